"""Working-time estimate (Sect. 5.1) and collector paths / association (Sect. 5.3, eq. 2-3)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from env_helpers import ascii_scenario
from gatherzoo.grid import fmm
from gatherzoo.planner import steady_state
from gatherzoo.planner.collectors import (
    OC,
    collector_upload,
    direct_times,
    first_handover,
    plan_collectors,
    tx_split,
)
from gatherzoo.planner.estimate import apportion, estimate_work
from gatherzoo.planner.options import PlannerOptions
from gatherzoo.planner.periods import mission_deliveries
from gatherzoo.planner.regions import graph_levels
from gatherzoo.planner.segmentation import segment
from gatherzoo.planner.steady_state import (
    CYCLES_IN_SYSTEM,
    REACH_QUANTILES,
    Streams,
    nearest_reach,
    reach_quantiles,
    steady_deliveries,
)
from gatherzoo.scenario.config import load_scenario, transmission_time

#: A 1-cell corridor of 200 cells (row 1), the OC at its west end.
CORRIDOR = "\n".join(["#" * 202, "#" + "." * 200 + "#", "#" * 202])


def _setup(name: str, method: str, n_c: int, model: str = "steady", **over):
    sc = load_scenario(name, n_collectors=None, **over)
    free = sc.mission[0]
    d_oc = fmm.travel_time(free, [sc.oc])
    options = PlannerOptions(delivery_model=model, refresh=model)  # type: ignore[arg-type]
    seg = segment(method, free, sc.n_agents - n_c, options, oc=sc.oc, d_oc=d_oc)
    work = estimate_work(sc, seg, options)
    col = plan_collectors(sc, options, d_oc, seg, work, n_c)
    return sc, free, d_oc, seg, work, col


def _corridor(tmp_path, d_com: float = 5.0):
    """The corridor's scenario, ``D_OC``, its BAP halves and their work estimate."""
    sc = ascii_scenario(
        tmp_path, CORRIDOR, (1, 1), n_goals=4, speed=2.0, d_com=d_com, t_mission=1000.0
    )
    free = sc.mission[0]
    d_oc = fmm.travel_time(free, [sc.oc])
    seg = segment("BAP", free, 2, oc=sc.oc, d_oc=d_oc)
    return sc, d_oc, seg, estimate_work(sc, seg)


def test_apportion_sums_and_stays_within_one_of_the_quota() -> None:
    w = np.array([5.0, 3.0, 3.0, 1.0, 0.0])
    k = apportion(10, w)
    assert k.sum() == 10 and (np.abs(k - 10 * w / w.sum()) < 1).all()
    assert apportion(2, np.array([1.0, 1.0, 1.0])).tolist() == [1, 1, 0]  # ties: lower index
    with pytest.raises(ValueError, match="weights"):
        apportion(3, np.array([0.0, 0.0]))


@pytest.mark.parametrize("method", ["BAP", "PAP", "RAP"])
def test_work_estimate_places_goals_inside_segments_and_adds_gather_time(method: str) -> None:
    sc, _, _, seg, work, _ = _setup("small-rooms", method, 1)
    assert work.goals.sum() == sc.n_goals
    assert np.allclose(work.share.sum(), sc.n_goals)
    assert (np.abs(work.goals - work.share) < 1).all()
    for i, goals in enumerate(work.pseudo_goals):
        assert goals.shape == (work.goals[i], 2)
        assert (seg.labels[goals[:, 0], goals[:, 1]] == i).all()
        assert len({tuple(g) for g in goals.tolist()}) == len(goals)
        # The route from the centroid through the goals in the stored order (inside the
        # segment) is the estimate's travel time.
        mask = seg.labels == i
        nodes = np.vstack([seg.centroids[i][None], goals])
        length = 0.0
        for k, (a, b) in enumerate(itertools.pairwise(nodes)):
            t_b = fmm.travel_time(mask, [tuple(b)])[tuple(a)]
            # The centroid's leg is read from the goal's field; goal-goal legs take the
            # smaller of the two FMM directions (the estimate symmetrises the matrix).
            length += t_b if k == 0 else min(t_b, fmm.travel_time(mask, [tuple(a)])[tuple(b)])
        assert work.travel[i] == pytest.approx(length / sc.speed, rel=1e-9, abs=1e-9)
    assert np.allclose(work.t_work, work.travel + work.goals * sc.t_gather)


def test_without_collectors_every_worker_goes_to_the_oc() -> None:
    sc, _, d_oc, seg, work, col = _setup("small-halls", "PAP", 0, model="paper")
    assert col.feasible and (col.delivery == OC).all() and col.collector_paths == []
    direct = direct_times(sc, seg, work, d_oc)
    t_i, reach = direct.period, direct.reach
    d = d_oc[seg.centroids[:, 0], seg.centroids[:, 1]]
    assert np.allclose(reach, np.maximum(0, d - sc.d_com) / sc.speed)
    assert np.allclose(t_i, 2 * reach + work.t_work + sc.t_tx * work.goals)
    assert col.t_refresh == pytest.approx(t_i.mean())
    # M_d: whole cycles after the first upload (deploy from the OC, work, back, transmit).
    first = d / sc.speed + work.t_work + reach + sc.t_tx * work.goals
    assert np.allclose(direct.lead, first)
    cycles = np.where(first <= sc.t_mission, np.floor((sc.t_mission - first) / t_i) + 1, 0)
    assert col.deliveries == pytest.approx((work.goals * cycles).sum())
    assert col.deliveries < sc.t_mission * (work.goals / t_i).sum()  # below the steady state
    # The steady-state default: the same first cycles, then fewer goals per cycle; the
    # periods are the steady state's upload periods of the workers that upload twice.
    steady = _setup("small-halls", "PAP", 0)[-1]
    assert steady.deliveries < col.deliveries
    quant = reach_quantiles(seg.labels, seg.n, d_oc, speed=sc.speed, d_com=sc.d_com)
    est = steady_deliveries(
        sc, work, Streams(quant, np.full(seg.n, np.nan), t_i, work.goals, first)
    )
    r = est.rate * work.share / sc.n_goals
    assert np.allclose(est.upload_period, est.period + np.exp(-r * est.period) / r)
    kept = est.upload_period <= sc.t_mission / 2
    assert steady.t_refresh == pytest.approx(est.upload_period[kept].mean())
    assert steady.deliveries >= (work.goals * (first <= sc.t_mission)).sum()


def test_direct_times_under_batch_transmission_count_t_tx_once() -> None:
    sc, _, d_oc, seg, work, _ = _setup("small-halls", "PAP", 0, tx_mode="batch")
    direct = direct_times(sc, seg, work, d_oc)
    t_i, reach = direct.period, direct.reach
    assert np.allclose(t_i, 2 * reach + work.t_work + sc.t_tx * (work.goals > 0))
    per_goal, once = tx_split(work.goals, sc.t_tx, "batch")
    assert (per_goal == 0).all() and np.array_equal(once, sc.t_tx * (work.goals > 0))
    assert tx_split(work.goals, 2.0, "package")[0].tolist() == [2.0] * seg.n


def test_package_upload_at_the_oc_lengthens_the_collector_period_by_hand() -> None:
    sc = load_scenario("tiny", speed=2.0, t_tx=1.0, d_com=10.0, tx_mode="package")
    near = sc.replace(d_com=2.0)
    goals, reach, once = np.array([5.0, 5.0]), np.array([10.0, 10.0]), np.zeros(2)
    # Everything fits (m = k = 10 packages); 2 d_com / v = 10 s in range: no dwell.
    period, m = collector_upload(sc, 100.0, goals, reach, np.full(2, 60.0), once)
    assert period == 100.0 and m.tolist() == [5.0, 5.0]
    # 2 s in range: 8 s more at the OC.
    period, _ = collector_upload(near, 100.0, goals, reach, np.full(2, 60.0), once)
    assert period == 108.0
    # Part of the goals fits, more as the period grows: the fixed point T = 98 + (T - 20) / 9.
    period, m = collector_upload(near, 100.0, goals, reach, np.full(2, 90.0), once)
    assert period == pytest.approx(107.75) and m.sum() == pytest.approx(9.75)
    # batch: the never-stopping T_c
    batch = near.replace(tx_mode="batch")
    period, m = collector_upload(batch, 100.0, goals, reach, np.full(2, 90.0), once)
    assert period == 100.0 and m.sum() == pytest.approx(10 * 80 / 90)


def test_mission_deliveries_count_whole_cycles_after_the_first() -> None:
    # 3 packages at 25, 35, 45 (T = 50); a stream that starts after the mission gives nothing.
    got = mission_deliveries(
        np.array([10.0, 10.0]), np.array([3.0, 5.0]), np.array([25.0, 60.0]), 50.0
    )
    assert got == 9.0
    # A collector of period 100 passes a cell 20 s from the OC at 20 (out) and 80 (back) s.
    ready = np.array([10.0, 85.0, 150.0, 190.0])
    np.testing.assert_allclose(
        first_handover(ready, np.full(4, 40.0), 100.0, 2.0), [100.0, 200.0, 200.0, 300.0]
    )


@pytest.mark.parametrize(
    ("name", "method", "n_c"),
    [
        ("small-rooms", "BAP", 1),
        ("small-rooms", "PAP", 2),
        ("small-halls", "RAP", 2),
        ("paper-d", "PAP", 2),
    ],
)
def test_collector_paths_association_and_eq3(name: str, method: str, n_c: int) -> None:
    sc, free, d_oc, seg, work, col = _setup(name, method, n_c, model="paper")
    assert col.feasible
    oc = np.asarray(sc.oc)
    levels = graph_levels(seg.adjacency, seg.segment_of(sc.oc))
    # The OC's segment and every segment up to the direct level upload to the OC.
    assert (col.delivery[levels <= col.direct_level] == OC).all()
    # The direct level is the best of the levels tried, and leaves N_c segments to serve.
    tried = dict(col.levels)
    assert tried[col.direct_level] == col.t_refresh == min(tried.values())
    assert int((levels > col.direct_level).sum()) >= n_c
    for j, path in enumerate(col.collector_paths):
        assert (path[0] == oc).all() and (path[-1] == col.x_col[j]).all()
        steps = np.abs(np.diff(path, axis=0))
        assert (steps.max(axis=1) == 1).all(), "a path must move one cell at a time"
        assert free[path[:, 0], path[:, 1]].all()
        members = np.flatnonzero(col.delivery == j)
        # T_c: the never-stopping round trip, plus the upload at the OC under "package"
        dwell = col.delivered[members].sum() * sc.t_tx - 2 * sc.d_com / sc.speed
        dwell = max(0.0, dwell) if sc.tx_mode == "package" else 0.0
        assert col.t_c[j] == pytest.approx(2 * fmm.path_length(path) / sc.speed + dwell)
        assert members.size >= 1  # the segment holding x_col always belongs to j
        cells = {tuple(c) for c in path.tolist()}
        assert all(tuple(col.delivery_cell[i]) in cells for i in members)
        ok = col.t_c[j] >= col.t_cycle[members] - 1e-9
        # eq. (3): each worker's time fits the collector's period, or it delivers only the
        # share of its goals that fits (and then the path was kept whole).
        assert np.allclose(col.delivered[members][ok], work.goals[members][ok])
        assert (col.delivered[members] <= work.goals[members] + 1e-12).all()
        if not ok.all():
            full = fmm.descend(d_oc, tuple(col.x_col[j]))[::-1]
            assert np.array_equal(full, path)
    # T_refresh and M_d from the uploaders, as documented.
    used = [j for j in range(n_c) if (col.delivery == j).any()]
    direct = col.delivery == OC
    periods = np.concatenate([col.t_c[used], col.t_cycle[direct]])
    assert col.t_refresh == pytest.approx(periods.mean())
    c = seg.centroids
    d_c = d_oc[c[:, 0], c[:, 1]]
    total = 0.0
    for i in range(seg.n):
        j = int(col.delivery[i])
        tx = transmission_time(work.goals[i], sc.t_tx, sc.tx_mode)
        if j == OC:
            period, p = col.t_cycle[i], work.goals[i]
            lead = d_c[i] / sc.speed + work.t_work[i] + col.t_reach[i] + tx
        else:
            period, p = col.t_c[j], col.delivered[i]
            ready = d_c[i] / sc.speed + work.t_work[i] + col.t_reach[i] + tx
            path = col.collector_paths[j]
            at = int(np.flatnonzero((path == col.delivery_cell[i]).all(axis=1))[0])
            s_meet = fmm.path_length(path[: at + 1])
            k = np.floor(ready / period)
            lead = period * (k + 1 + (ready - k * period > period - s_meet / sc.speed))
        if lead <= sc.t_mission:
            total += p * (np.floor((sc.t_mission - lead) / period + 1e-9) + 1)
    assert col.deliveries == pytest.approx(total)
    assert col.levels[0][0] in (0, 1)


@pytest.mark.parametrize("tx_mode", ["package", "batch"])
def test_steady_state_estimate_keeps_littles_law(tx_mode: str) -> None:
    sc, _, d_oc, seg, work, paper = _setup("small-rooms", "PAP", 2, model="paper", tx_mode=tx_mode)
    steady = _setup("small-rooms", "PAP", 2, tx_mode=tx_mode)[-1]
    assert np.array_equal(steady.delivery, paper.delivery)  # the same P_cw here
    via = paper.delivery >= 0
    t_col = np.where(via, paper.t_c[np.maximum(paper.delivery, 0)], np.nan)
    lead = np.zeros(seg.n)  # every stream starts at 0 here: only the steady part is tested
    quant = reach_quantiles(seg.labels, seg.n, d_oc, speed=sc.speed, d_com=sc.d_com)
    periods = np.where(via, t_col, paper.t_cycle)
    est = steady_deliveries(sc, work, Streams(quant, t_col, periods, paper.delivered, lead))
    a = work.share / sc.n_goals
    # M requests outstanding: c * lambda * sum a_i T_i = M
    assert CYCLES_IN_SYSTEM * est.rate * (a * est.period).sum() == pytest.approx(sc.n_goals)
    # direct workers find lambda a_i T_i(n_i) goals a cycle, with T_i(n_i) their period
    d = ~via
    assert np.allclose(est.per_cycle[d], est.rate * a[d] * est.period[d])
    k = work.goals.astype(float)
    gather = (work.t_work - work.travel) / np.maximum(k, 1)
    tx = np.array([transmission_time(n, sc.t_tx, sc.tx_mode) for n in est.per_cycle])
    way = np.array([nearest_reach(quant[i], est.per_cycle[i]) for i in range(seg.n)])
    t_i = 2 * way + work.travel * np.sqrt(est.per_cycle / np.maximum(k, 1))
    t_i += est.per_cycle * gather + tx
    assert np.allclose(est.period[d], t_i[d])
    # collector workers: the collector's period, the goals that arrive in it
    assert np.allclose(est.period[via], t_col[via])
    assert np.allclose(est.per_cycle[via], est.rate * a[via] * t_col[via])
    later = np.floor(sc.t_mission / est.period + 1e-9)
    assert est.deliveries == pytest.approx((paper.delivered + est.per_cycle * later).sum())
    # T_refresh: the direct workers' and the collectors' upload periods (two in the mission);
    # a collector uploads in the periods in which one of its workers had a request to hand
    # over, 1 - exp(-R T_c) of them for arrivals at R = lambda * (its workers' area share)
    served = [j for j in range(len(steady.t_c)) if (steady.delivery == j).any()]
    r_c = np.array([est.rate * a[steady.delivery == j].sum() for j in served])
    t_c = steady.t_c[served]
    periods = np.concatenate([est.upload_period[d], t_c / (1 - np.exp(-r_c * t_c))])
    assert (periods[-len(served) :] > t_c).all()
    assert steady.t_refresh == pytest.approx(periods[periods <= sc.t_mission / 2].mean())


def test_contraction_on_a_corridor_matches_eq3_by_hand(tmp_path) -> None:
    # The corridor: BAP gives the OC's half and the far half, served by one collector
    # running along the corridor.
    sc, d_oc, seg, work = _corridor(tmp_path)
    oc, speed, d_com, t_tx = sc.oc, sc.speed, sc.d_com, sc.t_tx
    col = plan_collectors(sc, PlannerOptions(), d_oc, seg, work, 1)
    assert col.feasible and col.direct_level == 0  # level 1 would leave nobody to serve
    far = seg.segment_of(oc) ^ 1
    assert col.delivery[far] == 0 and col.delivery[1 - far] == OC
    (path,) = col.collector_paths
    # The full path runs from the OC to x_far along the corridor; the centroid of the far
    # segment lies on it at arc length s_l (cells).
    full = fmm.descend(d_oc, tuple(col.x_far[0]))[::-1]
    assert np.array_equal(path, full[: len(path)])
    s_l = float(seg.centroids[far][1] - oc[1])
    fixed = work.t_work[far] + t_tx * work.goals[far]
    # eq. (3) at prefix end s: 2 s / v >= 2 max(0, s_l - s - d) / v + fixed; smallest such s.
    arc = np.arange(len(full), dtype=float)
    need = 2 * np.maximum(0.0, np.maximum(0.0, s_l - arc) - d_com) / speed + fixed
    e = int(np.argmax(2 * arc / speed >= need))
    assert len(path) == e + 1
    assert col.t_c[0] == pytest.approx(2 * e / speed)
    assert col.t_c[0] >= col.t_cycle[far]
    assert 2 * (e - 1) / speed < need[e - 1]  # one cell shorter violates eq. (3)
    assert col.delivered[far] == work.goals[far]
    assert tuple(col.delivery_cell[far]) == tuple(path[min(e, int(s_l))])


def test_a_worker_meeting_its_collector_in_the_ocs_link_area_is_paired_with_the_oc(
    tmp_path,
) -> None:
    # The corridor of the test above with d_com = 150 cells: the far segment's delivery cell
    # (where the contracted path ends) lies within d_com of the OC, in line of sight; in the
    # env that worker talks to the OC there, so the plan pairs it with the OC.
    sc, d_oc, seg, work = _corridor(tmp_path, d_com=150.0)
    paper = PlannerOptions(refresh="paper")
    col = plan_collectors(sc, paper, d_oc, seg, work, 1)
    t_i = direct_times(sc, seg, work, d_oc).period
    assert col.feasible and (col.delivery == OC).all()
    assert (col.delivery_cell == sc.oc).all() and np.allclose(col.t_cycle, t_i)
    assert col.t_refresh == pytest.approx(t_i.mean())  # no collector uploads
    near = plan_collectors(sc.replace(d_com=5.0), paper, d_oc, seg, work, 1)
    assert (near.delivery >= 0).sum() == 1  # with d_com = 5 the far worker keeps its collector


def test_a_mission_too_short_for_two_uploads_counts_every_direct_worker() -> None:
    # No direct worker's steady-state period fits twice in 15 s: rather than no uploader
    # (T_refresh = inf, an infeasible row), every direct worker counts.
    *_, col = _setup("tiny", "BAP", 0, t_mission=15.0)
    assert np.isfinite(col.t_refresh) and col.t_refresh > 15.0 / 2


def test_too_many_collectors_is_infeasible() -> None:
    *_, col = _setup("small-rooms", "BAP", 3)  # N_w = 3: at most 2 beyond the OC
    assert not col.feasible and np.isnan(col.t_refresh) and "N_c" in col.reason
    with pytest.raises(ValueError, match=r"^plan_collectors n_collectors -1: expected an integer"):
        _setup("small-rooms", "BAP", -1)


def test_steady_state_goals_solve_n_equals_rate_times_cycle() -> None:
    # The compiled per-worker bisection: n = rate_share * T(n) with T(n) = 2 w(n) + once +
    # travel sqrt(n / k) + n per_goal (w from the reach quantiles), or top when even top
    # goals arrive faster than a cycle of top serves them; the period returned is T(n).
    def cycle(n, q, once, travel, k, per_goal):
        m, big_q = max(1.0, n), len(q)
        way = sum(q[j] * (((big_q - j) / big_q) ** m - ((big_q - j - 1) / big_q) ** m)
                  for j in range(big_q))  # fmt: skip
        return 2 * way + once + (travel * np.sqrt(n / k) if k > 0 else 0.0) + n * per_goal

    rng = np.random.default_rng(3)
    for trial in range(100):
        n_w = int(rng.integers(1, 12))
        rate_share = rng.exponential(0.05, n_w) * [1e-3, 1.0, 30.0][trial % 3]
        quant = np.sort(rng.exponential(40.0, (n_w, REACH_QUANTILES)), axis=1)
        once = float(rng.choice([0.0, 1.0]))
        travel = rng.exponential(100.0, n_w) * (rng.random(n_w) > 0.2)
        k = rng.integers(0, 12, n_w).astype(np.float64)  # k = 0: no route term
        per_goal = rng.exponential(5.0, n_w)
        top = float(rng.integers(1, 200))
        n, period = steady_state._direct_goals(rate_share, quant, once, travel, k, per_goal, top)
        for i in range(n_w):
            args = (quant[i], once, travel[i], k[i], per_goal[i])
            assert period[i] == pytest.approx(cycle(n[i], *args), rel=1e-12), trial
            if top - rate_share[i] * cycle(top, *args) < 0:
                assert n[i] == top
            else:
                gap = 2 * steady_state._GOAL_TOL  # the bracket the bisection stops at
                assert n[i] == pytest.approx(rate_share[i] * period[i], rel=1e-9, abs=gap)


def test_reach_quantiles_rank_each_segments_cells_by_hand() -> None:
    # one row: segment 0 on cells 0-3, segment 1 on cells 4, 5, 7; D_OC = 2 * column
    labels = np.array([[0, 0, 0, 0, 1, 1, -1, 1]])
    d_oc = 2.0 * np.arange(8)[None, :]
    q = reach_quantiles(labels, 3, d_oc, speed=2.0, d_com=3.0)
    assert q.shape == (3, REACH_QUANTILES)
    reach0 = np.array([0.0, 0.0, 0.5, 1.5])  # max(0, D_OC - d_com) / speed, sorted
    ranks = np.floor((np.arange(REACH_QUANTILES) + 0.5) / REACH_QUANTILES * 4).astype(int)
    assert np.array_equal(q[0], reach0[ranks])
    assert set(q[1].tolist()) == {2.5, 3.5, 5.5} and (np.diff(q[1]) >= 0).all()
    assert np.isinf(q[2]).all()  # no cell: no reach


def test_nearest_reach_is_the_expected_least_of_n_draws() -> None:
    q = np.sort(np.random.default_rng(3).uniform(0, 50, REACH_QUANTILES))
    assert nearest_reach(q, 1) == pytest.approx(q.mean())
    assert nearest_reach(q, 0.25) == nearest_reach(q, 1)  # a cycle that runs has a goal
    pairs = np.minimum.outer(q, q).mean()  # every ordered pair of two independent draws
    assert nearest_reach(q, 2) == pytest.approx(pairs)
    triples = np.minimum(np.minimum.outer(q, q)[:, :, None], q[None, None, :]).mean()
    assert nearest_reach(q, 3) == pytest.approx(triples)
    ns = [1, 1.5, 2, 4, 8, 64]
    assert np.all(np.diff([nearest_reach(q, n) for n in ns]) < 0)
    assert nearest_reach(q, 1e6) == pytest.approx(q[0])
    assert nearest_reach(np.full(REACH_QUANTILES, 7.0), 5) == pytest.approx(7.0)
