"""Collector paths and worker association (Sect. 5.3; Alg. 3 l.8, the paper's ``coll_paths``).

Input: the worker segmentation ``S_w`` (Sect. 4), its working-time estimate (Sect. 5.1), the
OC field ``D_OC`` and ``N_c``. Steps, as in the paper (Fig. 4):

1. The segment graph (vertices: segments, edges: 4-neighbour contact). The workers of the
   OC's segment and of the segments up to graph level ``L`` from it upload directly to the
   OC ("direct workers"); their edges are removed from the graph. ``L = 1`` first (the OC's
   segment and its neighbours), then ``L = 2, 3, ...`` while the estimated ``T_refresh``
   decreases; the best level is kept. At a new level the collector segments of the previous
   level are kept (minus the segments that became direct) unless a turning point fell into
   a newly direct segment; then steps 2-3 run again on the smaller region.
2. The ``N_c`` remaining vertices of highest degree (in the graph without the direct
   vertices) give the initial turning points ``x_col`` (their centroids).
3. ``D_front``: FMM from the segment frontiers (cells with a 4-neighbour in another segment)
   over the non-direct cells. ``it_part(x_col, F)`` (Alg. 2) with ``F = (D_front + 1) /
   (max D_front + 1)`` forms the collector segments ``S_col``: wavefronts fill segment
   interiors fast and slow down at frontiers. Each non-direct worker is associated with the
   collector whose ``S_col`` covers most of its segment (``P_cw``; the segment holding
   ``x_col_j`` always goes to ``j``).
4. Collector paths ``pi_c``: descent of ``D_OC`` from each ``x_col``, reversed (OC ->
   ``x_col``).
5. Contraction (eq. 2-3): the path end moves back toward the OC one path cell at a time (all
   prefixes are evaluated in closed form) and the shortest prefix that still satisfies
   eq. (3) for every associated worker is kept; it minimises eq. (2)'s
   ``t(pi_c) - mean t(Pi_w)`` because ``T_c`` only falls and worker times only rise as the
   path contracts. When even the full path violates eq. (3) it is kept uncontracted.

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
  least one worker (``T_c``) and every direct worker (``T_i``). ``weighting="uploaders"``
  (default, the paper's "mean time of the collectors T_c and of the workers that transmit
  directly") weighs each uploader once; ``"packages"`` weighs each by its packages per cycle.
* ``M_d``: the packages the OC receives within ``T_mission``, counting whole cycles and the
  initial deployment from the OC (every robot starts there). By default (``model="steady"``)
  the first cycle below is followed by the steady state of
  :mod:`gatherzoo.planner.steady_state`; ``model="paper"`` repeats it: a stream of ``p``
  packages whose first delivery comes at ``L`` and then every ``T`` delivers ``p
  (floor((T_mission - L) / T) + 1)`` when ``L <= T_mission``. Direct worker ``i``: ``p =
  k_i``, ``T = T_i``, ``L = D_OC(c_i) / v + T_work,i + reach_i + tx(k_i)`` (deploy, work,
  come back, transmit). Collector worker ``i`` of ``j``: ``p = m_i``, ``T = T_c,j``; it is
  ready to hand over at ``r_i = D_OC(c_i) / v + T_work,i + reach_i + tx(k_i)`` (deploy,
  work, reach the path, transmit), the collector takes the packages at its first pass of the
  delivery cell after ``r_i`` (outbound at ``s / v``, inbound at ``T_c - s / v`` into each
  period, ``s`` the cell's arc length) and brings them to the OC at the end of that period:
  ``L`` = that period's end.

Other choices: degree ties go to the centroid farther from the OC, then the lower index;
non-direct segments that no collector segment reaches (another component of the non-direct
region) upload directly; a configuration with fewer non-direct segments than ``N_c`` at
level 1 is tried at level 0 (only the OC's segment direct), and is infeasible when even
then fewer remain (``feasible = False``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal, get_args

import numpy as np

from gatherzoo import fmm
from gatherzoo.planner.estimate import WorkEstimate
from gatherzoo.planner.iterative_partition import StepRule, it_part
from gatherzoo.planner.plan import Uploads
from gatherzoo.planner.regions import frontier, graph_levels
from gatherzoo.planner.segmentation import Segmentation
from gatherzoo.planner.steady_state import steady_deliveries
from gatherzoo.scenario import TX_MODES, TxMode
from gatherzoo.utility import WEIGHTINGS, Weighting, refresh_time

__all__ = [
    "DELIVERY_MODELS",
    "WEIGHTINGS",
    "CollectorPlan",
    "DeliveryModel",
    "Uploads",
    "Weighting",
    "collector_upload",
    "direct_times",
    "estimate_deliveries",
    "infeasible_plan",
    "mission_deliveries",
    "plan_collectors",
    "refresh_time",
    "tx_split",
]

DeliveryModel = Literal["steady", "paper"]
"""How ``M_d`` is estimated: the steady state (default) or the paper's ``k_i`` every cycle."""
DELIVERY_MODELS: tuple[DeliveryModel, ...] = get_args(DeliveryModel)
OC = -1
"""The delivery target of a direct worker in ``Uploads.delivery``."""


@dataclass(frozen=True, eq=False)
class CollectorPlan(Uploads):
    """Alg. 3 l.8's output for one configuration: the :class:`Uploads` and how they were found.

    Also what each direct level tried gave: :func:`plan_collectors` builds one per level and
    keeps the best.
    """

    feasible: bool
    reason: str
    """Why the configuration is infeasible ("" when feasible)."""
    oc_segment: int
    col_labels: np.ndarray | None = None
    """``S_col``: collector-segment index per cell (-1 elsewhere), None without collectors."""
    levels: list[tuple[int, float]] = field(default_factory=list)
    """``(level, T_refresh)`` of every direct level tried."""
    iterations: int = 0
    """``it_part`` FMM passes (of this level; summed over the levels tried in the result)."""
    x_far: np.ndarray | None = None
    """``(N_c, 2)`` turning points from ``it_part`` before the contraction."""


def tx_split(goals: np.ndarray, t_tx: float, tx_mode: TxMode) -> tuple[np.ndarray, np.ndarray]:
    """``(per_goal, once)``: a cycle of ``k`` goals transmits for ``k per_goal + once`` seconds
    under the scenario's reading (:func:`gatherzoo.scenario.transmission_time`)."""
    k = np.asarray(goals, dtype=np.float64)
    if tx_mode == "batch":
        return np.zeros_like(k), np.where(k > 0, float(t_tx), 0.0)
    return np.full_like(k, float(t_tx)), np.zeros_like(k)


def _tx_seconds(goals: np.ndarray, t_tx: float, tx_mode: TxMode) -> np.ndarray:
    per_goal, once = tx_split(goals, t_tx, tx_mode)
    return np.asarray(goals, dtype=np.float64) * per_goal + once


def direct_times(
    seg: Segmentation,
    work: WorkEstimate,
    d_oc: np.ndarray,
    *,
    speed: float,
    d_com: float,
    t_tx: float,
    tx_mode: TxMode = "package",
) -> tuple[np.ndarray, np.ndarray]:
    """``(T_i, reach_i)`` of every worker if it uploaded directly to the OC (s)."""
    d = d_oc[seg.centroids[:, 0], seg.centroids[:, 1]]
    reach = np.maximum(0.0, d - d_com) / speed
    return 2 * reach + work.t_work + _tx_seconds(work.goals, t_tx, tx_mode), reach


def direct_leads(
    seg: Segmentation,
    work: WorkEstimate,
    d_oc: np.ndarray,
    reach: np.ndarray,
    *,
    speed: float,
    t_tx: float,
    tx_mode: TxMode = "package",
) -> np.ndarray:
    """First upload of each worker if direct: deploy from the OC, work, come back, transmit."""
    d = d_oc[seg.centroids[:, 0], seg.centroids[:, 1]]
    return d / speed + work.t_work + reach + _tx_seconds(work.goals, t_tx, tx_mode)


def collector_upload(
    t_c: float,
    goals: np.ndarray,
    reach: np.ndarray,
    scalable: np.ndarray,
    once: np.ndarray,
    *,
    speed: float,
    d_com: float,
    t_tx: float,
    tx_mode: TxMode,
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
        return k * np.clip(frac, 0.0, 1.0)

    period = float(t_c)
    m = fits(period)
    if tx_mode == "batch":
        return period, m
    in_range = 2.0 * float(d_com) / float(speed)
    for _ in range(50):
        nxt = float(t_c) + max(0.0, float(m.sum()) * float(t_tx) - in_range)
        if abs(nxt - period) <= fmm.EPS:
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
    cycles[ok] = np.floor((t_mission - leads[ok]) / periods[ok] + fmm.EPS) + 1
    return float((packages * cycles).sum())


def estimate_deliveries(
    model: DeliveryModel,
    work: WorkEstimate,
    reach: np.ndarray,
    collector_period: np.ndarray,
    period: np.ndarray,
    first: np.ndarray,
    lead: np.ndarray,
    *,
    t_tx: float,
    tx_mode: TxMode,
    t_mission: float,
) -> float:
    """``M_d`` from per-worker streams: ``"steady"`` (:mod:`gatherzoo.planner.steady_state`)
    or ``"paper"`` (``first`` packages every ``period`` from ``lead`` on)."""
    if model == "paper":
        return mission_deliveries(period, first, lead, t_mission)
    return steady_deliveries(
        work,
        reach,
        collector_period,
        first,
        lead,
        n_goals=int(work.goals.sum()),
        t_tx=t_tx,
        tx_mode=tx_mode,
        t_mission=t_mission,
    ).deliveries


def _first_handover(ready: np.ndarray, s_meet: np.ndarray, t_c: float, speed: float) -> np.ndarray:
    """End of the first collector period whose pass of the delivery cell comes after ``ready``."""
    k = np.floor(ready / t_c)
    late = ready - k * t_c > t_c - s_meet / speed  # after the inbound pass of this period
    return t_c * (k + 1 + late)


def _arc(path: np.ndarray) -> np.ndarray:
    if len(path) < 2:
        return np.zeros(len(path))
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])


def _path_distances(
    free: np.ndarray, paths: list[np.ndarray], delivery: np.ndarray, centroids: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per worker: distance (cells) from its centroid to its collector's full path, and the
    index on that path where it arrives (``-1``/``inf`` for direct workers).

    One FMM from the union of all paths. The paths descend ``D_OC``, so they form a tree
    rooted at the OC; a worker whose nearest path cell ``p`` lies on another collector's
    branch goes to ``p`` and then down that branch to the first cell of its own path (the
    junction, at the latest the OC): ``D_i = D(c_i) + arc(p -> junction)``.
    """
    n_w = len(delivery)
    dist = np.full(n_w, np.inf)
    near = np.full(n_w, -1, dtype=np.int64)
    if not paths or not (delivery >= 0).any():
        return dist, near
    union = np.unique(np.vstack(paths), axis=0)
    t_union = fmm.travel_time(free, union)
    where: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for j, p in enumerate(paths):
        for k, (r, c) in enumerate(p):
            where.setdefault((int(r), int(c)), []).append((j, k))
    arcs = [_arc(p) for p in paths]
    for i in np.flatnonzero(delivery >= 0):
        j = int(delivery[i])
        cell = (int(centroids[i][0]), int(centroids[i][1]))
        end = fmm.descend(t_union, cell)[-1]
        hits = where[(int(end[0]), int(end[1]))]
        own = [k for jj, k in hits if jj == j]
        if own:
            dist[i], near[i] = t_union[cell], own[0]
            continue
        jj, k = hits[0]
        on_j = {(int(r), int(c)): kk for kk, (r, c) in enumerate(paths[j])}
        for kk in range(k, -1, -1):  # down branch jj toward the OC
            q = (int(paths[jj][kk][0]), int(paths[jj][kk][1]))
            if q in on_j:
                dist[i] = t_union[cell] + arcs[jj][k] - arcs[jj][kk]
                near[i] = on_j[q]
                break
    return dist, near


def _collector_segments(
    free: np.ndarray,
    seg: Segmentation,
    d_oc: np.ndarray,
    n_c: int,
    rest: np.ndarray,
    *,
    step: StepRule,
    gamma: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """``[S_col, x_col] <- it_part(x_col, grad D_front)`` over the non-direct segments ``rest``.

    Returns the turning points before contraction, ``S_col`` and the FMM passes run.
    """
    sub_adj = seg.adjacency[np.ix_(rest, rest)]
    degree = sub_adj.sum(axis=1)
    d_cent = d_oc[seg.centroids[rest, 0], seg.centroids[rest, 1]]
    order = np.lexsort((rest, -d_cent, -degree))
    x0 = seg.centroids[rest[order[:n_c]]]
    domain = free & np.isin(seg.labels, rest)
    front = frontier(seg.labels) & domain
    try:
        d_front = fmm.travel_time(domain, np.argwhere(front)) if front.any() else None
    except ValueError:  # a one-cell segment as a source: no FMM, flat speed
        d_front = None
    if d_front is None:
        d_front = np.where(domain, 0.0, np.inf)
    finite = np.isfinite(d_front) & domain
    top = float(d_front[finite].max()) if finite.any() else 0.0
    d_front = np.where(domain & ~np.isfinite(d_front), top, d_front)
    speed_map = np.where(domain, (d_front + 1.0) / (top + 1.0), 0.0)
    res = it_part(domain, x0, speed_map, step=step, gamma=gamma, max_iter=max_iter)
    return res.centroids, res.labels, res.iterations


def _level(
    free: np.ndarray,
    oc: tuple[int, int],
    d_oc: np.ndarray,
    seg: Segmentation,
    work: WorkEstimate,
    n_c: int,
    direct: np.ndarray,
    *,
    speed: float,
    d_com: float,
    t_tx: float,
    tx_mode: TxMode,
    t_mission: float,
    weighting: Weighting,
    model: DeliveryModel,
    step: StepRule,
    gamma: float,
    max_iter: int,
    level: int,
    previous: CollectorPlan | None = None,
) -> CollectorPlan:
    """Steps 2-5 with the segments ``direct`` uploading to the OC (direct level ``level``)."""
    n_w = seg.n
    t_direct, reach_direct = direct_times(
        seg, work, d_oc, speed=speed, d_com=d_com, t_tx=t_tx, tx_mode=tx_mode
    )
    rest = np.flatnonzero(~direct)
    iterations = 0
    kept = previous.x_far if previous is not None else None
    if (
        previous is not None
        and kept is not None
        and previous.col_labels is not None
        and not direct[seg.labels[kept[:, 0], kept[:, 1]]].any()
    ):
        # The direct set grew but every turning point stays beyond it: keep S_col and P_cw
        # of the previous level minus the segments that became direct.
        x_far = kept
        col_labels = np.where(np.isin(seg.labels, rest), previous.col_labels, -1)
        delivery = np.where(direct, OC, previous.delivery)
    else:
        x_far, col_labels, iterations = _collector_segments(
            free, seg, d_oc, n_c, rest, step=step, gamma=gamma, max_iter=max_iter
        )
        delivery = np.full(n_w, OC, dtype=np.int64)
        for s in rest:
            lab = col_labels[seg.labels == s]
            lab = lab[lab >= 0]
            if lab.size:
                delivery[s] = int(np.argmax(np.bincount(lab, minlength=n_c)))
        for j in range(n_c):
            delivery[seg.labels[x_far[j][0], x_far[j][1]]] = j
    meet = np.tile(np.asarray(oc, dtype=np.int64), (n_w, 1))
    t_reach = reach_direct.copy()
    t_cycle = t_direct.copy()
    delivered = work.goals.astype(np.float64).copy()
    paths: list[np.ndarray] = []
    t_c = np.zeros(n_c)
    x_col = np.zeros((n_c, 2), dtype=np.int64)
    periods: list[float] = [float(t) for t in t_direct[delivery == OC]]
    packages: list[float] = [float(k) for k in work.goals[delivery == OC]]
    # Per worker: its uploader's period, the first delivery of its stream (M_d).
    w_period = t_direct.copy()
    w_lead = direct_leads(seg, work, d_oc, reach_direct, speed=speed, t_tx=t_tx, tx_mode=tx_mode)
    w_collector = np.full(n_w, np.nan)
    per_goal, once = tx_split(work.goals, t_tx, tx_mode)
    scalable_all = work.t_work + per_goal * work.goals
    fulls = [fmm.descend(d_oc, tuple(x_far[j]))[::-1].copy() for j in range(n_c)]
    dist_all, near_all = _path_distances(free, fulls, delivery, seg.centroids)
    for j in range(n_c):
        full = fulls[j]
        arc = _arc(full)
        members = np.flatnonzero(delivery == j)
        if members.size == 0:
            paths.append(full)
            x_col[j] = full[-1]
            t_c[j] = 2 * arc[-1] / speed
            continue
        dist, near = dist_all[members], near_all[members]
        fixed = scalable_all[members] + once[members]
        # reach[m, e] for every prefix end e (closed-form contraction, one path cell a step)
        back = np.maximum(0.0, arc[near][:, None] - arc[None, :])
        reach = np.maximum(0.0, dist[:, None] + back - d_com) / speed
        need = 2 * reach + fixed[:, None]
        tc_all = 2 * arc / speed
        ok = tc_all >= need.max(axis=0)
        ok[0] = ok[0] and len(full) == 1
        e = int(np.argmax(ok)) if ok.any() else len(full) - 1
        paths.append(full[: e + 1])
        x_col[j] = full[e]
        t_c[j], delivered[members] = collector_upload(
            float(tc_all[e]),
            work.goals[members],
            reach[:, e],
            scalable_all[members],
            once[members],
            speed=speed,
            d_com=d_com,
            t_tx=t_tx,
            tx_mode=tx_mode,
        )
        meet[members] = full[np.minimum(near, e)]
        t_reach[members] = reach[:, e]
        t_cycle[members] = need[:, e]
        periods.append(float(t_c[j]))
        packages.append(float(delivered[members].sum()))
        c = seg.centroids[members]
        ready = d_oc[c[:, 0], c[:, 1]] / speed + fixed + reach[:, e]
        s_meet = arc[np.minimum(near, e)]
        w_lead[members] = _first_handover(ready, s_meet, float(t_c[j]), speed)
        w_period[members] = t_c[j]
        w_collector[members] = t_c[j]
    t_refresh = refresh_time(np.array(periods), np.array(packages), weighting)
    deliveries = estimate_deliveries(
        model,
        work,
        t_reach,
        w_collector,
        w_period,
        delivered,
        w_lead,
        t_tx=t_tx,
        tx_mode=tx_mode,
        t_mission=t_mission,
    )
    return CollectorPlan(
        n_collectors=n_c,
        delivery=delivery,
        delivery_cell=meet,
        t_reach=t_reach,
        t_cycle=t_cycle,
        delivered=delivered,
        collector_paths=paths,
        x_col=x_col,
        t_c=t_c,
        direct_level=level,
        t_refresh=t_refresh,
        deliveries=deliveries,
        feasible=True,
        reason="",
        oc_segment=seg.segment_of(oc),
        col_labels=col_labels,
        iterations=iterations,
        x_far=x_far,
    )


def infeasible_plan(seg: Segmentation, oc: tuple[int, int], n_c: int) -> CollectorPlan:
    """The plan of a configuration with fewer non-direct segments than ``N_c`` (NaN values)."""
    n_w = seg.n
    nan = np.full(n_w, np.nan)
    return CollectorPlan(
        n_collectors=n_c,
        delivery=np.full(n_w, OC, dtype=np.int64),
        delivery_cell=np.tile(np.asarray(oc, np.int64), (n_w, 1)),
        t_reach=nan,
        t_cycle=nan.copy(),
        delivered=nan.copy(),
        collector_paths=[],
        x_col=np.zeros((0, 2), np.int64),
        t_c=np.zeros(0),
        direct_level=-1,
        t_refresh=float("nan"),
        deliveries=float("nan"),
        feasible=False,
        reason=f"fewer than N_c = {n_c} segments remain beyond the OC's segment",
        oc_segment=seg.segment_of(oc),
    )


def plan_collectors(
    free: np.ndarray,
    oc: tuple[int, int],
    d_oc: np.ndarray,
    seg: Segmentation,
    work: WorkEstimate,
    n_c: int,
    *,
    speed: float,
    d_com: float,
    t_tx: float,
    t_mission: float,
    tx_mode: TxMode = "package",
    weighting: Weighting = "uploaders",
    model: DeliveryModel = "steady",
    step: StepRule = "geometric",
    gamma: float = 0.4,
    max_iter: int = 50,
    start_level: int = 1,
) -> CollectorPlan:
    """Alg. 3 l.8 (the paper's ``coll_paths``): collector paths, ``P_cw``, ``T_c``,
    ``T_refresh`` and ``M_d`` (Sect. 5.3)."""
    if isinstance(n_c, bool) or not isinstance(n_c, int | np.integer) or n_c < 0:
        raise ValueError(f"plan_collectors: n_c must be an integer >= 0, got {n_c!r}")
    if weighting not in WEIGHTINGS:
        raise ValueError(
            f"plan_collectors: weighting must be one of {WEIGHTINGS}, got {weighting!r}"
        )
    if model not in DELIVERY_MODELS:
        raise ValueError(f"plan_collectors: model must be one of {DELIVERY_MODELS}, got {model!r}")
    if tx_mode not in TX_MODES:
        raise ValueError(f"plan_collectors: tx_mode must be one of {TX_MODES}, got {tx_mode!r}")
    if isinstance(start_level, bool) or not isinstance(start_level, int) or start_level < 0:
        raise ValueError(
            f"plan_collectors: start_level must be an integer >= 0, got {start_level!r}"
        )
    n_w = seg.n
    oc_seg = seg.segment_of(oc)
    if oc_seg < 0:
        raise ValueError(f"plan_collectors: the OC {oc} is not in any segment")
    t_direct, reach = direct_times(
        seg, work, d_oc, speed=speed, d_com=d_com, t_tx=t_tx, tx_mode=tx_mode
    )
    goals = work.goals.astype(np.float64)
    if n_c == 0:
        t_refresh = refresh_time(t_direct, goals, weighting)
        first = direct_leads(seg, work, d_oc, reach, speed=speed, t_tx=t_tx, tx_mode=tx_mode)
        deliveries = estimate_deliveries(
            model,
            work,
            reach,
            np.full(n_w, np.nan),
            t_direct,
            goals,
            first,
            t_tx=t_tx,
            tx_mode=tx_mode,
            t_mission=t_mission,
        )
        return CollectorPlan(
            n_collectors=0,
            delivery=np.full(n_w, OC, dtype=np.int64),
            delivery_cell=np.tile(np.asarray(oc, np.int64), (n_w, 1)),
            t_reach=reach,
            t_cycle=t_direct,
            delivered=goals,
            collector_paths=[],
            x_col=np.zeros((0, 2), np.int64),
            t_c=np.zeros(0),
            direct_level=int(graph_levels(seg.adjacency, oc_seg).max()),
            t_refresh=t_refresh,
            deliveries=deliveries,
            feasible=True,
            reason="",
            oc_segment=oc_seg,
        )
    levels = graph_levels(seg.adjacency, oc_seg)
    level = start_level
    while level >= 0 and int((levels > level).sum()) < n_c:
        level -= 1
    if level < 0:
        return infeasible_plan(seg, oc, n_c)
    best: CollectorPlan | None = None
    tried: list[tuple[int, float]] = []
    iterations = 0
    while level <= int(levels.max()) and int((levels > level).sum()) >= n_c:
        direct = levels <= level
        cur = _level(
            free,
            oc,
            d_oc,
            seg,
            work,
            n_c,
            direct,
            speed=speed,
            d_com=d_com,
            t_tx=t_tx,
            tx_mode=tx_mode,
            t_mission=t_mission,
            weighting=weighting,
            model=model,
            step=step,
            gamma=gamma,
            max_iter=max_iter,
            level=level,
            previous=best,
        )
        iterations += cur.iterations
        tried.append((level, cur.t_refresh))
        if best is not None and not cur.t_refresh < best.t_refresh:
            break
        best = cur
        level += 1
    assert best is not None
    return replace(best, levels=tried, iterations=iterations)
