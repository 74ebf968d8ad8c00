"""The time-window routes of Sect. 6.1: BF-TW and NN+2O-TW under eq. (6).

A worker that delivers to a collector in movement must reach the collector's link area at
its delivery node before the window closes, with time left to transmit what it carries::

    T_c - t_tx >= t_accum + t_gj + t_gj-c ,   j = 1, ..., K            (6)

:func:`best_route_tw` / :func:`route_tw` choose the goals and their order under a
:class:`TimeWindow` (the terms of eq. 6 that are not route costs: ``T_c``, the transmission
time per package, the packages held and the time already spent); the cost matrix follows
the rules of :mod:`gatherzoo.planner.routing.routes` (square, non-negative, ``inf`` for
unreachable); :func:`window_slack` gives the slack of eq. (6) per goal of a route.

Choices the paper leaves open (or states loosely), made here:

* Eq. (6), checked for EVERY goal of the route, in route order (the k-th goal j):
  ``t_accum`` = ``t_elapsed`` (time already spent in the cycle) + travel + gather time of the
  k-1 goals already visited; ``t_gj`` = travel to j PLUS ``gather_time`` of j (the data of
  j must be taken before leaving); ``t_gj-c`` = travel from j to the delivery node;
  ``t_tx`` = ``per_package`` (transmission time per package) * (``held`` + k), i.e. the
  packages already held plus all collected up to and including j; ``T_c`` = the window's
  ``deadline``.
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
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gatherzoo.planner.routing.kernels import FloatArray, held_karp, two_opt_in_place
from gatherzoo.planner.routing.routes import (
    BF_MAX_NODES,
    DEFAULT_SWITCH,
    METHODS,
    Method,
    as_cost,
    as_node,
    check_bf_size,
    goal_nodes,
    local_matrix,
    path_cost,
    solve,
)
from gatherzoo.utils.checks import fail, integer, number, one_of

__all__ = ["TimeWindow", "best_route_tw", "route_tw", "window_slack"]


@dataclass(frozen=True)
class TimeWindow:
    """The terms of eq. (6) that are not route costs (see the module docstring)."""

    deadline: float
    """``T_c``: when the window closes, in seconds from the start of the cycle (``inf``: never;
    not NaN)."""
    per_package: float
    """Seconds of transmission per package held at the delivery node (finite, >= 0)."""
    held: int = 0
    """Packages already carried."""
    t_elapsed: float = 0.0
    """Seconds already spent in the cycle (finite, >= 0)."""

    def __post_init__(self) -> None:
        def field(name: str) -> str:
            return f"TimeWindow.{name}"

        object.__setattr__(self, "deadline", number(field("deadline"), self.deadline, finite=False))
        object.__setattr__(
            self, "per_package", number(field("per_package"), self.per_package, low=0)
        )
        object.__setattr__(self, "held", integer(field("held"), self.held, low=0))
        object.__setattr__(self, "t_elapsed", number(field("t_elapsed"), self.t_elapsed, low=0))


def _gather_times(gather_time: float | ArrayLike, n: int) -> FloatArray:
    try:
        g: FloatArray = np.broadcast_to(np.asarray(gather_time, dtype=np.float64), (n,)).copy()
    except (TypeError, ValueError):
        g = np.full(n, np.nan)
    if not (np.isfinite(g).all() and (g >= 0).all()):
        fail("gather_time", gather_time, f"a finite non-negative scalar or {n} per-node values")
    return g


def _window_args(
    cost: ArrayLike, start: int, collector: int, gather_time: float | ArrayLike
) -> tuple[FloatArray, int, int, FloatArray]:
    c = as_cost(cost)
    n = c.shape[0]
    start = as_node("start", start, n)
    collector = as_node("collector", collector, n)
    if collector == start:
        fail("collector", collector, f"a node other than start ({start})")
    return c, start, collector, _gather_times(gather_time, n)


def _slack_per_goal(
    c: FloatArray, order: Sequence[int], window: TimeWindow, g: FloatArray
) -> list[float]:
    """Slack of eq. (6) per goal of ``order`` = [start, *goals, collector] (>= 0: holds)."""
    col = order[-1]
    t, cur, out = window.t_elapsed, order[0], []
    for k, j in enumerate(order[1:-1], start=1):
        t = t + (c[cur, j] + g[j])  # same arithmetic as the DP (exact agreement)
        lhs = t + c[j, col]
        rhs = window.deadline - window.per_package * (window.held + k)
        out.append(float(rhs - lhs) if math.isfinite(lhs) else -math.inf)
        cur = j
    return out


def window_slack(
    cost: ArrayLike, order: Sequence[int], window: TimeWindow, gather_time: float | ArrayLike = 0.0
) -> list[float]:
    """Per goal of ``order`` = [start, *goals, delivery]: T_c - t_tx - (t_accum + t_gj + t_gj-c).

    Eq. (6) holds for the route iff every value is >= 0 (see the module docstring).
    """
    if len(order) < 2:
        fail("order", order, "[start, *goals, delivery]")
    c, _, _, g = _window_args(cost, order[0], order[-1], gather_time)
    return _slack_per_goal(c, list(order), window, g)


def _feasible_prefix(slack: list[float]) -> int:
    for k, s in enumerate(slack):
        if not s >= 0:
            return k
    return len(slack)


def best_route_tw(
    cost: ArrayLike,
    start: int,
    collector: int,
    window: TimeWindow,
    gather_time: float | ArrayLike = 0.0,
    method: Method = "bf",
    *,
    max_nodes: int = BF_MAX_NODES,
) -> tuple[list[int], float]:
    """Time-window route (eq. 6) to the delivery node ``collector``: ``(order, total)``.

    ``order`` = [start, *visited goals, collector] (goals = all other nodes; may be none).
    ``window``: eq. (6)'s ``T_c``, transmission time per package, packages held and time
    already spent; ``gather_time``: per goal (scalar or per node). ``total`` = travel +
    gather time of the route. ``"bf"``: exact BF-TW (max #goals, then min time);
    ``"nn2opt"``: NN+2O over all goals, truncated, prefix re-optimised.
    """
    one_of("method", method, METHODS)
    c, start, col, g = _window_args(cost, start, collector, gather_time)
    goals = goal_nodes(c.shape[0], start, col)
    order = [start, col]
    if goals.size and method == "bf":
        check_bf_size(c.shape[0], max_nodes)
        goal_goal = np.ascontiguousarray(c[np.ix_(goals, goals)] + g[goals][None, :])
        start_goal = window.t_elapsed + (c[start, goals] + g[goals])
        seq = held_karp(
            goal_goal,
            start_goal,
            c[goals, col].copy(),
            True,
            window.deadline,
            window.per_package,
            window.held,
        )
        order = [start, *goals[seq].tolist(), col]
    elif goals.size:
        full = solve(c, "nn2opt", start, col, False, max_nodes)
        k = _feasible_prefix(_slack_per_goal(c, full, window, g))
        order = [*full[: k + 1], col]
        if k >= 2:
            sub = np.asarray(order[1:-1], dtype=np.int64)
            loc, nodes = local_matrix(c, start, sub, col, False)
            r = two_opt_in_place(loc, np.arange(loc.shape[0], dtype=np.int64))
            better = nodes[r].tolist()
            if _feasible_prefix(_slack_per_goal(c, better, window, g)) == k:
                order = better
    return order, path_cost(c, order) + float(g[order[1:-1]].sum())


def route_tw(
    cost: ArrayLike,
    start: int,
    collector: int,
    window: TimeWindow,
    gather_time: float | ArrayLike = 0.0,
    switch: int = DEFAULT_SWITCH,
) -> tuple[list[int], float]:
    """The paper's TW rule: BF-TW when #goals <= ``switch``, else NN+2O-TW (``best_route_tw``)."""
    c = as_cost(cost)
    switch = integer("switch", switch, low=0)
    method: Method = "bf" if c.shape[0] - 2 <= switch else "nn2opt"
    return best_route_tw(c, start, collector, window, gather_time, method)
