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

The times, periods and deliveries of the estimate (T_c, T_i, m_i, T_refresh, M_d) are
:mod:`gatherzoo.planner.periods`.

A collector's worker whose delivery cell lies in the OC's link area (within ``d_com``, in line
of sight) is paired with the OC instead: the env's receiver rule sends its packages to the OC
there, so it uploads as a direct worker.

Other choices: degree ties go to the centroid farther from the OC, then the lower index;
non-direct segments that no collector segment reaches (another component of the non-direct
region) upload directly; a configuration with fewer non-direct segments than ``N_c`` at
level 1 is tried at level 0 (only the OC's segment direct), and is infeasible when even
then fewer remain (``feasible = False``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from gatherzoo.grid import fmm, links
from gatherzoo.planner.estimate import WorkEstimate
from gatherzoo.planner.iterative_partition import it_part
from gatherzoo.planner.options import PlannerOptions
from gatherzoo.planner.periods import (
    DirectTimes,
    collector_upload,
    direct_times,
    estimate_uploads,
    first_handover,
    tx_split,
)
from gatherzoo.planner.plan import Uploads
from gatherzoo.planner.regions import frontier, graph_levels
from gatherzoo.planner.segmentation import Segmentation
from gatherzoo.planner.steady_state import Streams, reach_quantiles
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.checks import integer

__all__ = [
    "CollectorPlan",
    "Uploads",
    "collector_upload",
    "direct_times",
    "first_handover",
    "infeasible_plan",
    "plan_collectors",
    "tx_split",
]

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


@dataclass(frozen=True, eq=False)
class _Context:
    """What every direct level of one configuration shares: Alg. 3 l.8's inputs and the
    times of its workers as direct uploaders."""

    scenario: Scenario
    options: PlannerOptions
    d_oc: np.ndarray
    seg: Segmentation
    work: WorkEstimate
    n_collectors: int
    direct: DirectTimes
    quantiles: np.ndarray
    """Each segment's reach quantiles (:func:`~gatherzoo.planner.steady_state.reach_quantiles`)."""


@dataclass(eq=False)
class _Workers:
    """Per worker, what one direct level gives it (arrays indexed by worker, filled in place)."""

    delivery: np.ndarray
    meet: np.ndarray
    """The delivery cell (``Uploads.delivery_cell``)."""
    t_reach: np.ndarray
    t_cycle: np.ndarray
    delivered: np.ndarray
    period: np.ndarray
    """Its uploader's period (``T_i`` direct, ``T_c`` via a collector)."""
    lead: np.ndarray
    """The first delivery of its stream at the OC (``M_d``)."""
    collector_period: np.ndarray
    """``T_c`` of its collector, NaN for a direct worker."""

    @classmethod
    def direct(cls, ctx: _Context, delivery: np.ndarray) -> _Workers:
        """Every worker with its direct times; ``delivery`` is its target (kept, not copied)."""
        n_w, d = ctx.seg.n, ctx.direct
        return cls(
            delivery=delivery,
            meet=np.tile(np.asarray(ctx.scenario.oc, dtype=np.int64), (n_w, 1)),
            t_reach=d.reach.copy(),
            t_cycle=d.period.copy(),
            delivered=ctx.work.goals.astype(np.float64).copy(),
            period=d.period.copy(),
            lead=d.lead.copy(),
            collector_period=np.full(n_w, np.nan),
        )

    def to_oc(self, ctx: _Context, i: int) -> None:
        """Worker ``i`` uploads to the OC: its direct times."""
        d = ctx.direct
        self.delivery[i], self.meet[i] = OC, ctx.scenario.oc
        self.t_reach[i], self.t_cycle[i] = d.reach[i], d.period[i]
        self.delivered[i] = ctx.work.goals[i]
        self.period[i], self.collector_period[i], self.lead[i] = d.period[i], np.nan, d.lead[i]


@dataclass(frozen=True, eq=False)
class _Collectors:
    """The collectors of one direct level: ``S_col``, the turning points and the paths."""

    x_far: np.ndarray | None
    col_labels: np.ndarray | None
    iterations: int
    paths: list[np.ndarray]
    x_col: np.ndarray
    t_c: np.ndarray

    @classmethod
    def none(cls) -> _Collectors:
        return cls(None, None, 0, [], np.zeros((0, 2), np.int64), np.zeros(0))


def _collector_segments(ctx: _Context, rest: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """``[S_col, x_col] <- it_part(x_col, grad D_front)`` over the non-direct segments ``rest``.

    Returns the turning points before contraction, ``S_col`` and the FMM passes run.
    """
    seg, d_oc = ctx.seg, ctx.d_oc
    sub_adj = seg.adjacency[np.ix_(rest, rest)]
    degree = sub_adj.sum(axis=1)
    d_cent = d_oc[seg.centroids[rest, 0], seg.centroids[rest, 1]]
    order = np.lexsort((rest, -d_cent, -degree))
    x0 = seg.centroids[rest[order[: ctx.n_collectors]]]
    domain = ctx.scenario.mission[0] & np.isin(seg.labels, rest)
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
    res = it_part(domain, x0, speed_map, ctx.options.collector_steps)
    return res.centroids, res.labels, res.iterations


def _associate(
    ctx: _Context, direct: np.ndarray, previous: CollectorPlan | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Steps 2-3: ``(x_far, S_col, P_cw, FMM passes)`` with the segments ``direct`` direct."""
    seg, n_c = ctx.seg, ctx.n_collectors
    rest = np.flatnonzero(~direct)
    kept = previous.x_far if previous is not None else None
    if (
        previous is not None
        and kept is not None
        and previous.col_labels is not None
        and not direct[seg.labels[kept[:, 0], kept[:, 1]]].any()
    ):
        # The direct set grew but every turning point stays beyond it: keep S_col and P_cw
        # of the previous level minus the segments that became direct.
        col_labels = np.where(np.isin(seg.labels, rest), previous.col_labels, -1)
        return kept, col_labels, np.where(direct, OC, previous.delivery), 0
    x_far, col_labels, iterations = _collector_segments(ctx, rest)
    delivery = np.full(seg.n, OC, dtype=np.int64)
    for s in rest:
        lab = col_labels[seg.labels == s]
        lab = lab[lab >= 0]
        if lab.size:
            delivery[s] = int(np.argmax(np.bincount(lab, minlength=n_c)))
    for j in range(n_c):
        delivery[seg.labels[x_far[j][0], x_far[j][1]]] = j
    return x_far, col_labels, delivery, iterations


def _contract(
    ctx: _Context, x_far: np.ndarray, workers: _Workers
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Steps 4-5: ``(paths, x_col, T_c)``, each path the shortest prefix of the ``D_OC``
    descent from ``x_far`` that meets eq. (3) for its workers (whose entries it fills)."""
    sc, seg, work, d_oc, n_c = ctx.scenario, ctx.seg, ctx.work, ctx.d_oc, ctx.n_collectors
    w = workers
    paths: list[np.ndarray] = []
    t_c = np.zeros(n_c)
    x_col = np.zeros((n_c, 2), dtype=np.int64)
    per_goal, once = tx_split(work.goals, sc.t_tx, sc.tx_mode)
    scalable_all = work.t_work + per_goal * work.goals
    fulls = [fmm.descend(d_oc, tuple(x_far[j]))[::-1].copy() for j in range(n_c)]
    dist_all, near_all = _path_distances(sc.mission[0], fulls, w.delivery, seg.centroids)
    for j in range(n_c):
        full = fulls[j]
        arc = _arc(full)
        members = np.flatnonzero(w.delivery == j)
        if members.size == 0:
            paths.append(full)
            x_col[j] = full[-1]
            t_c[j] = 2 * arc[-1] / sc.speed
            continue
        dist, near = dist_all[members], near_all[members]
        fixed = scalable_all[members] + once[members]
        # reach[m, e] for every prefix end e (closed-form contraction, one path cell a step)
        back = np.maximum(0.0, arc[near][:, None] - arc[None, :])
        reach = np.maximum(0.0, dist[:, None] + back - sc.d_com) / sc.speed
        need = 2 * reach + fixed[:, None]
        tc_all = 2 * arc / sc.speed
        ok = tc_all >= need.max(axis=0)
        ok[0] = ok[0] and len(full) == 1
        e = int(np.argmax(ok)) if ok.any() else len(full) - 1
        paths.append(full[: e + 1])
        x_col[j] = full[e]
        t_c[j], w.delivered[members] = collector_upload(
            sc,
            float(tc_all[e]),
            work.goals[members],
            reach[:, e],
            scalable_all[members],
            once[members],
        )
        w.meet[members] = full[np.minimum(near, e)]
        w.t_reach[members] = reach[:, e]
        w.t_cycle[members] = need[:, e]
        c = seg.centroids[members]
        ready = d_oc[c[:, 0], c[:, 1]] / sc.speed + fixed + reach[:, e]
        s_meet = arc[np.minimum(near, e)]
        w.lead[members] = first_handover(ready, s_meet, float(t_c[j]), sc.speed)
        w.period[members] = t_c[j]
        w.collector_period[members] = t_c[j]
    return paths, x_col, t_c


def _plan(ctx: _Context, workers: _Workers, col: _Collectors, level: int) -> CollectorPlan:
    """The :class:`CollectorPlan` of one direct level, with its ``T_refresh`` and ``M_d``."""
    work, w = ctx.work, workers
    total = float(work.share.sum())
    share = work.share / total if total > 0 else np.zeros_like(work.share)
    t_c, delivery = col.t_c, w.delivery
    uploaders = [
        (float(t_c[j]), float(w.delivered[delivery == j].sum()), float(share[delivery == j].sum()))
        for j in range(len(t_c))
        if (delivery == j).any()
    ]
    streams = Streams(ctx.quantiles, w.collector_period, w.period, w.delivered, w.lead)
    t_refresh, deliveries = estimate_uploads(ctx.scenario, ctx.options, work, streams, uploaders)
    return CollectorPlan(
        n_collectors=ctx.n_collectors,
        delivery=delivery,
        delivery_cell=w.meet,
        t_reach=w.t_reach,
        t_cycle=w.t_cycle,
        delivered=w.delivered,
        collector_paths=col.paths,
        x_col=col.x_col,
        t_c=t_c,
        direct_level=level,
        t_refresh=t_refresh,
        deliveries=deliveries,
        feasible=True,
        reason="",
        oc_segment=ctx.seg.segment_of(ctx.scenario.oc),
        col_labels=col.col_labels,
        iterations=col.iterations,
        x_far=col.x_far,
    )


def _level(
    ctx: _Context, direct: np.ndarray, level: int, previous: CollectorPlan | None
) -> CollectorPlan:
    """Steps 2-5 with the segments ``direct`` uploading to the OC (direct level ``level``)."""
    sc = ctx.scenario
    x_far, col_labels, delivery, iterations = _associate(ctx, direct, previous)
    workers = _Workers.direct(ctx, delivery)
    paths, x_col, t_c = _contract(ctx, x_far, workers)
    # A collector's worker whose delivery cell lies in the OC's link area talks to the OC
    # there (the env's receiver rule prefers the OC): the plan pairs it with the OC.
    free, meet = sc.mission[0], workers.meet
    for i in np.flatnonzero(delivery >= 0):
        if links.linked(free, (int(meet[i, 0]), int(meet[i, 1])), sc.oc, sc.d_com):
            workers.to_oc(ctx, int(i))
    col = _Collectors(x_far, col_labels, iterations, paths, x_col, t_c)
    return _plan(ctx, workers, col, level)


def infeasible_plan(n_w: int, oc: tuple[int, int], n_c: int, oc_segment: int = -1) -> CollectorPlan:
    """The plan of a configuration with fewer non-direct segments than ``N_c`` (NaN values):
    ``n_w`` workers, all direct; ``oc_segment`` -1 when the space was not segmented."""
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
        oc_segment=oc_segment,
    )


def plan_collectors(
    scenario: Scenario,
    options: PlannerOptions,
    d_oc: np.ndarray,
    seg: Segmentation,
    work: WorkEstimate,
    n_collectors: int,
) -> CollectorPlan:
    """Alg. 3 l.8 (the paper's ``coll_paths``): collector paths, ``P_cw``, ``T_c``,
    ``T_refresh`` and ``M_d`` (Sect. 5.3) of ``n_collectors`` collectors for the workers of
    ``seg`` in the scenario's mission space; ``d_oc`` is the FMM field from its OC."""
    n_c = integer("plan_collectors n_collectors", n_collectors, low=0)
    oc = scenario.oc
    oc_seg = seg.segment_of(oc)
    if oc_seg < 0:
        raise ValueError(f"plan_collectors: the OC {oc} is not in any segment")
    ctx = _Context(
        scenario,
        options,
        d_oc,
        seg,
        work,
        n_c,
        direct_times(scenario, seg, work, d_oc),
        reach_quantiles(seg.labels, seg.n, d_oc, speed=scenario.speed, d_com=scenario.d_com),
    )
    levels = graph_levels(seg.adjacency, oc_seg)
    if n_c == 0:
        workers = _Workers.direct(ctx, np.full(seg.n, OC, dtype=np.int64))
        return _plan(ctx, workers, _Collectors.none(), int(levels.max()))
    level = options.start_level
    while level >= 0 and int((levels > level).sum()) < n_c:
        level -= 1
    if level < 0:
        return infeasible_plan(seg.n, oc, n_c, oc_seg)
    best: CollectorPlan | None = None
    tried: list[tuple[int, float]] = []
    iterations = 0
    while level <= int(levels.max()) and int((levels > level).sum()) >= n_c:
        cur = _level(ctx, levels <= level, level, best)
        iterations += cur.iterations
        tried.append((level, cur.t_refresh))
        if best is not None and not cur.t_refresh < best.t_refresh:
            break
        best = cur
        level += 1
    assert best is not None
    return replace(best, levels=tried, iterations=iterations)
