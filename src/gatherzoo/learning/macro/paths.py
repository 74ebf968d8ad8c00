"""Shortest walks on the env's move graph: the macro mode's travel times and paths (numba).

The graph is the env's own: a node per mission cell (flat index ``row * cols + col``), an
edge for each move that :attr:`gatherzoo.mission.layout.Layout.move_mask` allows a resting
agent (the 8 moves of :data:`gatherzoo.grid.fmm.MOVES`; a diagonal is refused when both cells
beside the corner it cuts are blocked), as long as the env's mover takes over it: 1 cell
orthogonally, sqrt(2) diagonally. A travel time here is the exact length of a walk an agent can
make, move by move. The allowed moves are symmetric (a move's reverse ends on its start cell
and cuts the same corner), so the time from ``a`` to ``b`` is the time from ``b`` to ``a``.

Lengths are integers, :data:`ORTH` per orthogonal move and :data:`DIAG` per diagonal
(``round(sqrt(2) * ORTH)``, within 3e-7 of it), so walks of equal length tie exactly whatever
the order of their moves, and every comparison is exact.

* :meth:`PathSearch.nearest` -- one bounded Dijkstra from a source cell to a list of goal
  cells, on a bucket queue one orthogonal move wide (a cell cannot shorten another of its
  bucket, so buckets settle in any order; edges reach the next two buckets only). It stops
  once ``need`` goals are settled, with every cell of the bucket of the last of them: the
  ``need`` nearest goals, and any as near, get their exact lengths, the others -1.
* :meth:`PathSearch.path` -- the cells of a shortest walk from the last search's source to a
  cell it settled, read backwards along its parent pointers.
* :meth:`PathSearch.walk` -- A* to one goal and its path. The heuristic is the octile
  distance (exact on open ground and consistent), or, given a landmark table (``lm``,
  :mod:`gatherzoo.learning.macro.landmarks`), the larger of it and the landmark bounds (each
  consistent, so their maximum is); it is computed once per cell a search reaches. Ties go
  deeper first, so on open ground it walks straight on. The queue is a binary heap whose rows
  hold each entry's f, g and cell, so a comparison reads the heap, not the cell arrays.
* :meth:`PathSearch.field` -- the lengths from one cell to every cell (a full search).

Deterministic: a cell's parent is the first neighbour that reached it at its final length
(the order of the queue depends only on the inputs). The scratch arrays (lengths, parents,
queues) are allocated once per layout and never cleared: each search stamps what it touches
with a new epoch.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from gatherzoo.grid.arrays import BoolArray, IntArray
from gatherzoo.grid.fmm import MOVES

__all__ = [
    "DIAG",
    "ORTH",
    "PathSearch",
    "UInt8Array",
    "astar",
    "bound",
    "move_bits",
    "octile",
    "step_action",
    "trace",
]

UInt8Array = npt.NDArray[np.uint8]

ORTH = 1_000_000
"""An orthogonal move in the searches' integer length units."""
DIAG = round(math.sqrt(2.0) * ORTH)
"""A diagonal move in the same units."""
_DR = tuple(int(x) for x in MOVES[:, 0])
_DC = tuple(int(x) for x in MOVES[:, 1])
_LEN = tuple(DIAG if k % 2 else ORTH for k in range(8))
_SETTLED = -2


def move_bits(move_mask: BoolArray) -> UInt8Array:
    """``(rows * cols,)`` uint8: bit ``a`` set where ``move_mask[r, c, a + 1]`` (move ``a + 1``)."""
    rows, cols, _ = move_mask.shape
    bits = np.zeros(rows * cols, dtype=np.uint8)
    for a in range(8):
        bits |= move_mask[:, :, a + 1].reshape(-1).astype(np.uint8) << np.uint8(a)
    return bits


@njit(cache=True)
def step_action(cols: int, u: int, v: int) -> int:
    """The env action (1..8) of the move from flat cell ``u`` to its 8-neighbour ``v``."""
    dr = v // cols - u // cols
    dc = v % cols - u % cols
    for a in range(8):
        if _DR[a] == dr and _DC[a] == dc:
            return a + 1
    return 0


@njit(cache=True)
def _nearest(
    bits: UInt8Array,
    cols: int,
    src: int,
    goals: IntArray,
    need: int,
    epoch: int,
    seen: IntArray,
    done: IntArray,
    dist: IntArray,
    parent: IntArray,
    ring: IntArray,
    goal_stamp: IntArray,
    goal_count: IntArray,
    out: IntArray,
) -> int:
    """Bucket-queue Dijkstra from ``src`` (module docstring); ``out[g]`` the length of
    ``goals[g]`` or -1. Returns the cells settled."""
    for g in range(len(goals)):
        cell = goals[g]
        if goal_stamp[cell] != epoch:
            goal_stamp[cell] = epoch
            goal_count[cell] = 0
        goal_count[cell] += 1
        out[g] = -1
    fill = np.zeros(3, dtype=np.int64)
    seen[src] = epoch
    dist[src] = 0
    parent[src] = src
    ring[0, 0] = src
    fill[0] = 1
    k = 0
    settled = 0
    found = 0
    while fill[0] + fill[1] + fill[2] > 0:
        b = k % 3
        while fill[b] > 0:
            fill[b] -= 1
            u = ring[b, fill[b]]
            du = dist[u]
            if done[u] == epoch or du // ORTH != k:
                continue  # settled already, or queued again at a shorter length
            done[u] = epoch
            settled += 1
            if goal_stamp[u] == epoch:
                found += goal_count[u]
            m = bits[u]
            for a in range(8):
                if not (m >> a) & 1:
                    continue
                v = u + _DR[a] * cols + _DC[a]
                nd = du + _LEN[a]
                if seen[v] == epoch and (done[v] == epoch or nd >= dist[v]):
                    continue
                seen[v] = epoch
                dist[v] = nd
                parent[v] = u
                bv = (nd // ORTH) % 3
                ring[bv, fill[bv]] = v
                fill[bv] += 1
        if found >= need:
            break
        k += 1
    for g in range(len(goals)):
        if done[goals[g]] == epoch:
            out[g] = dist[goals[g]]
    return settled


@njit(cache=True)
def octile(u: int, v: int, cols: int) -> int:
    """The octile distance between flat cells ``u`` and ``v``: their walk on open ground."""
    dr = abs(u // cols - v // cols)
    dc = abs(u % cols - v % cols)
    return ORTH * max(dr, dc) + (DIAG - ORTH) * min(dr, dc)


@njit(cache=True)
def bound(lm: IntArray, cols: int, v: int, goal: int) -> int:
    """A* heuristic: the larger of the octile distance and the landmark bounds
    ``|d_l(v) - d_l(goal)|`` (``lm[cell, l]``, :mod:`gatherzoo.learning.macro.landmarks`)."""
    return _bound(lm, v, lm[goal], abs(v // cols - goal // cols), abs(v % cols - goal % cols))


@njit(cache=True)
def _bound(lm: IntArray, v: int, to: IntArray, dr: int, dc: int) -> int:
    """:func:`bound` of cell ``v`` at ``(dr, dc)`` from a goal whose landmark times are ``to``."""
    h = ORTH * max(dr, dc) + (DIAG - ORTH) * min(dr, dc)
    for k in range(len(to)):
        a, b = lm[v, k], to[k]
        d = a - b if a > b else b - a
        if d > h:
            h = d
    return int(h)


@njit(cache=True)
def _before(fa: int, ga: int, ca: int, fb: int, gb: int, cb: int) -> bool:
    """A* queue order: lower f, then higher g (deeper), then the lower cell."""
    if fa != fb:
        return fa < fb
    if ga != gb:
        return ga > gb
    return ca < cb


@njit(cache=True)
def _put(heap: IntArray, where: IntArray, i: int, f: int, g: int, cell: int) -> None:
    heap[0, i] = f
    heap[1, i] = g
    heap[2, i] = cell
    where[cell] = i


@njit(cache=True)
def _sift_up(heap: IntArray, where: IntArray, i: int) -> None:
    """Moves heap entry ``i`` up to its place (the queue's rows: f, g, cell)."""
    hf, hg, hc = heap[0], heap[1], heap[2]
    f, g, cell = hf[i], hg[i], hc[i]
    while i > 0:
        up = (i - 1) >> 1
        if not _before(f, g, cell, hf[up], hg[up], hc[up]):
            break
        _put(heap, where, i, hf[up], hg[up], hc[up])
        i = up
    _put(heap, where, i, f, g, cell)


@njit(cache=True)
def _sift_down(heap: IntArray, where: IntArray, n: int) -> None:
    """Moves heap entry 0 down to its place among the first ``n``."""
    hf, hg, hc = heap[0], heap[1], heap[2]
    i = 0
    f, g, cell = hf[0], hg[0], hc[0]
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        d = child + 1
        if d < n and _before(hf[d], hg[d], hc[d], hf[child], hg[child], hc[child]):
            child = d
        c = child
        if not _before(hf[c], hg[c], hc[c], f, g, cell):
            break
        _put(heap, where, i, hf[c], hg[c], hc[c])
        i = child
    _put(heap, where, i, f, g, cell)


@njit(cache=True)
def astar(
    bits: UInt8Array,
    cols: int,
    lm: IntArray,
    src: int,
    goal: int,
    epoch: int,
    seen: IntArray,
    done: IntArray,
    dist: IntArray,
    f: IntArray,
    parent: IntArray,
    where: IntArray,
    heap: IntArray,
) -> int:
    """A* from ``src`` to ``goal`` (module docstring); the goal's length, -1 if unreachable.

    The heuristic is the octile distance, or the larger landmark bound when ``lm`` (cells x
    landmarks, travel times from each landmark; no columns: none) has landmarks
    (:mod:`gatherzoo.learning.macro.landmarks`), computed once per cell reached. Marks settled
    cells ``done[cell] = epoch``, the goal included, so :func:`trace` reads the walk from
    ``parent``."""
    to = lm[goal]
    gr, gc = goal // cols, goal % cols
    seen[src] = epoch
    dist[src] = 0
    f[src] = bound(lm, cols, src, goal)
    parent[src] = src
    _put(heap, where, 0, f[src], 0, src)
    n = 1
    while n > 0:
        u = heap[2, 0]
        n -= 1
        where[u] = _SETTLED
        done[u] = epoch
        if n > 0:
            heap[0, 0], heap[1, 0], heap[2, 0] = heap[0, n], heap[1, n], heap[2, n]
            _sift_down(heap, where, n)
        if u == goal:
            return int(dist[u])
        m = bits[u]
        du = dist[u]
        ur, uc = u // cols, u % cols
        for a in range(8):
            if not (m >> a) & 1:
                continue
            v = u + _DR[a] * cols + _DC[a]
            nd = du + _LEN[a]
            fresh = seen[v] != epoch
            if fresh:
                f[v] = nd + _bound(lm, v, to, abs(ur + _DR[a] - gr), abs(uc + _DC[a] - gc))
            elif where[v] == _SETTLED or nd >= dist[v]:
                continue
            else:
                f[v] += nd - dist[v]  # the same heuristic, a shorter length
            dist[v] = nd
            parent[v] = u
            if fresh:
                seen[v] = epoch
                i = n
                n += 1
            else:
                i = where[v]
            heap[0, i], heap[1, i], heap[2, i] = f[v], nd, v
            _sift_up(heap, where, i)
    return -1


@njit(cache=True)
def trace(parent: IntArray, src: int, goal: int, out: IntArray) -> int:
    """Writes the cells ``src .. goal`` of the parent chain into ``out``; returns their count,
    or minus the count when ``out`` is too short (then nothing is written)."""
    n = 1
    v = goal
    while v != src:
        v = parent[v]
        n += 1
    if n > len(out):
        return -n
    v = goal
    for i in range(n - 1, -1, -1):
        out[i] = v
        v = parent[v]
    return n


class PathSearch:
    """Scratch arrays for searches on one layout's move graph (see the module docstring)."""

    def __init__(self, move_mask: BoolArray) -> None:
        rows, cols, _ = move_mask.shape
        self.rows, self.cols = int(rows), int(cols)
        size = rows * cols
        self.bits = move_bits(np.asarray(move_mask, dtype=np.bool_))
        self.seen = np.zeros(size, dtype=np.int64)
        self.done = np.zeros(size, dtype=np.int64)
        self.dist = np.zeros(size, dtype=np.int64)
        self.f = np.zeros(size, dtype=np.int64)
        self.parent = np.zeros(size, dtype=np.int64)
        self.where = np.zeros(size, dtype=np.int64)
        self.heap = np.zeros((3, size), dtype=np.int64)
        """A*'s queue: rows f, g and cell of each entry (ordered where they are compared)."""
        self.ring = np.zeros((3, size), dtype=np.int64)
        self.goal_stamp = np.zeros(size, dtype=np.int64)
        self.goal_count = np.zeros(size, dtype=np.int64)
        self.buf = np.zeros(size, dtype=np.int64)
        """Room for any walk (a walk visits a cell at most once)."""
        self.lm = np.zeros((size, 0), dtype=np.int64)
        """Landmark travel times for the A* heuristic (none: octile distance only)."""
        self.epoch = 0
        self.src = -1
        self.settled = 0
        """Cells settled by the last :meth:`nearest` (its cost)."""

    def flat(self, r: int, c: int) -> int:
        return r * self.cols + c

    def next_epoch(self) -> int:
        self.epoch += 1
        return self.epoch

    def nearest(self, src: int, goals: IntArray, need: int) -> IntArray:
        """Lengths (units of :data:`ORTH`) from flat cell ``src`` to the flat cells ``goals``:
        exact for the ``need`` nearest and any as near as the last of them, -1 for the rest."""
        out = np.full(len(goals), -1, dtype=np.int64)
        if not len(goals):
            return out
        self.src = src
        self.settled = _nearest(
            self.bits, self.cols, src, np.ascontiguousarray(goals, dtype=np.int64), need,
            self.next_epoch(), self.seen, self.done, self.dist, self.parent, self.ring,
            self.goal_stamp, self.goal_count, out,
        )  # fmt: skip
        return out

    def field(self, src: int) -> IntArray:
        """Lengths from ``src`` to every cell (a full search), -1 where no walk leads."""
        self.nearest(src, np.array([src], dtype=np.int64), 2)  # never satisfied: settles all
        out: IntArray = np.where(self.done == self.epoch, self.dist, -1)
        return out

    def path(self, goal: int) -> IntArray:
        """Flat cells of a shortest walk from the last search's source to ``goal``."""
        if self.done[goal] != self.epoch:
            raise ValueError(f"path: cell {goal} was not settled by the last search")
        out = np.empty(256, dtype=np.int64)
        n = trace(self.parent, self.src, goal, out)
        if n < 0:
            out = np.empty(-n, dtype=np.int64)
            n = trace(self.parent, self.src, goal, out)
        return out[:n]

    def walk(self, src: int, goal: int) -> tuple[int, IntArray]:
        """(length in units of :data:`ORTH`, flat cells) of a shortest walk (A*)."""
        self.src = src
        n = astar(
            self.bits, self.cols, self.lm, src, goal, self.next_epoch(), self.seen, self.done,
            self.dist, self.f, self.parent, self.where, self.heap,
        )  # fmt: skip
        if n < 0:
            raise ValueError(f"walk: cell {goal} cannot be reached from cell {src}")
        return n, self.path(goal)
