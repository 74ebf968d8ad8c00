"""Scenario segmentation (Sect. 4): BAP (4.1), PAP (4.2, Alg. 1) and RAP (4.3, Alg. 1-2).

Every method returns a :class:`Segmentation` of the mission space (the free region
4-connected to the OC) into exactly ``n`` (= N_w) segments: a label for every mission cell
(``-1`` elsewhere), one centroid per segment, the areas and the segment graph. Every segment
is 4-connected (the FMM stencil is 4-neighbour; see
:func:`gatherzoo.planner.regions.enforce_connectivity`).

**BAP** (Sect. 4.1). ``D_OC`` is the FMM field from the OC; ``A_opt = A / N_w`` cells. Each
round takes as origin the unclassified cell closest to the OC by ``D_OC`` and expands a
wavefront from it over the *unclassified* cells (FMM on the 4-connected unclassified
component holding the origin) until ``ceil(A_opt)`` cells are covered (the whole component
when it is smaller). When at least ``A_opt / 2`` cells were covered and fewer than ``N_w``
segments exist, they form a new segment; otherwise they join the adjacent segment of least
area. Choices the paper leaves open:

* "Expanding A_opt cells" = the ``ceil(A_opt)`` cells of smallest travel time from the
  origin (ties: row-major order); the threshold is ``A_opt / 2`` (``bap_threshold = 0.5`` of
  :class:`~gatherzoo.planner.options.PlannerOptions`).
* Adjacency for the merge is 4-neighbour contact; ties between equal smallest areas go to
  the lower segment index. A piece touching no segment at all (only possible in the first
  round) starts a segment.
* Halving (when fewer than ``N_w`` segments remain): the largest segment (ties: lower index)
  is split by a wavefront inside it from its cell farthest from its own BAP origin (an end
  of its geodesic diameter) covering half its cells; the covered half becomes a new segment
  (the next index). Pieces of the other half cut off from its largest 4-connected part join
  the new half, so both halves stay connected.
* BAP's "centroid" (the vertex of the segment graph, the start of the working tour of Sect.
  5.1) is the segment cell nearest to the segment's mean cell position.

**PAP / RAP** (Alg. 1): centroids initialised at successive maxima of ``D_o`` (the obstacle
field, :func:`gatherzoo.grid.fmm.obstacle_distance` of the mission mask), then
:func:`gatherzoo.planner.iterative_partition.it_part` on the plain grid (PAP, F = 1) or on the
speed map ``F = D_o / max D_o`` (RAP, :func:`gatherzoo.grid.fmm.speed_map`); the step rule,
iteration bound and cycle test are those of ``it_part`` with the options' ``segment_steps``.
BAP's ``iterations`` counts its wavefront rounds and it is always ``converged``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy import ndimage

from gatherzoo.grid import fmm
from gatherzoo.planner.iterative_partition import Steps, initialize_centroids, it_part
from gatherzoo.planner.options import DEFAULT_OPTIONS, PlannerOptions
from gatherzoo.planner.regions import (
    FOUR,
    adjacency,
    areas_of,
    crop_box,
    enforce_connectivity,
    snapped_centroids,
)
from gatherzoo.utils.checks import integer, one_of

__all__ = ["PARTITIONS", "Partition", "Segmentation", "bap", "pap", "rap", "segment"]

Partition = Literal["BAP", "PAP", "RAP"]
PARTITIONS: tuple[Partition, ...] = ("BAP", "PAP", "RAP")


@dataclass(frozen=True, eq=False)
class Segmentation:
    """A partition of the mission space into ``n`` 4-connected segments (Sect. 4)."""

    method: Partition
    labels: np.ndarray
    """``[row, col]`` int64: segment ``0..n-1`` on every mission cell, ``-1`` elsewhere."""
    centroids: np.ndarray
    """``(n, 2)`` int64 cells; ``centroids[i]`` lies in segment ``i``."""
    converged: bool
    """For PAP/RAP: ``it_part`` stopped on repeated positions (not on its bound)."""
    iterations: int
    """FMM passes of ``it_part`` (PAP/RAP) or wavefront rounds (BAP)."""
    areas: np.ndarray = field(init=False)
    """``(n,)`` cells per segment."""
    adjacency: np.ndarray = field(init=False)
    """``(n, n)`` bool segment graph (4-neighbour contact)."""

    def __post_init__(self) -> None:
        n = len(self.centroids)
        object.__setattr__(self, "areas", areas_of(self.labels, n))
        object.__setattr__(self, "adjacency", adjacency(self.labels, n))

    @property
    def n(self) -> int:
        return len(self.centroids)

    @property
    def edges(self) -> list[tuple[int, int]]:
        """The graph's edges ``(i, j)`` with ``i < j``."""
        i, j = np.nonzero(np.triu(self.adjacency, 1))
        return [(int(a), int(b)) for a, b in zip(i, j)]

    @property
    def area_spread(self) -> float:
        """``max(area) / min(area)``."""
        return float(self.areas.max() / max(int(self.areas.min()), 1))

    def segment_of(self, cell: tuple[int, int]) -> int:
        return int(self.labels[int(cell[0]), int(cell[1])])


def _check_n(free: np.ndarray, n: int) -> int:
    n = integer("segmentation: n (the number of workers N_w)", n, low=1)
    cells = int(free.sum())
    if n > cells:
        raise ValueError(f"segmentation: n = {n} segments exceed the {cells} mission cells")
    return int(n)


def _ball(region: np.ndarray, origin: tuple[int, int], count: int) -> np.ndarray:
    """The ``count`` cells of ``region`` nearest to ``origin`` by FMM (row-major ties)."""
    total = int(region.sum())
    if count >= total:
        whole: np.ndarray = region.copy()
        return whole
    box = crop_box(region, pad=0)
    sub = region[box]
    o = (origin[0] - box[0].start, origin[1] - box[1].start)
    # A narrow band first (4x the radius of a disc of `count` cells), the full march if the
    # band holds fewer than `count` cells: same cells, cheaper for the early, large regions.
    band = 4.0 * math.sqrt(count / math.pi) + 2.0
    t = fmm.travel_time(sub, [o], narrow=band)
    if int(np.isfinite(t).sum()) < count:
        t = fmm.travel_time(sub, [o])
    flat = t.ravel()
    finite = np.flatnonzero(np.isfinite(flat))
    if len(finite) >= count:  # the same cells as a stable sort of the whole box, cheaper
        order = finite[np.argsort(flat[finite], kind="stable")[:count]]
    else:
        order = np.argsort(flat, kind="stable")[:count]
    pick = np.zeros(sub.size, dtype=bool)
    pick[order] = True
    out = np.zeros(region.shape, dtype=bool)
    out[box] = pick.reshape(sub.shape) & sub
    return out


def _halve(labels: np.ndarray, seg: int, new: int, origin: tuple[int, int]) -> None:
    """Split segment ``seg`` in place into ``seg`` and ``new`` (see the module docstring)."""
    mask = labels == seg
    box = crop_box(mask, pad=0)
    sub = mask[box]
    o: tuple[int, int] = (origin[0] - box[0].start, origin[1] - box[1].start)
    if not sub[o]:
        r, c = (int(v) for v in np.argwhere(sub)[0])
        o = (r, c)
    t = fmm.travel_time(sub, [o])
    t_fin = np.where(np.isfinite(t), t, -1.0)
    far = np.unravel_index(int(np.argmax(t_fin)), sub.shape)
    half = _ball(sub, (int(far[0]), int(far[1])), int(sub.sum()) // 2)
    rest = sub & ~half
    comp, k = ndimage.label(rest, structure=FOUR)
    if k > 1:
        keep = int(np.argmax(np.bincount(comp.ravel())[1:]) + 1)
        half |= (comp > 0) & (comp != keep)
    view = labels[box]
    view[half] = new


def bap(
    free: np.ndarray,
    oc: tuple[int, int],
    n: int,
    options: PlannerOptions = DEFAULT_OPTIONS,
    d_oc: np.ndarray | None = None,
) -> Segmentation:
    """Balanced Area Partition (Sect. 4.1) of ``free`` into ``n`` segments from the OC.

    ``d_oc``: the FMM field from the OC over ``free`` (computed when None).
    """
    free = np.asarray(free, dtype=bool)
    n = _check_n(free, n)
    d = fmm.travel_time(free, [oc]) if d_oc is None else np.asarray(d_oc, dtype=np.float64)
    region = free & np.isfinite(d)
    a_opt = region.sum() / n
    count = math.ceil(a_opt)
    labels = np.full(free.shape, -1, dtype=np.int64)
    areas: list[int] = []
    origins: list[tuple[int, int]] = []
    rounds = 0
    key = np.where(region, d, np.inf)
    while True:
        todo = region & (labels < 0)
        if not todo.any():
            break
        rounds += 1
        origin_flat = int(np.argmin(np.where(todo, key, np.inf)))
        origin = divmod(origin_flat, free.shape[1])
        comp, _ = ndimage.label(todo, structure=FOUR)
        component = comp == comp[origin]
        cells = _ball(component, origin, count)
        size = int(cells.sum())
        touching = _touching(labels, cells)
        if len(areas) < n and (size >= options.bap_threshold * a_opt or touching.size == 0):
            labels[cells] = len(areas)
            areas.append(size)
            origins.append(origin)
        else:
            # Not reachable with touching empty once a segment exists (the origin's
            # upwind 4-neighbour is classified); fall back to the smallest segment.
            pool = touching if touching.size else np.arange(len(areas))
            target = int(pool[np.argmin(np.asarray(areas)[pool])])
            labels[cells] = target
            areas[target] += size
    while len(areas) < n:
        seg = int(np.argmax(areas))
        _halve(labels, seg, len(areas), origins[seg])
        areas = areas_of(labels, len(areas) + 1).tolist()
        origins.append(origins[seg])
    labels = enforce_connectivity(labels, n)
    cents = snapped_centroids(labels, n)
    return Segmentation("BAP", labels, cents, True, rounds)


def _touching(labels: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Sorted labels >= 0 of the 4-neighbours of ``cells``."""
    box = crop_box(cells, pad=1)
    sub = cells[box]
    grown = sub.copy()  # the 4-neighbour dilation, in the box around the cells
    grown[1:, :] |= sub[:-1, :]
    grown[:-1, :] |= sub[1:, :]
    grown[:, 1:] |= sub[:, :-1]
    grown[:, :-1] |= sub[:, 1:]
    lab = labels[box][grown & ~sub]
    return np.unique(lab[lab >= 0])


def _alg1(method: Partition, free: np.ndarray, n: int, steps: Steps) -> Segmentation:
    free = np.asarray(free, dtype=bool)
    n = _check_n(free, n)
    d_o = fmm.obstacle_distance(free)
    cents = initialize_centroids(free, n, d_o)
    speed = fmm.speed_map(free, d_o) if method == "RAP" else None
    res = it_part(free, cents, speed, steps)
    labels = np.where(free, res.labels, -1)
    if (labels[free] < 0).any():
        raise ValueError(f"{method}: the free mask is not 4-connected (use the mission space)")
    labels = enforce_connectivity(labels, n, res.centroids)
    return Segmentation(method, labels, res.centroids, res.converged, res.iterations)


def pap(free: np.ndarray, n: int, options: PlannerOptions = DEFAULT_OPTIONS) -> Segmentation:
    """Polygonal Area Partition (Sect. 4.2, Alg. 1 with ``costmap`` = the plain grid)."""
    return _alg1("PAP", free, n, options.segment_steps)


def rap(free: np.ndarray, n: int, options: PlannerOptions = DEFAULT_OPTIONS) -> Segmentation:
    """Room-like Area Partition (Sect. 4.3, Alg. 1 with ``costmap`` = ``D_o``)."""
    return _alg1("RAP", free, n, options.segment_steps)


def segment(
    method: Partition,
    free: np.ndarray,
    n: int,
    options: PlannerOptions = DEFAULT_OPTIONS,
    *,
    oc: tuple[int, int] | None = None,
    d_oc: np.ndarray | None = None,
) -> Segmentation:
    """``segment(grid, N_w)`` of Alg. 3 l.6 by ``method`` (``"BAP"`` needs ``oc``)."""
    one_of("segment method", method, PARTITIONS)
    if method == "BAP":
        if oc is None:
            raise ValueError("segment: method 'BAP' needs oc (the operation centre's cell)")
        return bap(free, oc, n, options, d_oc)
    return _alg1(method, free, n, options.segment_steps)
