"""Tests of the worker routing of Sect. 6.1 (BF, NN+2O and the eq. 6 time-window variants)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from gatherzoo.planner import routing as R

INF = math.inf
TW = R.TimeWindow


def euclid(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    return np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)


def random_cost(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    if kind == "euclid":
        return euclid(rng.uniform(0, 100, size=(n, 2)))
    c = rng.uniform(1, 50, size=(n, n))
    if kind == "inf":
        c[rng.random((n, n)) < 0.25] = INF
    np.fill_diagonal(c, 0.0)
    return c


def brute(c: np.ndarray, start: int, end: int | None, closed: bool) -> float:
    """Exhaustive enumeration over every order of the goals."""
    n = c.shape[0]
    goals = [g for g in range(n) if g not in (start, end)]
    if not goals:
        return 0.0 if end is None else float(c[start, end])
    perms = np.array(list(itertools.permutations(goals)), dtype=np.int64)
    cols = [np.full((len(perms), 1), start), perms]
    if end is not None:
        cols.append(np.full((len(perms), 1), end))
    elif closed:
        cols.append(np.full((len(perms), 1), start))
    full = np.hstack(cols)
    return float(c[full[:, :-1], full[:, 1:]].sum(axis=1).min())


def check_perm(order: list[int], n: int, start: int, end: int | None) -> None:
    assert sorted(order) == list(range(n))
    assert order[0] == start
    if end is not None:
        assert order[-1] == end


def same(a: float, b: float) -> bool:
    return (math.isinf(a) and math.isinf(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def eq6_ok(c, order, t_cycle, t_tx, gather, held=0, t_elapsed=0.0) -> bool:
    """Independent eq. (6) check on every prefix: T_c - t_tx >= t_accum + t_gj + t_gj-c."""
    g = np.broadcast_to(np.asarray(gather, dtype=float), (c.shape[0],))
    col, t_accum, cur = order[-1], t_elapsed, order[0]
    for k, j in enumerate(order[1:-1], start=1):
        t_gj = c[cur, j] + g[j]
        lhs = t_accum + t_gj + c[j, col]
        if not (math.isfinite(lhs) and t_cycle - t_tx * (held + k) >= lhs - 1e-9):
            return False
        t_accum += t_gj
        cur = j
    return True


def tw_brute(c, start, col, t_cycle, t_tx, gather, held=0, t_elapsed=0.0) -> tuple[int, float]:
    """Max #goals over all ordered goal subsets satisfying eq. (6), then min duration."""
    g = np.broadcast_to(np.asarray(gather, dtype=float), (c.shape[0],))
    goals = [x for x in range(c.shape[0]) if x not in (start, col)]
    best = (0, float(c[start, col]))
    for k in range(1, len(goals) + 1):
        for perm in itertools.permutations(goals, k):
            order = [start, *perm, col]
            if eq6_ok(c, order, t_cycle, t_tx, g, held, t_elapsed):
                dur = R.path_cost(c, order) + float(g[list(perm)].sum())
                if k > best[0] or (k == best[0] and dur < best[1] - 1e-12):
                    best = (k, dur)
    return best


# ----------------------------------------------------------------- hand-placed cases


LINE = euclid([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]])
SQUARE = euclid([[0, 0], [1, 0], [1, 1], [0, 1]])


@pytest.mark.parametrize("method", R.METHODS)
def test_line(method):
    assert R.best_route(LINE, method) == ([0, 1, 2, 3, 4], 4.0)
    order, total = R.best_route(LINE, method, start=2, end=4)
    assert total == 6.0 and order in ([2, 0, 1, 3, 4], [2, 1, 0, 3, 4])
    order, total = R.best_route(LINE, method, closed=True)
    assert total == 8.0 and order[0] == 0 and sorted(order) == list(range(5))


def test_line_bf_lexicographic_ties():
    assert R.best_route(LINE, start=2, end=4) == ([2, 0, 1, 3, 4], 6.0)
    assert R.best_route(LINE, closed=True) == ([0, 1, 2, 3, 4], 8.0)
    assert R.best_route(np.zeros((5, 5)), start=3, end=2) == ([3, 0, 1, 4, 2], 0.0)


@pytest.mark.parametrize("method", R.METHODS)
def test_square(method):
    order, total = R.best_route(SQUARE, method, closed=True)
    assert math.isclose(total, 4.0) and order in ([0, 1, 2, 3], [0, 3, 2, 1])
    order, total = R.best_route(SQUARE, method, end=2)
    assert math.isclose(total, 2.0 + math.sqrt(2.0)) and order[-1] == 2


def test_asymmetric_small():
    # going "forwards" 0->1->2->3 is cheap, backwards edges are expensive
    c = np.full((4, 4), 10.0)
    for i in range(3):
        c[i, i + 1] = 1.0
    c[3, 0] = 1.0
    np.fill_diagonal(c, 0.0)
    for method in R.METHODS:
        assert R.best_route(c, method, closed=True) == ([0, 1, 2, 3], 4.0)
        assert R.best_route(c, method) == ([0, 1, 2, 3], 3.0)
    # the reversed direction is not free: from 3 back to 0 the cheap way is the forward chain
    assert R.best_route(c, "bf", start=3, end=0) == ([3, 1, 2, 0], 21.0)
    assert brute(c, 3, 0, False) == 21.0


def test_trivial_sizes():
    one = np.zeros((1, 1))
    assert R.best_route(one) == ([0], 0.0)
    assert R.best_route(one, "nn2opt", closed=True) == ([0], 0.0)
    two = np.array([[0.0, 2.0], [3.0, 0.0]])
    assert R.best_route(two, end=1) == ([0, 1], 2.0)
    assert R.best_route(two, closed=True) == ([0, 1], 5.0)
    assert R.best_route(two, "nn2opt", start=1) == ([1, 0], 3.0)
    assert R.route(two, 0, 1) == ([0, 1], 2.0)


def test_unreachable():
    c = np.full((4, 4), INF)
    np.fill_diagonal(c, 0.0)
    c[0, 2] = c[2, 1] = c[1, 3] = 1.0
    for method in R.METHODS:
        assert R.best_route(c, method) == ([0, 2, 1, 3], 3.0)
    order, total = R.best_route(c, "bf", closed=True)
    assert total == INF and sorted(order) == [0, 1, 2, 3]


def test_route_switch():
    rng = np.random.default_rng(3)
    c = random_cost(rng, 16, "euclid")
    assert R.route(c, 0, 15, switch=14) == R.best_route(c, "bf", 0, 15)
    assert R.route(c, 0, 15, switch=13) == R.best_route(c, "nn2opt", 0, 15)
    assert R.route(c, 0, closed=True) == R.best_route(c, "nn2opt", 0, closed=True)
    assert R.route(c[:13, :13], 0) == R.best_route(c[:13, :13], "bf", 0)


def test_bf_runs_at_14_goals_and_refuses_large():
    rng = np.random.default_rng(4)
    c = random_cost(rng, 16, "euclid")
    order, total = R.best_route(c, "bf", 0, 15)
    check_perm(order, 16, 0, 15)
    assert total <= R.best_route(c, "nn2opt", 0, 15)[1] + 1e-9
    with pytest.raises(ValueError, match="max_nodes"):
        R.best_route(np.ones((21, 21)))
    with pytest.raises(ValueError, match="max_nodes"):
        R.best_route(c, max_nodes=10)


def test_deterministic():
    rng = np.random.default_rng(5)
    c = random_cost(rng, 40, "asym")
    assert R.best_route(c, "nn2opt") == R.best_route(c.copy(), "nn2opt")
    assert R.best_route(c[:10, :10]) == R.best_route(c[:10, :10].copy())


# ----------------------------------------------------------------- property loops


@pytest.mark.parametrize("kind", ["euclid", "asym", "inf"])
def test_bf_equals_enumeration(kind):
    rng = np.random.default_rng({"euclid": 10, "asym": 11, "inf": 12}[kind])
    for m in range(0, 9):
        for shape in ("open", "closed", "end"):
            n = m + (2 if shape == "end" else 1)
            c = random_cost(rng, n, kind)
            start = int(rng.integers(n))
            end = None
            if shape == "end":
                end = int((start + 1 + rng.integers(n - 1)) % n)
            closed = shape == "closed"
            order, total = R.best_route(c, "bf", start, end, closed)
            check_perm(order, n, start, end)
            assert same(total, R.path_cost(c, order, closed))
            assert same(total, brute(c, start, end, closed)), (kind, m, shape)


def two_opt_local_optimum(c: np.ndarray, order: list[int], closed: bool, fixed_end: bool) -> bool:
    """No single segment reversal (start, and end if fixed, kept) improves the true cost."""
    base = R.path_cost(c, order, closed)
    last = len(order) - (1 if fixed_end else 0)
    for i in range(1, last):
        for j in range(i + 1, last):
            cand = order[:i] + order[i : j + 1][::-1] + order[j + 1 :]
            if R.path_cost(c, cand, closed) < base - 1e-9 * (1 + base):
                return False
    return True


@pytest.mark.parametrize("kind", ["euclid", "asym", "inf"])
def test_nn2opt_properties(kind):
    rng = np.random.default_rng({"euclid": 20, "asym": 21, "inf": 22}[kind])
    for trial in range(30):
        n = int(rng.integers(2, 40))
        c = random_cost(rng, n, kind)
        start = int(rng.integers(n))
        end = int((start + 1 + rng.integers(n - 1)) % n) if trial % 3 == 0 else None
        closed = trial % 3 == 1
        nn_order, nn_total = R.nearest_neighbour(c, start, end, closed)
        order, total = R.best_route(c, "nn2opt", start, end, closed)
        check_perm(nn_order, n, start, end)
        check_perm(order, n, start, end)
        assert same(total, R.path_cost(c, order, closed))
        assert total <= nn_total + 1e-9 * (1 + nn_total) or nn_total == INF
        if n <= 15 and math.isfinite(total):
            assert two_opt_local_optimum(c, order, closed, fixed_end=end is not None)
        if n <= 9:
            assert total >= brute(c, start, end, closed) - 1e-9


def test_nearest_neighbour_and_two_opt():
    c = euclid([[0, 0], [5, 0], [1, 0], [6, 0], [2, 0]])
    assert R.nearest_neighbour(c) == ([0, 2, 4, 1, 3], 6.0)
    order, total = R.two_opt(c, [0, 1, 2, 3, 4], fixed_end=False)
    assert total <= R.path_cost(c, [0, 1, 2, 3, 4]) and order[0] == 0
    assert R.two_opt(c, [0, 3, 1, 4, 2])[0][-1] == 2


# ----------------------------------------------------------------- time windows (eq. 6)


def test_tw_line():
    # start 0, goals 1..3 on a line, collector at 4; travel 1 per cell, gather 1, t_tx 0.5
    c = LINE
    full = [0, 1, 2, 3, 4]  # arrival 4 + gather 3, tx 3 * 0.5 -> needs T_c >= 8.5
    for method in R.METHODS:
        assert R.best_route_tw(c, 0, 4, TW(8.5, 0.5), 1.0, method) == (full, 7.0)
        order, total = R.best_route_tw(c, 0, 4, TW(8.4, 0.5), 1.0, method)
        assert len(order) == 4 and total == 6.0 and eq6_ok(c, order, 8.4, 0.5, 1.0)
        assert R.best_route_tw(c, 0, 4, TW(5.0, 0.5), 1.0, method) == ([0, 4], 4.0)
        assert R.best_route_tw(c, 0, 4, TW(6.5, 0.5), 1.0, method)[0] == [0, 1, 4]
        # already holding 2 packages costs 1 s more of transmission
        assert R.best_route_tw(c, 0, 4, TW(8.5, 0.5, held=2), 1.0, method)[0] == [0, 1, 2, 4]
        assert R.best_route_tw(c, 0, 4, TW(9.5, 0.5, t_elapsed=1.0), 1.0, method)[0] == full
    assert R.window_slack(c, full, TW(8.5, 0.5), 1.0) == [3.0, 1.5, 0.0]
    assert R.route_tw(c, 0, 4, TW(8.5, 0.5), 1.0) == (full, 7.0)


def test_tw_per_goal_gather():
    c = LINE
    gather = [0.0, 1.0, 9.0, 1.0, 0.0]  # goal 2 is slow to gather: BF-TW skips it
    order, total = R.best_route_tw(c, 0, 4, TW(8.0, 0.5), gather)
    assert order == [0, 1, 3, 4] and total == 6.0


def test_tw_no_time_limit_equals_best_route():
    rng = np.random.default_rng(30)
    c = random_cost(rng, 9, "asym")
    order, total = R.best_route_tw(c, 0, 8, TW(INF, 1.0))
    assert (order, total) == R.best_route(c, "bf", 0, 8)


def test_tw_bf_equals_enumeration():
    rng = np.random.default_rng(31)
    for trial in range(40):
        n = int(rng.integers(2, 9))
        kind = ("euclid", "asym", "inf")[trial % 3]
        c = random_cost(rng, n, kind)
        start, col = (int(x) for x in rng.choice(n, size=2, replace=False))
        gather = rng.uniform(0, 10, size=n) if trial % 2 else float(rng.uniform(0, 10))
        t_tx, held = float(rng.uniform(0, 3)), int(rng.integers(0, 3))
        t_cycle = float(rng.uniform(0, 250))
        order, total = R.best_route_tw(c, start, col, TW(t_cycle, t_tx, held), gather)
        assert order[0] == start and order[-1] == col and len(set(order)) == len(order)
        assert eq6_ok(c, order, t_cycle, t_tx, gather, held)
        k, dur = tw_brute(c, start, col, t_cycle, t_tx, gather, held)
        assert len(order) - 2 == k
        assert same(total, dur), (trial, order, total, dur)


@pytest.mark.parametrize("kind", ["euclid", "asym", "inf"])
def test_tw_properties(kind):
    rng = np.random.default_rng({"euclid": 40, "asym": 41, "inf": 42}[kind])
    for _ in range(25):
        n = int(rng.integers(2, 14))
        c = random_cost(rng, n, kind)
        start, col = (int(x) for x in rng.choice(n, size=2, replace=False))
        gather, t_tx = float(rng.uniform(0, 5)), float(rng.uniform(0, 2))
        t_cycle = float(rng.uniform(0, 40 * n))
        held, t_el = int(rng.integers(0, 4)), float(rng.uniform(0, 20))
        window = TW(t_cycle, t_tx, held, t_el)
        bf, bf_t = R.best_route_tw(c, start, col, window, gather, "bf")
        nn, nn_t = R.best_route_tw(c, start, col, window, gather, "nn2opt")
        for order, total in ((bf, bf_t), (nn, nn_t)):
            assert order[0] == start and order[-1] == col
            assert len(set(order)) == len(order)
            assert eq6_ok(c, order, t_cycle, t_tx, gather, held, t_el)
            assert same(total, R.path_cost(c, order) + gather * (len(order) - 2))
            assert all(s >= 0 for s in R.window_slack(c, order, window, gather))
        assert len(bf) >= len(nn)
        if len(bf) == len(nn):
            assert bf_t <= nn_t + 1e-9


def test_tw_large_nn2opt():
    rng = np.random.default_rng(50)
    c = random_cost(rng, 102, "euclid")
    order, _ = R.route_tw(c, 0, 101, TW(700.0, 1.0), 5.0)
    assert 2 < len(order) < 102 and eq6_ok(c, order, 700.0, 1.0, 5.0)
    assert R.route_tw(c, 0, 101, TW(1e5, 1.0), 5.0)[0] == R.best_route(c, "nn2opt", 0, 101)[0]


# ----------------------------------------------------------------- errors


GOOD = np.ones((4, 4))

ERRORS = [
    (lambda: R.best_route(np.ones((3, 4))), "cost"),
    (lambda: R.best_route(np.ones(4)), "cost"),
    (lambda: R.best_route(np.zeros((0, 0))), "cost"),
    (lambda: R.best_route([[0, float("nan")], [1, 0]]), "cost"),
    (lambda: R.best_route([[0, -1.0], [1, 0]]), "cost"),
    (lambda: R.best_route([["a", "b"], ["c", "d"]]), "cost"),
    (lambda: R.best_route(GOOD, start=4), "start"),
    (lambda: R.best_route(GOOD, start=-1), "start"),
    (lambda: R.best_route(GOOD, start=1.0), "start"),
    (lambda: R.best_route(GOOD, end=7), "end"),
    (lambda: R.best_route(GOOD, start=2, end=2), "end"),
    (lambda: R.best_route(GOOD, end=2, closed=True), "end"),
    (lambda: R.best_route(GOOD, method="exhaustive"), "method"),
    (lambda: R.best_route(GOOD, max_nodes=0), "max_nodes"),
    (lambda: R.route(GOOD, 9), "start"),
    (lambda: R.route(GOOD, 0, switch=-1), "switch"),
    (lambda: R.nearest_neighbour(GOOD, 0, 0), "end"),
    (lambda: R.two_opt(GOOD, [0, 1, 1, 2]), "order"),
    (lambda: R.route_tw(GOOD, 0, 0, TW(10, 1)), r"^collector 0: expected a node other than"),
    (lambda: R.route_tw(GOOD, 0, 5, TW(10, 1)), r"^collector 5: expected an integer in \[0, 3\]"),
    (lambda: R.route_tw(GOOD, 5, 1, TW(10, 1)), r"^start 5: expected an integer in \[0, 3\]"),
    (lambda: TW(float("nan"), 1), r"^TimeWindow\.deadline nan: expected a number"),
    (lambda: TW(10, -1), r"^TimeWindow\.per_package -1: expected a finite number >= 0"),
    (lambda: TW(10, INF), r"^TimeWindow\.per_package inf: expected a finite number >= 0"),
    (lambda: R.route_tw(GOOD, 0, 1, TW(10, 1), -2.0), r"^gather_time -2\.0: expected a finite"),
    (lambda: R.route_tw(GOOD, 0, 1, TW(10, 1), [1.0, 2.0]), "gather_time"),
    (lambda: TW(10, 1, held=-1), r"^TimeWindow\.held -1: expected an integer >= 0"),
    (lambda: TW(10, 1, t_elapsed=-1), r"^TimeWindow\.t_elapsed -1: expected a finite number >= 0"),
    (lambda: R.route_tw(GOOD, 0, 1, TW(10, 1), switch=1.5), r"^switch 1\.5: expected an integer"),
    (lambda: R.route_tw(np.ones((3, 2)), 0, 1, TW(10, 1)), "cost"),
    (lambda: R.best_route_tw(GOOD, 0, 1, TW(10, 1), method="x"), r"^method 'x': expected one of"),
    (lambda: R.best_route_tw(np.ones((22, 22)), 0, 1, TW(10, 1)), "max_nodes"),
    (lambda: R.window_slack(GOOD, [0], TW(10, 1)), r"^order \[0\]: expected \[start"),
]


@pytest.mark.parametrize(("call", "name"), ERRORS)
def test_errors_name_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_bench_smoke(capsys):
    from gatherzoo.bench import routing as bench

    out = bench.run(json_out=True, instances=1, repeats=1)
    assert {r["method"] for r in out["rows"]} >= {"bf", "nn2opt", "bf-tw", "nn2opt-tw"}
    assert '"benchmark": "routing"' in capsys.readouterr().out
