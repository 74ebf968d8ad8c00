"""Centroid initialisation (Alg. 1 l.2) and the iterative partition ``it_part`` (Alg. 2).

Both PAP and RAP (Sect. 4.2-4.3), the pseudo-goal placement of the working-time estimate
(Sect. 5.1) and the collector segments of Sect. 5.3 run these two functions; only the free
mask and the costmap (the speed map F of eq. 4) differ.

:func:`initialize_centroids` -- Alg. 1 l.2: the centroids are successive maxima of the
obstacle field ``D_o``; after each pick every cell within Euclidean distance ``D_o(max)`` of
it (a disc of that radius, "the radius equal to the maximum") is removed from the
candidates. Choices the paper leaves open: ties go to the first cell in row-major order;
when the discs have removed every candidate before ``n`` centroids exist (small maps, many
segments) the remaining centroids are chosen by farthest-point sampling (the free cell of
largest Euclidean distance to the centroids already chosen).

:func:`it_part` -- Alg. 2. Each iteration runs one multi-source FMM from the centroids over
the costmap (l.2, :func:`gatherzoo.grid.fmm.partition`), takes in every segment the cell of
largest travel time ``x_pf`` (l.3), descends the field from ``x_pf`` back to the centroid
(l.4; the descent stays inside the segment) and moves the centroid along that path toward
``x_pf`` (l.5). Choices:

* How far a centroid moves per iteration (:class:`Steps`: ``step``, ``eta``, ``decay``).
  ``"geometric"`` (default): at iteration ``k`` (0-based) it moves ``round(eta * decay**k *
  L)`` path cells, ``L`` the length of its descent path in cells (``eta`` = :data:`ETA` =
  0.5; ``decay`` :data:`SEGMENT_DECAY` = 0.6 for the segmentation, :data:`GOAL_DECAY` =
  :data:`COLLECTOR_DECAY` = 0.4 for the pseudo-goals and the collector segments, see
  :class:`gatherzoo.planner.options.PlannerOptions`). Early iterations make large moves,
  later ones ever smaller, so the positions repeat after about ten FMM passes on the 220 x
  300 paper-a map (20 segments: 10 passes, largest segment radius 81 cells; ``decay =
  0.7``: 13 passes, 76 cells). A faster decay (0.5 / 0.3 / 0.3)
  makes Alg. 3 about 0.88 as long but its plans execute worse: on paper-a the collector's
  turning point of BAP N_c = 1 moves and the expert delivers 253 packages instead of 290
  (``docs/planner.md``). ``"unit"``: one path cell per iteration (the most literal reading);
  on paper-a it takes 150-200 passes to cycle (period 2) for a largest radius of 76-80 cells.
* Termination (``repeated_positions`` of l.1): the joint centroid positions are hashed after
  every move; stop as soon as a position vector repeats (a fixed point is a cycle of length
  1), or after ``max_iter`` iterations (:data:`MAX_ITER` = 50). The result reports
  ``converged``, ``iterations`` and the ``cycle`` length. The returned labels are those of
  the last FMM pass, i.e. of the returned centroids (a consistent pair), not of the
  repeated position.
* The FMM runs on the bounding box of the free mask (cheaper for small regions); cells of
  the box outside the mask are obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import ndimage

from gatherzoo.grid import fmm
from gatherzoo.planner.regions import crop_box, farthest_per_label
from gatherzoo.utils.checks import integer, number, one_of

__all__ = [
    "COLLECTOR_DECAY",
    "ETA",
    "GOAL_DECAY",
    "MAX_ITER",
    "SEGMENT_DECAY",
    "STEP_RULES",
    "ItPartResult",
    "StepRule",
    "Steps",
    "initialize_centroids",
    "it_part",
]

StepRule = Literal["geometric", "unit"]
STEP_RULES: tuple[StepRule, ...] = ("geometric", "unit")

ETA = 0.5
"""The geometric rule's first move, a fraction of the descent path."""
MAX_ITER = 50
"""The bound on ``it_part`` iterations."""
#: The geometric rule's decay for each use of ``it_part``: the planner's defaults
#: (:class:`gatherzoo.planner.options.PlannerOptions`; the module docstring says why).
SEGMENT_DECAY = 0.6
"""PAP and RAP (Sect. 4.2-4.3)."""
GOAL_DECAY = 0.4
"""The pseudo-goals of the working-time estimate (Sect. 5.1)."""
COLLECTOR_DECAY = 0.4
"""The collector segments (Sect. 5.3)."""


@dataclass(frozen=True)
class Steps:
    """How one use of ``it_part`` moves its centroids and when it stops (module docstring)."""

    step: StepRule = "geometric"
    """The step rule: ``"geometric"`` or ``"unit"`` (one path cell per iteration)."""
    eta: float = ETA
    """The geometric rule's first move, a fraction of the descent path, in (0, 1]."""
    decay: float = SEGMENT_DECAY
    """The geometric rule's decay per iteration, in (0, 1]: move ``k`` is ``eta decay**k`` of
    the path."""
    max_iter: int = MAX_ITER
    """The bound on the iterations (FMM passes), at least 1."""

    def __post_init__(self) -> None:
        one_of("Steps.step", self.step, STEP_RULES)
        for name in ("eta", "decay"):
            v = number(f"Steps.{name}", getattr(self, name), positive=True, high=1)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "max_iter", integer("Steps.max_iter", self.max_iter, low=1))


@dataclass(frozen=True)
class ItPartResult:
    """The outcome of Alg. 2: the partition ``S`` and the centroids ``x_c``."""

    labels: np.ndarray
    """Segment index per cell (int64), ``-1`` outside the free mask or unreachable."""
    times: np.ndarray
    """The last multi-source field ``D_c`` (inf outside)."""
    centroids: np.ndarray
    """``(n, 2)`` int64 cells, one per segment, ``centroids[i]`` inside segment ``i``."""
    converged: bool
    """True when a position vector repeated before ``max_iter``."""
    iterations: int
    """FMM passes run."""
    cycle: int
    """Length of the detected cycle (1: fixed point; 0: not converged)."""


def initialize_centroids(free: np.ndarray, n: int, d_o: np.ndarray | None = None) -> np.ndarray:
    """Alg. 1 l.2: ``n`` centroids at successive maxima of ``D_o`` (see the module docstring)."""
    free = np.asarray(free, dtype=bool)
    n = integer("initialize_centroids: n", n, low=1)
    n_free = int(free.sum())
    if n > n_free:
        raise ValueError(f"initialize_centroids: n = {n} exceeds the {n_free} free cells")
    d = fmm.obstacle_distance(free) if d_o is None else np.asarray(d_o, dtype=np.float64)
    cand = np.where(free, d, 0.0)
    rows, cols = free.shape
    out: list[tuple[int, int]] = []
    chosen = np.zeros(free.shape, dtype=bool)
    while len(out) < n:
        if cand.max() > 0:
            r, c = divmod(int(np.argmax(cand)), cols)
            rad = float(d[r, c])
            r0, r1 = max(0, int(r - rad) - 1), min(rows, int(r + rad) + 2)
            c0, c1 = max(0, int(c - rad) - 1), min(cols, int(c + rad) + 2)
            rr, cc = np.ogrid[r0:r1, c0:c1]
            cand[r0:r1, c0:c1][(rr - r) ** 2 + (cc - c) ** 2 <= rad * rad] = 0.0
        else:
            far = ndimage.distance_transform_edt(~chosen)
            far[~free | chosen] = -1.0
            r, c = divmod(int(np.argmax(far)), cols)
        out.append((r, c))
        chosen[r, c] = True
        cand[r, c] = 0.0
    return np.array(out, dtype=np.int64)


def _step(steps: Steps, k: int, length: int) -> int:
    if steps.step == "unit":
        return 1 if length >= 1 else 0
    return round(steps.eta * steps.decay**k * length)


def it_part(
    free: np.ndarray,
    centroids: np.ndarray,
    speed: float | np.ndarray | None = None,
    steps: Steps = Steps(),
) -> ItPartResult:
    """Alg. 2 on ``free`` from ``centroids`` with costmap ``speed`` (None: the plain grid).

    Returns the partition, the moved centroids and whether the positions repeated (see the
    module docstring for the step rule and the termination test).
    """
    free = np.asarray(free, dtype=bool)
    cents = np.array(centroids, dtype=np.int64).reshape(-1, 2)
    n = len(cents)
    if n == 0:
        raise ValueError("it_part: centroids must hold at least one (row, col) cell")
    if len({(int(r), int(c)) for r, c in cents}) != n:
        raise ValueError(f"it_part: centroids must be distinct cells, got {cents.tolist()}")
    box = crop_box(free, pad=0)
    sub = free[box]
    off = np.array([box[0].start, box[1].start], dtype=np.int64)
    spd = speed
    if speed is not None and not np.isscalar(speed):
        # scikit-fmm misreads a non-contiguous speed array (a crop view): copy it.
        spd = np.ascontiguousarray(np.asarray(speed, dtype=np.float64)[box])
    c = cents - off
    seen = {c.tobytes(): 0}
    converged, cycle, iterations = False, 0, 0
    labels = times = None
    for k in range(steps.max_iter):
        labels, times = fmm.partition(sub, c, spd)
        iterations = k + 1
        far = farthest_per_label(times, labels, n)
        new = c.copy()
        for i in range(n):
            if far[i][0] < 0 or labels[far[i][0], far[i][1]] != i:
                continue  # empty or unreachable segment: the centroid stays
            try:
                path = fmm.descend(times, (int(far[i][0]), int(far[i][1])))
            except ValueError:
                continue
            length = len(path) - 1
            s = min(_step(steps, k, length), length)
            new[i] = path[length - s]
        key = new.tobytes()
        if key in seen:
            converged, cycle = True, k + 1 - seen[key]
            break
        seen[key] = k + 1
        c = new
    assert labels is not None and times is not None
    full_labels = np.full(free.shape, -1, dtype=np.int64)
    full_times = np.full(free.shape, np.inf)
    full_labels[box] = labels
    full_times[box] = times
    return ItPartResult(full_labels, full_times, c + off, converged, iterations, cycle)
