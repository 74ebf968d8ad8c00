"""Line of sight and the link rule (paper Sect. 3.1: robots talk "within ``d_com`` and line of
sight").

The env, its layout, the planner and the policies all call these functions: one owner of the
rule. Conventions and open choices:

* :func:`line_of_sight` traverses every cell the segment between two cell centres touches
  (exact integer arithmetic, so a->b equals b->a). Passing exactly through a grid corner is
  blocked only when both cells beside the corner are obstacles.
* The link rule is :func:`linked` and its batched forms (:func:`linked_many`,
  :func:`link_matrix` for the env's agents): Euclidean distance between cell centres with
  ``d**2 <= d_com**2 + EPS`` (:func:`link_range2`; :data:`~gatherzoo.grid.arrays.EPS` absorbs the
  rounding of ``d_com**2``) and a clear :func:`line_of_sight`, which is tested on the physical
  obstacles only.
* :func:`string_pull` shortens a cell path to the cells needed for line-of-sight hops (the
  ``smooth`` option of :func:`gatherzoo.grid.fmm.descend`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np
import numpy.typing as npt

from gatherzoo.grid.arrays import EPS, BoolArray, Cell, IntArray, as_free

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.grid.maps import GridMap

__all__ = [
    "line_of_sight",
    "line_of_sight_many",
    "link_matrix",
    "link_range2",
    "linked",
    "linked_many",
    "string_pull",
]


@numba.njit(cache=True)
def _los(free: BoolArray, r0: int, c0: int, r1: int, c1: int) -> bool:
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


def line_of_sight(free: npt.ArrayLike | GridMap, a: Cell, b: Cell) -> bool:
    """True when the segment between the centres of cells ``a`` and ``b`` crosses no obstacle.

    False when either end is outside the grid or on an obstacle.
    """
    f = np.ascontiguousarray(as_free(free))
    return bool(_los(f, int(a[0]), int(a[1]), int(b[0]), int(b[1])))


@numba.njit(cache=True)
def _los_many(free: BoolArray, a: IntArray, b: IntArray) -> BoolArray:
    out = np.empty(len(a), dtype=np.bool_)
    for i in range(len(a)):
        out[i] = _los(free, a[i, 0], a[i, 1], b[i, 0], b[i, 1])
    return out


def line_of_sight_many(free: npt.ArrayLike, a: npt.ArrayLike, b: npt.ArrayLike) -> BoolArray:
    """Batched :func:`line_of_sight` over pairs ``a[i]``, ``b[i]`` (``(k, 2)`` int arrays)."""
    aa = np.ascontiguousarray(np.asarray(a, dtype=np.int64).reshape(-1, 2))
    bb = np.ascontiguousarray(np.asarray(b, dtype=np.int64).reshape(-1, 2))
    if aa.shape != bb.shape:
        raise ValueError(f"line_of_sight_many: a {aa.shape} and b {bb.shape} differ in shape")
    return _los_many(np.ascontiguousarray(as_free(free)), aa, bb)


# ------------------------------------------------------------------------------ link rule
def link_range2(d_com: float) -> float:
    """The link rule's bound on squared distances (cells^2): ``d_com**2 + EPS``."""
    return float(d_com) * float(d_com) + EPS


@numba.njit(cache=True)
def _linked(free: BoolArray, r0: int, c0: int, r1: int, c1: int, range2: float) -> bool:
    """THE link rule: within range (``d**2 <= range2``) and a clear line of sight."""
    dr = r0 - r1
    dc = c0 - c1
    return dr * dr + dc * dc <= range2 and _los(free, r0, c0, r1, c1)


@numba.njit(cache=True)
def _linked_many(free: BoolArray, a: IntArray, b: IntArray, range2: float) -> BoolArray:
    out = np.empty(len(b), dtype=np.bool_)
    one = len(a) == 1
    for i in range(len(b)):
        k = 0 if one else i
        out[i] = _linked(free, a[k, 0], a[k, 1], b[i, 0], b[i, 1], range2)
    return out


@numba.njit(cache=True)
def _link_matrix(
    free: BoolArray,
    pos: IntArray,
    pairs: BoolArray,
    active: BoolArray,
    range2: float,
    d2: IntArray,
    link: BoolArray,
) -> None:
    n = pos.shape[0]
    for i in range(n):
        for j in range(n):
            dy = pos[i, 0] - pos[j, 0]
            dx = pos[i, 1] - pos[j, 1]
            d2[i, j] = dy * dy + dx * dx
            link[i, j] = False
    for i in range(n):
        if not active[i]:
            continue
        for j in range(n):
            if not pairs[i, j] or not active[j] or link[i, j]:
                continue
            if _linked(free, pos[i, 0], pos[i, 1], pos[j, 0], pos[j, 1], range2):
                link[i, j] = True
                link[j, i] = True


def linked(free: npt.ArrayLike | GridMap, a: Cell, b: Cell, d_com: float) -> bool:
    """The link rule: cells ``a`` and ``b`` talk when their centres are within ``d_com``
    (``d**2 <= d_com**2 + EPS``) and :func:`line_of_sight` is clear between them."""
    f = np.ascontiguousarray(as_free(free))
    return bool(_linked(f, int(a[0]), int(a[1]), int(b[0]), int(b[1]), link_range2(d_com)))


def linked_many(free: npt.ArrayLike, a: npt.ArrayLike, b: npt.ArrayLike, d_com: float) -> BoolArray:
    """Batched :func:`linked` over pairs ``a[i]``, ``b[i]``; a single cell ``a`` pairs with all."""
    aa = np.ascontiguousarray(np.asarray(a, dtype=np.int64).reshape(-1, 2))
    bb = np.ascontiguousarray(np.asarray(b, dtype=np.int64).reshape(-1, 2))
    if len(aa) != 1 and aa.shape != bb.shape:
        raise ValueError(f"linked_many: a {aa.shape} and b {bb.shape}: expected equal shapes")
    f = np.ascontiguousarray(as_free(free))
    return _linked_many(f, aa, bb, link_range2(d_com))


def link_matrix(
    free: BoolArray,
    pos: IntArray,
    d_com: float,
    *,
    pairs: BoolArray,
    active: BoolArray,
    d2: IntArray,
    link: BoolArray,
) -> None:
    """The link rule over the pairs of a set of cells, in place (the env's per-step links).

    Writes every squared distance ``d2[i, j]`` (int64) and ``link[i, j] = link[j, i]`` for each
    ``pairs[i, j]`` whose two cells are ``active`` and :func:`linked`; every other entry of
    ``link`` is False. ``free`` is C-contiguous bool, ``pos`` ``(n, 2)`` int64, ``pairs``,
    ``d2`` and ``link`` ``(n, n)``: the arrays are used as given, with no copy or check.
    """
    _link_matrix(free, pos, pairs, active, link_range2(d_com), d2, link)


@numba.njit(cache=True)
def _string_pull(free: BoolArray, path: IntArray) -> IntArray:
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


def string_pull(free: BoolArray, path: IntArray) -> IntArray:
    """The cells of ``path`` needed for line-of-sight hops on ``free`` (first and last kept)."""
    return _string_pull(np.ascontiguousarray(free), np.ascontiguousarray(path))
