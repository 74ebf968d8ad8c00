"""Helpers shared by the planner tests: the maps to segment and the segmentation invariants.

``planner_maps()`` lists every map of ``maps/`` and of ``../shared/maps`` (when present) as
``(name, path, factor)``; real maps are downsampled so that their largest free region has at
most about ``MAX_CELLS`` cells. ``mission_of(path, factor)`` returns the mission mask and an
OC: the cell of largest obstacle distance in the largest 4-connected free region.
"""

from __future__ import annotations

import functools
import math
import warnings
from pathlib import Path

import numpy as np
from scipy import ndimage

from gatherzoo.grid import fmm
from gatherzoo.grid.maps import MAPS_DIR, load_map, mission_space
from gatherzoo.planner.segmentation import Segmentation

SHARED_MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"
MAX_CELLS = 20_000
FOUR = ndimage.generate_binary_structure(2, 1)


def planner_maps() -> list[tuple[str, Path, int]]:
    out = [(p.stem, p, 1) for p in sorted(MAPS_DIR.glob("*.map"))]
    if SHARED_MAPS.is_dir():
        for y in sorted(SHARED_MAPS.glob("*.yaml")):
            free = load_map(y).free
            largest = int(mission_space(free)[0].sum())
            factor = max(1, math.ceil(math.sqrt(largest / MAX_CELLS)))
            out.append((f"shared/{y.stem}", y, factor))
    return out


@functools.cache
def mission_of(path: Path, factor: int) -> tuple[np.ndarray, tuple[int, int]]:
    """The largest 4-connected free region of the (downsampled) map and an OC inside it."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a closed passage: we keep the largest
        grid = load_map(path).downsample(factor)
    mask, _ = mission_space(grid.free)
    d = fmm.obstacle_distance(mask)
    oc = tuple(int(v) for v in np.unravel_index(int(np.argmax(d)), d.shape))
    mask.setflags(write=False)
    return mask, oc  # type: ignore[return-value]


def check_segmentation(seg: Segmentation, free: np.ndarray, n: int) -> None:
    """Every mission cell in exactly one of n segments, each 4-connected and non-empty."""
    labels = seg.labels
    assert labels.shape == free.shape
    assert labels.dtype == np.int64
    assert (labels[free] >= 0).all(), "a mission cell has no segment"
    assert (labels[~free] == -1).all(), "a cell off the mission space has a segment"
    assert set(np.unique(labels[free]).tolist()) == set(range(n))
    assert seg.n == n and seg.centroids.shape == (n, 2)
    assert int(seg.areas.sum()) == int(free.sum())
    for i in range(n):
        r, c = seg.centroids[i]
        assert labels[r, c] == i, f"centroid {i} lies outside its segment"
        _, k = ndimage.label(labels == i, structure=FOUR)
        assert k == 1, f"segment {i} has {k} 4-connected pieces"
    # The adjacency graph is symmetric, without loops, and matches 4-neighbour contact.
    adj = seg.adjacency
    assert (adj == adj.T).all() and not adj.diagonal().any()
    a = np.concatenate([labels[:-1].ravel(), labels[:, :-1].ravel()])
    b = np.concatenate([labels[1:].ravel(), labels[:, 1:].ravel()])
    touch = (a >= 0) & (b >= 0) & (a != b)
    expected = np.zeros_like(adj)
    expected[a[touch], b[touch]] = True
    expected[b[touch], a[touch]] = True
    assert (adj == expected).all()
