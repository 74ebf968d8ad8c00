"""One worker's gathering cycle in the expert policy (paper Sect. 6.1-6.2), as a state machine.

A worker of the plan repeats a cycle: at its start it routes over the open requests of its
segment (:meth:`WorkerCycle._plan_cycle`), it gathers each goal of the route
(:attr:`Phase.GATHER`), then it delivers what it holds (:attr:`Phase.DELIVER`): to the OC
with BF / NN+2O (:func:`gatherzoo.planner.routing.route`), or to its collector with the
time-window variants (:func:`gatherzoo.planner.routing.route_tw`, eq. 6) against the
collector's next link windows at the worker's delivery cell. When the window has passed and
packages remain, it follows the collector's theoretical path towards the OC
(:attr:`Phase.SEARCH`, the faults of Sect. 6.2). An idle worker (:attr:`Phase.IDLE`) walks
to its segment centroid.

:class:`~gatherzoo.policies.expert.ExpertPolicy` owns one :class:`WorkerCycle` per worker and
calls :meth:`WorkerCycle.action` once per step with the :class:`StepView` of that step (the
OC's broadcast and the worker's own telemetry). The choices this module makes are listed in
the expert's module docstring ("Choices the paper leaves open"); in short:

* a cycle is re-planned when the previous one ends; requests issued in the segment during a
  cycle wait for the next one, except that a worker still waiting for its collector re-plans
  when new requests come (``refill``), and may postpone its delivery by one collector
  period at most (a later window always fits more goals: re-planning without that bound
  kept a worker of a busy segment from ever delivering);
* routing costs are walked descent lengths over the speed plus one step ``dt`` per leg; gathering
  and transmission times are rounded up to whole steps; eq. (6)'s ``t_tx`` is per package under
  ``tx_mode = "package"`` and once per delivery under ``"batch"``;
* the window chosen is the one with the most goals by eq. (6), ties to the earliest; its
  synchronisation mode (intercept, wait, follow) follows :func:`~gatherzoo.policies.sync.
  choose_mode`;
* a collector counts as failed after ``lost_steps`` steps expected within ``d_com / 2`` and
  silent, or after ``strikes`` searches in a row that end at the OC without it; the worker
  then uploads to the OC for the rest of the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, TypedDict

import numpy as np

from gatherzoo.planner.routing import TimeWindow, route, route_tw
from gatherzoo.policies.navigation import FullField, WorkArea, greedy_step
from gatherzoo.policies.sync import CollectorTrack, SyncEvent, SyncMode, choose_mode, contact_time

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.layout import Layout
    from gatherzoo.mission.world import Snapshot
    from gatherzoo.planner.plan import Plan
    from gatherzoo.scenario.config import Scenario

__all__ = [
    "CycleSettings",
    "ExpertStats",
    "Phase",
    "StepView",
    "WorkerCycle",
    "WorkerSetup",
]

Cell = tuple[int, int]
Window = tuple[float, float]
"""A link window ``(enter, exit)`` in seconds of mission time."""
Goal = tuple[int, Cell]
"""A request to gather: its id and its cell."""

#: ``Snapshot.transmitting_to`` of an agent whose radio link is to the OC.
OC_RECEIVER = -1
#: Phase changes a worker may make within one step before it acts.
_PHASE_CHANGES_PER_STEP = 4
#: A budget that no route reaches, for a window that never closes.
_OPEN_BUDGET = 1e12


class Phase(str, Enum):
    """A worker's phase within its gathering cycle."""

    IDLE = "idle"
    GATHER = "gather"
    DELIVER = "deliver"
    SEARCH = "search"
    """Following the collector's theoretical path to the OC (a missed or failed collector)."""


class ExpertStats(TypedDict):
    """Counters of one episode of the expert (for tests and the benchmark)."""

    act_seconds: float
    """Wall time spent in ``act``."""
    plans: int
    """Cycles routed (calls of the router)."""
    masked: int
    """Chosen actions the env's mask refused (replaced by staying)."""
    lost: int
    """Workers that declared their collector failed."""


def new_stats() -> ExpertStats:
    return {"act_seconds": 0.0, "plans": 0, "masked": 0, "lost": 0}


@dataclass(frozen=True)
class CycleSettings:
    """The scenario's timings as the env applies them, and the expert's options for a cycle."""

    dt: float
    speed: float
    d_com: float
    t_gather: float
    """Seconds a gathering lasts: ``ceil(t_gather / dt) * dt``."""
    tx_steps: int
    """Steps one package's transmission lasts: ``ceil(t_tx / dt)``."""
    t_tx: float
    """Seconds one transmission lasts: ``tx_steps * dt``."""
    batch: bool
    """``tx_mode = "batch"``: one transmission passes everything held (else one package)."""
    switch: int
    """BF up to this many goals, NN+2O above (Sect. 6.1)."""
    refill: bool
    """A worker waiting for its collector re-plans when new requests come."""
    lost_steps: int
    """Silent steps, with the collector expected within ``d_com / 2``, before it counts failed."""
    strikes: int
    """Searches in a row ending at the OC without the collector before it counts failed."""

    @classmethod
    def of(
        cls, scenario: Scenario, *, switch: int, refill: bool, lost_after: float, strikes: int
    ) -> CycleSettings:
        dt = float(scenario.step_seconds)
        tx_steps = scenario.steps(scenario.t_tx)
        return cls(
            dt=dt,
            speed=float(scenario.speed),
            d_com=float(scenario.d_com),
            t_gather=scenario.steps(scenario.t_gather) * dt,
            tx_steps=tx_steps,
            t_tx=tx_steps * dt,
            batch=scenario.tx_mode == "batch",
            switch=switch,
            refill=refill,
            lost_steps=max(1, math.ceil(lost_after / dt)),
            strikes=strikes,
        )


@dataclass(frozen=True, eq=False)
class WorkerSetup:
    """What a worker knows of its part of the plan, and its distance fields (built once)."""

    segment: np.ndarray
    """The worker's segment (a boolean mask of the map)."""
    centroid: Cell
    """The segment centroid, or the segment cell nearest to it when it lies off the segment."""
    collector: int | None
    """Agent index of the collector, None for a worker that uploads to the OC."""
    delivery_cell: Cell
    area: WorkArea
    home: FullField
    """The field towards the centroid."""
    meet: FullField | None
    """The field towards the delivery cell (None for a worker that uploads to the OC)."""

    @classmethod
    def build(cls, plan: Plan, mission: np.ndarray, worker: int, pad: int) -> WorkerSetup:
        """The setup of worker ``worker`` of ``plan``; ``pad`` cells around its work area."""
        segment = plan.labels == worker
        centroid = (int(plan.centroids[worker, 0]), int(plan.centroids[worker, 1]))
        if not segment[centroid]:  # a centroid off its segment: the segment cell nearest to it
            cells = np.argwhere(segment)
            k = int(np.argmin(((cells - np.asarray(centroid)) ** 2).sum(axis=1)))
            centroid = (int(cells[k, 0]), int(cells[k, 1]))
        j = int(plan.delivery[worker])
        collector = None if j < 0 else plan.n_workers + j
        cell = (int(plan.delivery_cell[worker, 0]), int(plan.delivery_cell[worker, 1]))
        covered = segment.copy()
        if collector is not None:
            covered[cell] = True
        return cls(
            segment=segment,
            centroid=centroid,
            collector=collector,
            delivery_cell=cell,
            area=WorkArea(mission, covered, pad),
            home=FullField(mission, centroid),
            meet=FullField(mission, cell) if collector is not None else None,
        )


@dataclass(frozen=True, eq=False)
class StepView:
    """What the workers read in one step: the OC's broadcast and the team's telemetry."""

    snapshot: Snapshot
    t: float
    slot_of: dict[int, int]
    """Request id -> slot of the broadcast."""
    request_segment: np.ndarray
    """The plan's segment label of each request's cell, per slot."""

    @classmethod
    def of(cls, snapshot: Snapshot, labels: np.ndarray) -> StepView:
        cells = snapshot.request_cells
        return cls(
            snapshot=snapshot,
            t=float(snapshot.t),
            slot_of={int(r): s for s, r in enumerate(snapshot.request_ids.tolist())},
            request_segment=labels[cells[:, 0], cells[:, 1]],
        )


@dataclass(eq=False)
class WorkerCycle:
    """The cycle state machine of one worker (see the module docstring).

    ``events`` and ``stats`` are the policy's: this worker appends its delivery attempts and
    counts its routings and failed collectors there.
    """

    index: int
    setup: WorkerSetup
    settings: CycleSettings
    layout: Layout
    track: CollectorTrack | None
    """The planned trajectory of the worker's collector (None for a worker of the OC)."""
    events: list[SyncEvent]
    stats: ExpertStats
    phase: Phase = Phase.IDLE
    goals: list[Goal] = field(default_factory=list)
    """The route of the current cycle, in order; a goal is dropped once it is gathered."""
    lost: bool = False
    """The collector counts as failed: deliver to the OC for the rest of the episode."""
    windows: list[Window] = field(default_factory=list)
    """The collector's link windows at the delivery cell within one period (phase times)."""
    window: Window = (0.0, 0.0)
    """The window of the current delivery (absolute times)."""
    mode: SyncMode = SyncMode.INTERCEPT
    event: SyncEvent | None = None
    silent_steps: int = 0
    """Steps with the collector expected within ``d_com / 2`` and no link (this search)."""
    next_plan: float = -math.inf
    """An idle worker routes again from this time on (or earlier, on a new request)."""
    seen_requests: frozenset[int] = frozenset()
    track_t0: float = 0.0
    """The collector track's ``t0`` when the current window was read."""
    strikes: int = 0
    """Searches in a row that ended at the OC without finding the collector."""
    deadline: float = math.inf
    """The latest window end a re-plan of this cycle may choose (``refill``)."""

    def __post_init__(self) -> None:
        if self.track is not None:
            free = np.ascontiguousarray(self.layout.grid.free)
            reach = self.track.in_range(free, self.setup.delivery_cell, self.settings.d_com)
            self.windows = self.track.windows(reach)

    @property
    def _to_oc(self) -> bool:
        """This cycle delivers to the OC (no collector, or a failed one)."""
        return self.setup.collector is None or self.lost

    def _collector_track(self) -> CollectorTrack:
        if self.track is None:  # pragma: no cover - only called for a collector's worker
            raise RuntimeError(f"worker {self.index} has no collector")
        return self.track

    # ------------------------------------------------------------------------ the step
    def action(self, view: StepView, pos: Cell) -> int:
        """This step's action (0..8) for the worker at ``pos``; advances its phase."""
        for _ in range(_PHASE_CHANGES_PER_STEP):
            if self.phase is Phase.IDLE:
                if view.t < self.next_plan and not self._has_new_requests(view):
                    return self._toward_home(pos)
                if not self._plan_cycle(view, pos):
                    return self._toward_home(pos)
            if self.phase is Phase.GATHER:
                a = self._gather_action(view, pos)
                if a is not None:
                    return a
                self.phase = Phase.DELIVER if view.snapshot.held[self.index] > 0 else Phase.IDLE
                continue
            if self.phase is Phase.DELIVER:
                a = self._deliver_action(view, pos)
                if a is not None:
                    return a
                self.phase = Phase.IDLE
                self.next_plan = -math.inf
                continue
            if self.phase is Phase.SEARCH:
                a = self._search_action(view, pos)
                if a is not None:
                    return a
                self.phase = Phase.IDLE
                self.next_plan = -math.inf
        return 0

    # -------------------------------------------------------------------- the requests
    def _open_slots(self, view: StepView) -> np.ndarray:
        """Per slot: an open request of this segment that no other robot is gathering."""
        snap = view.snapshot
        ok: np.ndarray = (view.request_segment == self.index) & ~snap.request_taken
        ok &= (snap.request_claimed_by < 0) | (snap.request_claimed_by == self.index)
        return ok

    def _open_goals(self, view: StepView) -> list[Goal]:
        snap = view.snapshot
        return [
            (
                int(snap.request_ids[s]),
                (int(snap.request_cells[s, 0]), int(snap.request_cells[s, 1])),
            )
            for s in np.flatnonzero(self._open_slots(view))
        ]

    def _has_new_requests(self, view: StepView) -> bool:
        ids = view.snapshot.request_ids[self._open_slots(view)]
        return bool(frozenset(ids.tolist()) - self.seen_requests)

    # ------------------------------------------------------------------------ moving
    def _toward_home(self, pos: Cell) -> int:
        return self.setup.home.action(pos) if pos != self.setup.centroid else 0

    def _move(self, pos: Cell, target: Cell) -> int:
        if pos == target:
            return 0
        a = self.setup.area.action(pos, target)
        if a:
            return a
        if pos != self.setup.centroid:
            return self.setup.home.action(pos)
        return greedy_step(pos, target, self.layout.move_mask[pos])

    def _move_to_meet(self, pos: Cell) -> int:
        meet = self.setup.meet
        if pos == self.setup.delivery_cell or meet is None:
            return 0
        return meet.action(pos)

    def _follow(self, view: StepView, pos: Cell) -> int:
        target = self._collector_track().position(view.t + self.settings.dt)
        if max(abs(target[0] - pos[0]), abs(target[1] - pos[1])) <= 1:
            return 0
        return greedy_step(pos, target, self.layout.move_mask[pos])

    # ------------------------------------------------------------------------ routing
    def _route_costs(self, pos: Cell, goals: list[Cell]) -> np.ndarray:
        """Seconds between the nodes [pos, *goals, delivery] (walked lengths / speed + dt)."""
        setup = self.setup
        n = len(goals) + 2
        cost = np.zeros((n, n))
        goal_cells = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
        for j, cell in enumerate(goals, start=1):
            cost[1:-1, j] = setup.area.times_to(cell, goal_cells)
            from_here = setup.area.time(pos, cell)
            if not np.isfinite(from_here):
                from_here = setup.home.time(pos) + setup.area.time(setup.centroid, cell)
            cost[0, j] = from_here
        nodes = np.vstack([np.asarray(pos, dtype=np.int64)[None], goal_cells])
        if self._to_oc or setup.meet is None:
            to_end = self.layout.oc_time[nodes[:, 0], nodes[:, 1]]
        else:
            to_end = setup.meet.walk[nodes[:, 0], nodes[:, 1]]
        cost[:-1, -1] = to_end
        cost[-1, :-1] = to_end
        seconds: np.ndarray = cost / self.settings.speed + self.settings.dt
        np.fill_diagonal(seconds, 0.0)
        return seconds

    def _plan_cycle(self, view: StepView, pos: Cell, by: float = math.inf) -> bool:
        """Route the next cycle; False when there is nothing to do (no goal, nothing held).

        ``by``: only windows that close by then (a re-plan while waiting keeps its window).
        """
        goals = self._open_goals(view)
        self.seen_requests = frozenset(r for r, _ in goals)
        held = int(view.snapshot.held[self.index])
        self.stats["plans"] += 1
        if not goals and held == 0:
            self.next_plan = math.inf
            return False
        cells = [c for _, c in goals]
        cost = self._route_costs(pos, cells)
        end = len(cells) + 1
        collector = self.setup.collector
        if self._to_oc or collector is None:
            order = route(cost, 0, end, switch=self.settings.switch)[0] if cells else [0, end]
            self.goals = [goals[k - 1] for k in order[1:-1]]
        else:
            chosen = self._choose_window(view, cost, held, by)
            if chosen is None:
                self.next_plan = view.t + 1.0
                return False
            order, self.window, self.mode = chosen
            self.goals = [goals[k - 1] for k in order[1:-1]]
            track = self._collector_track()
            if math.isinf(by):  # a new cycle: a re-plan may postpone it one period at most
                self.deadline = self.window[1] + (track.period if track.moving else 0.0)
            self.track_t0 = track.t0
            self.event = SyncEvent(
                self.index, collector, self.mode, self.window, held + len(self.goals), view.t
            )
            self.events.append(self.event)
            self.silent_steps = 0
        self.phase = Phase.GATHER
        return True

    def _choose_window(
        self, view: StepView, cost: np.ndarray, held: int, by: float = math.inf
    ) -> tuple[list[int], Window, SyncMode] | None:
        """The route and window with the most goals by eq. (6), ties to the earliest window,
        among the windows that close by ``by``."""
        track = self._collector_track()
        s = self.settings
        t = view.t
        end = cost.shape[0] - 1
        earliest = t + cost[0, end]
        horizon = (track.period if track.moving else 0.0) + cost[0, end] + s.dt
        candidates = [
            win
            for win in track.upcoming(self.windows, t, horizon)
            if win[1] - s.dt > earliest and win[1] <= by
        ]
        best: tuple[tuple[int, float], list[int], Window, SyncMode] | None = None
        for enter, exit_ in candidates:
            span = exit_ - enter
            budget = (exit_ - t - s.dt) if np.isfinite(exit_) else _OPEN_BUDGET
            if s.batch:  # eq. (6) with one t_tx for the whole batch: off the budget
                budget, per_package = max(0.0, budget - s.t_tx), 0.0
            else:
                per_package = s.t_tx
            in_window = TimeWindow(budget, per_package, held)
            order = route_tw(cost, 0, end, in_window, s.t_gather, s.switch)[0]
            k = len(order) - 2
            mode = choose_mode(contact_time(held + k, s.tx_steps, s.dt, s.batch), span)
            if mode is SyncMode.FOLLOW:  # be there when the area arrives, then follow
                arrive_by = max(0.0, enter - t)
                on_arrival = TimeWindow(arrive_by, 0.0, held)
                order = route_tw(cost, 0, end, on_arrival, s.t_gather, s.switch)[0]
                k = len(order) - 2
            if k == 0 and held == 0:
                continue
            score = (k, -enter)
            if best is None or score > best[0]:
                best = (score, order, (enter, exit_), mode)
        if best is None:
            return None
        return best[1], best[2], best[3]

    # ------------------------------------------------------------------------ phases
    def _gather_action(self, view: StepView, pos: Cell) -> int | None:
        """Move to the next goal still open for this worker; None when the route is done."""
        snap = view.snapshot
        while self.goals:
            rid, cell = self.goals[0]
            s = view.slot_of.get(rid)
            if (
                s is None
                or snap.request_taken[s]
                or snap.request_claimed_by[s] not in (-1, self.index)
            ):
                self.goals.pop(0)
                continue
            return self._move(pos, cell)
        return None

    def _finish_event(self, view: StepView) -> None:
        if self.event is not None and self.event.t_done is None:
            self.event.t_done = view.t

    def _deliver_action(self, view: StepView, pos: Cell) -> int | None:
        """Deliver what is held (OC or collector window); None once nothing is held."""
        snap = view.snapshot
        held = int(snap.held[self.index])
        lay = self.layout
        if held == 0:
            self._finish_event(view)
            return None
        if self._to_oc:
            return 0 if lay.oc_link[pos] else int(lay.oc_action[pos])
        receiver = int(snap.transmitting_to[self.index])
        if receiver == OC_RECEIVER:
            return 0
        ev = self.event
        if (
            self.settings.refill
            and ev is not None
            and ev.t_linked is None
            and view.t < self.window[0]
            and self._has_new_requests(view)
        ):  # waiting for the collector and new requests came: re-plan the cycle (eq. 6),
            # postponing it by one collector period at most (a later window always fits more
            # goals: without the bound a worker of a busy segment never delivered)
            self.events.remove(ev)
            self.event = None
            if not self._plan_cycle(view, pos, by=self.deadline):
                self.events.append(ev)  # nothing fits: keep waiting as planned
                self.event = ev
            elif self.phase is Phase.GATHER:
                a = self._gather_action(view, pos)
                if a is not None:
                    return a
                self.phase = Phase.DELIVER
            return self._move_to_meet(pos)
        track = self._collector_track()
        if track.t0 != self.track_t0:  # the collector was re-timed at the OC: the same pass,
            shift = track.t0 - self.track_t0  # moved by as much (not the next window, which
            self.track_t0 = track.t0  # may be an earlier pass the worker cannot reach)
            self.window = (self.window[0] + shift, self.window[1] + shift)
        if receiver >= 0:
            self.strikes = 0
            if ev is not None and ev.t_linked is None:
                ev.t_linked = view.t
            if self.mode is SyncMode.FOLLOW:
                return self._follow(view, pos)
            return self._move_to_meet(pos)
        if view.t <= self.window[1] + self.settings.dt:
            if self.mode is SyncMode.FOLLOW and ev is not None and ev.t_linked is not None:
                return self._follow(view, pos)
            return self._move_to_meet(pos)
        self.phase = Phase.SEARCH  # the window is over and packages remain: Sect. 6.2 faults
        if ev is not None:
            ev.searched = True
        return self._search_action(view, pos)

    def _declare_lost(self) -> None:
        if not self.lost:
            self.lost = True
            self.stats["lost"] += 1

    def _search_action(self, view: StepView, pos: Cell) -> int | None:
        """Follow the collector's theoretical path to the OC until linked or at the OC."""
        snap = view.snapshot
        if int(snap.held[self.index]) == 0:
            self._finish_event(view)
            return None
        lay = self.layout
        receiver = int(snap.transmitting_to[self.index])
        if receiver >= 0:  # found it
            self.silent_steps = 0
            self.strikes = 0
            if self.event is not None and self.event.t_linked is None:
                self.event.t_linked = view.t
            return self._follow(view, pos)
        expected = self._collector_track().position(view.t)
        near = (0.5 * self.settings.d_com) ** 2
        if (expected[0] - pos[0]) ** 2 + (expected[1] - pos[1]) ** 2 <= near:
            self.silent_steps += 1
            if self.silent_steps >= self.settings.lost_steps:
                self._declare_lost()
        if lay.oc_link[pos]:
            ev = self.event
            if ev is not None and not ev.via_oc:
                ev.via_oc = True
                self.strikes = self.strikes + 1 if ev.t_linked is None else 0
                if self.strikes >= self.settings.strikes:
                    self._declare_lost()
            return 0
        return int(lay.oc_action[pos])
