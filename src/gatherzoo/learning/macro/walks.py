"""Grid paths of the macro controller: candidates ranked by walking time, walks followed.

The ``paths = "grid"`` half of :class:`gatherzoo.learning.macro.controller.MacroController`
(its module docstring states the rules). :class:`GridWalks` keeps, per agent:

* the candidates of its last decision with their travel times and walks, from the exact
  ranking of :func:`gatherzoo.learning.macro.landmarks.rank_walks` (an A* search per goal in
  the order of their landmark bounds, each walk read back along its parent pointers);
* the walk it follows (``cells[i, :length[i]]``, lengths from its start in ``cum``, the index
  of the cell it stands on in ``at``, the cell it leads to in ``target``): the chosen
  candidate's walk, or an A* walk to a goal that has none (a handover partner) or that moved
  (a teammate heard at a new cell), or from a cell off the walk.

:func:`drive` turns every agent's macro into its primitive action in one call; the OC's
``upload`` follows the layout's descent toward the OC (``oc_action``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from numba import njit

from gatherzoo.grid.arrays import BoolArray, FloatArray, Int8Array, IntArray
from gatherzoo.learning.macro import kernels
from gatherzoo.learning.macro.landmarks import rank_walks
from gatherzoo.learning.macro.paths import ORTH, PathSearch, UInt8Array, astar, step_action, trace

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv


class Macros(Protocol):
    """What the walks read of the controller: its env, search and per-agent macro state
    (:class:`gatherzoo.learning.macro.controller.MacroController`)."""

    @property
    def bound(self) -> DataGatheringEnv: ...

    search: PathSearch | None
    kind: IntArray
    slot: IntArray
    mate: IntArray
    links: BoolArray
    oc_t: FloatArray
    oc_pos: IntArray
    dir_t: FloatArray
    dir_pos: IntArray


__all__ = ["GridWalks", "Macros", "drive"]

_UPLOAD_GOAL = -2  # the goal code of "walk down the OC's descent field"


@njit(cache=True)
def _goal(
    i: int,
    kind: IntArray,
    slot: IntArray,
    mate: IntArray,
    slot_cell: IntArray,
    link: BoolArray,
    oc_t: FloatArray,
    oc_pos: IntArray,
    dir_t: FloatArray,
    dir_pos: IntArray,
    cols: int,
) -> int:
    """Agent ``i``'s goal: a flat cell, :data:`_UPLOAD_GOAL`, or -1 (stay)."""
    km = kind[i]
    if km <= kernels.WAIT:
        return -1
    if km == kernels.UPLOAD:
        return _UPLOAD_GOAL
    if slot[i] >= 0:
        return int(slot_cell[slot[i], 0] * cols + slot_cell[slot[i], 1])
    j = mate[i]
    if j < 0 or link[i, j]:
        return -1
    r, c = kernels.heard_cell(i, j, oc_t, oc_pos, dir_t, dir_pos)
    return r * cols + c


@njit(cache=True)
def drive(
    bits: UInt8Array,
    lm: IntArray,
    oc_link: BoolArray,
    oc_action: Int8Array,
    kind: IntArray,
    slot: IntArray,
    mate: IntArray,
    pos: IntArray,
    enabled: BoolArray,
    move_left: FloatArray,
    slot_cell: IntArray,
    link: BoolArray,
    oc_t: FloatArray,
    oc_pos: IntArray,
    dir_t: FloatArray,
    dir_pos: IntArray,
    cells: IntArray,
    cum: IntArray,
    length: IntArray,
    at: IntArray,
    target: IntArray,
    epoch: int,
    seen: IntArray,
    done: IntArray,
    dist: IntArray,
    f: IntArray,
    parent: IntArray,
    where: IntArray,
    heap: IntArray,
    buf: IntArray,
    acts: IntArray,
) -> tuple[int, int]:
    """Every agent's primitive action (module docstring) into ``acts``.

    An agent at its goal stays; on its walk it takes the next move (stepping ``at`` on when it
    stands on the walk's next cell); elsewhere, or when its walk leads to another cell, it
    gets a new walk by A*. Returns ``(need, epoch)``: ``need`` -1, or the length a new walk
    needs when ``cells`` is too short for it (then nothing more is done); ``epoch`` the last
    search epoch used."""
    cols = oc_link.shape[1]
    for i in range(kind.shape[0]):
        acts[i] = 0
        if not enabled[i] or move_left[i] > 0:
            continue
        g = _goal(i, kind, slot, mate, slot_cell, link, oc_t, oc_pos, dir_t, dir_pos, cols)
        r0, c0 = pos[i, 0], pos[i, 1]
        p = r0 * cols + c0
        if g == _UPLOAD_GOAL:
            if not oc_link[r0, c0]:
                a = oc_action[r0, c0]
                acts[i] = a if a > 0 and (bits[p] >> (a - 1)) & 1 else 0
            continue
        if g < 0 or g == p:
            continue
        a = at[i]
        if target[i] == g and a + 1 < length[i] and cells[i, a + 1] == p:
            a += 1
            at[i] = a
        if target[i] != g or cells[i, a] != p or a + 1 >= length[i]:
            epoch += 1
            if astar(bits, cols, lm, p, g, epoch, seen, done, dist, f, parent, where, heap) < 0:
                target[i] = -1
                continue
            m = trace(parent, p, g, buf)
            if m > cells.shape[1]:
                return m, epoch
            for q in range(m):
                cells[i, q] = buf[q]
                cum[i, q] = dist[buf[q]]
            length[i] = m
            at[i] = 0
            target[i] = g
            a = 0
        acts[i] = step_action(cols, cells[i, a], cells[i, a + 1])
    return -1, epoch


@njit(cache=True)
def _countdown(
    kind: IntArray,
    slot: IntArray,
    mate: IntArray,
    pos: IntArray,
    slot_cell: IntArray,
    oc_t: FloatArray,
    oc_pos: IntArray,
    dir_t: FloatArray,
    dir_pos: IntArray,
    cols: int,
    cells: IntArray,
    cum: IntArray,
    length: IntArray,
    at: IntArray,
    target: IntArray,
    times: FloatArray,
) -> None:
    """The target's entry of ``times`` (cells): what is left of the walk to it, for the agents
    on a target macro whose walk leads to the target's cell (0 at it)."""
    for i in range(kind.shape[0]):
        k = kind[i] - kernels.TARGET
        if k < 0:
            continue
        if slot[i] >= 0:
            g = slot_cell[slot[i], 0] * cols + slot_cell[slot[i], 1]
        elif mate[i] >= 0:
            r, c = kernels.heard_cell(i, mate[i], oc_t, oc_pos, dir_t, dir_pos)
            g = r * cols + c
        else:
            continue
        p = pos[i, 0] * cols + pos[i, 1]
        if g == p:
            times[i, k] = 0.0
            continue
        if target[i] != g:
            continue
        a = at[i]
        if a + 1 < length[i] and cells[i, a + 1] == p:
            a += 1
        if cells[i, a] == p:
            times[i, k] = (cum[i, length[i] - 1] - cum[i, a]) / ORTH


class GridWalks:
    """Per-agent candidates' walks and followed walks (module docstring)."""

    def __init__(self, n: int, k: int, cap: int = 256) -> None:
        self.n, self.k = n, k
        self.time = np.zeros((n, k))
        self.cand_cells = np.zeros((n, k, cap), dtype=np.int64)
        self.cand_cum = np.zeros((n, k, cap), dtype=np.int64)
        self.cand_length = np.zeros((n, k), dtype=np.int64)
        self.cells = np.zeros((n, cap), dtype=np.int64)
        self.cum = np.zeros((n, cap), dtype=np.int64)
        self.length = np.zeros(n, dtype=np.int64)
        self.at = np.zeros(n, dtype=np.int64)
        self.target = np.full(n, -1, dtype=np.int64)
        self._acts = np.zeros(n, dtype=np.int64)
        # One decision's searched walks, per goal of the 2K (rank_walks' scratch).
        self._walks = np.zeros((2 * k, cap), dtype=np.int64)
        self._walk_cum = np.zeros((2 * k, cap), dtype=np.int64)
        self._walk_n = np.zeros(2 * k, dtype=np.int64)
        self._lengths = np.zeros(2 * k, dtype=np.int64)
        self._order = np.zeros(k, dtype=np.int64)

    def _grow(self, need: int) -> None:
        cap = self.cells.shape[1]
        while cap < need:
            cap *= 2
        pad = cap - self.cells.shape[1]
        if pad:
            self.cand_cells = np.pad(self.cand_cells, ((0, 0), (0, 0), (0, pad)))
            self.cand_cum = np.pad(self.cand_cum, ((0, 0), (0, 0), (0, pad)))
            self.cells = np.pad(self.cells, ((0, 0), (0, pad)))
            self.cum = np.pad(self.cum, ((0, 0), (0, pad)))
            self._walks = np.pad(self._walks, ((0, 0), (0, pad)))
            self._walk_cum = np.pad(self._walk_cum, ((0, 0), (0, pad)))

    def rank(
        self, search: PathSearch, i: int, pos: IntArray, cells: IntArray, items: IntArray,
        cand: IntArray,
    ) -> None:  # fmt: skip
        """``cand[i]``: the K of ``items`` (at ``cells``, in Euclidean order) nearest by walking
        time from ``pos``, ties in the given order (:func:`gatherzoo.learning.macro.landmarks.
        rank_walks`); their times and walks are kept."""
        cols = search.cols
        goals = np.ascontiguousarray(cells[:, 0] * cols + cells[:, 1], dtype=np.int64)
        src = int(pos[0]) * cols + int(pos[1])
        while True:
            n, search.epoch, need = rank_walks(
                search.bits, cols, search.lm, src, goals, self.k, search.epoch, search.seen,
                search.done, search.dist, search.f, search.parent, search.where, search.heap,
                search.buf, self._walks, self._walk_cum, self._walk_n, self._lengths,
                self._order,
            )  # fmt: skip
            if need < 0:
                break
            self._grow(need)
        sel = self._order[:n]
        cand[i, :n] = items[sel]
        self.time[i, :n] = self._lengths[sel] / ORTH
        m = self._walk_n[sel]
        width = int(m.max(initial=0))
        self.cand_cells[i, :n, :width] = self._walks[sel, :width]
        self.cand_cum[i, :n, :width] = self._walk_cum[sel, :width]
        self.cand_length[i, :n] = m

    def take(self, i: int, k: int) -> None:
        """Agent ``i`` follows the walk to its k-th candidate."""
        m = int(self.cand_length[i, k])
        self.cells[i, :m] = self.cand_cells[i, k, :m]
        self.cum[i, :m] = self.cand_cum[i, k, :m]
        self.length[i], self.at[i], self.target[i] = m, 0, self.cand_cells[i, k, m - 1]

    def drive(self, ctl: Macros) -> IntArray:
        """Every agent's primitive action for its macro (:func:`drive`)."""
        env, search = ctl.bound, ctl.search
        if search is None:  # pragma: no cover - reset() sets it in grid mode
            raise RuntimeError("GridWalks.drive: the controller has no path search")
        w, lay = env.world, env.layout
        while True:
            need, search.epoch = drive(
                search.bits, search.lm, lay.oc_link, lay.oc_action, ctl.kind, ctl.slot,
                ctl.mate, w.pos, w.enabled, w.move_left, w.slot_cell, ctl.links, ctl.oc_t,
                ctl.oc_pos, ctl.dir_t, ctl.dir_pos, self.cells, self.cum, self.length, self.at,
                self.target, search.epoch, search.seen, search.done, search.dist, search.f,
                search.parent, search.where, search.heap, search.buf, self._acts,
            )  # fmt: skip
            if need < 0:
                acts: IntArray = self._acts.copy()
                return acts
            self._grow(need)

    def times(self, ctl: Macros) -> FloatArray:
        """``(N, K)`` candidate times (cells) for the observation: those of each agent's last
        decision, its target's counting down along its walk."""
        w = ctl.bound.world
        out: FloatArray = self.time.copy()
        _countdown(
            ctl.kind, ctl.slot, ctl.mate, w.pos, w.slot_cell, ctl.oc_t, ctl.oc_pos, ctl.dir_t,
            ctl.dir_pos, ctl.bound.layout.cols, self.cells, self.cum, self.length,
            self.at, self.target, out,
        )  # fmt: skip
        return out
