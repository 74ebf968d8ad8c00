"""The Fast Marching toolkit (paper Sect. 3.2, eq. 4: ``|grad D(x)| F = 1``), on scikit-fmm.

Every planner step (segmentation, collector paths, worker routing) and the environment's
travel-time features stand on these functions. Conventions:

* Grids are boolean ``free[row, col]`` arrays; cells are ``(row, col)`` integer pairs.
* :func:`travel_time` returns the geodesic distance **from the source cell's centre**, in
  cells (``speed`` None) or seconds (``speed`` = F of eq. 4, a scalar or an array in cells/s).
  scikit-fmm puts the zero contour half a cell from the source centre; we add that half cell
  (``0.5 / F(source)``) back and set the source itself to 0. Obstacles and unreachable cells
  are ``inf`` (scikit-fmm returns them masked with data 0, which would look like a source).
  Second-order marching (``order=2``) throughout: on an empty grid its mean error against the
  exact Euclidean distance is about +0.15 cells, against +1.0 for first order.
* The stencil is 4-neighbour: the front never passes between two obstacle cells that touch
  only at a corner, and a region joined to the rest only through such a corner is unreachable.
* :func:`partition` labels every cell with the source whose front reaches it first, from one
  multi-source pass plus steepest-descent parent pointers (pointer jumping), not one pass per
  source. At exact ties the label is one of the tied sources.
* :func:`obstacle_distance` is the paper's obstacle field ``D_o`` (Fig. 2c). The shortest path
  from a free cell to its nearest obstacle is always a straight segment, so the geodesic FMM
  field equals the exact Euclidean distance transform; we compute it exactly with
  ``scipy.ndimage.distance_transform_edt`` (distance to the nearest obstacle cell centre, the
  grid border counting as obstacle). :func:`speed_map` is ``F = D_o / max(D_o)`` (used by RAP).
* :func:`descend` is discrete 8-neighbour steepest descent (largest drop per unit length) on a
  travel-time field: strictly decreasing, so it always ends, and on an FMM field it ends at a
  source. Diagonal steps between two blocked corner cells are never taken. ``smooth=True``
  applies line-of-sight string pulling.
* :func:`line_of_sight` traverses every cell the segment between two cell centres touches
  (exact integer arithmetic, so a->b equals b->a). Passing exactly through a grid corner is
  blocked only when both cells beside the corner are obstacles.
* scikit-fmm holds the GIL: parallelise over processes, not threads.
"""

from __future__ import annotations

import numba
import numpy as np
import skfmm
from scipy import ndimage

__all__ = [
    "MOVES",
    "MOVE_LENGTHS",
    "descend",
    "line_of_sight",
    "line_of_sight_many",
    "obstacle_distance",
    "partition",
    "path_length",
    "speed_map",
    "travel_time",
]

#: The 8 moves (d_row, d_col), in the order of the env's actions 1..8 (N, NE, E, SE, S, SW, W, NW).
MOVES = np.array(
    [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)], dtype=np.int64
)
MOVE_LENGTHS = np.hypot(MOVES[:, 0], MOVES[:, 1])


def _as_sources(free: np.ndarray, sources: object) -> np.ndarray:
    src = np.asarray(sources, dtype=np.int64)
    if src.ndim == 1:
        src = src.reshape(1, -1)
    if src.ndim != 2 or src.shape[1] != 2 or src.shape[0] == 0:
        raise ValueError(f"sources: expected a (row, col) pair or an (n, 2) array, got {sources!r}")
    rows, cols = free.shape
    for r, c in src:
        if not (0 <= r < rows and 0 <= c < cols):
            raise ValueError(f"source cell {(int(r), int(c))} is outside the {rows}x{cols} grid")
        if not free[r, c]:
            raise ValueError(f"source cell {(int(r), int(c))} is on an obstacle")
    return src


def _check_walled_in(free: np.ndarray, src: np.ndarray) -> None:
    rows, cols = free.shape
    for r, c in src:
        if not any(
            0 <= r + dr < rows and 0 <= c + dc < cols and free[r + dr, c + dc]
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
        ):
            raise ValueError(
                f"source cell {(int(r), int(c))} is walled in: none of its 4 neighbours is free"
            )


def _speed_array(free: np.ndarray, speed: float | np.ndarray | None) -> np.ndarray | None:
    if speed is None:
        return None
    if np.isscalar(speed):
        s = float(speed)  # type: ignore[arg-type]
        if not s > 0:
            raise ValueError(f"speed: expected a positive number, got {speed!r}")
        return np.full(free.shape, s)
    arr = np.asarray(speed, dtype=np.float64)
    if arr.shape != free.shape:
        raise ValueError(f"speed: expected shape {free.shape}, got {arr.shape}")
    if np.any(arr[free] <= 0) or not np.all(np.isfinite(arr[free])):
        raise ValueError("speed: must be finite and > 0 on every free cell")
    return arr


def travel_time(
    free: np.ndarray,
    sources: object,
    speed: float | np.ndarray | None = None,
    *,
    narrow: float = 0.0,
) -> np.ndarray:
    """Geodesic distance (cells) or time (s, when ``speed`` is given) to the nearest source.

    ``narrow`` > 0 stops the march at that distance (in the field's units); cells beyond it are
    ``inf``. Raises ``ValueError`` naming the cell for a source outside the grid, on an
    obstacle, or walled in.
    """
    free = np.asarray(free, dtype=bool)
    src = _as_sources(free, sources)
    spd = _speed_array(free, speed)
    phi = np.ones(free.shape)
    phi[src[:, 0], src[:, 1]] = -1.0
    masked = np.ma.MaskedArray(phi, mask=~free)
    try:
        if spd is None:
            out = skfmm.distance(masked, order=2, narrow=narrow)
        else:
            out = skfmm.travel_time(masked, spd, order=2, narrow=narrow)
    except ValueError as exc:
        _check_walled_in(free, src)
        raise ValueError(f"travel_time: scikit-fmm failed for sources {src.tolist()}: {exc}") from exc
    t = np.ma.filled(np.ma.masked_array(out), np.inf).astype(np.float64, copy=False)
    if narrow > 0:
        # scikit-fmm leaves cells beyond the band at +-narrow; mark them unreached.
        t[np.abs(t) >= narrow] = np.inf
    half = 0.5 if spd is None else 0.5 / spd[src[:, 0], src[:, 1]].min()
    t = t + half
    t[src[:, 0], src[:, 1]] = 0.0
    t[~free] = np.inf
    return t


@numba.njit(cache=True)
def _parents(t: np.ndarray, moves: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    rows, cols = t.shape
    parent = np.arange(rows * cols)
    for r in range(rows):
        for c in range(cols):
            tc = t[r, c]
            if not np.isfinite(tc):
                parent[r * cols + c] = -1
                continue
            best = 0.0
            arg = r * cols + c
            for k in range(8):
                nr = r + moves[k, 0]
                nc = c + moves[k, 1]
                if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                    continue
                tn = t[nr, nc]
                if not np.isfinite(tn) or tn >= tc:
                    continue
                if k % 2 == 1 and not (np.isfinite(t[nr, c]) or np.isfinite(t[r, nc])):
                    continue
                drop = (tc - tn) / lengths[k]
                if drop > best:
                    best = drop
                    arg = nr * cols + nc
            parent[r * cols + c] = arg
    return parent


def partition(
    free: np.ndarray, sources: object, speed: float | np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(labels, times)``: for each cell the index of the source reached first (one pass).

    ``labels`` is int64 with ``-1`` on obstacles and unreachable cells; ``times`` is
    :func:`travel_time` from all sources at once.
    """
    free = np.asarray(free, dtype=bool)
    src = _as_sources(free, sources)
    times = travel_time(free, src, speed)
    parent = _parents(times, MOVES, MOVE_LENGTHS)
    # Pointer jumping: log2(path length) rounds of parent = parent[parent].
    valid = parent >= 0
    p = np.where(valid, parent, np.arange(parent.size))
    while True:
        q = p[p]
        if np.array_equal(q, p):
            break
        p = q
    flat_src = src[:, 0] * free.shape[1] + src[:, 1]
    root_label = np.full(parent.size, -1, dtype=np.int64)
    # A later duplicate source keeps the first index.
    root_label[flat_src[::-1]] = np.arange(len(src))[::-1]
    labels = np.where(valid, root_label[p], -1)
    # Cells whose descent stalled on a plateau (rare numerical ties) take the label of
    # their lowest labelled neighbour.
    stalled = valid & (labels < 0)
    if stalled.any():
        lab = labels.reshape(free.shape)
        for _ in range(free.size):
            todo = np.argwhere(stalled.reshape(free.shape))
            if len(todo) == 0:
                break
            for r, c in todo:
                best, arg = np.inf, -1
                for dr, dc in MOVES:
                    nr, nc = r + dr, c + dc
                    inside = 0 <= nr < free.shape[0] and 0 <= nc < free.shape[1]
                    if inside and lab[nr, nc] >= 0 and times[nr, nc] < best:
                        best, arg = times[nr, nc], lab[nr, nc]
                if arg >= 0:
                    lab[r, c] = arg
            new_stalled = valid & (labels < 0)
            if np.array_equal(new_stalled, stalled):
                break
            stalled = new_stalled
    return labels.reshape(free.shape), times


def obstacle_distance(free: np.ndarray) -> np.ndarray:
    """The obstacle field ``D_o`` (paper Fig. 2c): distance (cells) to the nearest obstacle.

    The grid border counts as an obstacle; obstacles themselves are 0.
    """
    free = np.asarray(free, dtype=bool)
    padded = np.pad(free, 1, constant_values=False)
    return ndimage.distance_transform_edt(padded)[1:-1, 1:-1]


def speed_map(free: np.ndarray, d_o: np.ndarray | None = None) -> np.ndarray:
    """RAP's speed map ``F = D_o / max(D_o)``: fast in open areas, slow near walls and doors."""
    d = obstacle_distance(free) if d_o is None else np.asarray(d_o, dtype=np.float64)
    top = float(d.max())
    if top <= 0:
        raise ValueError("speed_map: the grid has no free cell")
    return d / top


@numba.njit(cache=True)
def _descend(t: np.ndarray, r: int, c: int, moves: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    rows, cols = t.shape
    out = np.empty((rows * cols, 2), dtype=np.int64)
    n = 0
    out[n, 0] = r
    out[n, 1] = c
    n += 1
    while True:
        tc = t[r, c]
        if tc <= 0.0:
            break
        best = 0.0
        br = -1
        bc = -1
        for k in range(8):
            nr = r + moves[k, 0]
            nc = c + moves[k, 1]
            if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                continue
            tn = t[nr, nc]
            if not np.isfinite(tn) or tn >= tc:
                continue
            if k % 2 == 1 and not (np.isfinite(t[nr, c]) or np.isfinite(t[r, nc])):
                continue
            drop = (tc - tn) / lengths[k]
            if drop > best:
                best = drop
                br = nr
                bc = nc
        if br < 0:
            break
        r = br
        c = bc
        out[n, 0] = r
        out[n, 1] = c
        n += 1
    return out[:n]


def descend(
    times: np.ndarray,
    start: tuple[int, int],
    *,
    free: np.ndarray | None = None,
    smooth: bool = False,
) -> np.ndarray:
    """The path of cells from ``start`` down ``times`` to a source (a cell with time 0).

    Returns an ``(k, 2)`` int array from ``start`` to the source. ``smooth`` keeps only the
    cells needed for line-of-sight hops (string pulling), on ``free`` (default: finite times).
    Raises ``ValueError`` when ``start`` is outside the grid or unreachable, or when the descent
    stalls before a source.
    """
    t = np.asarray(times, dtype=np.float64)
    r, c = int(start[0]), int(start[1])
    if not (0 <= r < t.shape[0] and 0 <= c < t.shape[1]):
        raise ValueError(f"descend: start {(r, c)} is outside the {t.shape[0]}x{t.shape[1]} grid")
    if not np.isfinite(t[r, c]):
        raise ValueError(f"descend: start {(r, c)} is an obstacle or unreachable")
    path = _descend(t, r, c, MOVES, MOVE_LENGTHS)
    end = path[-1]
    if t[end[0], end[1]] > 0:
        raise ValueError(f"descend: stalled at {tuple(end.tolist())} before reaching a source")
    if smooth and len(path) > 2:
        grid = np.isfinite(t) if free is None else np.asarray(free, dtype=bool)
        path = _string_pull(grid, path)
    return path


@numba.njit(cache=True)
def _string_pull(free: np.ndarray, path: np.ndarray) -> np.ndarray:
    out = np.empty_like(path)
    n = 0
    i = 0
    out[n] = path[0]
    n += 1
    last = len(path) - 1
    while i < last:
        j = last
        while j > i + 1 and not _los(free, path[i, 0], path[i, 1], path[j, 0], path[j, 1]):
            j -= 1
        out[n] = path[j]
        n += 1
        i = j
    return out[:n]


def path_length(path: np.ndarray) -> float:
    """Euclidean length of a polyline of cells, in cells."""
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


@numba.njit(cache=True)
def _los(free: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> bool:
    rows, cols = free.shape
    if r0 < 0 or r0 >= rows or c0 < 0 or c0 >= cols or r1 < 0 or r1 >= rows:
        return False
    if c1 < 0 or c1 >= cols or not free[r0, c0] or not free[r1, c1]:
        return False
    dr = abs(r1 - r0)
    dc = abs(c1 - c0)
    sr = 1 if r1 > r0 else -1
    sc = 1 if c1 > c0 else -1
    r = r0
    c = c0
    # Next row boundary at t = (1 + 2k) / (2 dr), next column boundary at (1 + 2j) / (2 dc):
    # compare (1 + 2k) * dc with (1 + 2j) * dr in integers.
    k = 0
    j = 0
    while r != r1 or c != c1:
        a = (1 + 2 * k) * dc  # row crossing time, scaled by 2 dr dc
        b = (1 + 2 * j) * dr  # column crossing time
        if dr == 0:
            a = b + 1
        if dc == 0:
            b = a + 1
        if a < b:
            r += sr
            k += 1
        elif b < a:
            c += sc
            j += 1
        else:
            if not free[r + sr, c] and not free[r, c + sc]:
                return False
            r += sr
            c += sc
            k += 1
            j += 1
        if not free[r, c]:
            return False
    return True


def line_of_sight(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True when the segment between the centres of cells ``a`` and ``b`` crosses no obstacle."""
    f = np.asarray(free, dtype=bool)
    return bool(_los(f, int(a[0]), int(a[1]), int(b[0]), int(b[1])))


@numba.njit(cache=True)
def _los_many(free: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(len(a), dtype=np.bool_)
    for i in range(len(a)):
        out[i] = _los(free, a[i, 0], a[i, 1], b[i, 0], b[i, 1])
    return out


def line_of_sight_many(free: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched :func:`line_of_sight` over pairs ``a[i]``, ``b[i]`` (``(k, 2)`` int arrays)."""
    aa = np.ascontiguousarray(np.asarray(a, dtype=np.int64).reshape(-1, 2))
    bb = np.ascontiguousarray(np.asarray(b, dtype=np.int64).reshape(-1, 2))
    if aa.shape != bb.shape:
        raise ValueError(f"line_of_sight_many: a {aa.shape} and b {bb.shape} differ in shape")
    return _los_many(np.ascontiguousarray(free, dtype=np.bool_), aa, bb)
