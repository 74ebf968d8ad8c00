"""Synchronisation of a worker with a collector in movement (paper Sect. 6.2, Fig. 5).

A collector never stops: it travels its planned path OC -> ``x_col`` and back, so its
communication area (the cells within ``d_com`` and line of sight of it) moves with it. A worker
uploads in a *dynamic rendezvous area*: it must stay linked for the whole transmission of the
packages it holds. Sect. 6.2 distinguishes three behaviours by the transmission time against
the time the moving area covers the worker's rendezvous point (the "vertical section" of
Fig. 5a, here the *window* ``W`` at the point):

* **Intercepting** (``t_tx`` much lower than ``W``): the worker simply traverses the area; it
  must be in it by ``t_exit - t_tx`` and leaves as soon as its last package has crossed.
* **Waiting** (``t_tx`` about ``W``): the worker stands at the point and waits inside the area
  until it has transmitted; it must be there by ``t_exit - t_tx``.
* **Following** (``t_tx`` higher than ``W``): the worker is at the point when the area
  arrives (``t_enter``) and then follows the collector until the transmission is complete.

Choices the paper leaves open, made here:

* The planned trajectory (:class:`CollectorTrack`): the collector leaves the OC at ``t = 0``
  (or, for a hand-placed collector, from the first vertex of its cycle that matches its
  position at reset) and is on vertex ``k`` of its out-and-back cycle from its arrival there
  until its arrival at ``k + 1``, at ``speed`` cells/s along the 8-neighbour path (the env's
  motion rule: a move lasts ``length / speed``; time left in a step carries into the next move,
  so the plan does not drift). Its period is the cycle length over the speed, the planner's
  ``T_c``.
* The rendezvous point is the worker's delivery cell of the plan (``delivery_cell``: the path
  cell the planner associated with the segment). Its windows are the maximal time intervals in
  which the planned collector is within ``d_com`` (Euclidean, cell centres) and line of sight
  of the point, the env's link rule (:func:`gatherzoo.grid.links.linked`); they repeat with the
  period.
* Thresholds: ``INTERCEPT`` when the contact time needed is at most ``W / 2`` (the worker can
  cross half the area while transmitting), ``WAIT`` up to ``W``, ``FOLLOW`` beyond. The contact
  time needed for ``k`` packages is ``(k * ceil(t_tx / dt) + 1) * dt``: the env starts a
  transmission at the first step end with a link and completes each package after
  ``ceil(t_tx / dt)`` further linked steps (under ``tx_mode = "batch"`` all ``k`` cross
  together: ``(ceil(t_tx / dt) + 1) * dt``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from gatherzoo.grid.arrays import EPS
from gatherzoo.grid.links import linked_many

__all__ = ["CollectorTrack", "SyncMode", "choose_mode", "contact_time"]

Cell = tuple[int, int]


class SyncMode(str, Enum):
    """The three synchronisation behaviours of Sect. 6.2."""

    INTERCEPT = "intercept"
    WAIT = "wait"
    FOLLOW = "follow"


def contact_time(packages: int, tx_steps: int, dt: float, batch: bool = False) -> float:
    """Seconds of unbroken contact the env needs to pass ``packages`` packages (one per
    ``tx_steps`` steps, or all of them in one ``tx_steps`` under ``batch`` transmission)."""
    if packages <= 0:
        return 0.0
    return ((1 if batch else packages) * tx_steps + 1) * dt


def choose_mode(needed: float, window: float) -> SyncMode:
    """Sect. 6.2: intercept if ``needed <= window / 2``, wait if ``<= window``, else follow."""
    if needed < 0 or window < 0:
        raise ValueError(f"choose_mode: needed {needed!r} and window {window!r} must be >= 0")
    if needed <= 0.5 * window:
        return SyncMode.INTERCEPT
    if needed <= window:
        return SyncMode.WAIT
    return SyncMode.FOLLOW


class CollectorTrack:
    """The planned, periodic position of one collector on its path (see the module docstring).

    ``path`` is the plan's ``(L, 2)`` cells OC -> ``x_col`` (consecutive 8-neighbours); the
    cycle is ``path`` followed by ``path[-2:0:-1]`` (back to the OC without repeating it).
    ``t0`` is the time at which the collector stands on cycle vertex ``start``.
    """

    def __init__(self, path: np.ndarray, speed: float, *, start: int = 0, t0: float = 0.0) -> None:
        p = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        if len(p) == 0:
            raise ValueError("CollectorTrack: path is empty")
        if speed <= 0:
            raise ValueError(f"CollectorTrack: speed {speed!r}, expected > 0")
        steps = np.abs(np.diff(p, axis=0))
        if len(p) > 1 and (steps.max() > 1 or (steps.sum(axis=1) == 0).any()):
            raise ValueError("CollectorTrack: consecutive path cells must be 8-neighbours")
        self.path = p
        self.cycle = np.concatenate([p, p[-2:0:-1]]) if len(p) > 1 else p.copy()
        k = len(self.cycle)
        nxt = np.roll(self.cycle, -1, axis=0)
        lengths = np.hypot(*(nxt - self.cycle).T) if k > 1 else np.zeros(1)
        self.arrive = np.concatenate([[0.0], np.cumsum(lengths)[:-1]]) / speed
        """Arrival time at each cycle vertex within a period (vertex 0 at 0)."""
        self.period = float(lengths.sum() / speed)
        if not 0 <= start < k:
            raise ValueError(f"CollectorTrack: start {start!r}, expected a vertex in [0, {k})")
        self.t0 = float(t0) - float(self.arrive[start])
        """The time the planned collector stands on vertex 0 (moved by :meth:`anchor`)."""

    def anchor(self, t: float, vertex: int = 0) -> None:
        """Re-time the plan so that the collector stands on ``vertex`` at time ``t``.

        Used while a collector dwells at the OC to upload (the OC broadcasts its departure).
        Every window of the track moves by the change of :attr:`t0`.
        """
        self.t0 = float(t) - float(self.arrive[vertex])

    @property
    def moving(self) -> bool:
        return self.period > 0

    def vertex(self, t: float) -> int:
        """Index of the cycle vertex the planned collector stands on at time ``t``."""
        if not self.moving:
            return 0
        phase = (t - self.t0) % self.period
        return int(np.searchsorted(self.arrive, phase + EPS, side="right") - 1)

    def position(self, t: float) -> Cell:
        r, c = self.cycle[self.vertex(t)]
        return int(r), int(c)

    def in_range(self, free: np.ndarray, point: Cell, d_com: float) -> np.ndarray:
        """Per cycle vertex: is the planned collector linked with ``point`` there?

        The env's link rule, :func:`gatherzoo.grid.links.linked`.
        """
        return linked_many(free, np.asarray([point]), self.cycle, d_com)

    def windows(self, in_range: np.ndarray) -> list[tuple[float, float]]:
        """Link windows ``(enter, exit)`` within one period (phase times, relative to ``t0``).

        A window that wraps the period's end is returned once, with ``exit > period``. A
        collector that never moves and is in range gives ``[(0, inf)]``.
        """
        if not self.moving:
            return [(0.0, math.inf)] if in_range[0] else []
        k = len(in_range)
        if in_range.all():
            return [(0.0, math.inf)]
        ends = np.concatenate([self.arrive, [self.period]])
        out: list[tuple[float, float]] = []
        # start the scan at a vertex out of range so that every run is contiguous
        first = int(np.flatnonzero(~in_range)[0])
        i = 0
        while i < k:
            v = (first + i) % k
            if in_range[v]:
                j = i
                while j + 1 < k and in_range[(first + j + 1) % k]:
                    j += 1
                a = float(self.arrive[v])
                w = (first + j) % k
                b = float(ends[w + 1])
                if b <= a:
                    b += self.period
                out.append((a, b))
                i = j + 1
            else:
                i += 1
        return sorted(out)

    def upcoming(
        self, windows: list[tuple[float, float]], t_from: float, horizon: float
    ) -> list[tuple[float, float]]:
        """Absolute windows with ``exit > t_from`` and ``enter < t_from + horizon``, in order."""
        if not windows:
            return []
        if not self.moving or math.isinf(windows[0][1]):
            return [(t_from, math.inf)]
        out: list[tuple[float, float]] = []
        base = math.floor((t_from - self.t0) / self.period) - 1
        for n in range(int(base), int(base) + 3 + int(horizon / self.period) + 1):
            off = self.t0 + n * self.period
            for a, b in windows:
                if b + off > t_from and a + off < t_from + horizon:
                    out.append((a + off, b + off))
        return sorted(out)


@dataclass
class SyncEvent:
    """One delivery attempt of a collector worker (for tests and reports)."""

    worker: int
    collector: int
    mode: SyncMode
    window: tuple[float, float]
    packages: int
    t_planned: float
    t_linked: float | None = None
    t_done: float | None = None
    searched: bool = False
    """The worker fell back to following the collector's path (Sect. 6.2 faults)."""
    via_oc: bool = False
    """The packages ended at the OC directly (collector not found)."""
