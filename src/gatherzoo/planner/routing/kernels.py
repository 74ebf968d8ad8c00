"""Numba kernels of the worker routing of Sect. 6.1: Held-Karp, nearest neighbour, 2-opt.

These are the inner loops behind :mod:`gatherzoo.planner.routing.routes` (BF, NN+2O) and
:mod:`gatherzoo.planner.routing.time_windows` (BF-TW, NN+2O-TW, eq. 6). They take plain
contiguous float64 matrices, validate nothing (the callers do) and draw no random numbers;
ties go to the lowest index.

* :func:`held_karp` -- BF ("testing all the possible routes") computed exactly by dynamic
  programming over goal subsets, O(2^m m^2) time and O(2^m m) memory for m goals. With
  ``time_window`` it drops every state whose partial route violates eq. (6) and returns the
  feasible state with the most goals, then the lowest arrival at the delivery node (ties by
  the lowest subset bitmask, then the lowest last goal).
* :func:`nearest_neighbour_order` -- NN on a local matrix whose first and last rows are the
  fixed start and terminal.
* :func:`two_opt_in_place` -- first-improvement segment reversal with the true cost of the
  reversed segment (prefix sums of forward and backward edge costs, :func:`edge_prefix_sums`),
  so asymmetric matrices are handled exactly; a move must improve by more than
  ``1e-12 * (1 + |length|)``.

Numba pays (2-core CPU, ``gatherzoo.bench.routing``): Held-Karp 12 goals 1.1 ms (a numpy
version vectorised over subset layers: 2.6 ms), 14 goals 5.7 ms; NN+2O 100 goals 0.15 ms
(numpy best-improvement 2-opt: ~3 ms). Kernels are cached on disk (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "FloatArray",
    "IntArray",
    "edge_prefix_sums",
    "held_karp",
    "nearest_neighbour_order",
    "two_opt_in_place",
]


@njit(cache=True)
def held_karp(
    goal_goal: FloatArray,
    start_goal: FloatArray,
    goal_end: FloatArray,
    time_window: bool,
    deadline: float,
    per_package: float,
    held: int,
) -> IntArray:
    """Held-Karp over goal subsets; returns the goal sequence (local indices 0..m-1).

    Plain (``time_window`` False): the cheapest path start -> all goals -> end, with
    ``start_goal``, ``goal_goal`` and ``goal_end`` costs. Time window: ``start_goal`` and
    ``goal_goal`` include ``t_elapsed`` and the gather times, ``goal_end`` is goal -> delivery;
    states violating eq. (6) (``t_accum + t_gj + t_gj-c <= deadline - per_package (held +
    k)``, the :class:`~gatherzoo.planner.routing.time_windows.TimeWindow` terms) are dropped
    and the result is the feasible state with the most goals, then the lowest arrival at the
    delivery node.
    """
    m = start_goal.shape[0]
    full = 1 << m
    cost = np.full((full, m), np.inf)
    parent = np.full((full, m), -1, np.int8)
    size = np.zeros(full, np.int64)
    best_set, best_last, best_size, best_arrival = 0, -1, 0, np.inf
    for subset in range(1, full):
        size[subset] = size[subset >> 1] + (subset & 1)
        for j in range(m):
            if not (subset >> j) & 1:
                continue
            prev = subset ^ (1 << j)
            if prev == 0:
                val = start_goal[j]
            else:
                val = np.inf
                arg = -1
                for i in range(m):
                    if (prev >> i) & 1:
                        v = cost[prev, i] + goal_goal[i, j]
                        if arg < 0 or v < val:
                            val = v
                            arg = i
                parent[subset, j] = arg
            if time_window:
                arrival = val + goal_end[j]
                latest = deadline - per_package * (held + size[subset])
                if not (arrival <= latest and arrival < np.inf):
                    continue
                if size[subset] > best_size or (
                    size[subset] == best_size and arrival < best_arrival
                ):
                    best_set, best_last = subset, j
                    best_size, best_arrival = size[subset], arrival
            cost[subset, j] = val
    if not time_window:
        best_set, best_last = full - 1, 0
        for j in range(m):
            v = cost[full - 1, j] + goal_end[j]
            if v < best_arrival:
                best_arrival, best_last = v, j
        best_size = m
    seq = np.empty(best_size, np.int64)
    subset, j = best_set, best_last
    for pos in range(best_size - 1, -1, -1):
        seq[pos] = j
        i = parent[subset, j]
        subset ^= 1 << j
        j = i
    return seq


@njit(cache=True)
def nearest_neighbour_order(c: FloatArray) -> IntArray:
    """Nearest neighbour on a local matrix: 0 first, then 1..k-2 greedily, k-1 last."""
    k = c.shape[0]
    order = np.empty(k, np.int64)
    order[0] = 0
    order[k - 1] = k - 1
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
        order[pos] = arg
        cur = arg
    return order


@njit(cache=True)
def edge_prefix_sums(
    c: FloatArray, order: IntArray, forward: FloatArray, backward: FloatArray
) -> float:
    """Fill the prefix sums of ``order``'s edges both ways; return the improvement tolerance."""
    for t in range(order.shape[0] - 1):
        forward[t + 1] = forward[t] + c[order[t], order[t + 1]]
        backward[t + 1] = backward[t] + c[order[t + 1], order[t]]
    tol: float = 1e-12 * (1.0 + abs(forward[order.shape[0] - 1]))
    return tol


@njit(cache=True)
def two_opt_in_place(c: FloatArray, order: IntArray) -> IntArray:
    """First-improvement 2-opt in place on ``order`` (first and last fixed); finite ``c``."""
    k = order.shape[0]
    forward = np.zeros(k)
    backward = np.zeros(k)
    improved = True
    while improved:
        improved = False
        tol = edge_prefix_sums(c, order, forward, backward)
        for i in range(k - 3):
            for j in range(i + 2, k - 1):
                a, b, d, e = order[i], order[i + 1], order[j], order[j + 1]
                # edges (a,b),(d,e) -> (a,d),(b,e); inner segment b..d is traversed backwards
                delta = c[a, d] + c[b, e] - c[a, b] - c[d, e] + (backward[j] - backward[i + 1])
                delta -= forward[j] - forward[i + 1]
                if delta < -tol:
                    lo, hi = i + 1, j
                    while lo < hi:
                        order[lo], order[hi] = order[hi], order[lo]
                        lo += 1
                        hi -= 1
                    tol = edge_prefix_sums(c, order, forward, backward)
                    improved = True
    return order
