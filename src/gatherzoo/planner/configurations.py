"""The general planning procedure (Alg. 3, Sect. 5.2): every configuration, chosen by eq. (5).

For each partition method (BAP, PAP, RAP; l.3) and each ``N_c = 0 .. floor(N/2)`` (l.4):
``N_w = N - N_c`` (l.5), segment the mission space for ``N_w`` workers (l.6, Sect. 4),
estimate the working times (l.7, Sect. 5.1), compute the collector paths, ``P_cw``, ``T_c``
and ``M_d`` (l.8, Sect. 5.3, :func:`~gatherzoo.planner.collectors.plan_collectors`) and keep
every configuration's ``(T_refresh, M_d)`` (l.9).
The plan is the configuration maximising eq. (5) (l.12; :mod:`gatherzoo.scenario.utility`):

    U = alpha (1 - T_refresh / max T_refresh) + beta M_d / max M_d

with the scenario's ``alpha`` and ``beta``, the maxima taken over all feasible
configurations of the table, as in the paper. Choices:

* Configurations are independent, so they run in parallel processes
  (:func:`gatherzoo.utils.parallel.parallel_map`; scikit-fmm holds the GIL), dearest first
  (:func:`_cost_rank`); the table is always in the order BAP, PAP, RAP x ``N_c``
  ascending. ``processes`` counts the calling process, which evaluates configurations too
  (``in_parent``: it starts at once while the ``processes - 1`` spawned workers start up;
  the planning commands start that worker as they start, so it is mostly up by then,
  :func:`gatherzoo.commands.cli.start_planner_pool`). Each process computes ``D_OC`` once per map
  and OC (a cache of :data:`OC_FIELD_CACHE_SIZE` fields). Worker processes are spawned,
  so a script calling :func:`search_configurations` with more than one process needs the
  ``if __name__ == "__main__":`` guard; ``processes=1`` runs in-process.
* Infeasible configurations (see :mod:`gatherzoo.planner.collectors`) stay in the table with
  ``utility`` None and are never chosen. Ties in ``U`` go to the first row of the table.
  ``N_c > N_w - 1`` is infeasible from the counts alone (the OC's segment is always direct),
  so such a configuration is not segmented: its row has no segmentation figures (``None``).
* When the scenario pins ``n_collectors`` (not None), the table still holds every ``N_c``
  (plus the pinned one if it exceeds ``N/2``) and is normalised as a whole, but the choice is
  the best row with that ``N_c``. ``--set n_collectors=none`` lets eq. (5) choose ``N_c``.
* The planner draws no random numbers: the same scenario gives the same plan, bit for bit,
  in any process (ties are broken by index everywhere). The scenario's ``seed`` is unused.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gatherzoo.grid import fmm
from gatherzoo.grid.maps import GridMap
from gatherzoo.planner.collectors import CollectorPlan, infeasible_plan, plan_collectors
from gatherzoo.planner.estimate import WorkEstimate, estimate_work
from gatherzoo.planner.options import PlannerOptions
from gatherzoo.planner.plan import Plan
from gatherzoo.planner.segmentation import PARTITIONS, Partition, Segmentation, segment
from gatherzoo.scenario.config import Scenario
from gatherzoo.scenario.utility import eq5_utilities
from gatherzoo.utils.caching import LRUCache
from gatherzoo.utils.checks import one_of
from gatherzoo.utils.parallel import Backend, parallel_map

__all__ = [
    "Configuration",
    "ConfigurationSearch",
    "PlannerOptions",
    "choose",
    "collector_counts",
    "evaluate",
    "infeasible_from_counts",
    "plan",
    "search_configurations",
]


@dataclass(frozen=True, eq=False)
class Configuration:
    """One row of Alg. 3: a partition method and ``N_c`` with all its intermediate results."""

    partition: Partition
    n_collectors: int
    segmentation: Segmentation | None
    """None when ``N_c > N_w - 1``: infeasible before any segmentation (the OC's segment is
    always direct, so fewer than ``N_c`` segments would remain for the collectors)."""
    work: WorkEstimate | None
    """None when the configuration is infeasible before any estimate (N_c >= N_w)."""
    collectors: CollectorPlan
    seconds: float
    """Wall time spent on this configuration (not part of the plan files)."""
    cpu_seconds: float = 0.0
    """CPU time of the process spent on it (unlike ``seconds``, not inflated by other load)."""

    @property
    def n_workers(self) -> int:
        return int(self.collectors.delivery.shape[0])  # one delivery entry per worker

    @property
    def feasible(self) -> bool:
        return self.collectors.feasible

    @property
    def t_refresh(self) -> float:
        return self.collectors.t_refresh

    @property
    def deliveries(self) -> float:
        return self.collectors.deliveries


@dataclass(frozen=True, eq=False)
class ConfigurationSearch:
    """Every configuration, their utilities, and the chosen plan."""

    scenario: Scenario
    configurations: list[Configuration]
    utilities: np.ndarray
    """eq. (5) per configuration (NaN where infeasible)."""
    chosen: int
    plan: Plan
    seconds: float = 0.0
    """Wall time of the whole of Alg. 3."""
    extra: dict[str, Any] = field(default_factory=dict)


def collector_counts(scenario: Scenario) -> list[int]:
    """``N_c = 0 .. floor(N/2)`` (Alg. 3 l.4), plus a pinned ``n_collectors`` beyond it."""
    counts = list(range(scenario.n_agents // 2 + 1))
    pinned = scenario.n_collectors
    if pinned is not None and pinned not in counts:
        counts.append(int(pinned))
    return [n for n in counts if scenario.n_agents - n >= 1]


def choose(utility: np.ndarray, n_collectors: list[int], pinned: int | None = None) -> int:
    """Index of the largest utility (first on ties), among rows with ``N_c = pinned`` if set."""
    u = np.asarray(utility, dtype=np.float64)
    ok = np.isfinite(u)
    if pinned is not None:
        ok &= np.asarray(n_collectors) == pinned
    if not ok.any():
        what = f" with n_collectors = {pinned}" if pinned is not None else ""
        raise ValueError(
            f"Alg. 3: no feasible configuration{what}; "
            "try --set n_collectors=none or a smaller n_agents"
        )
    return int(np.flatnonzero(ok)[np.argmax(u[ok])])


#: ``D_OC`` fields kept per process, by map and OC (one float64 array of the map each).
OC_FIELD_CACHE_SIZE = 4
_OC_FIELDS: LRUCache[tuple[GridMap, tuple[int, int]], np.ndarray] = LRUCache(
    OC_FIELD_CACHE_SIZE, "D_OC fields"
)


def _d_oc(scenario: Scenario) -> np.ndarray:
    """``D_OC``: the FMM distance from the OC over the mission space (computed once per map)."""
    oc = (int(scenario.oc[0]), int(scenario.oc[1]))
    return _OC_FIELDS.get_or_compute(
        (scenario.grid, oc), lambda: fmm.travel_time(scenario.mission[0], [scenario.oc])
    )


def infeasible_from_counts(n_agents: int, n_collectors: int) -> bool:
    """``N_c > N_w - 1``: the OC's segment is always direct, so fewer than ``N_c`` segments
    would remain for the collectors; such a configuration is not segmented."""
    return n_collectors > n_agents - n_collectors - 1


def evaluate(
    scenario: Scenario,
    partition: Partition,
    n_collectors: int,
    options: PlannerOptions | None = None,
) -> Configuration:
    """Alg. 3 l.5-8 for one configuration."""
    opt = options or PlannerOptions()
    one_of("partition", partition, PARTITIONS)
    t0, c0 = time.perf_counter(), time.process_time()
    free = scenario.mission[0]
    d_oc = _d_oc(scenario)
    n_w = scenario.n_agents - n_collectors
    if n_w < 1:
        raise ValueError(f"n_collectors = {n_collectors} leaves no worker of {scenario.n_agents}")

    def done(
        seg: Segmentation | None, work: WorkEstimate | None, uploads: CollectorPlan
    ) -> Configuration:
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return Configuration(partition, n_collectors, seg, work, uploads, wall, cpu)

    if infeasible_from_counts(scenario.n_agents, n_collectors):
        return done(None, None, infeasible_plan(n_w, scenario.oc, n_collectors))
    seg = segment(partition, free, n_w, opt, oc=scenario.oc, d_oc=d_oc)
    work = estimate_work(scenario, seg, opt)
    uploads = plan_collectors(scenario, opt, d_oc, seg, work, n_collectors)
    return done(seg, work, uploads)


def _evaluate_task(task: tuple[Scenario, Partition, int, PlannerOptions]) -> Configuration:
    return evaluate(*task)


def _cost_rank(
    scenario: Scenario, partition: Partition, n_collectors: int, index: int
) -> tuple[bool, bool, bool, int, int]:
    """Sort key putting the dearest configurations first, so that the pool ends balanced.

    Infeasible ones (``N_c > N_w - 1``: nothing to compute) come last, then those without
    collectors (no collector step), then BAP (no ``it_part``); more collectors cost more.
    """
    infeasible = infeasible_from_counts(scenario.n_agents, n_collectors)
    return (infeasible, n_collectors == 0, partition == "BAP", -n_collectors, index)


def _row(c: Configuration, u: float) -> dict[str, Any]:
    def num(x: float) -> float | None:
        return float(x) if np.isfinite(x) else None

    seg = c.segmentation
    return {
        "partition": c.partition,
        "n_collectors": c.n_collectors,
        "n_workers": c.n_workers,
        "feasible": c.feasible,
        "t_refresh": num(c.t_refresh) if c.feasible else None,
        "deliveries": num(c.deliveries) if c.feasible else None,
        "utility": num(u) if c.feasible else None,
        "direct_level": c.collectors.direct_level,
        "converged": None if seg is None else seg.converged,
        "iterations": None if seg is None else seg.iterations,
        "area_spread": None if seg is None else float(seg.area_spread),
        "t_c": [float(t) for t in c.collectors.t_c],
        "reason": c.collectors.reason,
    }


def build_plan(
    scenario: Scenario, configs: list[Configuration], utility: np.ndarray, chosen: int
) -> Plan:
    """The :class:`Plan` of row ``chosen`` with the whole table."""
    c = configs[chosen]
    seg, work, uploads = c.segmentation, c.work, c.collectors
    if seg is None or work is None:
        raise ValueError(f"build_plan: configuration {chosen} is infeasible: it has no plan")
    return Plan(
        scenario=scenario.to_dict(),
        oc=(int(scenario.oc[0]), int(scenario.oc[1])),
        partition=c.partition,
        n_collectors=c.n_collectors,
        labels=seg.labels.astype(np.int64),
        centroids=seg.centroids.astype(np.int64),
        edges=seg.edges,
        delivery=uploads.delivery.astype(np.int64),
        delivery_cell=uploads.delivery_cell.astype(np.int64),
        goals=work.goals.astype(np.int64),
        goal_share=work.share.astype(np.float64),
        t_work=work.t_work.astype(np.float64),
        t_cycle=uploads.t_cycle.astype(np.float64),
        t_reach=uploads.t_reach.astype(np.float64),
        delivered=uploads.delivered.astype(np.float64),
        collector_paths=[p.astype(np.int64) for p in uploads.collector_paths],
        x_col=uploads.x_col.astype(np.int64).reshape(-1, 2),
        t_c=uploads.t_c.astype(np.float64),
        direct_level=int(uploads.direct_level),
        t_refresh=float(uploads.t_refresh),
        deliveries=float(uploads.deliveries),
        utility=float(utility[chosen]),
        configurations=[_row(k, float(u)) for k, u in zip(configs, utility)],
        chosen=int(chosen),
    )


def search_configurations(
    scenario: Scenario,
    *,
    options: PlannerOptions | None = None,
    processes: int | None = None,
    backend: Backend = "local",
    progress: bool = True,
    partitions: tuple[Partition, ...] = PARTITIONS,
) -> ConfigurationSearch:
    """Alg. 3 on ``scenario``: every configuration, eq. (5), the chosen :class:`Plan`."""
    opt = options or PlannerOptions()
    for p in partitions:
        one_of("partition", p, PARTITIONS)
    t0 = time.perf_counter()
    counts = collector_counts(scenario)
    tasks = [(scenario, p, n, opt) for p in partitions for n in counts]
    order = sorted(range(len(tasks)), key=lambda i: _cost_rank(scenario, *tasks[i][1:3], i))
    done = parallel_map(
        _evaluate_task,
        [tasks[i] for i in order],
        processes=processes,
        backend=backend,
        desc="Alg. 3 configurations",
        progress=progress,
        in_parent=True,
    )
    configs: list[Configuration] = [None] * len(tasks)  # type: ignore[list-item]
    for i, c in zip(order, done):
        configs[i] = c
    t = np.array([c.t_refresh if c.feasible else np.nan for c in configs])
    m = np.array([c.deliveries if c.feasible else np.nan for c in configs])
    u = eq5_utilities(t, m, scenario.alpha, scenario.beta)
    chosen = choose(u, [c.n_collectors for c in configs], scenario.n_collectors)
    result_plan = build_plan(scenario, configs, u, chosen)
    return ConfigurationSearch(scenario, configs, u, chosen, result_plan, time.perf_counter() - t0)


def plan(scenario: Scenario, **kwargs: Any) -> Plan:
    """The plan chosen by Alg. 3 (see :func:`search_configurations` for the keyword arguments)."""
    return search_configurations(scenario, **kwargs).plan
