"""The time-window routes of Sect. 6.1: BF-TW and NN+2O-TW under eq. (6).

A worker that delivers to a collector in movement must reach the collector's link area at
its delivery node before the window closes, with time left to transmit what it carries::

    T_c - t_tx >= t_accum + t_gj + t_gj-c ,   j = 1, ..., K            (6)

:func:`best_route_tw` / :func:`route_tw` choose the goals and their order; the cost matrix
follows the rules of :mod:`gatherzoo.planner.routing.routes` (square, non-negative, ``inf``
for unreachable); :func:`window_slack` gives the slack of eq. (6) per goal of a route.

Choices the paper leaves open (or states loosely), made here:

* Eq. (6), checked for EVERY goal of the route, in route order (the k-th goal j):
  ``t_accum`` = ``t_elapsed`` (time already spent in the cycle) + travel + gather time of the
  k-1 goals already visited; ``t_gj`` = travel to j PLUS ``gather_time`` of j (the data of
  j must be taken before leaving); ``t_gj-c`` = travel from j to the delivery node;
  ``t_tx`` = ``t_tx`` (transmission time per package) * (``held`` + k), i.e. the packages
  already held plus all collected up to and including j.
  ``gather_time`` is a scalar or one value per node (start/delivery entries ignored).
* BF-TW: exact argmax of the number of goals (eq. 1) over all subsets and orders whose
  every prefix satisfies eq. (6); ties by the lowest arrival time at the delivery node, then
  the lowest subset bitmask, then the lowest last goal. Eq. (6) only caps the cost of a
  partial route per (subset, last goal), so a Held-Karp DP that discards infeasible states
  is exact even without the triangle inequality.
* NN+2O-TW: NN+2O route over ALL goals with the delivery node as fixed end; it is cut
  before the first goal violating eq. (6) (no further goals are added); the kept goals are
  re-optimised by 2-opt (start and delivery fixed) and the re-optimised order is kept only
  if it still satisfies eq. (6) at every prefix.
* Results: the order is ``[start, *goals, delivery]``; ``goals`` may be empty (the route
  start -> delivery is returned even if it cannot meet T_c: the worker must still deliver
  what it holds). The total is the route duration: travel + gather times of the visited
  goals (``t_elapsed`` and transmission excluded).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from gatherzoo.planner.routing.kernels import FloatArray, held_karp, two_opt_in_place
from gatherzoo.planner.routing.routes import (
    BF_MAX_NODES,
    DEFAULT_SWITCH,
    Method,
    as_cost,
    as_node,
    check_bf_size,
    check_int,
    check_method,
    goal_nodes,
    local_matrix,
    path_cost,
    solve,
)

__all__ = ["best_route_tw", "eq6_slack", "route_tw", "window_slack"]


def _check_time(name: str, value: float, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if math.isnan(v) or v < 0 or (math.isinf(v) and not allow_inf):
        kind = "non-negative number" if allow_inf else "finite non-negative number"
        raise ValueError(f"{name} must be a {kind}, got {value!r}")
    return v


def _gather_times(gather_time: float | ArrayLike, n: int) -> FloatArray:
    try:
        g: FloatArray = np.broadcast_to(np.asarray(gather_time, dtype=np.float64), (n,)).copy()
    except (TypeError, ValueError):
        g = np.full(n, np.nan)
    if not (np.isfinite(g).all() and (g >= 0).all()):
        msg = f"a finite non-negative scalar or {n} per-node values, got {gather_time!r}"
        raise ValueError(f"gather_time must be {msg}")
    return g


def _window_args(
    cost: ArrayLike,
    start: int,
    collector: int,
    t_cycle: float,
    t_tx: float,
    gather_time: float | ArrayLike,
    held: int,
    t_elapsed: float,
) -> tuple[FloatArray, int, int, float, float, FloatArray, int, float]:
    c = as_cost(cost)
    n = c.shape[0]
    start = as_node("start", start, n)
    collector = as_node("collector", collector, n)
    if collector == start:
        raise ValueError(f"collector must differ from start, got both = {start}")
    try:
        tc = float(t_cycle)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"t_cycle must be a number, got {t_cycle!r}") from exc
    if math.isnan(tc):
        raise ValueError("t_cycle must not be NaN")
    tx, te = _check_time("t_tx", t_tx), _check_time("t_elapsed", t_elapsed)
    return (
        c,
        start,
        collector,
        tc,
        tx,
        _gather_times(gather_time, n),
        check_int("held", held, 0),
        te,
    )


def _slack_per_goal(
    c: FloatArray,
    order: Sequence[int],
    t_cycle: float,
    t_tx: float,
    g: FloatArray,
    held: int,
    t_elapsed: float,
) -> list[float]:
    """Slack of eq. (6) per goal of ``order`` = [start, *goals, collector] (>= 0: holds)."""
    col = order[-1]
    t, cur, out = t_elapsed, order[0], []
    for k, j in enumerate(order[1:-1], start=1):
        t = t + (c[cur, j] + g[j])  # same arithmetic as the DP (exact agreement)
        lhs = t + c[j, col]
        rhs = t_cycle - t_tx * (held + k)
        out.append(float(rhs - lhs) if math.isfinite(lhs) else -math.inf)
        cur = j
    return out


def window_slack(
    cost: ArrayLike,
    order: Sequence[int],
    t_cycle: float,
    t_tx: float,
    gather_time: float | ArrayLike = 0.0,
    *,
    held: int = 0,
    t_elapsed: float = 0.0,
) -> list[float]:
    """Per goal of ``order`` = [start, *goals, delivery]: T_c - t_tx - (t_accum + t_gj + t_gj-c).

    Eq. (6) holds for the route iff every value is >= 0 (see the module docstring).
    """
    if len(order) < 2:
        raise ValueError(f"order must be [start, *goals, delivery], got {order!r}")
    c, _, _, tc, tx, g, h, te = _window_args(
        cost, order[0], order[-1], t_cycle, t_tx, gather_time, held, t_elapsed
    )
    return _slack_per_goal(c, list(order), tc, tx, g, h, te)


def _feasible_prefix(slack: list[float]) -> int:
    for k, s in enumerate(slack):
        if not s >= 0:
            return k
    return len(slack)


def best_route_tw(
    cost: ArrayLike,
    start: int,
    collector: int,
    t_cycle: float,
    t_tx: float,
    gather_time: float | ArrayLike = 0.0,
    method: Method = "bf",
    *,
    held: int = 0,
    t_elapsed: float = 0.0,
    max_nodes: int = BF_MAX_NODES,
) -> tuple[list[int], float]:
    """Time-window route (eq. 6) to the delivery node ``collector``: ``(order, total)``.

    ``order`` = [start, *visited goals, collector] (goals = all other nodes; may be none).
    ``t_cycle``: T_c; ``t_tx``: transmission time PER PACKAGE (eq. 6 uses
    ``t_tx * (held + k)`` at the k-th goal); ``gather_time``: per goal (scalar or per node);
    ``held``: packages already carried; ``t_elapsed``: time already spent in the cycle.
    ``total`` = travel + gather time of the route. ``"bf"``: exact BF-TW (max #goals, then
    min time); ``"nn2opt"``: NN+2O over all goals, truncated, prefix re-optimised.
    """
    check_method(method)
    c, start, col, tc, tx, g, held, te = _window_args(
        cost, start, collector, t_cycle, t_tx, gather_time, held, t_elapsed
    )
    goals = goal_nodes(c.shape[0], start, col)
    order = [start, col]
    if goals.size and method == "bf":
        check_bf_size(c.shape[0], max_nodes)
        goal_goal = np.ascontiguousarray(c[np.ix_(goals, goals)] + g[goals][None, :])
        start_goal = te + (c[start, goals] + g[goals])
        seq = held_karp(goal_goal, start_goal, c[goals, col].copy(), True, tc, tx, held)
        order = [start, *goals[seq].tolist(), col]
    elif goals.size:
        full = solve(c, "nn2opt", start, col, False, max_nodes)
        k = _feasible_prefix(_slack_per_goal(c, full, tc, tx, g, held, te))
        order = [*full[: k + 1], col]
        if k >= 2:
            sub = np.asarray(order[1:-1], dtype=np.int64)
            loc, nodes = local_matrix(c, start, sub, col, False)
            r = two_opt_in_place(loc, np.arange(loc.shape[0], dtype=np.int64))
            better = nodes[r].tolist()
            if _feasible_prefix(_slack_per_goal(c, better, tc, tx, g, held, te)) == k:
                order = better
    return order, path_cost(c, order) + float(g[order[1:-1]].sum())


def route_tw(
    cost: ArrayLike,
    start: int,
    collector: int,
    t_cycle: float,
    t_tx: float,
    gather_time: float | ArrayLike = 0.0,
    switch: int = DEFAULT_SWITCH,
    *,
    held: int = 0,
    t_elapsed: float = 0.0,
) -> tuple[list[int], float]:
    """The paper's TW rule: BF-TW when #goals <= ``switch``, else NN+2O-TW (``best_route_tw``)."""
    c = as_cost(cost)
    switch = check_int("switch", switch, 0)
    method: Method = "bf" if c.shape[0] - 2 <= switch else "nn2opt"
    return best_route_tw(
        c, start, collector, t_cycle, t_tx, gather_time, method, held=held, t_elapsed=t_elapsed
    )


eq6_slack = window_slack
"""The former name of :func:`window_slack` (the slack of eq. 6), kept for existing callers."""
