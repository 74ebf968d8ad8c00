"""Landmark lower bounds (ALT) on the move graph, and the exact ranking they prune (numba).

ALT (A*, landmarks, triangle inequality; Goldberg & Harrelson, SODA 2005): the exact walking
time ``d_L`` from each of a few landmark cells to every cell of the move graph of
:mod:`gatherzoo.learning.macro.paths` gives, by the triangle inequality on a symmetric graph,
the lower bound ``|d_L(u) - d_L(v)| <= d(u, v)``. The bound used here is the largest over the
landmarks and the octile distance (exact on open ground): each term is a consistent A*
heuristic, and so is their maximum.

* :class:`Landmarks` -- ``dist[cell, l]``, the travel times of :data:`LANDMARKS` landmarks
  chosen by farthest-point selection (the first is the cell farthest from the lowest mission
  cell, each next one the cell farthest from all chosen so far: landmarks "behind" goals give
  tight bounds). Built once per move graph in a few full Dijkstra passes and shared by every
  env of a process through :data:`LANDMARK_TABLES`, keyed by a hash of the graph (a build
  takes a fraction of a second on ``paper-a``, less than reading the table from disk would,
  so nothing is written to disk).
* :func:`rank_walks` -- the K nearest of a list of goals by exact walking time, and the walks
  to them. Goals are taken in the order of their lower bounds; each gets an exact A* search
  with the ALT heuristic (:func:`gatherzoo.learning.macro.paths.astar`); the loop stops once K
  lengths are known and the next lower bound exceeds the K-th of them. A goal left out cannot
  be nearer than the K-th, or tie with it, so the result is the one of a Dijkstra from the
  source that settles every goal: the K smallest lengths, ties in the given order. Cells
  that landmark 0 does not reach lie in another component of the graph than those it does:
  a goal on the other side is unreachable and never searched.
"""

from __future__ import annotations

import hashlib

import numpy as np
from numba import njit

from gatherzoo.grid.arrays import IntArray
from gatherzoo.learning.macro.paths import PathSearch, UInt8Array, astar, bound, trace
from gatherzoo.utils.caching import LRUCache

__all__ = [
    "LANDMARKS",
    "LANDMARK_TABLES",
    "LANDMARK_TABLE_CACHE_SIZE",
    "Landmarks",
    "landmarks_for",
    "lower_bound",
    "rank_walks",
]

LANDMARKS = 32
"""Landmarks per move graph: more tighten the bounds, and cost a load per landmark per cell
an A* search touches."""
_FAR = np.iinfo(np.int64).max


class Landmarks:
    """Travel times from :data:`LANDMARKS` landmark cells to every cell (module docstring)."""

    def __init__(self, search: PathSearch, count: int = LANDMARKS) -> None:
        size = search.rows * search.cols
        cells = np.flatnonzero(search.bits)
        self.cells = np.zeros(0, dtype=np.int64)
        self.dist = np.full((size, 0), -1, dtype=np.int64)
        if not len(cells):
            return
        rows: list[tuple[int, IntArray]] = []
        nearest = search.field(int(cells[0]))  # -1 off landmark 0's component, never chosen
        for _ in range(count):
            start = int(np.argmax(nearest))
            if nearest[start] <= 0:
                break  # every reachable cell is a landmark
            d = search.field(start)
            rows.append((start, d))
            nearest = np.where(d < 0, -1, np.minimum(nearest, d))
        self.cells = np.array([c for c, _ in rows], dtype=np.int64)
        table = np.stack([d for _, d in rows], axis=1)
        small = table.max(initial=0) < np.iinfo(np.int32).max  # half the memory per cell
        self.dist = np.ascontiguousarray(table, dtype=np.int32 if small else np.int64)


LANDMARK_TABLE_CACHE_SIZE = 8
LANDMARK_TABLES: LRUCache[bytes, Landmarks] = LRUCache(LANDMARK_TABLE_CACHE_SIZE, "landmark tables")
"""Landmark tables per move graph (:data:`LANDMARKS` int32 columns: 8.4 MB for ``paper-a``;
listed with the package's other caches in :mod:`gatherzoo.planner.cache`)."""


def landmarks_for(search: PathSearch) -> Landmarks:
    """The (shared) landmark table of ``search``'s move graph."""
    h = hashlib.sha256(np.int64(search.cols).tobytes() + search.bits.tobytes()).digest()
    return LANDMARK_TABLES.get_or_compute(h, lambda: Landmarks(search))


@njit(cache=True)
def lower_bound(lm: IntArray, cols: int, u: int, v: int) -> int:
    """A lower bound of the walking time from ``u`` to ``v`` (module docstring); -1 when
    landmark 0 reaches one of them and not the other (no walk joins them)."""
    if lm.shape[1] and (lm[u, 0] < 0) != (lm[v, 0] < 0):
        return -1
    return bound(lm, cols, u, v)


@njit(cache=True)
def rank_walks(
    bits: UInt8Array,
    cols: int,
    lm: IntArray,
    src: int,
    goals: IntArray,
    k: int,
    epoch: int,
    seen: IntArray,
    done: IntArray,
    dist: IntArray,
    f: IntArray,
    parent: IntArray,
    where: IntArray,
    heap: IntArray,
    buf: IntArray,
    walks: IntArray,
    walk_cum: IntArray,
    walk_n: IntArray,
    lengths: IntArray,
    order: IntArray,
) -> tuple[int, int, int]:
    """The K nearest ``goals`` from ``src`` (module docstring).

    ``lengths[g]`` the exact length of goal ``g`` or -1 (not searched or unreachable);
    ``order[:n]`` the ranked goals; ``walks[g, :walk_n[g]]`` (cells) and ``walk_cum`` (lengths
    from ``src``) the walk to each searched goal. Returns ``(n, epoch, need)``: ``need`` -1, or
    the length a walk needs when ``walks`` is too short for it (then nothing is ranked)."""
    ng = len(goals)
    lb = np.empty(ng, dtype=np.int64)
    by_lb = np.empty(ng, dtype=np.int64)
    m = 0
    for g in range(ng):
        lengths[g] = -1
        h = lower_bound(lm, cols, src, goals[g])
        if h < 0:
            continue
        lb[g] = h
        j = m  # insertion by (bound, index): stable
        while j > 0 and lb[by_lb[j - 1]] > h:
            by_lb[j] = by_lb[j - 1]
            j -= 1
        by_lb[j] = g
        m += 1
    known = 0
    kth = _FAR  # the k-th smallest length known so far
    for q in range(m):
        g = by_lb[q]
        if known >= k and lb[g] > kth:
            break
        epoch += 1
        d = astar(bits, cols, lm, src, goals[g], epoch, seen, done, dist, f, parent, where, heap)
        if d < 0:
            continue
        steps = trace(parent, src, goals[g], buf)
        if steps > walks.shape[1]:
            return 0, epoch, steps
        for s in range(steps):
            walks[g, s] = buf[s]
            walk_cum[g, s] = dist[buf[s]]
        walk_n[g] = steps
        lengths[g] = d
        known += 1
        if known >= k:
            kth = _kth(lengths, ng, k)
    n = 0
    for g in range(ng):  # insertion by (length, index), the first k kept
        if lengths[g] < 0:
            continue
        j = min(n, k)
        while j > 0 and lengths[order[j - 1]] > lengths[g]:
            if j < k:
                order[j] = order[j - 1]
            j -= 1
        if j < k:
            order[j] = g
            n = min(n + 1, k)
    return n, epoch, -1


@njit(cache=True)
def _kth(lengths: IntArray, ng: int, k: int) -> int:
    """The k-th smallest of the non-negative ``lengths[:ng]`` (at least k of them)."""
    best = np.full(k, _FAR, dtype=np.int64)
    for g in range(ng):
        x = lengths[g]
        if x < 0 or x >= best[k - 1]:
            continue
        j = k - 1
        while j > 0 and best[j - 1] > x:
            best[j] = best[j - 1]
            j -= 1
        best[j] = x
    return int(best[k - 1])
