"""A steady-state estimate of the deliveries ``M_d`` (Sect. 5.1, 5.3; the planner's default).

The paper's estimate (Sect. 5.1) gives every cycle of segment ``i`` its whole area share
``k_i = M A_i / A`` of the requests. That holds for the first cycle only: the OC issues m new
requests when it receives m (Sect. 3.1), so after the first deliveries new requests appear at
the team's delivery rate ``lambda`` (requests per second), uniformly over the mission space,
and a segment finds only the requests that arrived since its last cycle. This module
estimates ``M_d`` a priori (from plan data only) under that steady state:

* **Goals per cycle.** Segment ``i`` receives ``lambda a_i`` requests per second (``a_i =
  A_i / A``), so a cycle of ``T_i`` seconds finds ``n_i = lambda a_i T_i(n_i)`` of them. A
  direct worker's period depends on its goals: ``T_i(n) = 2 w_i(n) + travel_i sqrt(n / k_i)
  + n t_g + tx(n)``, with ``travel_i`` and ``t_g`` the planner's route time for ``k_i``
  goals and gathering time per goal (Sect. 5.1) and ``tx(n)`` the scenario's transmission
  time (``n t_tx`` per package, ``t_tx`` for a batch). The square root is the Beardwood-
  Halton-Hammersley law: a tour over ``n`` uniform points of a region grows as ``sqrt(n A)``.
  ``w_i(n)`` is the way in and out: a worker starts each cycle where it uploaded, at the
  edge of the OC's link range, and walks to the nearest of its ``n`` goals, not to its
  centroid (the paper's ``reach_i``, which the first cycle keeps). For goals uniform over
  the segment's cells, ``w_i(n)`` is the expected least of ``max(1, n)`` independent reaches
  ``max(0, D_OC(x) - d_com) / v`` (a cycle that runs has a goal), computed from
  :data:`REACH_QUANTILES` equal-mass quantiles ``q_1 <= ... <= q_Q`` of the segment's
  reaches (:func:`reach_quantiles`): ``w(m) = sum_j q_j [((Q - j + 1) / Q)^m - ((Q - j) /
  Q)^m]``, the mean reach at ``m = 1``, the nearest cells' as ``m`` grows. (The centroid's
  ``reach_i`` instead overestimated the cycles of few goals: on ``paper-d``'s all-direct PAP
  plan the six workers within 50 s of the OC delivered 2-5 packages more each than
  estimated, and ``paper-d``'s mean ``|M_d|`` gap was 18.5 packages against 14.6 with
  ``w_i(n)``; ``docs/reproduction.md``.)
  A collector's worker has the collector's period ``T_c`` and delivers the requests its
  segment receives in a period, ``n_i = lambda a_i T_c``. (An eq. (6) cap, the largest
  ``n`` with ``2 reach_i + travel_i sqrt(n / k_i) + n t_g + tx(n) <= T_c``, was tried and
  measured too pessimistic: on ``paper-a``'s BAP 1 plan it let the far workers bring
  0.03-0.9 goals a period, where they delivered 2-3.5 in execution, starting each cycle
  from their delivery cell and taking the nearest goals first; ``docs/planner.md``.)
* **The rate, by Little's law.** M requests are always outstanding, so ``M = lambda E[time
  in system]``. A request that arrives at a uniform phase of its segment's cycle waits for
  the next cycle to start (half a period on average: the expert routes once per cycle) and
  is delivered at that cycle's end (one period): ``E[tau_i] = 1.5 T_i``. Hence
  ``M = c lambda sum_i a_i T_i`` with ``c`` = :data:`CYCLES_IN_SYSTEM` = 1.5, solved for
  ``lambda`` by bisection (the left side grows with ``lambda``).
* **Deliveries.** Each worker's first cycle delivers the paper's first-cycle packages at the
  paper's first delivery ``L_i`` (:mod:`gatherzoo.planner.collectors`: ``k_i``, or the
  share ``m_i`` that fits for a collector's worker), then ``n_i`` every ``T_i``:
  ``M_d = sum_i [L_i <= T_mission] (first_i + n_i floor((T_mission - L_i) / T_i))``.

* **Upload periods** (for ``T_refresh``, :func:`gatherzoo.planner.periods.estimate_uploads`).
  A direct worker uploads every ``T_i(n_i)``, and when its cycle found no new request (for
  Poisson arrivals at ``r_i = lambda a_i``, probability ``exp(-r_i T_i)``) it waits for the
  next one, ``1 / r_i`` on average (memoryless): ``P_i = T_i(n_i) + exp(-r_i T_i) / r_i``
  (``inf`` when ``r_i = 0``). A collector's worker: ``T_c``; the collector itself uploads
  every ``T_c / (1 - exp(-R_j T_c))``, ``R_j`` the arrival rate over its workers' segments
  (:func:`collector_upload_periods`).

Assumptions: requests arrive uniformly in space and time at the steady rate from the first
cycle on (the deployment transient is in ``L_i`` only), so a cycle's goals are uniform over
its segment's cells; a request waits at most one cycle
(nothing is left behind by a route); the idle wait of the upload periods does not enter
Little's sum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from gatherzoo.grid.arrays import EPS
from gatherzoo.planner.estimate import WorkEstimate
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.checks import number

__all__ = [
    "CYCLES_IN_SYSTEM",
    "REACH_QUANTILES",
    "SteadyState",
    "Streams",
    "collector_upload_periods",
    "nearest_reach",
    "reach_quantiles",
    "steady_deliveries",
]

#: Mean time a request spends in the system, in periods of its segment's uploader: half a
#: period waiting for the next cycle (uniform arrival phase) plus the cycle that serves it.
CYCLES_IN_SYSTEM = 1.5
#: Equal-mass quantiles of a segment's reaches that stand for its cells in ``w_i(n)``.
REACH_QUANTILES = 32
#: ``log((Q - j) / Q)`` for ``j = 0 .. Q - 1``: the survival terms of ``w(m)`` are their exp.
_LOG_SURVIVAL = np.log((REACH_QUANTILES - np.arange(REACH_QUANTILES)) / REACH_QUANTILES)
_BISECTIONS = 60
#: Bisections stop when the bracket is this narrow: goals per cycle (absolute) and the rate
#: (relative); far below anything the estimate resolves.
_GOAL_TOL = 1e-9
_RATE_TOL = 1e-10


@dataclass(frozen=True)
class Streams:
    """Per worker, what the estimate of a configuration's uploads needs (arrays indexed by
    worker; :func:`steady_deliveries`, :func:`gatherzoo.planner.periods.estimate_uploads`)."""

    reach_quantiles: np.ndarray
    """``(n_w, Q)``: each segment's reach quantiles from the OC's link range (s; the steady
    state's way in and out of a direct worker's cycle, :func:`reach_quantiles`)."""
    collector_period: np.ndarray
    """``T_c`` of a collector's worker, NaN for a direct worker."""
    period: np.ndarray
    """The paper's period of the worker's uploads (``T_i`` direct, ``T_c`` via a collector)."""
    first: np.ndarray
    """Packages of the first cycle (``k_i``, or ``m_i`` for a collector's worker)."""
    lead: np.ndarray
    """Time of the first delivery at the OC (s)."""


@dataclass(frozen=True)
class SteadyState:
    """The steady-state estimate: ``M_d``, the rate and each worker's goals and period."""

    deliveries: float
    rate: float
    """``lambda``: requests delivered per second in steady state."""
    per_cycle: np.ndarray
    """``n_i``: goals per steady cycle of each worker."""
    period: np.ndarray
    """``T_i(n_i)`` (direct) or ``T_c`` (a collector's worker), seconds."""
    upload_period: np.ndarray
    """``P_i``: ``period`` plus a direct worker's expected idle wait (s; ``inf`` without
    arrivals)."""


def reach_quantiles(
    labels: np.ndarray, n: int, d_oc: np.ndarray, *, speed: float, d_com: float
) -> np.ndarray:
    """``(n, REACH_QUANTILES)``: per segment, equal-mass quantiles (ascending) of the reach
    ``max(0, D_OC(x) - d_com) / speed`` (s) of its cells ``x``: the cell at rank ``floor((j +
    1/2) N / Q)`` of the ``N`` sorted ones for ``j = 0 .. Q-1`` (inf for an empty segment)."""
    inside = (labels >= 0) & (labels < n)
    # A stable sort of small integers is a radix sort: group the cells by segment, then
    # sort each segment's reaches (4x faster than one lexsort on paper-a).
    lab = labels[inside].astype(np.int16 if n < 2**15 else np.int64)
    reach = np.maximum(0.0, d_oc[inside] - float(d_com)) / float(speed)
    reach = reach[np.argsort(lab, kind="stable")]
    count = np.bincount(lab, minlength=n)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    rank = (np.arange(REACH_QUANTILES) + 0.5) / REACH_QUANTILES
    out = np.full((n, REACH_QUANTILES), np.inf)
    for i in np.flatnonzero(count):
        cells = np.sort(reach[start[i] : start[i] + count[i]])
        out[i] = cells[np.floor(rank * count[i]).astype(np.int64)]
    return out


@numba.njit(cache=True)
def _nearest_reach_one(quantiles: np.ndarray, n: float) -> float:
    """``w(max(1, n))`` of one segment from its reach quantiles (see the module docstring),
    summed by parts: ``q_1 + sum_{j >= 2} (q_j - q_{j-1}) ((Q - j + 1) / Q)^m``."""
    m = max(1.0, n)
    total = float(quantiles[0])
    if not np.isfinite(total):  # an empty segment
        return total
    for j in range(1, len(quantiles)):
        step = float(quantiles[j] - quantiles[j - 1])
        if step > 0:
            total += step * float(np.exp(m * _LOG_SURVIVAL[j]))
    return total


@numba.njit(cache=True)
def _cycle_time_one(
    n: float, quantiles: np.ndarray, once: float, travel: float, k: float, per_goal: float
) -> float:
    """``T_i(n)`` of one direct worker: ``2 w(n) + once + travel sqrt(n / k) + n per_goal``."""
    root = np.sqrt(n / k) if k > 0 else 0.0
    return 2.0 * _nearest_reach_one(quantiles, n) + once + travel * root + n * per_goal


@numba.njit(cache=True)
def _cycle_times(
    n: np.ndarray,
    quantiles: np.ndarray,
    once: float,
    travel: np.ndarray,
    k: np.ndarray,
    per_goal: np.ndarray,
) -> np.ndarray:
    out = np.empty(len(n))
    for i in range(len(n)):
        out[i] = _cycle_time_one(n[i], quantiles[i], once, travel[i], k[i], per_goal[i])
    return out


def nearest_reach(quantiles: np.ndarray, n: float) -> float:
    """``w(max(1, n))``: the expected least reach (s) of ``n`` uniform goals of a segment
    with these reach quantiles (:func:`reach_quantiles`)."""
    return float(_nearest_reach_one(np.ascontiguousarray(quantiles, dtype=np.float64), float(n)))


@numba.njit(cache=True)
def _direct_goals_kernel(
    rate_share: np.ndarray,
    quantiles: np.ndarray,
    once: float,
    travel: np.ndarray,
    k: np.ndarray,
    per_goal: np.ndarray,
    top: float,
    bisections: int,
    tol: float,
) -> np.ndarray:
    out = np.empty(len(rate_share))
    for i in range(len(rate_share)):
        r, q, t, g, p = rate_share[i], quantiles[i], travel[i], k[i], per_goal[i]
        if top - r * _cycle_time_one(top, q, once, t, g, p) < 0:
            out[i] = top
            continue
        lo, hi = 0.0, top
        for _ in range(bisections):
            if hi - lo <= tol:
                break
            mid = 0.5 * (lo + hi)
            if mid - r * _cycle_time_one(mid, q, once, t, g, p) < 0:
                lo = mid
            else:
                hi = mid
        out[i] = 0.5 * (lo + hi)
    return out


def _direct_goals(
    rate_share: np.ndarray,
    quantiles: np.ndarray,
    once: float,
    travel: np.ndarray,
    k: np.ndarray,
    per_goal: np.ndarray,
    top: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Per direct worker, the ``n`` in ``[0, top]`` with ``n = rate_share T(n)`` (else
    ``top``) and its ``T(n)``: a compiled bisection per worker (it runs once per step of the
    rate's bisection)."""
    f = np.float64
    travel, k, per_goal = (np.ascontiguousarray(a, dtype=f) for a in (travel, k, per_goal))
    quantiles = np.ascontiguousarray(quantiles, dtype=f)
    n = _direct_goals_kernel(
        np.ascontiguousarray(rate_share, dtype=f),
        quantiles,
        float(once),
        travel,
        k,
        per_goal,
        float(top),
        _BISECTIONS,
        _GOAL_TOL,
    )
    return n, _cycle_times(n, quantiles, float(once), travel, k, per_goal)


def steady_deliveries(
    scenario: Scenario,
    work: WorkEstimate,
    streams: Streams,
    cycles_in_system: float = CYCLES_IN_SYSTEM,
) -> SteadyState:
    """The steady-state ``M_d`` (see the module docstring) under the scenario's transmission
    and ``t_mission``, for the ``M = sum k_i`` pseudo-goals of ``work``.

    Of ``streams`` it reads the reach quantiles (only the direct workers'), the collector
    periods (NaN for a direct worker) and the paper's first-cycle packages and first
    delivery times.
    """
    number("steady_deliveries cycles_in_system", cycles_in_system, positive=True)
    t_tx, t_mission = scenario.t_tx, scenario.t_mission
    n_goals = int(work.goals.sum())
    k = work.goals.astype(np.float64)
    travel = work.travel.astype(np.float64)
    gather = np.divide(work.t_work - travel, k, out=np.zeros_like(k), where=k > 0)
    share = work.share.astype(np.float64) / float(n_goals)
    batch = scenario.tx_mode == "batch"
    per_goal = gather + (0.0 if batch else float(t_tx))
    once = float(t_tx) if batch else 0.0
    quantiles = np.asarray(streams.reach_quantiles, dtype=np.float64)
    t_col = np.asarray(streams.collector_period, dtype=np.float64)
    via = np.isfinite(t_col)
    top = float(n_goals)

    def state(rate: float) -> tuple[np.ndarray, np.ndarray]:
        n = np.zeros_like(k)
        period = np.where(via, t_col, 0.0)
        d = ~via
        if d.any():
            n[d], period[d] = _direct_goals(
                rate * share[d], quantiles[d], once, travel[d], k[d], per_goal[d], top
            )
        n[via] = rate * share[via] * t_col[via]
        return n, period

    def outstanding(rate: float) -> float:
        return cycles_in_system * rate * float((share * state(rate)[1]).sum())

    lo, hi = 0.0, 0.01
    for _ in range(_BISECTIONS):
        if outstanding(hi) >= n_goals:
            break
        lo, hi = hi, 2.0 * hi
    for _ in range(_BISECTIONS):
        if hi - lo <= _RATE_TOL * hi:
            break
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if outstanding(mid) < n_goals else (lo, mid)
    rate = 0.5 * (lo + hi)
    n, period = state(rate)
    lead = np.asarray(streams.lead, dtype=np.float64)
    ok = (lead <= t_mission) & np.isfinite(lead) & (period > 0)
    later = np.zeros_like(k)
    later[ok] = np.floor((t_mission - lead[ok]) / period[ok] + EPS)
    total = float((np.asarray(streams.first, dtype=np.float64) * ok + n * later).sum())
    arrivals = rate * share
    idle = np.divide(
        np.exp(-arrivals * period), arrivals, out=np.full_like(k, np.inf), where=arrivals > 0
    )
    upload = np.where(via, period, period + idle)
    return SteadyState(total, rate, n, period, upload)


def collector_upload_periods(
    rate: float, share: np.ndarray, t_c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(P_j, packages per period)`` of collectors with periods ``t_c`` whose workers' segments
    hold ``share`` of the mission space, at the steady rate ``rate`` (see the module docstring).

    A collector uploads in a period when one of its workers had a request to hand over: for
    Poisson arrivals at ``R_j = rate share_j``, in ``1 - exp(-R_j T_c,j)`` of the periods, so
    ``P_j = T_c,j / (1 - exp(-R_j T_c,j))`` (``inf`` without arrivals); it carries
    ``R_j T_c,j`` packages a period.
    """
    arrivals = rate * np.asarray(share, dtype=np.float64)
    busy = -np.expm1(-arrivals * t_c)
    period = np.divide(t_c, busy, out=np.full_like(t_c, np.inf), where=busy > 0)
    carried: np.ndarray = arrivals * t_c
    return period, carried
