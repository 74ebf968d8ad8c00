"""The route API of the worker routing of Sect. 6.1: BF and NN+2O to a fixed end (the OC).

A worker visits the goals of its segment and then delivers the data. To the OC this is an
open route start -> goals -> end (:func:`best_route`, :func:`route`); to a collector in
movement it is a time-window route (:mod:`gatherzoo.planner.routing.time_windows`, eq. 6).
All costs come as one square matrix ``cost[i, j]`` (time from node i to node j; the paper
reads them off FMM gradients). It may be asymmetric; ``inf`` means unreachable; the diagonal
is never used (it is still validated: no NaN, no negative entry anywhere). The helpers that
validate and localise a matrix are shared with the time-window variants.

Choices the paper leaves open (or states loosely), made here:

* BF ("testing all the possible routes") is computed EXACTLY by Held-Karp dynamic
  programming (:func:`gatherzoo.planner.routing.kernels.held_karp`) instead of enumerating
  m! orders; same optimum. It is refused above ``max_nodes`` (default ``BF_MAX_NODES`` = 20)
  matrix nodes.
* Route shapes: ``end=None`` is an open path from ``start`` through every other node (no
  return); ``end=e`` fixes the last node; ``closed=True`` returns to ``start`` (that edge is
  counted, ``start`` is not repeated in the order). Every order starts with ``start``.
* Switch rule: BF when the number of goals (nodes other than start/end) is ``<= switch``,
  NN+2O otherwise, default 12 ("BF ... up to 12 goals"). The paper says "less than 12"
  for BF-TW; the same ``<= switch`` rule is used for both (configurable).
* NN: from ``start`` always go to the cheapest unvisited goal; ``end`` (if any) is appended.
  2-opt: first-improvement segment reversal, scanning (i, j) in lexicographic order, full
  passes until no move improves by more than 1e-12 * (1 + |length|); asymmetric matrices
  are handled exactly. ``start`` and ``end`` stay fixed; a free end is modelled by a
  zero-cost dummy terminal (so reversing a suffix is a move); a closed tour by a copy of
  ``start`` as terminal (for asymmetric tours only the reversal of the segment not
  containing ``start`` is tried).
* Unreachable edges: BF works with ``inf`` directly and returns ``total = inf`` when no
  finite route exists. NN/2-opt replace ``inf`` by a finite penalty larger than any finite
  route, so they minimise the number of unreachable edges first.
* Determinism: no randomness; ties go to the lowest index. BF runs Held-Karp over
  suffixes (the forward DP on the transposed matrix) and rebuilds the order forwards, so
  it returns the lexicographically smallest optimal order (up to rounding of equal sums);
  NN takes the lowest-index nearest goal; 2-opt applies only strict improvements.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from gatherzoo.planner.routing.kernels import (
    FloatArray,
    IntArray,
    held_karp,
    nearest_neighbour_order,
    two_opt_in_place,
)
from gatherzoo.utils.checks import integer, one_of

Method = Literal["bf", "nn2opt"]
METHODS: tuple[Method, ...] = ("bf", "nn2opt")
BF_MAX_NODES = 20
DEFAULT_SWITCH = 12

__all__ = [
    "BF_MAX_NODES",
    "DEFAULT_SWITCH",
    "METHODS",
    "Method",
    "best_route",
    "nearest_neighbour",
    "path_cost",
    "route",
    "two_opt",
]


# --------------------------------------------------------------------------- validation


def as_cost(cost: ArrayLike) -> FloatArray:
    try:
        c = np.ascontiguousarray(cost, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"cost must be a square numeric (n x n) matrix: {exc}") from exc
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise ValueError(f"cost must be a square (n x n) matrix, got shape {c.shape}")
    if c.shape[0] == 0:
        raise ValueError("cost must have at least one node, got a 0 x 0 matrix")
    if np.isnan(c).any():
        raise ValueError("cost must not contain NaN (use inf for unreachable)")
    if (c < 0).any():
        raise ValueError(f"cost must be non-negative, got minimum {c.min()}")
    return c


def as_node(name: str, value: object, n: int) -> int:
    """``value`` as the index of one of the ``n`` nodes of a matrix."""
    return integer(name, value, low=0, high=n - 1)


def _endpoints(c: FloatArray, start: int, end: int | None, closed: bool) -> tuple[int, int | None]:
    n = c.shape[0]
    start = as_node("start", start, n)
    if end is not None:
        end = as_node("end", end, n)
        if closed:
            raise ValueError("end must be None when closed=True (a closed tour ends at start)")
        if end == start and n > 1:
            raise ValueError(f"end must differ from start when n > 1, got start = end = {end}")
        if end == start:
            end = None
    return start, end


def check_bf_size(n: int, max_nodes: int) -> None:
    max_nodes = integer("max_nodes", max_nodes, low=1)
    if n > max_nodes:
        raise ValueError(
            f"cost has {n} nodes but method='bf' is limited to max_nodes={max_nodes} "
            "(memory grows as 2^n * n); use method='nn2opt' or raise max_nodes"
        )


# --------------------------------------------------------------------------- helpers


def path_cost(cost: ArrayLike, order: Sequence[int], closed: bool = False) -> float:
    """Sum of ``cost`` along ``order`` (plus the edge back to ``order[0]`` if ``closed``)."""
    c = np.asarray(cost, dtype=np.float64)
    idx = np.asarray(order, dtype=np.int64)
    if closed and idx.size > 1:
        idx = np.append(idx, idx[0])
    return float(c[idx[:-1], idx[1:]].sum()) if idx.size > 1 else 0.0


def local_matrix(
    c: FloatArray, start: int, goals: IntArray, end: int | None, closed: bool
) -> tuple[FloatArray, IntArray]:
    """Matrix over [start, *goals, terminal] with inf replaced by a finite penalty.

    The terminal is ``end``, a copy of ``start`` (closed) or a zero-cost dummy (open).
    Returns the matrix and the global node of every local row except a dummy terminal.
    """
    head = np.concatenate(([start], goals)).astype(np.int64)
    k = head.size + 1
    loc = np.zeros((k, k))
    loc[: k - 1, : k - 1] = c[np.ix_(head, head)]
    if end is not None:
        loc[: k - 1, k - 1] = c[head, end]
        nodes = np.append(head, end)
    else:
        if closed:
            loc[: k - 1, k - 1] = c[head, start]
        nodes = head
    loc[:, 0] = 0.0  # never entered
    loc[k - 1, :] = 0.0  # never left
    np.fill_diagonal(loc, 0.0)
    finite = np.isfinite(loc)
    if not finite.all():
        big = (float(loc[finite].max()) + 1.0) * k + 1.0  # > any all-finite route
        loc[~finite] = big
    return loc, nodes


def goal_nodes(n: int, start: int, end: int | None) -> IntArray:
    """The goals of an ``n``-node matrix: every node but ``start`` and ``end``, ascending."""
    keep = np.ones(n, dtype=bool)
    keep[start] = False
    if end is not None:
        keep[end] = False
    return np.flatnonzero(keep).astype(np.int64)


def solve(
    c: FloatArray, method: Method, start: int, end: int | None, closed: bool, max_nodes: int
) -> list[int]:
    """The order of a route through every node of a validated matrix ``c`` by ``method``."""
    n = c.shape[0]
    goals = goal_nodes(n, start, end)
    tail = [] if end is None else [end]
    if goals.size == 0:
        return [start, *tail]
    if method == "bf":
        check_bf_size(n, max_nodes)
        if end is not None:
            goal_end = c[goals, end]
        elif closed:
            goal_end = c[goals, start]
        else:
            goal_end = np.zeros(goals.size)
        # DP over suffixes = forward DP on the transposed matrix from the terminal; rebuilt
        # forwards it takes the lowest-index optimal successor at every step.
        goal_goal_t = np.ascontiguousarray(c[np.ix_(goals, goals)].T)
        seq = held_karp(goal_goal_t, goal_end.copy(), c[start, goals].copy(), False, 0.0, 0.0, 0)
        return [start, *goals[seq[::-1]].tolist(), *tail]
    loc, nodes = local_matrix(c, start, goals, end, closed)
    r = two_opt_in_place(loc, nearest_neighbour_order(loc))
    route: list[int] = nodes[r[: nodes.size]].tolist()
    return route


# --------------------------------------------------------------------------- public API


def nearest_neighbour(
    cost: ArrayLike, start: int = 0, end: int | None = None, closed: bool = False
) -> tuple[list[int], float]:
    """Plain nearest-neighbour route (the NN+2O initialisation); returns (order, total)."""
    c = as_cost(cost)
    start, end = _endpoints(c, start, end, closed)
    goals = goal_nodes(c.shape[0], start, end)
    if goals.size == 0:
        order = [start] if end is None else [start, end]
    else:
        loc, nodes = local_matrix(c, start, goals, end, closed)
        order = nodes[nearest_neighbour_order(loc)[: nodes.size]].tolist()
    return order, path_cost(c, order, closed)


def two_opt(
    cost: ArrayLike, order: Sequence[int], fixed_end: bool = True, closed: bool = False
) -> tuple[list[int], float]:
    """2-opt improvement of a given route (first node fixed; last fixed if ``fixed_end``).

    ``order`` must be a permutation of all nodes of ``cost``. Never returns a worse route.
    """
    c = as_cost(cost)
    n = c.shape[0]
    o = np.asarray(order, dtype=np.int64)
    if o.shape != (n,) or not np.array_equal(np.sort(o), np.arange(n)):
        raise ValueError(f"order must be a permutation of the {n} nodes of cost, got {order!r}")
    end = int(o[-1]) if fixed_end and not closed and n > 1 else None
    loc, nodes = local_matrix(c, int(o[0]), o[1:-1] if end is not None else o[1:], end, closed)
    r = two_opt_in_place(loc, np.arange(loc.shape[0], dtype=np.int64))
    out = nodes[r[: nodes.size]].tolist()
    return out, path_cost(c, out, closed)


def best_route(
    cost: ArrayLike,
    method: Method = "bf",
    start: int = 0,
    end: int | None = None,
    closed: bool = False,
    *,
    max_nodes: int = BF_MAX_NODES,
) -> tuple[list[int], float]:
    """Route through ALL nodes of ``cost``: ``(order, total)``.

    ``order`` starts with ``start`` and ends with ``end`` if given (open route
    start -> goals -> end); ``end=None``: open path with a free last node; ``closed``: tour
    back to ``start`` (edge counted, ``start`` not repeated). ``method``: ``"bf"`` exact
    Held-Karp (refused above ``max_nodes`` nodes), ``"nn2opt"`` nearest neighbour + 2-opt.
    """
    one_of("method", method, METHODS)
    c = as_cost(cost)
    start, end = _endpoints(c, start, end, closed)
    order = solve(c, method, start, end, bool(closed), max_nodes)
    return order, path_cost(c, order, closed)


def route(
    cost: ArrayLike,
    start: int,
    end: int | None = None,
    switch: int = DEFAULT_SWITCH,
    closed: bool = False,
) -> tuple[list[int], float]:
    """The paper's rule: BF when #goals (nodes other than start/end) <= ``switch``, else NN+2O."""
    c = as_cost(cost)
    switch = integer("switch", switch, low=0)
    start, end = _endpoints(c, start, end, closed)
    m = goal_nodes(c.shape[0], start, end).size
    return best_route(c, "bf" if m <= switch else "nn2opt", start, end, closed)
