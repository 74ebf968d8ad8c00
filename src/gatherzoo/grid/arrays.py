"""Array types of the public API: numpy arrays named by dtype, and grid cells.

No section of the paper: these aliases are how the signatures of the environment, the FMM
toolkit (Sect. 3.2), the planner's ``Plan`` and the policies say what they take and return,
so that the type checker (mypy, run by ``make test``) can follow arrays across modules.

Choices: an alias fixes the dtype and leaves the shape open (``numpy.typing.NDArray``); the
shape is in each function's docstring. Parameters that are converted with ``np.asarray``
accept :data:`numpy.typing.ArrayLike` instead. A cell is a ``(row, col)`` pair of ints.
Two conventions live here too, as every layer shares them: :func:`as_free`, how a grid
argument (a boolean array or anything with a ``.free`` mask, such as a
:class:`~gatherzoo.grid.maps.GridMap`) is read, and :data:`EPS`, the one rounding tolerance.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.grid.maps import GridMap

__all__ = [
    "EPS",
    "BoolArray",
    "Cell",
    "Float32Array",
    "FloatArray",
    "Int8Array",
    "IntArray",
    "as_free",
]

BoolArray = npt.NDArray[np.bool_]
"""Boolean masks: free cells, mission spaces, links, enabled flags."""
Int8Array = npt.NDArray[np.int8]
"""Action masks (1 allowed, 0 masked) and action tables (0..8)."""
IntArray = npt.NDArray[np.int64]
"""Cells ``(k, 2)``, labels, indices, counts."""
FloatArray = npt.NDArray[np.float64]
"""Travel times, distances, speeds, request times."""
Float32Array = npt.NDArray[np.float32]
"""Observations and the global state, as the env's spaces declare them."""
Cell = tuple[int, int]
"""A grid cell ``(row, col)``."""

#: The one rounding tolerance of the project's float comparisons: the link rule's squared
#: distances (integer cell offsets against ``d_com**2``, which a real ``d_com`` may round just
#: below) and times (a move is complete when what is left of it is within ``EPS`` seconds).
EPS = 1e-9


def as_free(free: npt.ArrayLike | GridMap, what: str = "free") -> BoolArray:
    """The boolean mask of ``free`` (an array or anything with a ``.free`` array)."""
    arr = np.asarray(getattr(free, "free", free))
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{what}: expected a non-empty 2-D boolean grid, got shape {arr.shape}")
    return arr.astype(bool, copy=False)
