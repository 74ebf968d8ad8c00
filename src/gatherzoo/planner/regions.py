"""Label-map utilities shared by the segmentation and the collector steps (Sect. 4, 5.3).

A *label map* is an int64 array ``labels[row, col]`` with a segment index ``0..n-1`` on every
mission cell and ``-1`` elsewhere. Everything here is plain numpy/scipy on such maps:

* :func:`crop_box` -- the bounding box of a mask (FMM on a crop is much cheaper than on the
  whole map when a segment is small).
* :func:`adjacency` -- the segment graph of Sect. 5.3 (Fig. 4b): two segments are adjacent
  when a cell of one is a 4-neighbour of a cell of the other (the FMM stencil is
  4-neighbour, so 8-neighbour contact does not let a wavefront through).
* :func:`frontier` -- the frontier cells of Fig. 4b (blue points): mission cells with a
  4-neighbour in another segment.
* :func:`enforce_connectivity` -- makes every segment 4-connected. A multi-source FMM
  partition labels cells by 8-neighbour steepest descent, so a segment can touch itself only
  at a corner; and BAP's halving can cut a piece off. Each segment keeps its 4-connected
  component holding its *anchor* cell (its centroid), or its largest component when no
  anchor is given; the other cells are re-labelled by growing the kept components
  breadth-first over the 4-neighbour grid (ties: N, E, S, W neighbour order). Every kept
  component keeps its cells, so no segment disappears.
* :func:`farthest_per_label` -- ``x_pf`` of Alg. 2 l.3: the cell of largest finite field value
  in each segment (ties: the first cell in row-major order).
* :func:`graph_levels` -- breadth-first levels of the segment graph from one vertex.
"""

from __future__ import annotations

from collections import deque

import numba
import numpy as np
from scipy import ndimage

__all__ = [
    "adjacency",
    "areas_of",
    "crop_box",
    "enforce_connectivity",
    "farthest_per_label",
    "frontier",
    "graph_levels",
    "snapped_centroids",
]

FOUR = ndimage.generate_binary_structure(2, 1)


def crop_box(mask: np.ndarray, pad: int = 1) -> tuple[slice, slice]:
    """Row and column slices of the bounding box of ``mask``, grown by ``pad`` cells."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        raise ValueError("crop_box: the mask has no True cell")
    r0, r1 = max(int(rows[0]) - pad, 0), min(int(rows[-1]) + pad + 1, mask.shape[0])
    c0, c1 = max(int(cols[0]) - pad, 0), min(int(cols[-1]) + pad + 1, mask.shape[1])
    return slice(r0, r1), slice(c0, c1)


def areas_of(labels: np.ndarray, n: int) -> np.ndarray:
    """Cells per segment, ``(n,)`` int64."""
    lab = labels[labels >= 0]
    return np.bincount(lab, minlength=n)[:n].astype(np.int64)


def _pairs(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Label pairs (a, b) of all 4-neighbour cell pairs with different labels, both >= 0."""
    a = np.concatenate([labels[:-1, :].ravel(), labels[:, :-1].ravel()])
    b = np.concatenate([labels[1:, :].ravel(), labels[:, 1:].ravel()])
    keep = (a >= 0) & (b >= 0) & (a != b)
    return a[keep], b[keep]


def adjacency(labels: np.ndarray, n: int) -> np.ndarray:
    """The segment graph: ``(n, n)`` symmetric bool matrix, True where segments touch."""
    a, b = _pairs(labels)
    adj = np.zeros((n, n), dtype=bool)
    adj[a, b] = True
    adj[b, a] = True
    return adj


def frontier(labels: np.ndarray) -> np.ndarray:
    """Bool mask of labelled cells with a 4-neighbour labelled differently (and >= 0)."""
    out = np.zeros(labels.shape, dtype=bool)
    lab = labels
    diff_v = (lab[:-1, :] != lab[1:, :]) & (lab[:-1, :] >= 0) & (lab[1:, :] >= 0)
    diff_h = (lab[:, :-1] != lab[:, 1:]) & (lab[:, :-1] >= 0) & (lab[:, 1:] >= 0)
    out[:-1, :] |= diff_v
    out[1:, :] |= diff_v
    out[:, :-1] |= diff_h
    out[:, 1:] |= diff_h
    return out


def enforce_connectivity(
    labels: np.ndarray, n: int, anchors: np.ndarray | None = None
) -> np.ndarray:
    """A copy of ``labels`` in which every segment ``0..n-1`` is 4-connected.

    ``anchors`` (``(n, 2)`` cells) names the component each segment keeps; see the module
    docstring for the rule. Cells labelled ``-1`` stay ``-1``.
    """
    out = np.array(labels, dtype=np.int64, copy=True)
    pending = np.zeros(out.shape, dtype=bool)
    objects = ndimage.find_objects(out + 1)  # objects[i] is the box of segment i
    for i in range(n):
        if i >= len(objects) or objects[i] is None:
            continue
        box = objects[i]
        mask = out[box] == i
        comp, k = ndimage.label(mask, structure=FOUR)
        if k <= 1:
            continue
        keep = 0
        if anchors is not None:
            r, c = int(anchors[i][0]) - box[0].start, int(anchors[i][1]) - box[1].start
            if 0 <= r < mask.shape[0] and 0 <= c < mask.shape[1]:
                keep = int(comp[r, c])
        if keep == 0:
            keep = int(np.argmax(np.bincount(comp.ravel())[1:]) + 1)
        stray = (comp > 0) & (comp != keep)
        pending[box] |= stray
    if not pending.any():
        return out
    out[pending] = -2
    rows, cols = out.shape
    # Breadth-first growth of the kept components into the stray cells, one ring per round.
    while True:
        todo = np.argwhere(out == -2)
        if todo.size == 0:
            break
        changed = False
        new = out.copy()
        for dr, dc in ((-1, 0), (0, 1), (1, 0), (0, -1)):
            nr, nc = todo[:, 0] + dr, todo[:, 1] + dc
            ok = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
            sel = np.flatnonzero(ok)
            lab = out[nr[sel], nc[sel]]
            tr, tc = todo[sel, 0], todo[sel, 1]
            take = (lab >= 0) & (new[tr, tc] == -2)
            new[tr[take], tc[take]] = lab[take]
            changed |= bool(take.any())
        out = new
        if not changed:  # stray cells cut off from every kept component: drop them
            out[out == -2] = -1
            break
    return out


@numba.njit(cache=True)
def _farthest(times: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    rows, cols = times.shape
    best = np.full(n, -1.0)
    out = np.full((n, 2), -1, dtype=np.int64)
    for r in range(rows):
        for c in range(cols):
            lab = labels[r, c]
            if lab < 0 or lab >= n:
                continue
            t = times[r, c]
            if np.isfinite(t) and t > best[lab]:
                best[lab] = t
                out[lab, 0] = r
                out[lab, 1] = c
    return out


def farthest_per_label(times: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    """``(n, 2)`` int64: per segment the cell with the largest finite ``times`` value.

    Ties go to the first cell in row-major order; a segment without a finite cell gets
    ``(-1, -1)``.
    """
    t = np.ascontiguousarray(times, dtype=np.float64)
    lab = np.ascontiguousarray(labels, dtype=np.int64)
    return _farthest(t, lab, int(n))


def snapped_centroids(labels: np.ndarray, n: int) -> np.ndarray:
    """Per segment, the cell of the segment nearest (Euclidean) to its mean cell position."""
    out = np.zeros((n, 2), dtype=np.int64)
    objects = ndimage.find_objects(labels + 1)
    for i in range(n):
        if i >= len(objects) or objects[i] is None:
            raise ValueError(f"snapped_centroids: segment {i} has no cell")
        box = objects[i]
        cells = np.argwhere(labels[box] == i)
        mean = cells.mean(axis=0)
        j = int(np.argmin(((cells - mean) ** 2).sum(axis=1)))
        out[i] = cells[j] + (box[0].start, box[1].start)
    return out


def graph_levels(adj: np.ndarray, root: int) -> np.ndarray:
    """Breadth-first level of every vertex from ``root`` (``-1`` where unreachable)."""
    n = adj.shape[0]
    level = np.full(n, -1, dtype=np.int64)
    level[root] = 0
    queue = deque([root])
    while queue:
        v = queue.popleft()
        for w in np.flatnonzero(adj[v]):
            if level[w] < 0:
                level[w] = level[v] + 1
                queue.append(int(w))
    return level
