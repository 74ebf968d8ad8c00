"""The Fast Marching toolkit (paper Sect. 3.2, eq. 4: ``|grad D(x)| F = 1``), on scikit-fmm.

The planner and the env's travel-time features stand on it. Conventions and open choices:

* Grids are boolean ``free[row, col]`` arrays (a :class:`~gatherzoo.grid.maps.GridMap` is accepted
  too); cells are ``(row, col)`` integer pairs.
* :func:`travel_time` returns the geodesic distance **from the source cell's centre**, in
  cells (``speed`` None) or seconds (``speed`` = F of eq. 4, a scalar or an array in cells/s).
  The level set handed to scikit-fmm is 0 on the source cells and +1 elsewhere, so its zero
  contour is the source centres themselves: no half-cell offset to correct, the same for any
  speed map, and distances along a grid axis are exact integers. Obstacles and unreachable
  cells are ``inf`` (scikit-fmm returns them masked with data 0, which would look like a
  source). Second-order marching (``order=2``) throughout: on an empty grid its error against
  the exact Euclidean distance lies in [0, +0.33] cells (mean about +0.2; first order: +1.0).
* The stencil is 4-neighbour: the front never passes between two obstacle cells that touch
  only at a corner, and a region joined to the rest only through such a corner is unreachable.
* :func:`partition` labels every cell with the source whose front reaches it first, from one
  multi-source pass plus steepest-descent parent pointers (each chain walked once), not one
  pass per source: the segment frontiers are where the wavefronts collide (Sect. 3.2). Where two
  sources are within the scheme's accuracy of each other (under about 0.6 cells apart in
  single-source time) the label may differ from the argmin over single-source runs.
* :func:`obstacle_distance` is the paper's obstacle field ``D_o`` (Fig. 2c). The shortest path
  from a free cell to its nearest obstacle is always a straight segment, so the geodesic FMM
  field equals the exact Euclidean distance transform; we compute it exactly with
  ``scipy.ndimage.distance_transform_edt`` (distance to the nearest obstacle cell centre, the
  grid border counting as obstacle). :func:`speed_map` is ``F = D_o / max(D_o)`` (used by RAP).
* :func:`descend` is discrete 8-neighbour steepest descent (largest drop per unit length) on a
  travel-time field: strictly decreasing, so it always ends, and on an FMM field it ends at a
  source. A diagonal step between two blocked corner cells is never taken (one blocked corner
  is allowed, as in :func:`gatherzoo.grid.links.line_of_sight`). ``smooth=True`` applies
  line-of-sight string pulling; :func:`descent_actions` tabulates the rule as the env's move
  per cell.
* Line of sight and the link rule (Sect. 3.1) live in :mod:`gatherzoo.grid.links`; the
  rounding tolerance :data:`~gatherzoo.grid.arrays.EPS` in :mod:`gatherzoo.grid.arrays`.
* A source outside the grid, on an obstacle, or walled in (none of its 4 neighbours free, so
  the 4-neighbour front cannot leave it) raises ``ValueError`` naming the cell.
* scikit-fmm holds the GIL: parallelise over processes, not threads.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np
import numpy.typing as npt
import skfmm
from scipy import ndimage

from gatherzoo.grid.arrays import BoolArray, Cell, FloatArray, Int8Array, IntArray, as_free
from gatherzoo.grid.links import string_pull
from gatherzoo.utils.checks import number

if TYPE_CHECKING:
    from gatherzoo.grid.maps import GridMap

__all__ = [
    "MOVES",
    "MOVE_LENGTHS",
    "descend",
    "descent_actions",
    "descent_lengths",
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
MOVES.setflags(write=False)
MOVE_LENGTHS.setflags(write=False)

_FOUR = ((-1, 0), (1, 0), (0, -1), (0, 1))


def _as_sources(free: BoolArray, sources: npt.ArrayLike) -> IntArray:
    raw = np.asarray(sources)
    if raw.size == 0 or raw.dtype.kind not in "iuf" or raw.ndim not in (1, 2):
        raise ValueError(f"sources: expected a (row, col) pair or an (n, 2) array, got {sources!r}")
    src = raw.reshape(1, -1) if raw.ndim == 1 else raw
    if src.shape[1] != 2:
        raise ValueError(f"sources: expected a (row, col) pair or an (n, 2) array, got {sources!r}")
    if raw.dtype.kind == "f" and not np.all(np.isfinite(src) & (src == np.round(src))):
        raise ValueError(f"sources: cells must be integer (row, col) pairs, got {sources!r}")
    src = src.astype(np.int64)
    rows, cols = free.shape
    if _first_bad_source(free, src) < 0:
        return src
    # Name the first bad cell.
    for r, c in src:
        cell = (int(r), int(c))
        if not (0 <= r < rows and 0 <= c < cols):
            raise ValueError(f"source cell {cell} is outside the {rows}x{cols} grid")
        if not free[r, c]:
            raise ValueError(f"source cell {cell} is on an obstacle")
        if not any(
            0 <= r + dr < rows and 0 <= c + dc < cols and free[r + dr, c + dc] for dr, dc in _FOUR
        ):
            raise ValueError(f"source cell {cell} is walled in: none of its 4 neighbours is free")
    return src


@numba.njit(cache=True)
def _first_bad_source(free: BoolArray, src: IntArray) -> int:
    """Index of the first source outside the grid, on an obstacle or walled in; -1 if none."""
    rows, cols = free.shape
    for i in range(len(src)):
        r, c = src[i, 0], src[i, 1]
        if not (0 <= r < rows and 0 <= c < cols) or not free[r, c]:
            return i
        if not (
            (r > 0 and free[r - 1, c])
            or (r + 1 < rows and free[r + 1, c])
            or (c > 0 and free[r, c - 1])
            or (c + 1 < cols and free[r, c + 1])
        ):
            return i
    return -1


def _speed_array(free: BoolArray, speed: float | FloatArray | None) -> FloatArray | None:
    if speed is None:
        return None
    if np.isscalar(speed):
        s = number("speed", float(speed), positive=True)  # type: ignore[arg-type]
        return np.full(free.shape, s)
    arr = np.ascontiguousarray(speed, dtype=np.float64)  # scikit-fmm misreads strided views
    if arr.shape != free.shape:
        raise ValueError(f"speed: expected shape {free.shape}, got {arr.shape}")
    on_free = arr[free]
    if not (np.all(np.isfinite(on_free)) and np.all(on_free > np.finfo(np.float64).eps)):
        raise ValueError("speed: must be finite and > machine epsilon on every free cell")
    return arr


def travel_time(
    free: npt.ArrayLike | GridMap,
    sources: npt.ArrayLike,
    speed: float | FloatArray | None = None,
    *,
    narrow: float = 0.0,
) -> FloatArray:
    """Geodesic distance (cells) or time (s, when ``speed`` is given) to the nearest source.

    Returns a float64 array of the grid's shape: 0 on the sources, ``inf`` on obstacles and
    unreachable cells. ``narrow`` > 0 stops the march at that value (in the field's units);
    cells beyond it are ``inf``. Raises ``ValueError`` naming the cell for a source outside the
    grid, on an obstacle, or walled in.
    """
    free = as_free(free)
    src = _as_sources(free, sources)
    spd = _speed_array(free, speed)
    narrow = number("narrow", float(narrow), low=0)
    phi = np.ones(free.shape)
    phi[src[:, 0], src[:, 1]] = 0.0
    masked = np.ma.MaskedArray(phi, mask=~free)
    try:
        if spd is None:
            out = skfmm.distance(masked, order=2, narrow=narrow)
        else:
            out = skfmm.travel_time(masked, spd, order=2, narrow=narrow)
    except ValueError as exc:  # pragma: no cover - the checks above should prevent it
        raise ValueError(
            f"travel_time: scikit-fmm failed for sources {src.tolist()}: {exc}"
        ) from exc
    t = np.ma.filled(out, np.inf).astype(np.float64, copy=False)
    if narrow > 0:
        t[t > narrow] = np.inf
    t[~free] = np.inf
    t[src[:, 0], src[:, 1]] = 0.0
    return t


@numba.njit(cache=True)
def _steepest(t: FloatArray, r: int, c: int, moves: IntArray, lengths: FloatArray) -> int:
    """Flat index of the 8-neighbour with the largest drop per unit length; -1 if none drops.

    Neighbours must be finite and strictly lower; a diagonal whose two side cells are both
    non-finite (blocked) is skipped.
    """
    rows, cols = t.shape
    tc = t[r, c]
    best = 0.0
    arg = -1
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
    return arg


#: :data:`MOVES` and :data:`MOVE_LENGTHS` as tuples: compiled code reads them as constants.
_MOVE_STEPS = tuple((int(dr), int(dc)) for dr, dc in MOVES)
_STEP_LENGTHS = tuple(float(x) for x in MOVE_LENGTHS)


@numba.njit(cache=True)
def _parents(t: FloatArray) -> IntArray:
    """Steepest-descent parent of every cell: itself at a minimum, -1 where ``t`` is inf.

    The rule of :func:`_steepest` (first largest drop per unit length in :data:`MOVES` order,
    no diagonal between two non-finite side cells) on a copy of ``t`` padded with ``inf``,
    which stands for the cells outside the grid, so the loop needs no bounds checks.
    """
    rows, cols = t.shape
    pad = np.full((rows + 2, cols + 2), np.inf)
    pad[1:-1, 1:-1] = t
    parent = np.empty(rows * cols, dtype=np.int64)
    for r in range(rows):
        for c in range(cols):
            i = r * cols + c
            tc = pad[r + 1, c + 1]
            if not np.isfinite(tc):
                parent[i] = -1
                continue
            best = 0.0
            arg = i
            for k in range(8):
                dr, dc = _MOVE_STEPS[k]
                tn = pad[r + 1 + dr, c + 1 + dc]
                if not (tn < tc) or not np.isfinite(tn):
                    continue
                if k % 2 == 1 and not (
                    np.isfinite(pad[r + 1 + dr, c + 1]) or np.isfinite(pad[r + 1, c + 1 + dc])
                ):
                    continue
                drop = (tc - tn) / _STEP_LENGTHS[k]
                if drop > best:
                    best = drop
                    arg = (r + dr) * cols + c + dc
            parent[i] = arg
    return parent


def partition(
    free: npt.ArrayLike | GridMap,
    sources: npt.ArrayLike,
    speed: float | FloatArray | None = None,
) -> tuple[IntArray, FloatArray]:
    """``(labels, times)``: for each cell the index of the source reached first (one pass).

    ``labels`` is int64 with ``-1`` on obstacles and unreachable cells; ``times`` is
    :func:`travel_time` from all sources at once. A source listed twice keeps its first index.
    """
    free = as_free(free)
    src = _as_sources(free, sources)
    times = travel_time(free, src, speed)
    parent = _parents(times)
    flat_src = src[:, 0] * free.shape[1] + src[:, 1]
    root_label = np.full(parent.size, -1, dtype=np.int64)
    root_label[flat_src[::-1]] = np.arange(len(src))[::-1]
    labels = _follow_parents(parent, root_label).reshape(free.shape)
    valid = parent >= 0
    stalled = np.argwhere(valid.reshape(free.shape) & (labels < 0))
    if len(stalled):
        # A descent that stopped on a numerical plateau before a source (not seen on FMM
        # fields, kept as a guard): take the label of the lowest labelled 8-neighbour,
        # repeating until nothing changes.
        _fill_stalled(labels, times, stalled)
    return labels, times


@numba.njit(cache=True)
def _follow_parents(parent: IntArray, root_label: IntArray) -> IntArray:
    """Label of the root each cell's parent chain ends at (-1: no parent or a non-source root).

    Each chain is walked once and every cell on it labelled (path compression): O(cells).
    """
    n = parent.size
    labels: IntArray = root_label.copy()
    done = labels >= 0
    chain = np.empty(n, dtype=np.int64)
    for i in range(n):
        if done[i] or parent[i] < 0:
            continue
        k = 0
        j = i
        while not done[j] and parent[j] != j:
            chain[k] = j
            k += 1
            j = parent[j]
        lab = labels[j]
        done[j] = True
        for m in range(k):
            labels[chain[m]] = lab
            done[chain[m]] = True
    return labels


def _fill_stalled(labels: IntArray, times: FloatArray, todo: IntArray) -> None:
    rows, cols = labels.shape
    while len(todo):
        left = []
        for r, c in todo:
            best, arg = np.inf, -1
            for dr, dc in MOVES:
                nr, nc = r + dr, c + dc
                inside = 0 <= nr < rows and 0 <= nc < cols
                if inside and labels[nr, nc] >= 0 and times[nr, nc] < best:
                    best, arg = times[nr, nc], labels[nr, nc]
            if arg >= 0:
                labels[r, c] = arg
            else:
                left.append((r, c))
        if len(left) == len(todo):
            break
        todo = np.array(left, dtype=np.int64).reshape(-1, 2)


def obstacle_distance(free: npt.ArrayLike | GridMap) -> FloatArray:
    """The obstacle field ``D_o`` (paper Fig. 2c): distance (cells) to the nearest obstacle.

    The grid border counts as an obstacle; obstacles themselves are 0.
    """
    free = as_free(free)
    padded = np.pad(free, 1, constant_values=False)
    d_o: FloatArray = ndimage.distance_transform_edt(padded)
    return d_o[1:-1, 1:-1]


def speed_map(free: npt.ArrayLike | GridMap, d_o: npt.ArrayLike | None = None) -> FloatArray:
    """RAP's speed map ``F = D_o / max(D_o)``: fast in open areas, slow near walls and doors.

    Values lie in (0, 1] on free cells and are 0 on obstacles.
    """
    free = as_free(free)
    d = obstacle_distance(free) if d_o is None else np.asarray(d_o, dtype=np.float64)
    if d.shape != free.shape:
        raise ValueError(f"speed_map: d_o has shape {d.shape}, expected {free.shape}")
    top = float(d.max())
    if top <= 0:
        raise ValueError("speed_map: the grid has no free cell")
    return d / top


@numba.njit(cache=True)
def _descend(t: FloatArray, r: int, c: int, moves: IntArray, lengths: FloatArray) -> IntArray:
    cols = t.shape[1]
    out = np.empty((256, 2), dtype=np.int64)
    n = 0
    while True:
        if n == len(out):
            bigger = np.empty((2 * len(out), 2), dtype=np.int64)
            bigger[:n] = out
            out = bigger
        out[n, 0] = r
        out[n, 1] = c
        n += 1
        if t[r, c] <= 0.0:
            break
        arg = _steepest(t, r, c, moves, lengths)
        if arg < 0:
            break
        r = arg // cols
        c = arg % cols
    path: IntArray = out[:n].copy()
    return path


def descend(
    times: npt.ArrayLike,
    start: Cell,
    *,
    free: npt.ArrayLike | GridMap | None = None,
    smooth: bool = False,
) -> IntArray:
    """The path of cells from ``start`` down ``times`` to a source (a cell with time 0).

    Returns a ``(k, 2)`` int64 array from ``start`` to the source; consecutive cells are
    8-neighbours. ``smooth`` keeps only the cells needed for line-of-sight hops (string
    pulling), on ``free`` (default: the finite cells of ``times``). Raises ``ValueError`` when
    ``start`` is outside the grid or unreachable, or when the descent stalls before a source.
    """
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 2:
        raise ValueError(f"descend: times must be a 2-D field, got shape {t.shape}")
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
        grid = np.isfinite(t) if free is None else as_free(free)
        if grid.shape != t.shape:
            raise ValueError(f"descend: free has shape {grid.shape}, expected {t.shape}")
        path = string_pull(grid, path)
    return path


def descent_actions(times: npt.ArrayLike) -> Int8Array:
    """The steepest-descent action (1..8: :data:`MOVES` index + 1) at every cell; 0 at minima.

    The rule of :func:`descend` as a table (an env action per cell): the largest drop per unit
    length, the first move in :data:`MOVES` order on ties, no diagonal between two non-finite
    corner cells. Cells with an infinite time get 0.
    """
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 2:
        raise ValueError(f"descent_actions: times must be a 2-D field, got shape {t.shape}")
    rows, cols = t.shape
    pad = np.pad(t, 1, constant_values=np.inf)
    fin = np.isfinite(pad)
    drops = np.full((8, rows, cols), -np.inf)
    here = np.isfinite(t)
    for k, (dr, dc) in enumerate(MOVES):
        tn = pad[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        ok = here & np.isfinite(tn) & (tn < t)
        if k % 2 == 1:
            side_r = fin[1 + dr : 1 + dr + rows, 1 : 1 + cols]
            side_c = fin[1 : 1 + rows, 1 + dc : 1 + dc + cols]
            ok &= side_r | side_c
        with np.errstate(invalid="ignore"):
            drops[k] = np.where(ok, (t - tn) / MOVE_LENGTHS[k], -np.inf)
    best = np.argmax(drops, axis=0)
    has = np.take_along_axis(drops, best[None], axis=0)[0] > 0
    return np.where(has, best + 1, 0).astype(np.int8)


@numba.njit(cache=True)
def _walk_lengths(actions: Int8Array, lengths: FloatArray) -> FloatArray:
    rows, cols = actions.shape
    out = np.full(rows * cols, -1.0)
    chain = np.empty(rows * cols, dtype=np.int64)
    for start in range(rows * cols):
        k = 0
        j = start
        while out[j] < 0:
            a = actions[j // cols, j % cols]
            if a == 0:
                out[j] = 0.0
                break
            chain[k] = j
            k += 1
            j += _MOVE_STEPS[a - 1][0] * cols + _MOVE_STEPS[a - 1][1]
        for m in range(k - 1, -1, -1):
            i = chain[m]
            out[i] = out[j] + lengths[actions[i // cols, i % cols] - 1]
            j = i
    return out.reshape(rows, cols)


def descent_lengths(times: npt.ArrayLike, actions: npt.ArrayLike | None = None) -> FloatArray:
    """Length in cells of the path that :func:`descent_actions` walks from every cell.

    What an agent following the descent actually travels to the field's minimum: the sum of
    its 8-neighbour moves (1 or sqrt 2 each). On open ground it exceeds the FMM value by up
    to about 8% (a grid path against the straight line; 2-6% on average over the far
    segments of paper-a); beside obstacle corners, where the 4-neighbour stencil overestimates,
    it can fall below it. ``inf`` where ``times`` is; 0 at the minima. ``actions`` defaults
    to ``descent_actions(times)``.
    """
    t = np.asarray(times, dtype=np.float64)
    acts = descent_actions(t) if actions is None else np.asarray(actions, dtype=np.int8)
    if acts.shape != t.shape:
        raise ValueError(f"descent_lengths: actions shape {acts.shape}, expected {t.shape}")
    out = _walk_lengths(np.ascontiguousarray(acts), np.asarray(_STEP_LENGTHS))
    out[~np.isfinite(t)] = np.inf
    return out


def path_length(path: npt.ArrayLike) -> float:
    """Euclidean length of a polyline of cells, in cells."""
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())
