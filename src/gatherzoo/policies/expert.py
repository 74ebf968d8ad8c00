"""The paper's planner as an expert policy of ``DataGathering-v0`` (Sect. 5-6.2, Alg. 3).

:class:`ExpertPolicy` executes a :class:`~gatherzoo.planner.plan.Plan` (the output of Alg. 3)
through the env's action space only. At reset it sets the plan's roles with the env's reset
option ``roles`` (agents ``0 .. N_w-1`` workers, agent ``i`` on segment ``i``; the last
``N_c`` collectors). Then every step:

* **Collectors** ride their planned path OC -> ``x_col`` -> OC without stopping (Sect. 5.1,
  5.3), except on the OC cell, where they finish uploading (see ``dwell`` below).
* **Workers** (Sect. 6.1) deploy to their segment and, at the start of every cycle, route over
  the *open requests of their segment*: to the OC with BF (at most 12 goals) or NN+2O
  (:func:`gatherzoo.planner.routing.route`) when the plan pairs them with the OC, or with the
  time-window variants BF-TW / NN+2O-TW (:func:`~gatherzoo.planner.routing.route_tw`, eq. 6)
  when they deliver to a collector, against the collector's next link windows at their
  delivery cell. They gather each goal of the route (stay ``t_gather``), then deliver.
* **Synchronisation** with the moving collector (Sect. 6.2, :mod:`gatherzoo.policies.sync`):
  intercepting, waiting or following, chosen by the transmission time of the packages held
  against the window in which the collector's communication area covers the delivery cell.
* **Faults** (Sect. 6.2, last paragraph): a worker that misses its collector follows the
  collector's theoretical path towards the OC (the descent of ``D_OC``, which is how the
  planner built the path) until it is linked with it or reaches the OC's link area and
  uploads there. A worker that expected the collector within ``d_com / 2`` of itself for
  ``lost_after`` seconds and heard nothing, or whose search ended at the OC without finding
  the collector ``strikes`` cycles in a row, considers it failed and uploads to the OC
  directly for the rest of the episode (BF / NN+2O). No package is lost: a worker keeps its packages
  until some receiver has them.

What the expert reads (nothing a real team could not know)
----------------------------------------------------------
* **The plan**, computed before the mission and shared by all agents (Sect. 7: "the plan is
  obtained with Alg. 3 and shared between the agents"): segments, ``P_cw``, delivery cells,
  collector paths and periods.
* **The clock** ``t`` and therefore **the collectors' planned positions**, which follow from
  the plan and the clock (:class:`~gatherzoo.policies.sync.CollectorTrack`). It never reads a
  collector's actual position during the episode (only once at reset, to place a
  hand-placed collector on its cycle).
* From :meth:`~gatherzoo.mission.data_gathering.DataGatheringEnv.snapshot`: the OC's *broadcast*
  (``request_ids``, ``request_cells``, ``request_taken``: the open requests the OC announces;
  ``request_claimed_by``: a request another robot is gathering is not re-targeted) and, for
  each agent, only **its own** telemetry: ``positions[i]``, ``enabled[i]``,
  ``in_transit[i]``, ``held[i]`` (a robot knows where it is and what it carries) and
  ``transmitting_to[i]`` (a robot knows whether its own radio link to a receiver is up).
* Static knowledge: ``env.scenario`` (timings, ``d_com``, speed) and ``env.layout`` (the
  mission mask, the OC's FMM field and link area), which the planner had too.

It never reads future requests (the env's request stream), other agents' telemetry, or the
env's internal state; observations are only used for their action masks.

Choices the paper leaves open
-----------------------------
* A cycle is re-planned when the previous one ends (every package delivered, or no goal left
  and nothing held); an idle worker re-plans when a new request appears in its segment and
  otherwise walks to its segment centroid. Requests issued in the segment during a cycle wait
  for the next cycle (the paper plans per gathering cycle).
* Routing costs are FMM distances (:mod:`gatherzoo.policies.navigation`) over the speed, plus
  one step ``dt`` per leg for the env's discrete timing; the gathering time per goal is the
  env's ``ceil(t_gather / dt) * dt``; eq. (6)'s ``t_tx`` per package is ``ceil(t_tx / dt) *
  dt`` and the window's end is brought forward by one step.
* Windows: the candidate windows are those of the next collector period whose end comes after
  the earliest arrival; the chosen one has the most goals by eq. (6), ties to the earliest
  window (the most goals is eq. (1), the earliest is the lower refresh time).
* **Upload at the OC (a deviation, option ``dwell``, default on).** The env passes one
  package per ``ceil(t_tx / dt)`` steps, and a collector that never stops is within the OC's
  link area for only about ``2 d_com / speed`` seconds a cycle (10 s in the paper's setting:
  10 packages), far fewer than its workers hand it. A collector therefore stops on the OC
  cell until it has uploaded every package and then resumes its path; the OC, which
  broadcasts the requests, broadcasts its departure, and every worker re-times that
  collector's planned positions from it (:meth:`CollectorTrack.anchor`). ``dwell=False``
  gives the strict never-stopping collector (its packages then pile up).
* ``direct`` (:class:`DirectPolicy`): the same expert restricted to ``N_c = 0``: the plan of
  the best Alg. 3 row with no collector (eq. (5) over the whole table), every worker uploads
  to the OC.
* Without a given plan, Alg. 3 runs at the first reset for the scenario and its result is
  cached per scenario (in this process), so repeated episodes do not re-plan.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from gatherzoo.fmm import MOVES
from gatherzoo.mission.world import steps_for
from gatherzoo.planner.cache import plan_for, scenario_key, search_for
from gatherzoo.planner.plan import Plan
from gatherzoo.planner.routing import DEFAULT_SWITCH, route, route_tw
from gatherzoo.policies import register_policy
from gatherzoo.policies.base import Observations, Policy
from gatherzoo.policies.navigation import FullField, WorkArea, greedy_step
from gatherzoo.policies.sync import (
    CollectorTrack,
    SyncEvent,
    SyncMode,
    choose_mode,
    contact_time,
)
from gatherzoo.roles import Role

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.scenario import Scenario

__all__ = ["DirectPolicy", "ExpertPolicy", "Phase", "SyncEvent", "plan_for", "search_for"]

Cell = tuple[int, int]
_ACTION_OF = {(int(dr), int(dc)): k + 1 for k, (dr, dc) in enumerate(MOVES)}
_OC_RECEIVER = -1


class Phase(str, Enum):
    """A worker's phase within its gathering cycle."""

    IDLE = "idle"
    GATHER = "gather"
    DELIVER = "deliver"
    SEARCH = "search"
    """Following the collector's theoretical path to the OC (a missed or failed collector)."""


@dataclass
class _WorkerStatic:
    segment: np.ndarray
    centroid: Cell
    collector: int | None
    """Agent index of the collector, None for a direct worker."""
    delivery_cell: Cell
    area: WorkArea
    home: FullField
    meet: FullField | None


@dataclass
class _Worker:
    i: int
    static: _WorkerStatic
    phase: Phase = Phase.IDLE
    goals: list[tuple[int, Cell]] = field(default_factory=list)
    lost: bool = False
    windows: list[tuple[float, float]] = field(default_factory=list)
    window: tuple[float, float] = (0.0, 0.0)
    mode: SyncMode = SyncMode.INTERCEPT
    event: SyncEvent | None = None
    miss: int = 0
    next_plan: float = -math.inf
    seen_requests: frozenset[int] = frozenset()
    track_version: int = 0
    strikes: int = 0


# ---------------------------------------------------------------------------- the policy
class ExpertPolicy(Policy):
    """The paper's planner executed in the env (see the module docstring).

    ``plan``: the plan to execute (default: Alg. 3 on the env's scenario, cached); ``direct``:
    restrict to ``N_c = 0``; ``switch``: the BF / NN+2O switch of Sect. 6.1 (12 goals);
    ``pad``: cells around a segment's bounding box for its work-area fields; ``lost_after``:
    seconds of expected but silent contact after which a collector counts as failed;
    ``strikes``: searches in a row ending at the OC without the collector, idem; ``dwell``:
    collectors stop on the OC cell until they have uploaded every package (see below);
    ``processes``: for Alg. 3 when the plan is computed here.
    """

    name: ClassVar[str] = "expert"

    def __init__(
        self,
        plan: Plan | None = None,
        *,
        direct: bool = False,
        switch: int = DEFAULT_SWITCH,
        pad: int = 4,
        lost_after: float = 3.0,
        strikes: int = 2,
        dwell: bool = True,
        refill: bool = True,
        processes: int | None = 1,
    ) -> None:
        if plan is not None and not isinstance(plan, Plan):
            raise TypeError(f"ExpertPolicy plan: expected a Plan or None, got {type(plan)}")
        if plan is not None and direct and plan.n_collectors:
            raise ValueError(
                f"ExpertPolicy(direct=True): the plan has N_c = {plan.n_collectors}, expected 0"
            )
        if isinstance(switch, bool) or not isinstance(switch, int) or switch < 0:
            raise ValueError(f"ExpertPolicy switch {switch!r}: expected an integer >= 0")
        if not lost_after > 0:
            raise ValueError(f"ExpertPolicy lost_after {lost_after!r}: expected seconds > 0")
        self._given = plan
        self.direct = bool(direct)
        self.switch = switch
        self.pad = int(pad)
        self.lost_after = float(lost_after)
        self.dwell = bool(dwell)
        self.refill = bool(refill)
        if isinstance(strikes, bool) or not isinstance(strikes, int) or strikes < 1:
            raise ValueError(f"ExpertPolicy strikes {strikes!r}: expected an integer >= 1")
        self.strikes = strikes
        self.processes = processes
        self.plan: Plan | None = plan
        self._plan_key: str | None = None
        self._static: dict[int, _WorkerStatic] = {}
        self._static_for: tuple[int, int] | None = None
        self._env: DataGatheringEnv | None = None
        self.events: list[SyncEvent] = []
        self.stats: dict[str, float] = {}

    # ------------------------------------------------------------------------- reset
    def plan_for(self, scenario: Scenario) -> Plan:
        """The plan this policy executes on ``scenario`` (computed and cached if not given)."""
        if self._given is not None:
            return self._given
        k = scenario_key(scenario)
        if self.plan is None or self._plan_key != k:
            self.plan = plan_for(scenario, direct=self.direct, processes=self.processes)
            self._plan_key = k
        return self.plan

    def reset_options(self, scenario: Scenario) -> dict[str, Any]:
        plan = self.plan_for(scenario)
        if plan.n_agents != scenario.n_agents:
            raise ValueError(
                f"plan for {plan.n_agents} agents, scenario {scenario.name!r} has "
                f"n_agents = {scenario.n_agents}"
            )
        return {"roles": plan.roles}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        sc = env.scenario
        plan = self.plan_for(sc)
        lay = env.layout
        if tuple(plan.oc) != tuple(lay.oc) or plan.labels.shape != lay.mission.shape:
            raise ValueError(
                f"plan for OC {plan.oc} on a {plan.labels.shape} map, env has OC {lay.oc} on "
                f"{lay.mission.shape}"
            )
        snap = env.snapshot()
        roles = np.where(np.arange(plan.n_agents) < plan.n_workers, Role.WORKER, Role.COLLECTOR)
        if not np.array_equal(snap.roles, roles):
            raise ValueError(
                "ExpertPolicy: the env's roles differ from the plan's; reset the env with "
                "policy.reset_options(scenario) (run_episode does)"
            )
        self._env = env
        self.dt = float(sc.step_seconds)
        self.speed = float(sc.speed)
        self.d_com = float(sc.d_com)
        self.t_gather = steps_for(sc.t_gather, self.dt) * self.dt
        self.tx_steps = steps_for(sc.t_tx, self.dt)
        self.t_tx = self.tx_steps * self.dt
        self._free = np.ascontiguousarray(lay.grid.free)
        key = (id(plan), id(lay))
        if self._static_for != key:
            self._static = {i: self._worker_static(plan, lay, i) for i in range(plan.n_workers)}
            self._static_for = key
        self._tracks: dict[int, CollectorTrack] = {}
        self._cidx: dict[int, int] = {}
        for j in range(plan.n_collectors):
            a = plan.n_workers + j
            path = plan.collector_paths[j]
            pos = tuple(int(v) for v in snap.positions[a])
            probe = CollectorTrack(path, self.speed)
            hits = np.flatnonzero((probe.cycle == np.asarray(pos)).all(axis=1))
            start = int(hits[0]) if hits.size else 0
            self._tracks[a] = CollectorTrack(path, self.speed, start=start, t0=snap.t)
            self._cidx[a] = start
        self._workers = {i: _Worker(i, self._static[i]) for i in range(plan.n_workers)}
        for w in self._workers.values():
            st = w.static
            if st.collector is not None:
                tr = self._tracks[st.collector]
                w.windows = tr.windows(tr.in_range(self._free, st.delivery_cell, self.d_com))
        self._index = {a: k for k, a in enumerate(env.possible_agents)}
        self._lost_steps = max(1, math.ceil(self.lost_after / self.dt))
        self.events = []
        self.stats = {"act_seconds": 0.0, "plans": 0, "masked": 0, "lost": 0}

    def _worker_static(self, plan: Plan, lay: Any, i: int) -> _WorkerStatic:
        seg = plan.labels == i
        centroid = (int(plan.centroids[i, 0]), int(plan.centroids[i, 1]))
        if not seg[centroid]:  # a centroid off its segment: the segment cell nearest to it
            cells = np.argwhere(seg)
            k = int(np.argmin(((cells - np.asarray(centroid)) ** 2).sum(axis=1)))
            centroid = (int(cells[k, 0]), int(cells[k, 1]))
        j = int(plan.delivery[i])
        collector = None if j < 0 else plan.n_workers + j
        cell = (int(plan.delivery_cell[i, 0]), int(plan.delivery_cell[i, 1]))
        mask = seg.copy()
        if collector is not None:
            mask[cell] = True
        return _WorkerStatic(
            segment=seg,
            centroid=centroid,
            collector=collector,
            delivery_cell=cell,
            area=WorkArea(lay.mission, mask, self.pad),
            home=FullField(lay.mission, centroid),
            meet=FullField(lay.mission, cell) if collector is not None else None,
        )

    # --------------------------------------------------------------------------- act
    def act(
        self, observations: Observations, infos: Mapping[str, Mapping[str, Any]]
    ) -> dict[str, int]:
        env = self._env
        if env is None:
            raise RuntimeError("ExpertPolicy.act() before reset(env, seed)")
        t_start = time.perf_counter()
        snap = env.snapshot()
        self._snap = snap
        self._t = float(snap.t)
        self._slot_of = {int(r): s for s, r in enumerate(snap.request_ids.tolist())}
        cells = snap.request_cells
        self._req_seg = self.plan.labels[cells[:, 0], cells[:, 1]]  # type: ignore[union-attr]
        out: dict[str, int] = {}
        for agent in observations:
            i = self._index[agent]
            a = 0
            if snap.enabled[i] and not snap.in_transit[i]:
                pos = (int(snap.positions[i, 0]), int(snap.positions[i, 1]))
                if i in self._workers:
                    a = self._worker_action(self._workers[i], pos)
                else:
                    a = self._collector_action(i, pos)
            mask = observations[agent]["action_mask"]
            if not mask[a]:
                self.stats["masked"] += 1
                a = 0
            out[agent] = int(a)
        self.stats["act_seconds"] += time.perf_counter() - t_start
        return out

    # ---------------------------------------------------------------------- collectors
    def _collector_action(self, i: int, pos: Cell) -> int:
        track = self._tracks[i]
        cyc = track.cycle
        k = len(cyc)
        if k == 1:
            return 0 if pos == tuple(cyc[0]) else int(self._env.layout.oc_action[pos])  # type: ignore[union-attr]
        idx = self._cidx[i]
        nxt = (idx + 1) % k
        if pos == (int(cyc[nxt, 0]), int(cyc[nxt, 1])):
            idx = nxt
            self._cidx[i] = idx
            nxt = (idx + 1) % k
        if pos != (int(cyc[idx, 0]), int(cyc[idx, 1])):  # off its cycle: back to the OC first
            if pos == (int(cyc[0, 0]), int(cyc[0, 1])):
                self._cidx[i] = 0
            return int(self._env.layout.oc_action[pos])  # type: ignore[union-attr]
        if idx == 0:  # on the OC cell: (dwell until empty, then) leave; the OC broadcasts it
            track.anchor(self._t, 0)
            if self.dwell and self._snap.held[i] > 0:
                return 0
        return _ACTION_OF[(int(cyc[nxt, 0]) - pos[0], int(cyc[nxt, 1]) - pos[1])]

    # ------------------------------------------------------------------------ workers
    def _worker_action(self, w: _Worker, pos: Cell) -> int:
        for _ in range(4):  # a few phase changes within one step
            if w.phase is Phase.IDLE:
                if self._t < w.next_plan and not self._new_requests(w):
                    return self._toward_home(w, pos)
                if not self._plan_cycle(w, pos):
                    return self._toward_home(w, pos)
            if w.phase is Phase.GATHER:
                a = self._gather_action(w, pos)
                if a is not None:
                    return a
                w.phase = Phase.DELIVER if self._snap.held[w.i] > 0 else Phase.IDLE
                continue
            if w.phase is Phase.DELIVER:
                a = self._deliver_action(w, pos)
                if a is not None:
                    return a
                w.phase = Phase.IDLE
                w.next_plan = -math.inf
                continue
            if w.phase is Phase.SEARCH:
                a = self._search_action(w, pos)
                if a is not None:
                    return a
                w.phase = Phase.IDLE
                w.next_plan = -math.inf
        return 0

    def _open_goals(self, w: _Worker) -> list[tuple[int, Cell]]:
        snap = self._snap
        ok = (self._req_seg == w.i) & ~snap.request_taken
        ok &= (snap.request_claimed_by < 0) | (snap.request_claimed_by == w.i)
        return [
            (
                int(snap.request_ids[s]),
                (int(snap.request_cells[s, 0]), int(snap.request_cells[s, 1])),
            )
            for s in np.flatnonzero(ok)
        ]

    def _new_requests(self, w: _Worker) -> bool:
        snap = self._snap
        ok = (self._req_seg == w.i) & ~snap.request_taken
        ok &= (snap.request_claimed_by < 0) | (snap.request_claimed_by == w.i)
        return bool(frozenset(snap.request_ids[ok].tolist()) - w.seen_requests)

    def _toward_home(self, w: _Worker, pos: Cell) -> int:
        return w.static.home.action(pos) if pos != w.static.centroid else 0

    def _move(self, w: _Worker, pos: Cell, target: Cell) -> int:
        if pos == target:
            return 0
        a = w.static.area.action(pos, target)
        if a:
            return a
        if pos != w.static.centroid:
            return w.static.home.action(pos)
        return greedy_step(pos, target, self._env.layout.move_mask[pos])  # type: ignore[union-attr]

    # routing ---------------------------------------------------------------------
    def _costs(self, w: _Worker, pos: Cell, goals: list[Cell]) -> np.ndarray:
        """Seconds between the nodes [pos, *goals, delivery] (FMM distances / speed + dt)."""
        st = w.static
        n = len(goals) + 2
        c = np.zeros((n, n))
        g = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
        for j, cell in enumerate(goals, start=1):
            c[1:-1, j] = st.area.times_to(cell, g)
            t0 = st.area.time(pos, cell)
            if not np.isfinite(t0):
                t0 = st.home.time(pos) + st.area.time(st.centroid, cell)
            c[0, j] = t0
        nodes = np.vstack([np.asarray(pos, dtype=np.int64)[None], g])
        if st.collector is None or w.lost:
            to_end = self._env.layout.oc_time[nodes[:, 0], nodes[:, 1]]  # type: ignore[union-attr]
        else:
            to_end = st.meet.times[nodes[:, 0], nodes[:, 1]]  # type: ignore[union-attr]
        c[:-1, -1] = to_end
        c[-1, :-1] = to_end
        c = c / self.speed + self.dt
        np.fill_diagonal(c, 0.0)
        return c

    def _plan_cycle(self, w: _Worker, pos: Cell) -> bool:
        """Route the next cycle; False when there is nothing to do (no goal, nothing held)."""
        goals = self._open_goals(w)
        w.seen_requests = frozenset(r for r, _ in goals)
        held = int(self._snap.held[w.i])
        self.stats["plans"] += 1
        if not goals and held == 0:
            w.next_plan = math.inf
            return False
        cells = [c for _, c in goals]
        cost = self._costs(w, pos, cells)
        end = len(cells) + 1
        if w.static.collector is None or w.lost:
            order = route(cost, 0, end, switch=self.switch)[0] if cells else [0, end]
            w.goals = [goals[k - 1] for k in order[1:-1]]
        else:
            chosen = self._choose_window(w, cost, held)
            if chosen is None:
                w.next_plan = self._t + 1.0
                return False
            order, w.window, w.mode = chosen
            w.goals = [goals[k - 1] for k in order[1:-1]]
            w.track_version = self._tracks[w.static.collector].version  # type: ignore[index]
            w.event = SyncEvent(
                w.i, w.static.collector, w.mode, w.window, held + len(w.goals), self._t
            )
            self.events.append(w.event)
            w.miss = 0
        w.phase = Phase.GATHER
        return True

    def _choose_window(
        self, w: _Worker, cost: np.ndarray, held: int
    ) -> tuple[list[int], tuple[float, float], SyncMode] | None:
        track = self._tracks[w.static.collector]  # type: ignore[index]
        t = self._t
        end = cost.shape[0] - 1
        earliest = t + cost[0, end]
        horizon = (track.period if track.moving else 0.0) + cost[0, end] + self.dt
        cands = [
            win for win in track.upcoming(w.windows, t, horizon) if win[1] - self.dt > earliest
        ]
        best: tuple[tuple[int, float], list[int], tuple[float, float], SyncMode] | None = None
        for enter, exit_ in cands:
            span = exit_ - enter
            budget = (exit_ - t - self.dt) if np.isfinite(exit_) else 1e12
            order = route_tw(
                cost, 0, end, budget, self.t_tx, self.t_gather, self.switch, held=held
            )[0]
            k = len(order) - 2
            mode = choose_mode(contact_time(held + k, self.tx_steps, self.dt), span)
            if mode is SyncMode.FOLLOW:  # be there when the area arrives, then follow
                order = route_tw(
                    cost,
                    0,
                    end,
                    max(0.0, enter - t),
                    0.0,
                    self.t_gather,
                    self.switch,
                    held=held,
                )[0]
                k = len(order) - 2
            if k == 0 and held == 0:
                continue
            score = (k, -enter)
            if best is None or score > best[0]:
                best = (score, order, (enter, exit_), mode)
        if best is None:
            return None
        return best[1], best[2], best[3]

    # phases ----------------------------------------------------------------------
    def _gather_action(self, w: _Worker, pos: Cell) -> int | None:
        snap = self._snap
        while w.goals:
            rid, cell = w.goals[0]
            s = self._slot_of.get(rid)
            if s is None or snap.request_taken[s] or snap.request_claimed_by[s] not in (-1, w.i):
                w.goals.pop(0)
                continue
            return self._move(w, pos, cell)
        return None

    def _deliver_action(self, w: _Worker, pos: Cell) -> int | None:
        snap = self._snap
        held = int(snap.held[w.i])
        st = w.static
        lay = self._env.layout  # type: ignore[union-attr]
        if held == 0:
            if w.event is not None and w.event.t_done is None:
                w.event.t_done = self._t
            return None
        if st.collector is None or w.lost:
            return 0 if lay.oc_link[pos] else int(lay.oc_action[pos])
        tx = int(snap.transmitting_to[w.i])
        if tx == _OC_RECEIVER:
            return 0
        ev = w.event
        if (
            self.refill
            and ev is not None
            and ev.t_linked is None
            and self._t < w.window[0]
            and self._new_requests(w)
        ):  # waiting for the collector and new requests came: re-plan the cycle (eq. 6)
            self.events.remove(ev)
            w.event = None
            if self._plan_cycle(w, pos) and w.phase is Phase.GATHER:
                a = self._gather_action(w, pos)
                if a is not None:
                    return a
                w.phase = Phase.DELIVER
            return self._move_meet(w, pos)
        track = self._tracks[st.collector]
        if track.version != w.track_version:  # the collector was re-timed at the OC
            w.track_version = track.version
            wins = track.upcoming(w.windows, self._t, track.period + self.dt)
            if wins:
                w.window = wins[0]
        if tx >= 0:
            w.strikes = 0
            if ev is not None and ev.t_linked is None:
                ev.t_linked = self._t
            if w.mode is SyncMode.FOLLOW:
                return self._follow(w, pos)
            return self._move_meet(w, pos)
        if self._t <= w.window[1] + self.dt:
            if w.mode is SyncMode.FOLLOW and ev is not None and ev.t_linked is not None:
                return self._follow(w, pos)
            return self._move_meet(w, pos)
        w.phase = Phase.SEARCH  # the window is over and packages remain: Sect. 6.2 faults
        if ev is not None:
            ev.searched = True
        return self._search_action(w, pos)

    def _move_meet(self, w: _Worker, pos: Cell) -> int:
        st = w.static
        if pos == st.delivery_cell:
            return 0
        return st.meet.action(pos)  # type: ignore[union-attr]

    def _follow(self, w: _Worker, pos: Cell) -> int:
        target = self._tracks[w.static.collector].position(self._t + self.dt)  # type: ignore[index]
        if max(abs(target[0] - pos[0]), abs(target[1] - pos[1])) <= 1:
            return 0
        return greedy_step(pos, target, self._env.layout.move_mask[pos])  # type: ignore[union-attr]

    def _search_action(self, w: _Worker, pos: Cell) -> int | None:
        """Follow the collector's theoretical path to the OC until linked or at the OC."""
        snap = self._snap
        if int(snap.held[w.i]) == 0:
            if w.event is not None and w.event.t_done is None:
                w.event.t_done = self._t
            return None
        lay = self._env.layout  # type: ignore[union-attr]
        tx = int(snap.transmitting_to[w.i])
        if tx >= 0:  # found it
            w.miss = 0
            w.strikes = 0
            if w.event is not None and w.event.t_linked is None:
                w.event.t_linked = self._t
            return self._follow(w, pos)
        expected = self._tracks[w.static.collector].position(self._t)  # type: ignore[index]
        if (expected[0] - pos[0]) ** 2 + (expected[1] - pos[1]) ** 2 <= (0.5 * self.d_com) ** 2:
            w.miss += 1
            if w.miss >= self._lost_steps and not w.lost:
                w.lost = True
                self.stats["lost"] += 1
        if lay.oc_link[pos]:
            ev = w.event
            if ev is not None and not ev.via_oc:
                ev.via_oc = True
                w.strikes = w.strikes + 1 if ev.t_linked is None else 0
                if w.strikes >= self.strikes and not w.lost:
                    w.lost = True
                    self.stats["lost"] += 1
            return 0
        return int(lay.oc_action[pos])


class DirectPolicy(ExpertPolicy):
    """The expert restricted to ``N_c = 0``: every worker uploads to the OC (Alg. 3's baseline)."""

    name: ClassVar[str] = "direct"

    def __init__(self, plan: Plan | None = None, **kwargs: Any) -> None:
        kwargs.pop("direct", None)
        super().__init__(plan, direct=True, **kwargs)


register_policy("expert", ExpertPolicy, replace=True)
register_policy("direct", DirectPolicy, replace=True)
