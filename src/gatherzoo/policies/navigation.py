"""Distance fields and path following for the expert policy (paper Sect. 3.2 and 6.1).

The paper's workers read their routing costs "from the FMM gradient" (Sect. 6.1) and follow
its steepest descent. Running a full-map FMM per agent per step would cost far more than the
environment itself, so the expert keeps three kinds of fields, all built with
:func:`gatherzoo.grid.fmm.travel_time` and turned into per-cell descent actions with the env's own
rule (:func:`gatherzoo.grid.fmm.descent_actions`, the rule of :func:`gatherzoo.grid.fmm.descend`):

* **The OC's field** -- the env's static ``Layout.oc_time`` / ``oc_action`` (computed once per
  map by the env). It is also the descent that produced the collectors' paths (Sect. 5.3: the
  paths descend ``D_OC`` from ``x_col``), so descending it from a cell of a collector's path
  follows that path back to the OC -- what a worker does when its collector fails (Sect. 6.2).
* **Anchor fields** (:class:`FullField`) -- full-map fields from a few fixed cells per
  worker: its segment centroid and its delivery cell on the collector path. They depend only
  on the plan, so they are computed once per plan and shared by every episode.
* **Work-area fields** (:class:`WorkArea`) -- per-goal fields computed on the sub-grid of the
  worker's bounding box (its segment and its delivery cell, padded by ``pad`` cells), kept in
  an LRU cache. Goals lie in the segment, so their fields are small narrow computations:
  a 60 x 60 box costs a fraction of a millisecond instead of ~10 ms for a 220 x 300 map.

Choices the paper leaves open: a cell outside the box (or cut off from the target inside it)
falls back to the anchor field of the segment centroid, so the worker first walks back into
its segment; the routing cost of such a start is ``D_centroid(start) + D_goal(centroid)`` (an
upper bound by the triangle inequality). The distances a field reports (:meth:`FullField.time`,
:meth:`WorkArea.time`) are the lengths of the paths its descent actions walk
(:func:`gatherzoo.grid.fmm.descent_lengths`), not the FMM values: an 8-neighbour path is about 5%
longer than the geodesic on the paper's maps (8-13 cells on the far segments of paper-a), and a
worker that timed its trip by the FMM value reached a 5-13 s link window of its collector
late. Distances are in cells; the expert converts them to seconds with the scenario's speed.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from gatherzoo.grid.fmm import MOVES, descent_actions, descent_lengths, travel_time
from gatherzoo.utils.checks import integer

__all__ = ["FullField", "WorkArea", "greedy_step"]

Cell = tuple[int, int]


class FullField:
    """A full-map FMM field from ``cell`` over ``free``, its descent actions (0 at the cell)
    and the length of the path they walk from every cell (``walk``, cells)."""

    __slots__ = ("actions", "cell", "times", "walk")

    def __init__(self, free: np.ndarray, cell: Cell) -> None:
        self.cell = (int(cell[0]), int(cell[1]))
        self.times = travel_time(free, self.cell)
        self.actions = descent_actions(self.times)
        self.walk = descent_lengths(self.times, self.actions)

    def time(self, pos: Cell) -> float:
        """Cells the descent walks from ``pos`` to the cell."""
        return float(self.walk[pos])

    def action(self, pos: Cell) -> int:
        return int(self.actions[pos])


class WorkArea:
    """Cached FMM fields of target cells on one worker's bounding box (a sub-grid of the map).

    ``mask`` marks the cells the box must cover (the segment and its delivery cell); the box is
    their bounding box padded by ``pad`` cells, clipped to the map. Targets must lie in the box.
    """

    def __init__(self, free: np.ndarray, mask: np.ndarray, pad: int, cache: int = 256) -> None:
        if mask.shape != free.shape:
            raise ValueError(f"WorkArea: mask shape {mask.shape} != map shape {free.shape}")
        rr, cc = np.nonzero(mask)
        if rr.size == 0:
            raise ValueError("WorkArea: mask is empty (a worker segment without cells)")
        pad = integer("WorkArea pad", pad, low=0)
        self.r0 = max(0, int(rr.min()) - pad)
        self.c0 = max(0, int(cc.min()) - pad)
        self.r1 = min(free.shape[0], int(rr.max()) + pad + 1)
        self.c1 = min(free.shape[1], int(cc.max()) + pad + 1)
        self.free = np.ascontiguousarray(free[self.r0 : self.r1, self.c0 : self.c1])
        self._cache_size = int(cache)
        self._fields: OrderedDict[Cell, tuple[np.ndarray, np.ndarray, np.ndarray]] = OrderedDict()
        self.computed = 0
        """Fields computed so far (cache misses), for the benchmark."""

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape

    def contains(self, pos: Cell) -> bool:
        inside: bool = self.r0 <= pos[0] < self.r1 and self.c0 <= pos[1] < self.c1
        return inside

    def _field(self, target: Cell) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(times, actions, walk)`` towards ``target`` on the box."""
        f = self._fields.get(target)
        if f is not None:
            self._fields.move_to_end(target)
            return f
        if not self.contains(target):
            raise ValueError(
                f"WorkArea: target {target} is outside the box rows [{self.r0}, {self.r1}) "
                f"x cols [{self.c0}, {self.c1})"
            )
        local = (target[0] - self.r0, target[1] - self.c0)
        times = travel_time(self.free, local)
        actions = descent_actions(times)
        f = (times, actions, descent_lengths(times, actions))
        self.computed += 1
        self._fields[target] = f
        if len(self._fields) > self._cache_size:
            self._fields.popitem(last=False)
        return f

    def time(self, pos: Cell, target: Cell) -> float:
        """Cells the descent walks from ``pos`` to ``target`` in the box (inf: outside, cut off)."""
        if not self.contains(pos):
            return float("inf")
        return float(self._field(target)[2][pos[0] - self.r0, pos[1] - self.c0])

    def times_to(self, target: Cell, cells: np.ndarray) -> np.ndarray:
        """:meth:`time` from each of ``cells`` ``(k, 2)`` (all inside the box) to ``target``."""
        t = self._field(target)[2]
        times: np.ndarray = t[cells[:, 0] - self.r0, cells[:, 1] - self.c0]
        return times

    def action(self, pos: Cell, target: Cell) -> int | None:
        """The descent action toward ``target``; None when ``pos`` is outside or cut off."""
        if not self.contains(pos):
            return None
        times, actions, _ = self._field(target)
        lr, lc = pos[0] - self.r0, pos[1] - self.c0
        if not np.isfinite(times[lr, lc]):
            return None
        return int(actions[lr, lc])


def greedy_step(pos: Cell, target: Cell, allowed: np.ndarray) -> int:
    """The allowed move (1..8) that brings ``pos`` closest to ``target`` (Euclidean), or 0.

    Used over short distances only (a worker following a collector it is linked with, which
    is within ``d_com`` and line of sight). Returns 0 when no move gets strictly closer.
    """
    best, best_d = 0, (pos[0] - target[0]) ** 2 + (pos[1] - target[1]) ** 2
    for k in range(8):
        if not allowed[k + 1]:
            continue
        r, c = pos[0] + int(MOVES[k, 0]), pos[1] + int(MOVES[k, 1])
        d = (r - target[0]) ** 2 + (c - target[1]) ** 2
        if d < best_d:
            best, best_d = k + 1, d
    return best
