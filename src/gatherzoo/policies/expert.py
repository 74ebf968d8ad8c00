"""The paper's planner as an expert policy of ``DataGathering-v0`` (Sect. 5-6.2, Alg. 3).

:class:`ExpertPolicy` executes a :class:`~gatherzoo.planner.plan.Plan` (the output of Alg. 3)
through the env's action space only. At reset it sets the plan's roles with the env's reset
option ``roles`` (agents ``0 .. N_w-1`` workers, agent ``i`` on segment ``i``; the last
``N_c`` collectors) and the plan's pairing ``P_cw`` with option ``direct`` (the workers the
plan pairs with the OC send to the OC only: without it a direct worker that passes a
collector on its way to the OC hands its packages over, which the plan does not count: 30-59 %
of the direct workers' packages on 9 of 12 ``paper-d`` plans). Then every step:

* **Collectors** ride their planned path OC -> ``x_col`` -> OC without stopping (Sect. 5.1,
  5.3); under ``tx_mode = "package"`` they finish uploading on the OC cell (see ``dwell``
  below), under ``"batch"`` they never stop.
* **Workers** (Sect. 6.1, :class:`~gatherzoo.policies.worker_cycle.WorkerCycle`) deploy to
  their segment and, at the start of every cycle, route over the *open requests of their
  segment*: to the OC with BF (at most 12 goals) or NN+2O
  (:func:`gatherzoo.planner.routing.route`) when the plan pairs them with the OC, or with
  the time-window variants BF-TW / NN+2O-TW (:func:`~gatherzoo.planner.routing.route_tw`,
  eq. 6) when they deliver to a collector, against the collector's next link windows at
  their delivery cell. They gather each goal of the route (stay ``t_gather``), then deliver.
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
* Routing costs are the lengths of the paths the workers walk down the FMM fields
  (:mod:`gatherzoo.policies.navigation`: about 5% above the FMM values on the paper's maps) over the
  speed, plus one step ``dt`` per leg for the env's discrete timing; the gathering time per goal is
  the env's ``ceil(t_gather / dt) * dt``; eq. (6)'s ``t_tx`` is ``ceil(t_tx / dt) * dt`` per package
  (``tx_mode = "package"``) or once per delivery (``"batch"``), and the window's end is brought
  forward by one step.
* Windows: the candidate windows are those of the next collector period whose end comes after
  the earliest arrival; the chosen one has the most goals by eq. (6), ties to the earliest
  window (the most goals is eq. (1), the earliest is the lower refresh time).
* **Upload at the OC (under ``tx_mode = "package"`` only: a deviation, option ``dwell``, default
  on).** The env then passes one package per ``ceil(t_tx / dt)`` steps, and a collector that never
  stops is within the OC's link area for only about ``2 d_com / speed`` seconds a cycle (10 s in the
  paper's setting: 10 packages), far fewer than its workers hand it. A collector therefore stops on
  the OC cell until it has uploaded every package and then resumes its path; the OC, which
  broadcasts the requests, broadcasts its departure, and every worker re-times that collector's
  planned positions from it (:meth:`CollectorTrack.anchor`); a worker on its way to a window moves
  it by as much (the same pass of the collector, never an earlier one it could not reach).
  ``dwell=False`` gives the strict never-stopping collector (its packages then pile up). The
  planner's ``T_c`` counts this upload under ``"package"``
  (:func:`gatherzoo.planner.collectors.collector_upload`). Under ``"batch"`` everything a collector
  holds crosses in one ``t_tx``, well within its pass of the OC's area, so it never stops, as the
  paper's collectors (Sect. 5.1), whatever ``dwell`` says.
* ``direct`` (:class:`DirectPolicy`): the same expert restricted to ``N_c = 0``: the plan of
  the best Alg. 3 row with no collector (eq. (5) over the whole table), every worker uploads
  to the OC.
* Without a given plan, Alg. 3 runs at the first reset for the scenario and its result is
  cached per scenario (in this process, :mod:`gatherzoo.planner.cache`), so repeated
  episodes do not re-plan. Both policies are :class:`~gatherzoo.policies.planned.PlanPolicy`
  classes: the evaluation asks them for their plan (:meth:`ExpertPolicy.scenario_plan`).

Where the code lives
--------------------
This module is the policy adapter: the plan, the roles, the collectors' ride on their
planned cycle (:class:`CollectorRide`) and the step loop. Each worker's cycle (route, gather,
deliver, search) is the state machine of :mod:`gatherzoo.policies.worker_cycle`; the
synchronisation rules are :mod:`gatherzoo.policies.sync`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from gatherzoo.grid.fmm import MOVES
from gatherzoo.planner.cache import plan_for, scenario_key, search_for
from gatherzoo.planner.plan import Plan
from gatherzoo.planner.routing import DEFAULT_SWITCH
from gatherzoo.policies.base import Observations
from gatherzoo.policies.planned import PlanPolicy
from gatherzoo.policies.sync import CollectorTrack, SyncEvent
from gatherzoo.policies.worker_cycle import (
    CycleSettings,
    ExpertStats,
    Phase,
    StepView,
    WorkerCycle,
    WorkerSetup,
    new_stats,
)
from gatherzoo.scenario.roles import Role
from gatherzoo.utils.checks import integer, number

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.mission.layout import Layout
    from gatherzoo.scenario.config import Scenario

__all__ = [
    "CollectorRide",
    "DirectPolicy",
    "ExpertPolicy",
    "ExpertStats",
    "Phase",
    "SyncEvent",
    "plan_for",
    "search_for",
]

Cell = tuple[int, int]
_ACTION_OF = {(int(dr), int(dc)): k + 1 for k, (dr, dc) in enumerate(MOVES)}


@dataclass(eq=False)
class CollectorRide:
    """A collector riding its planned cycle OC -> ``x_col`` -> OC (Sect. 5.1, 5.3).

    ``vertex`` is the cycle vertex it stands on (or left last). Off its cycle (a hand-placed
    collector, or one pushed aside) it first descends ``D_OC`` back to the OC.
    """

    track: CollectorTrack
    vertex: int

    def action(self, pos: Cell, t: float, held: int, layout: Layout, dwell: bool) -> int:
        """This step's action for the collector at ``pos`` holding ``held`` packages."""
        cycle = self.track.cycle
        k = len(cycle)
        if k == 1:
            return 0 if pos == tuple(cycle[0]) else int(layout.oc_action[pos])
        here = self.vertex
        nxt = (here + 1) % k
        if pos == (int(cycle[nxt, 0]), int(cycle[nxt, 1])):
            here = nxt
            self.vertex = here
            nxt = (here + 1) % k
        if pos != (int(cycle[here, 0]), int(cycle[here, 1])):  # off its cycle: to the OC first
            if pos == (int(cycle[0, 0]), int(cycle[0, 1])):
                self.vertex = 0
            return int(layout.oc_action[pos])
        if here == 0:  # on the OC cell: (dwell until empty, then) leave; the OC broadcasts it
            self.track.anchor(t, 0)
            if dwell and held > 0:
                return 0
        return _ACTION_OF[(int(cycle[nxt, 0]) - pos[0], int(cycle[nxt, 1]) - pos[1])]


# ---------------------------------------------------------------------------- the policy
class ExpertPolicy(PlanPolicy):
    """The paper's planner executed in the env (see the module docstring).

    ``plan``: the plan to execute (default: Alg. 3 on the env's scenario, cached); ``direct``:
    restrict to ``N_c = 0``; ``switch``: the BF / NN+2O switch of Sect. 6.1 (12 goals);
    ``pad``: cells around a segment's bounding box for its work-area fields; ``lost_after``:
    seconds of expected but silent contact after which a collector counts as failed;
    ``strikes``: searches in a row ending at the OC without the collector, idem; ``dwell``:
    collectors stop on the OC cell until they have uploaded every package (see below);
    ``refill``: a worker waiting for its collector re-plans when new requests come
    (postponing its delivery by one collector period at most);
    ``processes``: for Alg. 3 when the plan is computed here.
    """

    name: ClassVar[str] = "expert"
    direct_only: ClassVar[bool] = False
    """The class executes the best plan with ``N_c = 0`` (``direct``)."""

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
        direct = bool(direct) or self.direct_only
        if plan is not None and not isinstance(plan, Plan):
            raise TypeError(f"ExpertPolicy plan: expected a Plan or None, got {type(plan)}")
        if plan is not None and direct and plan.n_collectors:
            raise ValueError(
                f"{type(self).__name__}(direct=True): the plan has N_c = {plan.n_collectors}, "
                "expected 0"
            )
        switch = integer("ExpertPolicy switch", switch, low=0)
        lost_after = number("ExpertPolicy lost_after (s)", lost_after, positive=True, finite=False)
        strikes = integer("ExpertPolicy strikes", strikes, low=1)
        self._given = plan
        self.direct = direct
        self.switch = switch
        self.pad = int(pad)
        self.lost_after = float(lost_after)
        self.dwell = bool(dwell)
        self.refill = bool(refill)
        self.strikes = strikes
        self.processes = processes
        self.plan: Plan | None = plan
        self._dwell = self.dwell
        self._plan_key: str | None = None
        self._setups: dict[int, WorkerSetup] = {}
        self._setups_for: tuple[int, int] | None = None
        self._env: DataGatheringEnv | None = None
        self._labels: np.ndarray = np.zeros((0, 0), dtype=np.int64)
        self._rides: dict[int, CollectorRide] = {}
        self._workers: dict[int, WorkerCycle] = {}
        self._index: dict[str, int] = {}
        self.events: list[SyncEvent] = []
        self.stats: ExpertStats = new_stats()

    # ------------------------------------------------------------------------- the plan
    @classmethod
    def scenario_plan(cls, scenario: Scenario, *, processes: int | None = 1) -> Plan:
        """Alg. 3's plan for ``scenario`` (``direct``: the best row with ``N_c = 0``), cached."""
        return plan_for(scenario, direct=cls.direct_only, processes=processes)

    def plan_for(self, scenario: Scenario) -> Plan:
        """The plan this policy executes on ``scenario`` (computed and cached if not given)."""
        if self._given is not None:
            return self._given
        k = scenario_key(scenario)
        if self.plan is None or self._plan_key != k:
            self.plan = plan_for(scenario, direct=self.direct, processes=self.processes)
            self._plan_key = k
        return self.plan

    # ------------------------------------------------------------------------- reset
    def reset_options(self, scenario: Scenario) -> dict[str, Any]:
        plan = self.plan_for(scenario)
        if plan.n_agents != scenario.n_agents:
            raise ValueError(
                f"plan for {plan.n_agents} agents, scenario {scenario.name!r} has "
                f"n_agents = {scenario.n_agents}"
            )
        return {"roles": plan.roles, "direct": plan.direct_workers}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        scenario = env.scenario
        plan = self.plan_for(scenario)
        layout = env.layout
        if tuple(plan.oc) != tuple(layout.oc) or plan.labels.shape != layout.mission.shape:
            raise ValueError(
                f"plan for OC {plan.oc} on a {plan.labels.shape} map, env has OC {layout.oc} "
                f"on {layout.mission.shape}"
            )
        snap = env.snapshot()
        roles = np.where(np.arange(plan.n_agents) < plan.n_workers, Role.WORKER, Role.COLLECTOR)
        if not np.array_equal(snap.roles, roles):
            raise ValueError(
                "ExpertPolicy: the env's roles differ from the plan's; reset the env with "
                "policy.reset_options(scenario) (run_episode does)"
            )
        self._env = env
        self._dwell = self.dwell and scenario.tx_mode == "package"
        self._labels = plan.labels
        settings = CycleSettings.of(
            scenario,
            switch=self.switch,
            refill=self.refill,
            lost_after=self.lost_after,
            strikes=self.strikes,
        )
        key = (id(plan), id(layout))
        if self._setups_for != key:  # distance fields depend on the plan only: built once
            self._setups = {
                i: WorkerSetup.build(plan, layout.mission, i, self.pad)
                for i in range(plan.n_workers)
            }
            self._setups_for = key
        self._rides = {}
        for j in range(plan.n_collectors):
            agent = plan.n_workers + j
            path = plan.collector_paths[j]
            pos = tuple(int(v) for v in snap.positions[agent])
            probe = CollectorTrack(path, settings.speed)
            hits = np.flatnonzero((probe.cycle == np.asarray(pos)).all(axis=1))
            start = int(hits[0]) if hits.size else 0
            track = CollectorTrack(path, settings.speed, start=start, t0=snap.t)
            self._rides[agent] = CollectorRide(track, start)
        self.events = []
        self.stats = new_stats()
        self._workers = {}
        for i in range(plan.n_workers):
            setup = self._setups[i]
            ride = self._rides.get(setup.collector) if setup.collector is not None else None
            self._workers[i] = WorkerCycle(
                i,
                setup,
                settings,
                layout,
                ride.track if ride is not None else None,
                self.events,
                self.stats,
            )
        self._index = {a: k for k, a in enumerate(env.possible_agents)}

    # --------------------------------------------------------------------------- act
    def act(
        self, observations: Observations, infos: Mapping[str, Mapping[str, Any]]
    ) -> dict[str, int]:
        env = self._env
        if env is None:
            raise RuntimeError("ExpertPolicy.act() before reset(env, seed)")
        t_start = time.perf_counter()
        snap = env.snapshot()
        view = StepView.of(snap, self._labels)
        out: dict[str, int] = {}
        for agent in observations:
            i = self._index[agent]
            a = 0
            if snap.enabled[i] and not snap.in_transit[i]:
                pos = (int(snap.positions[i, 0]), int(snap.positions[i, 1]))
                worker = self._workers.get(i)
                if worker is not None:
                    a = worker.action(view, pos)
                else:
                    held = int(snap.held[i])
                    a = self._rides[i].action(pos, view.t, held, env.layout, self._dwell)
            mask = observations[agent]["action_mask"]
            if not mask[a]:
                self.stats["masked"] += 1
                a = 0
            out[agent] = int(a)
        self.stats["act_seconds"] += time.perf_counter() - t_start
        return out


class DirectPolicy(ExpertPolicy):
    """The expert restricted to ``N_c = 0``: every worker uploads to the OC (Alg. 3's baseline).

    It takes the expert's options; ``direct`` is always True."""

    name: ClassVar[str] = "direct"
    direct_only: ClassVar[bool] = True
