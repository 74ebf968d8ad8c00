"""Times, periods and deliveries of the planner's estimate (Sect. 5.1, 5.3, eq. 2-3).

The formulas that :mod:`gatherzoo.planner.collectors` evaluates for every configuration of
Alg. 3: the transmission reading, the direct workers' periods and first uploads, the
collector's period with its OC upload, and ``M_d`` (paper model or steady state).

Formulas (``v`` = speed in cells/s, ``d`` = ``d_com`` in cells, ``k_i`` = pseudo-goals of
worker ``i``, ``T_work,i`` of Sect. 5.1, ``s(l)`` = arc length of the path up to cell ``l``):

* Transmission follows the scenario's reading (``tx_mode``): ``tx(k) = t_tx k`` under
  ``"package"``, ``t_tx`` under ``"batch"`` (:func:`tx_split`).
* Collector period: ``T_c = 2 s(end) / v`` (OC -> x_col -> OC without stopping); under
  ``"package"`` plus the OC upload of the ``P = sum m_i`` packages it carries, ``max(0, P t_tx
  - 2 d / v)`` (a never-stopping pass is ``2 d / v`` in the OC's link area), a priori and
  iterated to its fixed point with ``m_i`` (:func:`collector_upload`).
* Direct worker ``i``: ``T_i = 2 max(0, D_OC(c_i) - d) / v + T_work,i + tx(k_i)``.
* Collector worker ``i``: its geodesic distance ``D_i`` from its centroid ``c_i`` to the full
  path (one FMM from the path cells), reached at path cell ``l_i``. For the prefix ending at
  ``e``: ``reach_i = max(0, D_i + max(0, s(l_i) - s(e)) - d) / v`` (to the path, then along
  it: an upper bound by the triangle inequality) and its need per cycle is
  ``T_i = 2 reach_i + T_work,i + tx(k_i)``. Eq. (3): ``T_c >= T_i`` for all its workers.
  Its delivery cell is path cell ``min(l_i, e)``.
* Packages per cycle: ``m_i = k_i`` for direct workers and for collector workers meeting
  eq. (3); otherwise only the share of its goals that fits:
  ``m_i = k_i * clip((T_c - 2 reach_i - once) / (T_work,i + per k_i), 0, 1)`` (``per, once``
  = ``t_tx, 0`` under ``"package"``, ``0, t_tx`` under ``"batch"``).
* ``T_refresh`` = mean of the upload periods of the *uploaders*: every collector with at
  least one worker (``T_c``) and the direct workers. ``weighting="uploaders"`` (default, the
  paper's "mean time of the collectors T_c and of the workers that transmit directly")
  weighs each uploader once; ``"packages"`` weighs each by its packages per cycle. A direct
  worker's period is, by default (``refresh="steady"``), the steady state's ``P_i``
  (:mod:`gatherzoo.planner.steady_state`: the cycle of the goals that arrive, plus the wait
  for one when none came), and a collector's is ``T_c / (1 - exp(-R_j T_c))``: it uploads
  in the periods in which one of its workers had a request to hand over, for Poisson
  arrivals at ``R_j = lambda`` x its workers' area share (collectors of small segments came
  back empty from many passes of paper-d's RAP 7 plan: 243-494 s between their uploads
  against ``T_c`` = 94-160 s). An uploader counts only when its period is at most
  ``T_mission / 2`` (its uploads come at about ``P, 2 P, ...``, and the executed measure
  needs two; when that leaves no uploader at all, every one counts); ``refresh="paper"`` is
  the paper's ``T_i`` with the whole share ``k_i`` every cycle, for every direct worker, and
  ``T_c`` for every collector with workers.
* ``M_d``: the packages the OC receives within ``T_mission``, counting whole cycles and the
  initial deployment from the OC (every robot starts there). By default
  (``delivery_model="steady"``) the first cycle below is followed by the steady state of
  :mod:`gatherzoo.planner.steady_state`; ``delivery_model="paper"`` repeats it: a stream of
  ``p`` packages whose first delivery comes at ``L`` and then every ``T`` delivers ``p
  (floor((T_mission - L) / T) + 1)`` when ``L <= T_mission``. Direct worker ``i``: ``p =
  k_i``, ``T = T_i``, ``L = D_OC(c_i) / v + T_work,i + reach_i + tx(k_i)`` (deploy, work,
  come back, transmit). Collector worker ``i`` of ``j``: ``p = m_i``, ``T = T_c,j``; it is
  ready to hand over at ``r_i = D_OC(c_i) / v + T_work,i + reach_i + tx(k_i)`` (deploy,
  work, reach the path, transmit), the collector takes the packages at its first pass of the
  delivery cell after ``r_i`` (outbound at ``s / v``, inbound at ``T_c - s / v`` into each
  period, ``s`` the cell's arc length) and brings them to the OC at the end of that period:
  ``L`` = that period's end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gatherzoo.grid.arrays import EPS
from gatherzoo.planner.estimate import WorkEstimate
from gatherzoo.planner.options import PlannerOptions
from gatherzoo.planner.segmentation import Segmentation
from gatherzoo.planner.steady_state import Streams, collector_upload_periods, steady_deliveries
from gatherzoo.scenario.config import Scenario, TxMode
from gatherzoo.scenario.utility import refresh_time

__all__ = [
    "DirectTimes",
    "collector_upload",
    "direct_times",
    "estimate_uploads",
    "first_handover",
    "mission_deliveries",
    "tx_split",
]


def tx_split(goals: np.ndarray, t_tx: float, tx_mode: TxMode) -> tuple[np.ndarray, np.ndarray]:
    """``(per_goal, once)``: a cycle of ``k`` goals transmits for ``k per_goal + once`` seconds
    under the scenario's reading (:func:`gatherzoo.scenario.config.transmission_time`)."""
    k = np.asarray(goals, dtype=np.float64)
    if tx_mode == "batch":
        return np.zeros_like(k), np.where(k > 0, float(t_tx), 0.0)
    return np.full_like(k, float(t_tx)), np.zeros_like(k)


def _tx_seconds(goals: np.ndarray, t_tx: float, tx_mode: TxMode) -> np.ndarray:
    per_goal, once = tx_split(goals, t_tx, tx_mode)
    seconds: np.ndarray = np.asarray(goals, dtype=np.float64) * per_goal + once
    return seconds


@dataclass(frozen=True)
class DirectTimes:
    """Per worker, its times if it uploaded directly to the OC (s)."""

    period: np.ndarray
    """``T_i = 2 reach_i + T_work,i + tx(k_i)``."""
    reach: np.ndarray
    """``reach_i = max(0, D_OC(c_i) - d_com) / v``: from the centroid to the OC's link range."""
    lead: np.ndarray
    """The first upload: deploy from the OC, work, come back, transmit."""


def direct_times(
    scenario: Scenario, seg: Segmentation, work: WorkEstimate, d_oc: np.ndarray
) -> DirectTimes:
    """:class:`DirectTimes` of every worker of ``seg`` (the scenario's speed, ``d_com`` and
    transmission)."""
    d = d_oc[seg.centroids[:, 0], seg.centroids[:, 1]]
    reach = np.maximum(0.0, d - scenario.d_com) / scenario.speed
    tx = _tx_seconds(work.goals, scenario.t_tx, scenario.tx_mode)
    period = 2 * reach + work.t_work + tx
    lead = d / scenario.speed + work.t_work + reach + tx
    return DirectTimes(period, reach, lead)


def collector_upload(
    scenario: Scenario,
    t_c: float,
    goals: np.ndarray,
    reach: np.ndarray,
    scalable: np.ndarray,
    once: np.ndarray,
) -> tuple[float, np.ndarray]:
    """``(period, m)``: a collector's period with its OC upload, and its workers' packages.

    ``m_i = k_i clip((T - 2 reach_i - once_i) / scalable_i, 0, 1)`` is the share of worker
    ``i``'s goals that fits a period ``T`` (eq. 6). Under ``"package"`` transmission the
    collector, in the OC's link area for ``2 d_com / v`` of a never-stopping pass, needs
    ``sum(m) t_tx`` there: ``T = T_c + max(0, sum(m) t_tx - 2 d_com / v)``, iterated to its
    fixed point (``m`` grows with ``T``, at most to ``k``). Under ``"batch"``, ``T = T_c``.
    """
    k = np.asarray(goals, dtype=np.float64)

    def fits(period: float) -> np.ndarray:
        frac = np.divide(
            period - 2 * reach - once, scalable, out=np.ones(k.size), where=scalable > 0
        )
        share: np.ndarray = k * np.clip(frac, 0.0, 1.0)
        return share

    period = float(t_c)
    m = fits(period)
    if scenario.tx_mode == "batch":
        return period, m
    in_range = 2.0 * float(scenario.d_com) / float(scenario.speed)
    for _ in range(50):
        nxt = float(t_c) + max(0.0, float(m.sum()) * float(scenario.t_tx) - in_range)
        if abs(nxt - period) <= EPS:
            break
        period = nxt
        m = fits(period)
    return period, m


def mission_deliveries(
    periods: np.ndarray, packages: np.ndarray, leads: np.ndarray, t_mission: float
) -> float:
    """``M_d``: stream ``u`` delivers ``packages[u]`` at ``leads[u] + k periods[u]``, k >= 0."""
    periods = np.asarray(periods, dtype=np.float64)
    packages = np.asarray(packages, dtype=np.float64)
    leads = np.asarray(leads, dtype=np.float64)
    ok = (leads <= t_mission) & (periods > 0) & np.isfinite(leads)
    cycles = np.zeros_like(periods)
    cycles[ok] = np.floor((t_mission - leads[ok]) / periods[ok] + EPS) + 1
    return float((packages * cycles).sum())


def estimate_uploads(
    scenario: Scenario,
    options: PlannerOptions,
    work: WorkEstimate,
    streams: Streams,
    collectors: list[tuple[float, float, float]],
) -> tuple[float, float]:
    """``(T_refresh, M_d)`` of a configuration (see the module docstring): the options'
    ``delivery_model``, ``refresh`` and ``weighting``, the scenario's transmission and
    ``t_mission``.

    ``collectors``: ``(T_c, packages per period, area share of its workers' segments)`` of
    every collector with workers. The direct workers are those with a NaN
    ``collector_period``.
    """
    t_mission = scenario.t_mission
    direct = ~np.isfinite(streams.collector_period)
    state = None
    if options.delivery_model == "steady" or options.refresh == "steady":
        state = steady_deliveries(scenario, work, streams)
    t_c = np.array([c[0] for c in collectors], dtype=np.float64)
    if options.refresh == "steady":
        assert state is not None
        share = np.array([c[2] for c in collectors], dtype=np.float64)
        t_up, carried = collector_upload_periods(state.rate, share, t_c)
        periods = np.concatenate([state.upload_period[direct], t_up])
        packages = np.concatenate([state.per_cycle[direct], carried])
        keep = periods <= t_mission / 2  # sessions at about P, 2 P, ...: two in the mission
        if not keep.any():  # a mission too short for two: every uploader counts
            keep[:] = True
        periods, packages = periods[keep], packages[keep]
    else:
        carried = np.array([c[1] for c in collectors], dtype=np.float64)
        periods = np.concatenate([streams.period[direct], t_c])
        packages = np.concatenate([work.goals[direct].astype(np.float64), carried])
    t_refresh = refresh_time(periods, packages, options.weighting)
    if options.delivery_model == "paper":
        return t_refresh, mission_deliveries(streams.period, streams.first, streams.lead, t_mission)
    assert state is not None
    return t_refresh, state.deliveries


def first_handover(ready: np.ndarray, s_meet: np.ndarray, t_c: float, speed: float) -> np.ndarray:
    """End of the first collector period whose pass of the delivery cell comes after ``ready``."""
    k = np.floor(ready / t_c)
    late = ready - k * t_c > t_c - s_meet / speed  # after the inbound pass of this period
    return t_c * (k + 1 + late)
