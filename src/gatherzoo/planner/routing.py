"""Worker routing: the goal-visit methods of Sect. 6.1 (BF, NN+2O, BF-TW, NN+2O-TW, eq. 6).

A worker visits the goals of its segment and then delivers the data, either to the OC
(``best_route`` / ``route``, an open route start -> goals -> end) or to a collector in
movement (``best_route_tw`` / ``route_tw``, the time-window variants of eq. 6)::

    T_c - t_tx >= t_accum + t_gj + t_gj-c ,   j = 1, ..., K            (6)

All costs come as one square matrix ``cost[i, j]`` (time from node i to node j; the paper
reads them off FMM gradients). It may be asymmetric; ``inf`` means unreachable; the
diagonal is never used (it is still validated: no NaN, no negative entry anywhere).

Choices the paper leaves open (or states loosely), made here:

* BF ("testing all the possible routes") is computed EXACTLY by Held-Karp dynamic
  programming over goal subsets, O(2^m m^2) time and O(2^m m) memory for m goals, instead
  of enumerating m! orders; same optimum. It is refused above ``max_nodes`` (default
  ``BF_MAX_NODES`` = 20) matrix nodes.
* Route shapes: ``end=None`` is an open path from ``start`` through every other node (no
  return); ``end=e`` fixes the last node; ``closed=True`` returns to ``start`` (that edge is
  counted, ``start`` is not repeated in the order). Every order starts with ``start``.
* Switch rule: BF when the number of goals (nodes other than start/end) is ``<= switch``,
  NN+2O otherwise, default 12 ("BF ... up to 12 goals"). The paper says "less than 12"
  for BF-TW; we use the same ``<= switch`` rule for both (configurable).
* NN: from ``start`` always go to the cheapest unvisited goal; ``end`` (if any) is appended.
  2-opt: first-improvement segment reversal, scanning (i, j) in lexicographic order, full
  passes until no move improves by more than 1e-12 * (1 + |length|). The gain of a reversal
  uses the true cost of the reversed segment (prefix sums of forward and backward edge
  costs), so asymmetric matrices are handled exactly. ``start`` and ``end`` stay fixed; a
  free end is modelled by a zero-cost dummy terminal (so reversing a suffix is a move); a
  closed tour by a copy of ``start`` as terminal (for asymmetric tours only the reversal of
  the segment not containing ``start`` is tried).
* Unreachable edges: BF works with ``inf`` directly and returns ``total = inf`` when no
  finite route exists. NN/2-opt replace ``inf`` by a finite penalty larger than any finite
  route, so they minimise the number of unreachable edges first.
* Determinism: no randomness; ties go to the lowest index. BF runs Held-Karp over
  suffixes (the forward DP on the transposed matrix) and rebuilds the order forwards, so
  it returns the lexicographically smallest optimal order (up to rounding of equal sums);
  NN takes the lowest-index nearest goal; 2-opt applies only strict improvements; BF-TW
  (a forward DP, eq. 6 caps prefixes) breaks remaining ties by the lowest subset bitmask,
  then the lowest last goal.
* Eq. (6), checked for EVERY goal of the route, in route order (the k-th goal j):
  ``t_accum`` = ``t_elapsed`` (time already spent in the cycle) + travel + gather time of the
  k-1 goals already visited; ``t_gj`` = travel to j PLUS ``gather_time`` of j (the data of
  j must be taken before leaving); ``t_gj-c`` = travel from j to the delivery node;
  ``t_tx`` = ``t_tx`` (transmission time per package) * (``held`` + k), i.e. the packages
  already held plus all collected up to and including j.
  ``gather_time`` is a scalar or one value per node (start/delivery entries ignored).
* BF-TW: exact argmax of the number of goals (eq. 1) over all subsets and orders whose
  every prefix satisfies eq. (6); ties by the lowest arrival time at the delivery node.
  Eq. (6) only caps the cost of a partial route per (subset, last goal), so a Held-Karp
  DP that discards infeasible states is exact even without the triangle inequality.
* NN+2O-TW: NN+2O route over ALL goals with the delivery node as fixed end; it is cut
  before the first goal violating eq. (6) (no further goals are added); the kept goals are
  re-optimised by 2-opt (start and delivery fixed) and the re-optimised order is kept only
  if it still satisfies eq. (6) at every prefix.
* TW results: the order is ``[start, *goals, delivery]``; ``goals`` may be empty (the route
  start -> delivery is returned even if it cannot meet T_c: the worker must still deliver
  what it holds). The total is the route duration: travel + gather times of the visited
  goals (``t_elapsed`` and transmission excluded).

Numba pays (2-core CPU, ``gatherzoo.bench.routing``): Held-Karp 12 goals 1.1 ms (a numpy
version vectorised over subset layers: 2.6 ms), 14 goals 5.7 ms; NN+2O 100 goals 0.15 ms
(numpy best-improvement 2-opt: ~3 ms). Kernels are cached on disk (``cache=True``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

Method = Literal["bf", "nn2opt"]
METHODS: tuple[Method, ...] = ("bf", "nn2opt")
BF_MAX_NODES = 20
DEFAULT_SWITCH = 12

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "BF_MAX_NODES",
    "DEFAULT_SWITCH",
    "METHODS",
    "Method",
    "best_route",
    "best_route_tw",
    "eq6_slack",
    "nearest_neighbour",
    "path_cost",
    "route",
    "route_tw",
    "two_opt",
]


# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def _held_karp(
    cgg: FloatArray,
    csg: FloatArray,
    cge: FloatArray,
    tw: bool,
    t_cycle: float,
    t_tx: float,
    held: int,
) -> IntArray:
    """Held-Karp over goal subsets; returns the goal sequence (local indices 0..m-1).

    Plain (``tw`` False): cheapest path start -> all goals -> end, with ``csg`` start->goal,
    ``cgg`` goal->goal and ``cge`` goal->end costs. TW: ``csg``/``cgg`` include t_elapsed and
    gather times, ``cge`` is goal->delivery; states violating eq. (6) are dropped and the
    result is the feasible state with most goals, then lowest arrival at the delivery node.
    """
    m = csg.shape[0]
    full = 1 << m
    dp = np.full((full, m), np.inf)
    par = np.full((full, m), -1, np.int8)
    pcs = np.zeros(full, np.int64)
    best_s, best_j, best_k, best_v = 0, -1, 0, np.inf
    for s in range(1, full):
        pcs[s] = pcs[s >> 1] + (s & 1)
        for j in range(m):
            if not (s >> j) & 1:
                continue
            prev = s ^ (1 << j)
            if prev == 0:
                val = csg[j]
            else:
                val = np.inf
                arg = -1
                for i in range(m):
                    if (prev >> i) & 1:
                        v = dp[prev, i] + cgg[i, j]
                        if arg < 0 or v < val:
                            val = v
                            arg = i
                par[s, j] = arg
            if tw:
                lhs = val + cge[j]
                rhs = t_cycle - t_tx * (held + pcs[s])
                if not (lhs <= rhs and lhs < np.inf):
                    continue
                if pcs[s] > best_k or (pcs[s] == best_k and lhs < best_v):
                    best_s, best_j, best_k, best_v = s, j, pcs[s], lhs
            dp[s, j] = val
    if not tw:
        best_s, best_j = full - 1, 0
        for j in range(m):
            v = dp[full - 1, j] + cge[j]
            if v < best_v:
                best_v, best_j = v, j
        best_k = m
    seq = np.empty(best_k, np.int64)
    s, j = best_s, best_j
    for pos in range(best_k - 1, -1, -1):
        seq[pos] = j
        i = par[s, j]
        s ^= 1 << j
        j = i
    return seq


@njit(cache=True)
def _nn_local(c: FloatArray) -> IntArray:
    """Nearest neighbour on a local matrix: 0 first, then 1..k-2 greedily, k-1 last."""
    k = c.shape[0]
    r = np.empty(k, np.int64)
    r[0] = 0
    r[k - 1] = k - 1
    used = np.zeros(k, np.bool_)
    cur = 0
    for pos in range(1, k - 1):
        arg = -1
        best = np.inf
        for t in range(1, k - 1):
            if not used[t] and (arg < 0 or c[cur, t] < best):
                arg = t
                best = c[cur, t]
        used[arg] = True
        r[pos] = arg
        cur = arg
    return r


@njit(cache=True)
def _prefix(c: FloatArray, r: IntArray, fw: FloatArray, bw: FloatArray) -> float:
    for t in range(r.shape[0] - 1):
        fw[t + 1] = fw[t] + c[r[t], r[t + 1]]
        bw[t + 1] = bw[t] + c[r[t + 1], r[t]]
    return 1e-12 * (1.0 + abs(fw[r.shape[0] - 1]))


@njit(cache=True)
def _two_opt_local(c: FloatArray, r: IntArray) -> IntArray:
    """First-improvement 2-opt in place on ``r`` (r[0] and r[-1] fixed); finite ``c``."""
    k = r.shape[0]
    fw = np.zeros(k)
    bw = np.zeros(k)
    improved = True
    while improved:
        improved = False
        tol = _prefix(c, r, fw, bw)
        for i in range(k - 3):
            for j in range(i + 2, k - 1):
                a, b, d, e = r[i], r[i + 1], r[j], r[j + 1]
                # edges (a,b),(d,e) -> (a,d),(b,e); inner segment b..d is traversed backwards
                delta = c[a, d] + c[b, e] - c[a, b] - c[d, e] + (bw[j] - bw[i + 1])
                delta -= fw[j] - fw[i + 1]
                if delta < -tol:
                    lo, hi = i + 1, j
                    while lo < hi:
                        r[lo], r[hi] = r[hi], r[lo]
                        lo += 1
                        hi -= 1
                    tol = _prefix(c, r, fw, bw)
                    improved = True
    return r


# --------------------------------------------------------------------------- validation


def _as_cost(cost: ArrayLike) -> FloatArray:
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


def _as_node(name: str, value: object, n: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer node index in [0, {n}), got {value!r}")
    if not 0 <= int(value) < n:
        raise ValueError(f"{name} must be a node index in [0, {n}), got {value}")
    return int(value)


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def _check_int(name: str, value: object, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _check_time(name: str, value: float, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if math.isnan(v) or v < 0 or (math.isinf(v) and not allow_inf):
        kind = "non-negative number" if allow_inf else "finite non-negative number"
        raise ValueError(f"{name} must be a {kind}, got {value!r}")
    return v


def _endpoints(c: FloatArray, start: int, end: int | None, closed: bool) -> tuple[int, int | None]:
    n = c.shape[0]
    start = _as_node("start", start, n)
    if end is not None:
        end = _as_node("end", end, n)
        if closed:
            raise ValueError("end must be None when closed=True (a closed tour ends at start)")
        if end == start and n > 1:
            raise ValueError(f"end must differ from start when n > 1, got start = end = {end}")
        if end == start:
            end = None
    return start, end


def _check_bf_size(n: int, max_nodes: int) -> None:
    max_nodes = _check_int("max_nodes", max_nodes, 1)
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


def _local(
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


def _goals(n: int, start: int, end: int | None) -> IntArray:
    keep = np.ones(n, dtype=bool)
    keep[start] = False
    if end is not None:
        keep[end] = False
    return np.flatnonzero(keep).astype(np.int64)


def _solve(
    c: FloatArray, method: Method, start: int, end: int | None, closed: bool, max_nodes: int
) -> list[int]:
    n = c.shape[0]
    goals = _goals(n, start, end)
    tail = [] if end is None else [end]
    if goals.size == 0:
        return [start, *tail]
    if method == "bf":
        _check_bf_size(n, max_nodes)
        if end is not None:
            cge = c[goals, end]
        elif closed:
            cge = c[goals, start]
        else:
            cge = np.zeros(goals.size)
        # DP over suffixes = forward DP on the transposed matrix from the terminal; rebuilt
        # forwards it takes the lowest-index optimal successor at every step.
        cgg_t = np.ascontiguousarray(c[np.ix_(goals, goals)].T)
        seq = _held_karp(cgg_t, cge.copy(), c[start, goals].copy(), False, 0.0, 0.0, 0)
        return [start, *goals[seq[::-1]].tolist(), *tail]
    loc, nodes = _local(c, start, goals, end, closed)
    r = _two_opt_local(loc, _nn_local(loc))
    return nodes[r[: nodes.size]].tolist()


# --------------------------------------------------------------------------- public API


def nearest_neighbour(
    cost: ArrayLike, start: int = 0, end: int | None = None, closed: bool = False
) -> tuple[list[int], float]:
    """Plain nearest-neighbour route (the NN+2O initialisation); returns (order, total)."""
    c = _as_cost(cost)
    start, end = _endpoints(c, start, end, closed)
    goals = _goals(c.shape[0], start, end)
    if goals.size == 0:
        order = [start] if end is None else [start, end]
    else:
        loc, nodes = _local(c, start, goals, end, closed)
        order = nodes[_nn_local(loc)[: nodes.size]].tolist()
    return order, path_cost(c, order, closed)


def two_opt(
    cost: ArrayLike, order: Sequence[int], fixed_end: bool = True, closed: bool = False
) -> tuple[list[int], float]:
    """2-opt improvement of a given route (first node fixed; last fixed if ``fixed_end``).

    ``order`` must be a permutation of all nodes of ``cost``. Never returns a worse route.
    """
    c = _as_cost(cost)
    n = c.shape[0]
    o = np.asarray(order, dtype=np.int64)
    if o.shape != (n,) or not np.array_equal(np.sort(o), np.arange(n)):
        raise ValueError(f"order must be a permutation of the {n} nodes of cost, got {order!r}")
    end = int(o[-1]) if fixed_end and not closed and n > 1 else None
    loc, nodes = _local(c, int(o[0]), o[1:-1] if end is not None else o[1:], end, closed)
    r = _two_opt_local(loc, np.arange(loc.shape[0], dtype=np.int64))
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
    _check_method(method)
    c = _as_cost(cost)
    start, end = _endpoints(c, start, end, closed)
    order = _solve(c, method, start, end, bool(closed), max_nodes)
    return order, path_cost(c, order, closed)


def route(
    cost: ArrayLike,
    start: int,
    end: int | None = None,
    switch: int = DEFAULT_SWITCH,
    closed: bool = False,
) -> tuple[list[int], float]:
    """The paper's rule: BF when #goals (nodes other than start/end) <= ``switch``, else NN+2O."""
    c = _as_cost(cost)
    switch = _check_int("switch", switch, 0)
    start, end = _endpoints(c, start, end, closed)
    m = _goals(c.shape[0], start, end).size
    return best_route(c, "bf" if m <= switch else "nn2opt", start, end, closed)


def _gather(gather_time: float | ArrayLike, n: int) -> FloatArray:
    try:
        g = np.broadcast_to(np.asarray(gather_time, dtype=np.float64), (n,)).copy()
    except (TypeError, ValueError):
        g = np.full(n, np.nan)
    if not (np.isfinite(g).all() and (g >= 0).all()):
        msg = f"a finite non-negative scalar or {n} per-node values, got {gather_time!r}"
        raise ValueError(f"gather_time must be {msg}")
    return g


def _tw_args(
    cost: ArrayLike,
    start: int,
    collector: int,
    t_cycle: float,
    t_tx: float,
    gather_time: float | ArrayLike,
    held: int,
    t_elapsed: float,
) -> tuple[FloatArray, int, int, float, float, FloatArray, int, float]:
    c = _as_cost(cost)
    n = c.shape[0]
    start = _as_node("start", start, n)
    collector = _as_node("collector", collector, n)
    if collector == start:
        raise ValueError(f"collector must differ from start, got both = {start}")
    try:
        tc = float(t_cycle)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"t_cycle must be a number, got {t_cycle!r}") from exc
    if math.isnan(tc):
        raise ValueError("t_cycle must not be NaN")
    tx, te = _check_time("t_tx", t_tx), _check_time("t_elapsed", t_elapsed)
    return c, start, collector, tc, tx, _gather(gather_time, n), _check_int("held", held, 0), te


def _eq6(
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


def eq6_slack(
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
    c, _, _, tc, tx, g, h, te = _tw_args(
        cost, order[0], order[-1], t_cycle, t_tx, gather_time, held, t_elapsed
    )
    return _eq6(c, list(order), tc, tx, g, h, te)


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
    _check_method(method)
    c, start, col, tc, tx, g, held, te = _tw_args(
        cost, start, collector, t_cycle, t_tx, gather_time, held, t_elapsed
    )
    goals = _goals(c.shape[0], start, col)
    order = [start, col]
    if goals.size and method == "bf":
        _check_bf_size(c.shape[0], max_nodes)
        cgg = np.ascontiguousarray(c[np.ix_(goals, goals)] + g[goals][None, :])
        csg = te + (c[start, goals] + g[goals])
        seq = _held_karp(cgg, csg, c[goals, col].copy(), True, tc, tx, held)
        order = [start, *goals[seq].tolist(), col]
    elif goals.size:
        full = _solve(c, "nn2opt", start, col, False, max_nodes)
        k = _feasible_prefix(_eq6(c, full, tc, tx, g, held, te))
        order = [*full[: k + 1], col]
        if k >= 2:
            sub = np.asarray(order[1:-1], dtype=np.int64)
            loc, nodes = _local(c, start, sub, col, False)
            r = _two_opt_local(loc, np.arange(loc.shape[0], dtype=np.int64))
            better = nodes[r].tolist()
            if _feasible_prefix(_eq6(c, better, tc, tx, g, held, te)) == k:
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
    c = _as_cost(cost)
    switch = _check_int("switch", switch, 0)
    method: Method = "bf" if c.shape[0] - 2 <= switch else "nn2opt"
    return best_route_tw(
        c, start, collector, t_cycle, t_tx, gather_time, method, held=held, t_elapsed=t_elapsed
    )
