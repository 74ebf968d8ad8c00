"""Working-time estimate of every worker segment (Sect. 5.1, Alg. 3 l.7 ``estim_work_time``).

Goals are assumed uniform over the mission space, so segment ``i`` of area ``A_si`` expects
``M_si = M * A_si / A`` of the ``M`` requests. The planner places that many pseudo-goals in
the segment with PAP (Alg. 1-2 run on the segment alone, so they are spread evenly and
respect the obstacles) and routes a worker from the segment centroid over them with NN+2O
(Sect. 6.1, :func:`gatherzoo.planner.routing.best_route` with ``method="nn2opt"``). The
working time is ``T_work,i = t(tour) + k_i * t_gather``.

Choices the paper leaves open:

* ``M_si`` is real; the number of pseudo-goals ``k_i`` is an integer apportionment of ``M``
  by area (largest remainders, ties to the lower segment index), so ``sum(k_i) = M`` and
  ``|k_i - M_si| < 1``. A segment with ``k_i = 0`` has ``T_work = 0``; ``k_i`` is capped at
  the segment's cell count.
* The "tour from the centroid" is an **open** route: centroid -> pseudo-goals, ending at the
  last goal (the trip to the delivery point and back is added in Sect. 5.3, see
  :mod:`gatherzoo.planner.collectors`).
* Travel costs between the centroid and the pseudo-goals are FMM travel times computed
  inside the segment (the worker's working area) on the segment's bounding box: one FMM per
  pseudo-goal (the centroid's row is read from the goals' fields), and the matrix is made
  symmetric with the smaller of the two directions (second-order FMM is not exactly
  symmetric). Times are cells / ``speed``.
* Pseudo-goals are placed by ``it_part`` from ``initialize_centroids`` on the segment alone
  (plain grid, as PAP), with the options' ``goal_steps`` (the step decay ``goal_decay``,
  default :data:`~gatherzoo.planner.iterative_partition.GOAL_DECAY`).
* A segment's pseudo-goals and route depend only on its cells (its bounding-box crop), its
  centroid, ``k_i`` and the step options, and segmentations for different ``N_w`` often
  share whole segments (on ``paper-d``, halls behind narrow corridors: a third of the
  segments of Alg. 3's table repeat). So each process keeps the routes it computed in
  :data:`ROUTES` (:data:`ROUTE_CACHE_SIZE` entries, a few hundred bytes each), keyed by a
  digest of those inputs; a repeated segment costs a hash instead of ``k_i + 5`` FMMs, and
  gives the same route bit for bit.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from gatherzoo.grid import fmm
from gatherzoo.planner.iterative_partition import Steps, initialize_centroids, it_part
from gatherzoo.planner.options import DEFAULT_OPTIONS, PlannerOptions
from gatherzoo.planner.regions import crop_box
from gatherzoo.planner.routing import best_route
from gatherzoo.planner.segmentation import Segmentation
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.caching import LRUCache

__all__ = ["ROUTES", "ROUTE_CACHE_SIZE", "WorkEstimate", "apportion", "estimate_work"]

#: Segment routes kept per process (more than one Alg. 3 table's segments: 465 on paper-a).
ROUTE_CACHE_SIZE = 2048
ROUTES: LRUCache[bytes, tuple[np.ndarray, float]] = LRUCache(ROUTE_CACHE_SIZE, "segment routes")
"""Per segment crop, centroid, ``k_i`` and step options: its pseudo-goals (crop cells, in
visiting order) and route length (cells)."""


@dataclass(frozen=True, eq=False)
class WorkEstimate:
    """Per-segment working time (Sect. 5.1); arrays are indexed by segment."""

    share: np.ndarray
    """``M_si = M * A_si / A`` (float)."""
    goals: np.ndarray
    """``k_i``: pseudo-goals placed (int, sums to ``M``)."""
    pseudo_goals: list[np.ndarray]
    """Per segment, ``(k_i, 2)`` cells in visiting order."""
    travel: np.ndarray
    """Seconds of the NN+2O route centroid -> pseudo-goals."""
    t_work: np.ndarray
    """``T_work,i = travel_i + k_i * t_gather`` (s)."""


def apportion(total: int, weights: np.ndarray) -> np.ndarray:
    """Largest-remainder apportionment of ``total`` by ``weights`` (ties: lower index)."""
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or w.size == 0 or (w < 0).any() or w.sum() <= 0:
        raise ValueError(f"apportion: weights must be non-negative with a positive sum, got {w}")
    quota = total * w / w.sum()
    base: np.ndarray = np.floor(quota).astype(np.int64)
    left = int(total - base.sum())
    order = np.lexsort((np.arange(w.size), -(quota - base)))
    base[order[:left]] += 1
    return base


def _segment_route(
    mask: np.ndarray, centroid: tuple[int, int], k: int, steps: Steps
) -> tuple[np.ndarray, float]:
    """Pseudo-goals of one segment (visiting order, cells) and the route length (cells)."""
    box = crop_box(mask, pad=0)
    sub = np.ascontiguousarray(mask[box])
    off = np.array([box[0].start, box[1].start], dtype=np.int64)
    area = int(sub.sum())
    k = min(k, area)
    if k == 0:
        return np.zeros((0, 2), dtype=np.int64), 0.0
    if area == 1:
        goals = np.argwhere(sub)
        return goals + off, 0.0
    start = np.asarray(centroid, dtype=np.int64) - off
    digest = hashlib.blake2b(np.packbits(sub).tobytes(), digest_size=20)
    digest.update(repr((sub.shape, start.tolist(), k, steps)).encode())
    key = digest.digest()
    cached = ROUTES.get(key)
    if cached is None:
        cached = _place_and_route(sub, start, k, steps)
        cached[0].setflags(write=False)
        ROUTES.put(key, cached)
    goals, length = cached
    return goals + off, length


def _place_and_route(
    sub: np.ndarray, start: np.ndarray, k: int, steps: Steps
) -> tuple[np.ndarray, float]:
    """:func:`_segment_route` on the crop ``sub`` from crop cell ``start`` (``k >= 1``)."""
    init = initialize_centroids(sub, k)
    goals = it_part(sub, init, None, steps).centroids
    nodes = np.vstack([start, goals])
    # One FMM per pseudo-goal; the centroid's row follows by symmetry of travel times.
    cost = np.zeros((len(nodes), len(nodes)))
    for a, p in enumerate(goals, start=1):
        t = fmm.travel_time(sub, [(int(p[0]), int(p[1]))])
        cost[a] = t[nodes[:, 0], nodes[:, 1]]
    cost[0] = cost[:, 0]
    cost = np.minimum(cost, cost.T)  # symmetrise the FMM's small asymmetry
    order, total = best_route(cost, "nn2opt", start=0)
    visit = np.asarray(order[1:], dtype=np.int64) - 1
    return goals[visit], float(total)


def estimate_work(
    scenario: Scenario, seg: Segmentation, options: PlannerOptions = DEFAULT_OPTIONS
) -> WorkEstimate:
    """``estim_work_time(S_w)`` of Alg. 3 l.7 for every segment of ``seg`` (Sect. 5.1), for the
    scenario's ``n_goals``, ``speed`` and ``t_gather``."""
    n_goals = scenario.n_goals
    areas = seg.areas.astype(np.float64)
    share = n_goals * areas / areas.sum()
    goals = apportion(int(n_goals), areas) if n_goals > 0 else np.zeros(seg.n, np.int64)
    placed: list[np.ndarray] = []
    travel = np.zeros(seg.n)
    steps = options.goal_steps
    for i in range(seg.n):
        mask = seg.labels == i
        cells, length = _segment_route(mask, tuple(seg.centroids[i]), int(goals[i]), steps)
        placed.append(cells)
        travel[i] = length / scenario.speed
    goals = np.array([len(p) for p in placed], dtype=np.int64)
    t_work = travel + goals * float(scenario.t_gather)
    return WorkEstimate(share, goals, placed, travel, t_work)
