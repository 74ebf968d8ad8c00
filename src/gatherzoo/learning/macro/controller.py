"""Macro-actions for workers and collectors, executed by FMM navigation (MacDec-POMDP options).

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
  the K best by FMM travel time (straight lines mislead in rooms joined by doors).
* **News.** What an agent knows of a teammate (cell, load) is the latest of what the OC heard
  (the teammate within the OC's link area, rebroadcast to all like the requests) and what it
  heard itself over a link (``d_com`` and line of sight), with the age of that news. The
  handover and the collector's target macro navigate to the *last-heard* cell.
* **Navigation.** Steepest descent on the FMM field of the target cell over the mission space
  (:func:`gatherzoo.grid.fmm.travel_time`, :func:`gatherzoo.mission.layout.descent_actions`),
  fields cached per cell in an LRU; the OC's field is the layout's.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from gatherzoo.grid.arrays import BoolArray, Cell, Float32Array, FloatArray, Int8Array, IntArray
from gatherzoo.grid.fmm import descent_actions, travel_time
from gatherzoo.grid.links import line_of_sight_many
from gatherzoo.mission.world import RequestState, Role
from gatherzoo.utils.checks import integer, number

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv

__all__ = [
    "BASE_FEATURES",
    "CANDIDATE_FEATURES",
    "MATE_FEATURES",
    "Macro",
    "MacroConfig",
    "MacroController",
]


class Macro(IntEnum):
    """The fixed macro ids; ``TARGET + k`` is the k-th candidate."""

    CONTINUE = 0
    WAIT = 1
    UPLOAD = 2
    HANDOVER = 3
    TARGET = 4


NONE = -1  # no macro: the agent is at a decision point
# Plain ints for the hot loops (IntEnum attribute access costs more than the rest).
_CONTINUE, _WAIT, _UPLOAD, _HANDOVER, _TARGET = (int(m) for m in Macro)
_WORKER, _COLLECTOR = int(Role.WORKER), int(Role.COLLECTOR)
_OPEN, _HELD = int(RequestState.OPEN), int(RequestState.HELD)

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
_LOAD_SCALE = 8.0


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
    """FMM fields kept per env (LRU)."""

    def __post_init__(self) -> None:
        integer("MacroConfig k", self.k, low=1, high=32)
        number("MacroConfig wait_s", self.wait_s, positive=True, finite=False)
        number(
            "MacroConfig max_macro_s", self.max_macro_s, positive=True, finite=False, optional=True
        )
        integer("MacroConfig cache", self.cache, low=8)

    @property
    def n_actions(self) -> int:
        return int(Macro.TARGET) + self.k

    @property
    def obs_size(self) -> int:
        return len(BASE_FEATURES) + self.k * len(CANDIDATE_FEATURES) + len(MATE_FEATURES)

    def observation_space(self) -> spaces.Dict:
        return spaces.Dict(
            {
                "observation": spaces.Box(-1.0, 1.0, shape=(self.obs_size,), dtype=np.float32),
                "action_mask": spaces.Box(0, 1, shape=(self.n_actions,), dtype=np.int8),
            }
        )


class MacroController:
    """Macro state, news, candidates, observations and execution on one primitive env."""

    def __init__(self, config: MacroConfig | None = None) -> None:
        self.config = config or MacroConfig()
        self._fields: OrderedDict[Cell, tuple[Float32Array, Int8Array]] = OrderedDict()
        self._layout: object = None
        self.env: DataGatheringEnv | None = None
        self.fields_computed = 0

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
        self.env = env
        w = env.world
        n, cfg = w.n, self.config
        self.dt = w.dt
        self.wait_steps = max(1, env.scenario.steps(cfg.wait_s))
        max_s = cfg.max_macro_s
        if max_s is None:
            max_s = 2.0 * env.layout.oc_time_max / env.scenario.speed
        self.max_steps = max(1, env.scenario.steps(max_s))
        self.kind = np.full(n, NONE, dtype=np.int64)
        self.slot = np.full(n, -1, dtype=np.int64)  # target request slot
        self.rid = np.full(n, -1, dtype=np.int64)  # target request id
        self.mate = np.full(n, -1, dtype=np.int64)  # target teammate
        self.start = np.zeros(n, dtype=np.int64)
        self.cand = np.full((n, cfg.k), -1, dtype=np.int64)  # slot or agent per candidate
        # News: what the OC heard of each agent, and what each agent heard directly.
        self.oc_t = np.full(n, -np.inf)
        self.oc_pos = w.pos.copy()
        self.oc_held = np.zeros(n, dtype=np.int64)
        self.dir_t = np.full((n, n), -np.inf)
        self.dir_pos = np.repeat(w.pos[None], n, axis=0).copy()
        self.dir_held = np.zeros((n, n), dtype=np.int64)
        self.links = np.zeros((n, n), dtype=bool)
        self._known: tuple[IntArray, IntArray, FloatArray] | None = None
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
        self._known = None
        w = self.bound.world
        t = w.t
        lay = self.bound.layout
        en = w.enabled
        heard = en & lay.oc_link[w.pos[:, 0], w.pos[:, 1]]
        self.oc_t[heard] = t
        self.oc_pos[heard] = w.pos[heard]
        self.oc_held[heard] = w.held[heard]
        d = w.pos[:, None, :] - w.pos[None, :, :]
        near = (d * d).sum(axis=2) <= float(lay.d_com) ** 2 + 1e-9
        near &= en[:, None] & en[None, :]
        iu, ju = np.nonzero(np.triu(near, 1))
        links = np.zeros_like(self.links)
        if len(iu):
            los = line_of_sight_many(w._free, w.pos[iu], w.pos[ju])
            links[iu[los], ju[los]] = True
            links |= links.T
        self.links = links
        np.fill_diagonal(links, en)  # an enabled agent knows itself
        ii, jj = np.nonzero(links)
        self.dir_t[ii, jj] = t
        self.dir_pos[ii, jj] = w.pos[jj]
        self.dir_held[ii, jj] = w.held[jj]
        np.fill_diagonal(self.links, False)

    def known(self, i: int) -> tuple[IntArray, IntArray, FloatArray]:
        """(cells, loads, news times) of every agent as agent ``i`` last heard them."""
        if self._known is not None:
            return self._known[0][i], self._known[1][i], self._known[2][i]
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

    def _candidates(self, i: int) -> IntArray:
        w = self.bound.world
        k = self.config.k
        pos = w.pos[i]
        if w.role[i] == _WORKER:
            ok = (w.slot_state == _OPEN) & np.isin(w.slot_claim, (-1, i))
            mine = (self.kind >= _TARGET) & (w.role == _WORKER)
            mine[i] = False
            ok[self.slot[mine]] = False
            items = np.flatnonzero(ok)
            cells = w.slot_cell[items]
        else:
            cells_all, held, _ = self.known(i)
            ok = (w.role == _WORKER) & w.enabled & (held > 0)
            items = np.flatnonzero(ok)
            cells = cells_all[items]
        out = np.full(k, -1, dtype=np.int64)
        if not len(items):
            return out
        d2 = ((cells - pos) ** 2).sum(axis=1)
        pre = np.argsort(d2, kind="stable")[: 2 * k]
        p = (int(pos[0]), int(pos[1]))
        times = np.array([self.field((int(cells[j, 0]), int(cells[j, 1])))[0][p] for j in pre])
        best = pre[np.argsort(times, kind="stable")[:k]]
        out[: len(best)] = items[best]
        return out

    def observe(self) -> tuple[Float32Array, Int8Array]:
        """``(obs, masks)`` of every agent; candidates are refreshed for deciding agents."""
        env = self.bound
        w, lay, cfg = env.world, env.layout, self.config
        n = w.n
        obs = np.zeros((n, cfg.obs_size), dtype=np.float32)
        masks = np.zeros((n, cfg.n_actions), dtype=np.int8)
        dec = self.deciding()
        newer = self.dir_t >= self.oc_t[None, :]
        self._known = (
            np.where(newer[:, :, None], self.dir_pos, self.oc_pos[None, :, :]),
            np.where(newer, self.dir_held, self.oc_held[None, :]),
            np.maximum(self.dir_t, self.oc_t[None, :]),
        )
        scale = float(max(lay.rows, lay.cols))
        t_mis = float(env.scenario.t_mission)
        tmax = float(lay.oc_time_max)
        nb = len(BASE_FEATURES)
        nc = len(CANDIDATE_FEATURES)
        t = w.t
        has_coll = bool(np.any((w.role == _COLLECTOR) & w.enabled))
        open_unclaimed = int(np.sum((w.slot_state == _OPEN) & (w.slot_claim < 0)))
        for i in range(n):
            o = obs[i]
            pos = w.pos[i]
            p = (int(pos[0]), int(pos[1]))
            worker = w.role[i] == _WORKER
            held_slots = np.flatnonzero((w.slot_holder == i) & (w.slot_state == _HELD))
            o[0] = float(w.role[i])
            o[1] = min(int(w.held[i]), _LOAD_SCALE) / _LOAD_SCALE
            o[2] = (t - w.slot_t[held_slots].min()) / t_mis if len(held_slots) else 0.0
            o[3] = float(lay.oc_link[p])
            mates = self.links[i] & (w.role != w.role[i])
            o[4] = float(mates.any())
            o[5] = 1.0 - min(t / t_mis, 1.0)
            o[6] = pos[0] / max(lay.rows - 1, 1)
            o[7] = pos[1] / max(lay.cols - 1, 1)
            o[8] = min(float(lay.oc_time[p]) / tmax, 1.0) if tmax > 0 else 0.0
            o[9] = open_unclaimed / w.m
            if not w.enabled[i]:
                masks[i, _CONTINUE] = 1
                continue
            if dec[i]:
                self.cand[i] = self._candidates(i)
            cells_k, held_k, news_k = self.known(i)
            for k in range(cfg.k):
                c = int(self.cand[i, k])
                if c < 0:
                    continue
                b = nb + k * nc
                if worker:
                    cell = w.slot_cell[c]
                    age, load = (t - w.slot_t[c]) / t_mis, 0.0
                else:
                    cell = cells_k[c]
                    age = min((t - news_k[c]) / t_mis, 1.0)
                    load = min(int(held_k[c]), _LOAD_SCALE) / _LOAD_SCALE
                tt = self.field((int(cell[0]), int(cell[1])))[0][p]
                o[b : b + nc] = (
                    1.0,
                    (cell[0] - pos[0]) / scale,
                    (cell[1] - pos[1]) / scale,
                    min(float(tt) / (2 * tmax), 1.0) if tmax > 0 else 0.0,
                    min(max(age, 0.0), 1.0),
                    load,
                )
            j = self._nearest_collector(i)
            if j >= 0:
                cell = cells_k[j]
                b = nb + cfg.k * nc
                d = math.hypot(cell[0] - pos[0], cell[1] - pos[1])
                o[b : b + len(MATE_FEATURES)] = (
                    1.0,
                    (cell[0] - pos[0]) / scale,
                    (cell[1] - pos[1]) / scale,
                    min(d / (2 * tmax), 1.0) if tmax > 0 else 0.0,
                    min((t - news_k[j]) / t_mis, 1.0),
                    min(int(held_k[j]), _LOAD_SCALE) / _LOAD_SCALE,
                )
            if not dec[i]:
                masks[i, _CONTINUE] = 1
                continue
            masks[i, _WAIT] = 1
            held = int(w.held[i]) > 0
            masks[i, _UPLOAD] = held
            masks[i, _HANDOVER] = worker and held and has_coll and j >= 0
            masks[i, _TARGET:] = self.cand[i] >= 0
        return obs, masks

    def _nearest_collector(self, i: int) -> int:
        w = self.bound.world
        cells, _, news = self.known(i)
        ok = (w.role == _COLLECTOR) & w.enabled & np.isfinite(news)
        ok[i] = False
        if not ok.any():
            return -1
        js = np.flatnonzero(ok)
        d2 = ((cells[js] - w.pos[i]) ** 2).sum(axis=1)
        return int(js[np.argmin(d2)])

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
        elif action == _HANDOVER:
            self.mate[i] = self._nearest_collector(i)
        self.kind[i] = int(action)

    # -------------------------------------------------------------------------- execution
    def primitive(self) -> IntArray:
        """``(N,)`` int64 primitive actions for the current macros (all allowed by the env)."""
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
        for i in range(w.n):
            kind = int(self.kind[i])
            if kind == NONE:
                continue
            if not w.enabled[i]:
                self.kind[i] = NONE
                continue
            age = w.k - int(self.start[i])
            held = int(w.held[i])
            done = age >= self.max_steps
            if kind == _WAIT:
                done |= age >= self.wait_steps
            elif kind == _UPLOAD:
                done |= held == 0
            elif self.slot[i] >= 0:
                s = int(self.slot[i])
                gone = (
                    w.slot_id[s] != self.rid[i]
                    or w.slot_state[s] != _OPEN
                    or w.slot_claim[s] not in (-1, i)
                )
                done |= bool(gone)
            elif self.mate[i] >= 0:
                j = int(self.mate[i])
                cells, held_j, _ = self.known(i)
                at = bool(np.array_equal(cells[j], w.pos[i]))
                lost = not w.enabled[j] or (at and not self.links[i, j])
                if w.role[i] == _WORKER:
                    done |= held == 0 or lost
                else:
                    done |= int(held_j[j]) == 0 or lost
            else:
                done = True
            if done:
                self.kind[i] = NONE
