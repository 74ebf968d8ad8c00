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
* :meth:`PathSearch.walk` -- A* to one goal (octile distance as the heuristic: exact on open
  ground and consistent; ties go deeper first, so on open ground it walks straight on) and its
  path.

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

__all__ = ["DIAG", "ORTH", "PathSearch", "UInt8Array", "move_bits", "step_action"]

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
def _octile(u: int, v: int, cols: int) -> int:
    dr = abs(u // cols - v // cols)
    dc = abs(u % cols - v % cols)
    return ORTH * max(dr, dc) + (DIAG - ORTH) * min(dr, dc)


@njit(cache=True)
def _first(f: IntArray, g: IntArray, a: int, b: int) -> bool:
    """A* queue order: lower f, then higher g (deeper), then the lower cell."""
    if f[a] != f[b]:
        return bool(f[a] < f[b])
    if g[a] != g[b]:
        return bool(g[a] > g[b])
    return a < b


@njit(cache=True)
def _sift_up(heap: IntArray, where: IntArray, f: IntArray, g: IntArray, i: int) -> None:
    node = heap[i]
    while i > 0:
        up = (i - 1) >> 1
        q = heap[up]
        if not _first(f, g, node, q):
            break
        heap[i] = q
        where[q] = i
        i = up
    heap[i] = node
    where[node] = i


@njit(cache=True)
def _sift_down(heap: IntArray, where: IntArray, f: IntArray, g: IntArray, n: int) -> None:
    i = 0
    node = heap[0]
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        if child + 1 < n and _first(f, g, heap[child + 1], heap[child]):
            child += 1
        if not _first(f, g, heap[child], node):
            break
        heap[i] = heap[child]
        where[heap[i]] = i
        i = child
    heap[i] = node
    where[node] = i


@njit(cache=True)
def astar(
    bits: UInt8Array,
    cols: int,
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

    Marks settled cells ``done[cell] = epoch``, the goal included, so :func:`trace` reads the
    walk from ``parent``."""
    seen[src] = epoch
    dist[src] = 0
    f[src] = _octile(src, goal, cols)
    parent[src] = src
    heap[0] = src
    where[src] = 0
    n = 1
    while n > 0:
        u = heap[0]
        n -= 1
        where[u] = _SETTLED
        done[u] = epoch
        if n > 0:
            heap[0] = heap[n]
            _sift_down(heap, where, f, dist, n)
        if u == goal:
            return int(dist[u])
        m = bits[u]
        du = dist[u]
        for a in range(8):
            if not (m >> a) & 1:
                continue
            v = u + _DR[a] * cols + _DC[a]
            nd = du + _LEN[a]
            fresh = seen[v] != epoch
            if not fresh and (where[v] == _SETTLED or nd >= dist[v]):
                continue
            dist[v] = nd
            f[v] = nd + _octile(v, goal, cols)
            parent[v] = u
            if fresh:
                seen[v] = epoch
                heap[n] = v
                n += 1
                _sift_up(heap, where, f, dist, n - 1)
            else:
                _sift_up(heap, where, f, dist, where[v])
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
        self.heap = np.zeros(size, dtype=np.int64)
        self.ring = np.zeros((3, size), dtype=np.int64)
        self.goal_stamp = np.zeros(size, dtype=np.int64)
        self.goal_count = np.zeros(size, dtype=np.int64)
        self.buf = np.zeros(size, dtype=np.int64)
        """Room for any walk (a walk visits a cell at most once)."""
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
            self.bits, self.cols, src, goal, self.next_epoch(), self.seen, self.done,
            self.dist, self.f, self.parent, self.where, self.heap,
        )  # fmt: skip
        if n < 0:
            raise ValueError(f"walk: cell {goal} cannot be reached from cell {src}")
        return n, self.path(goal)
