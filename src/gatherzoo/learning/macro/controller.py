"""Macro-actions for workers and collectors, executed along shortest walks (MacDec-POMDP options).

The paper's robots execute temporally extended tasks (Sect. 6: a worker gathers a route of
goals, then meets its collector or uploads; a collector shuttles between the OC and its
workers). Learning over such options, which end at different times for different robots, is
the MacDec-POMDP setting (Amato et al., JAIR 2019; Xiao et al., CoRL 2019). A
:class:`MacroController` sits on a :class:`~gatherzoo.mission.data_gathering.DataGatheringEnv`,
keeps each agent's current macro, turns it into one primitive action per step, and says who
must choose a new one. :class:`gatherzoo.learning.macro.env.MacroEnv` (the ParallelEnv wrapper) and
:class:`gatherzoo.learning.macro.policy.MacroPolicy` (the policy interface on the primitive env)
share it.

Macros (one ``Discrete(4 + K)`` space for both roles, so one shared policy serves both):

====  ==========  =========================================  ===================================
id    name        worker                                     collector
====  ==========  =========================================  ===================================
0     continue    keep the current macro (the only choice    same
                  of an agent that is not at a decision
                  point)
1     wait        stay ``wait_s`` seconds                    same
2     upload      walk down the OC's FMM field until linked  go to the OC's link area and stay
                  to the OC, stay until nothing is held      until nothing is held
3     handover    walk to the nearest collector (as last     (masked)
                  heard) and stay linked until nothing is
                  held
4+k   target k    go to the k-th of the K nearest open,      go to the k-th of the K nearest
                  unclaimed requests and gather it           workers last heard holding packages
====  ==========  =========================================  ===================================

Choices:

* **Decision points.** An enabled agent at rest decides when it has no macro: at reset, when
  its macro completes (the request gathered, nothing held any more, the wait over), when its
  target is gone (the request claimed or taken by another, the teammate not found at the cell
  where it was last heard, a teammate disabled), or after ``max_macro_s`` seconds. An agent in
  the middle of a diagonal move finishes it first. Disabled agents never decide.
* **Candidates.** A worker's candidates exclude requests already taken, claimed in the env by
  another worker, or the target of another worker's macro; a worker may choose a request while
  it still holds packages (batching). Ranking: the ``2K`` nearest by Euclidean distance, then
  the K best by travel time (straight lines mislead in rooms joined by doors; see "Paths").
* **News.** What an agent knows of a teammate (cell, load) is the latest of what the OC heard
  (the teammate within the OC's link area, rebroadcast to all like the requests) and what it
  heard itself over a link (``d_com`` and line of sight), with the age of that news. The
  handover and the collector's target macro navigate to the *last-heard* cell.
* **Paths** (``MacroConfig.paths``). ``"grid"`` (the default for new configurations): travel
  times are exact walking times on the env's own move graph (1 cell orthogonally, sqrt 2
  diagonally, :mod:`gatherzoo.learning.macro.paths`). The ranking is exact and searches
  little: landmark lower bounds (ALT, :mod:`gatherzoo.learning.macro.landmarks`, a table per
  map built once per process) order the 2K goals, an A* search guided by them gives the exact
  walk to each in that order, and the searches stop once the next bound exceeds the K-th
  length found; the result is that of a Dijkstra that settles every goal. The chosen
  candidate's walk is followed move by move; an A* walk replaces it for a goal without one (a
  handover partner) or one that moved (a teammate heard at a new cell), or when the agent is
  off its walk (:mod:`gatherzoo.learning.macro.walks`). In the observation a target's time
  counts down along its walk; the other candidates keep the times of the decision. ``"fmm"``:
  FMM fields per target cell (:func:`gatherzoo.grid.fmm.travel_time`), steepest descent on them
  (:func:`gatherzoo.grid.fmm.descent_actions`), an LRU of ``cache`` fields, every candidate's
  time read afresh at each step. A saved policy that records no ``paths`` ran ``"fmm"``
  (:func:`saved_config`), so its settings reproduce its recorded figures. Either way the
  ``upload`` macro descends the layout's field toward the OC (``oc_action``).
* **Per-step work.** News, macro ends, the masks and the observation of all agents are numba
  kernels (:mod:`gatherzoo.learning.macro.kernels`).
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np
from gymnasium import spaces

from gatherzoo.grid.arrays import BoolArray, Cell, Float32Array, FloatArray, Int8Array, IntArray
from gatherzoo.grid.fmm import descent_actions, travel_time
from gatherzoo.grid.links import link_matrix
from gatherzoo.learning.macro import kernels
from gatherzoo.learning.macro.landmarks import landmarks_for
from gatherzoo.learning.macro.paths import PathSearch
from gatherzoo.learning.macro.walks import GridWalks
from gatherzoo.mission.world import RequestState, Role
from gatherzoo.utils.checks import integer, number, one_of

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv

__all__ = [
    "BASE_FEATURES",
    "CANDIDATE_FEATURES",
    "MATE_FEATURES",
    "Macro",
    "MacroConfig",
    "MacroController",
    "PathMode",
    "saved_config",
]


class Macro(IntEnum):
    """The fixed macro ids; ``TARGET + k`` is the k-th candidate."""

    CONTINUE = kernels.CONTINUE
    WAIT = kernels.WAIT
    UPLOAD = kernels.UPLOAD
    HANDOVER = kernels.HANDOVER
    TARGET = kernels.TARGET


NONE = kernels.NONE  # no macro: the agent is at a decision point
_WAIT, _UPLOAD, _HANDOVER, _TARGET = kernels.WAIT, kernels.UPLOAD, kernels.HANDOVER, kernels.TARGET
_WORKER, _COLLECTOR = int(Role.WORKER), int(Role.COLLECTOR)
_OPEN = int(RequestState.OPEN)

PathMode = Literal["fmm", "grid"]
"""How travel times and navigation are computed (module docstring, "Paths")."""

BASE_FEATURES = (
    "role",
    "held",  # min(held, 8) / 8
    "oldest_held_age",  # age of the oldest package held / t_mission
    "oc_link",
    "linked",  # a worker: some collector linked; a collector: some worker linked
    "time_left",
    "row",
    "col",
    "oc_time",  # FMM distance to the OC / its maximum
    "unclaimed",  # open unclaimed requests / M
)
CANDIDATE_FEATURES = ("present", "d_row", "d_col", "time", "age", "load")
"""Per candidate: a request (age since issue; load 0) or a worker (age of the news; load)."""
MATE_FEATURES = ("present", "d_row", "d_col", "time", "age", "load")
"""The nearest other collector as last heard (a worker's handover partner)."""


@dataclass(frozen=True)
class MacroConfig:
    """Settings of the macro mode (they travel with a saved policy)."""

    k: int = 4
    """Candidates per choice (requests for workers, workers for collectors)."""
    wait_s: float = 2.0
    """Duration of the ``wait`` macro (seconds)."""
    max_macro_s: float | None = None
    """A macro ends after this long; default the largest FMM travel time from the OC, x2."""
    cache: int = 512
    """FMM fields kept per env (LRU; ``paths = "fmm"`` only)."""
    paths: PathMode = "grid"
    """``"grid"``: exact walking times on the env's move graph; ``"fmm"``: FMM fields per
    target cell (module docstring, "Paths"; a saved policy without the field:
    :func:`saved_config`)."""

    def __post_init__(self) -> None:
        integer("MacroConfig k", self.k, low=1, high=32)
        number("MacroConfig wait_s", self.wait_s, positive=True, finite=False)
        number(
            "MacroConfig max_macro_s", self.max_macro_s, positive=True, finite=False, optional=True
        )
        integer("MacroConfig cache", self.cache, low=8)
        one_of("MacroConfig paths", self.paths, get_args(PathMode))

    @property
    def n_actions(self) -> int:
        return int(Macro.TARGET) + self.k

    @property
    def obs_size(self) -> int:
        return len(BASE_FEATURES) + self.k * len(CANDIDATE_FEATURES) + len(MATE_FEATURES)

    def settings(self) -> dict[str, Any]:
        """Every field, ``paths`` included: what a saved policy records to run as trained."""
        return dataclasses.asdict(self)

    def observation_space(self) -> spaces.Dict:
        return spaces.Dict(
            {
                "observation": spaces.Box(-1.0, 1.0, shape=(self.obs_size,), dtype=np.float32),
                "action_mask": spaces.Box(0, 1, shape=(self.n_actions,), dtype=np.int8),
            }
        )


def saved_config(fields: Mapping[str, Any]) -> MacroConfig:
    """The :class:`MacroConfig` of a saved policy's recorded fields. One that records no
    ``paths`` was trained and evaluated with FMM paths, so it gets ``"fmm"``."""
    return MacroConfig(**{"paths": "fmm", **fields})


class MacroController:
    """Macro state, news, candidates, observations and execution on one primitive env."""

    def __init__(self, config: MacroConfig | None = None) -> None:
        self.config = config or MacroConfig()
        self._fields: OrderedDict[Cell, tuple[Float32Array, Int8Array]] = OrderedDict()
        self._layout: object = None
        self.env: DataGatheringEnv | None = None
        self.fields_computed = 0
        self.search: PathSearch | None = None
        self.grid = self.config.paths == "grid"

    @property
    def bound(self) -> DataGatheringEnv:
        """The env of the last :meth:`reset`."""
        if self.env is None:
            raise RuntimeError("MacroController used before reset(env)")
        return self.env

    # ------------------------------------------------------------------------------- episode
    def reset(self, env: DataGatheringEnv) -> None:
        """Bind to ``env`` right after its ``reset``: every enabled agent decides."""
        if env.layout is not self._layout:
            self._fields.clear()
            self._layout = env.layout
            self.search = PathSearch(env.layout.move_mask) if self.grid else None
            if self.search is not None:
                self.search.lm = landmarks_for(self.search).dist
        self.env = env
        w = env.world
        n, k = w.n, self.config.k
        self.dt = w.dt
        self.wait_steps = max(1, env.scenario.steps(self.config.wait_s))
        max_s = self.config.max_macro_s
        if max_s is None:
            max_s = 2.0 * env.layout.oc_time_max / env.scenario.speed
        self.max_steps = max(1, env.scenario.steps(max_s))
        self.kind = np.full(n, NONE, dtype=np.int64)
        self.slot = np.full(n, -1, dtype=np.int64)  # target request slot
        self.rid = np.full(n, -1, dtype=np.int64)  # target request id
        self.mate = np.full(n, -1, dtype=np.int64)  # target teammate
        self.start = np.zeros(n, dtype=np.int64)
        self.cand = np.full((n, k), -1, dtype=np.int64)  # slot or agent per candidate
        self.cand_time = np.zeros((n, k))  # its travel time (cells), "grid": at the decision
        # News: what the OC heard of each agent, and what each agent heard directly.
        self.oc_t = np.full(n, -np.inf)
        self.oc_pos = w.pos.copy()
        self.oc_held = np.zeros(n, dtype=np.int64)
        self.dir_t = np.full((n, n), -np.inf)
        self.dir_pos = np.repeat(w.pos[None], n, axis=0).copy()
        self.dir_held = np.zeros((n, n), dtype=np.int64)
        self.links = np.zeros((n, n), dtype=bool)
        self._d2 = np.zeros((n, n), dtype=np.int64)
        self._pairs = ~np.eye(n, dtype=bool)
        if self.grid:
            self._walks = GridWalks(n, k)
        self._hear()

    # ------------------------------------------------------------------------------- fields
    def field(self, cell: Cell) -> tuple[Float32Array, Int8Array]:
        """(travel time in cells, descent actions) toward ``cell`` over the mission space."""
        f = self._fields.get(cell)
        if f is not None:
            self._fields.move_to_end(cell)
            return f
        times = travel_time(self.bound.layout.mission, cell)
        f = (times.astype(np.float32), descent_actions(times))
        self.fields_computed += 1
        self._fields[cell] = f
        if len(self._fields) > self.config.cache:
            self._fields.popitem(last=False)
        return f

    # --------------------------------------------------------------------------------- news
    def _hear(self) -> None:
        w = self.bound.world
        link_matrix(
            w._free, w.pos, self.bound.layout.d_com, pairs=self._pairs, active=w.enabled,
            d2=self._d2, link=self.links,
        )  # fmt: skip
        kernels.hear(
            w.t, w.pos, w.enabled, w.held, self.bound.layout.oc_link, self.links, self.oc_t,
            self.oc_pos, self.oc_held, self.dir_t, self.dir_pos, self.dir_held,
        )  # fmt: skip

    def known(self, i: int) -> tuple[IntArray, IntArray, FloatArray]:
        """(cells, loads, news times) of every agent as agent ``i`` last heard them."""
        newer = self.dir_t[i] >= self.oc_t
        pos = np.where(newer[:, None], self.dir_pos[i], self.oc_pos)
        held = np.where(newer, self.dir_held[i], self.oc_held)
        return pos, held, np.maximum(self.dir_t[i], self.oc_t)

    # -------------------------------------------------------------------------- decisions
    def deciding(self) -> BoolArray:
        """``(N,)`` bool: agents at a decision point (enabled, at rest, without a macro)."""
        w = self.bound.world
        dec: BoolArray = (self.kind == NONE) & w.enabled & (w.move_left <= 0.0)
        return dec

    def _items(self, i: int) -> tuple[IntArray, IntArray]:
        """Agent ``i``'s possible candidates (slots or agents) and their cells."""
        w = self.bound.world
        if w.role[i] == _WORKER:
            claim = w.slot_claim
            ok = (w.slot_state == _OPEN) & ((claim == -1) | (claim == i))
            mine = (self.kind >= _TARGET) & (w.role == _WORKER)
            mine[i] = False
            ok[self.slot[mine]] = False
            items = np.flatnonzero(ok)
            return items, w.slot_cell[items]
        cells_all, held, _ = self.known(i)
        items = np.flatnonzero((w.role == _WORKER) & w.enabled & (held > 0))
        return items, cells_all[items]

    def _rank(self, i: int) -> None:
        """``cand[i]``: the K nearest by travel time of the 2K nearest by Euclidean distance."""
        k = self.config.k
        items, cells = self._items(i)
        self.cand[i] = -1
        if not len(items):
            return
        pos = self.bound.world.pos[i]
        d2 = ((cells - pos) ** 2).sum(axis=1)
        pre = np.argsort(d2, kind="stable")[: 2 * k]
        if self.grid:
            self._walks.rank(self._search(), i, pos, cells[pre], items[pre], self.cand)
            return
        p = (int(pos[0]), int(pos[1]))
        times = np.array([self.field((int(cells[j, 0]), int(cells[j, 1])))[0][p] for j in pre])
        best = pre[np.argsort(times, kind="stable")[:k]]
        self.cand[i, : len(best)] = items[best]

    def _search(self) -> PathSearch:
        if self.search is None:  # pragma: no cover - reset() sets it in grid mode
            raise RuntimeError("MacroController: no path search (paths = 'fmm')")
        return self.search

    def _times(self) -> FloatArray:
        """``(N, K)`` travel times (cells) of the candidates, for the observation."""
        if self.grid:
            return self._walks.times(self)
        w = self.bound.world
        out = self.cand_time
        for i in np.flatnonzero(w.enabled & (self.cand >= 0).any(axis=1)).tolist():
            p = (int(w.pos[i, 0]), int(w.pos[i, 1]))
            worker = w.role[i] == _WORKER
            cells = w.slot_cell if worker else self.known(i)[0]
            for k in np.flatnonzero(self.cand[i] >= 0):
                cell = cells[self.cand[i, k]]
                out[i, k] = self.field((int(cell[0]), int(cell[1])))[0][p]
        return out

    def observe(self) -> tuple[Float32Array, Int8Array]:
        """``(obs, masks)`` of every agent; candidates are refreshed for deciding agents."""
        env = self.bound
        w, lay, cfg = env.world, env.layout, self.config
        obs = np.zeros((w.n, cfg.obs_size), dtype=np.float32)
        masks = np.zeros((w.n, cfg.n_actions), dtype=np.int8)
        dec = self.deciding()
        for i in np.flatnonzero(dec):
            self._rank(int(i))
        kernels.observe(
            w.t, float(env.scenario.t_mission), float(lay.oc_time_max), w.m, dec, w.pos,
            w.role, w.enabled, w.held, w.slot_cell, w.slot_t, w.slot_state, w.slot_claim,
            w.slot_holder, lay.oc_link, lay.oc_time, self.links, self.oc_t, self.oc_pos,
            self.oc_held, self.dir_t, self.dir_pos, self.dir_held, self.cand, self._times(),
            obs, masks,
        )  # fmt: skip
        return obs, masks

    def _nearest_collector(self, i: int) -> int:
        w = self.bound.world
        return int(
            kernels.nearest_collector(
                i, w.pos, w.role, w.enabled, self.oc_t, self.oc_pos, self.dir_t, self.dir_pos
            )
        )

    def assign(self, i: int, action: int) -> None:
        """Start macro ``action`` for agent ``i`` (validated by the caller against its mask)."""
        w = self.bound.world
        self.start[i] = w.k
        self.slot[i] = self.rid[i] = self.mate[i] = -1
        if action >= _TARGET:
            c = int(self.cand[i, action - _TARGET])
            if w.role[i] == _WORKER:
                self.slot[i], self.rid[i] = c, int(w.slot_id[c])
            else:
                self.mate[i] = c
            if self.grid:
                self._walks.take(i, action - _TARGET)
        elif action == _HANDOVER:
            self.mate[i] = self._nearest_collector(i)
        self.kind[i] = int(action)

    # -------------------------------------------------------------------------- execution
    def primitive(self) -> IntArray:
        """``(N,)`` int64 primitive actions for the current macros (all allowed by the env)."""
        if self.grid:
            return self._walks.drive(self)
        env = self.bound
        w, lay = env.world, env.layout
        masks = w.action_masks()
        acts = np.zeros(w.n, dtype=np.int64)
        for i in range(w.n):
            kind = int(self.kind[i])
            if kind <= _WAIT or not w.enabled[i] or w.move_left[i] > 0:
                continue
            p = (int(w.pos[i, 0]), int(w.pos[i, 1]))
            a = 0
            if kind == _UPLOAD:
                a = 0 if lay.oc_link[p] else int(lay.oc_action[p])
            elif self.slot[i] >= 0:
                cell = (int(w.slot_cell[self.slot[i], 0]), int(w.slot_cell[self.slot[i], 1]))
                a = 0 if cell == p else int(self.field(cell)[1][p])
            elif self.mate[i] >= 0:
                j = int(self.mate[i])
                if not self.links[i, j]:
                    cells, _, _ = self.known(i)
                    cell = (int(cells[j, 0]), int(cells[j, 1]))
                    a = 0 if cell == p else int(self.field(cell)[1][p])
            acts[i] = a if masks[i, a] else 0
        return acts

    def after_step(self) -> None:
        """Update news and end the macros that completed, lost their target or ran too long."""
        self._hear()
        w = self.bound.world
        kernels.end_macros(
            w.k, self.wait_steps, self.max_steps, self.kind, self.start, self.slot, self.rid,
            self.mate, w.pos, w.role, w.enabled, w.held, w.slot_id, w.slot_state, w.slot_claim,
            self.links, self.oc_t, self.oc_pos, self.oc_held, self.dir_t, self.dir_pos,
            self.dir_held,
        )  # fmt: skip
