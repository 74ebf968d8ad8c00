"""Array types of the public API: numpy arrays named by dtype, and grid cells.

No section of the paper: these aliases are how the signatures of the environment, the FMM
toolkit (Sect. 3.2), the planner's ``Plan`` and the policies say what they take and return,
so that the type checker (mypy, run by ``make test``) can follow arrays across modules.

Choices: an alias fixes the dtype and leaves the shape open (``numpy.typing.NDArray``); the
shape is in each function's docstring. Parameters that are converted with ``np.asarray``
accept :data:`numpy.typing.ArrayLike` instead. A cell is a ``(row, col)`` pair of ints.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["BoolArray", "Cell", "Float32Array", "FloatArray", "Int8Array", "IntArray"]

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
