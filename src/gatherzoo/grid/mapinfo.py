"""Map info: the figures ``gatherzoo map info`` prints and the demo reports (Sect. 3.1).

Size, free cells, 4-connected free regions, the mission space from an OC (the free region
4-connected to it) with the cells it leaves out, and the largest FMM distance from the OC. It
sits above :mod:`gatherzoo.grid.maps` and :mod:`gatherzoo.grid.fmm`, which do not import each
other's callers.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gatherzoo.grid import fmm
from gatherzoo.grid.maps import GridMap, mission_space

__all__ = ["map_summary"]


def map_summary(grid: GridMap, oc: tuple[int, int] | None = None) -> dict[str, object]:
    """The figures of ``gatherzoo map info`` for ``grid`` (and its mission space from ``oc``):
    size, free cells, 4-connected free regions, mission and dropped cells and, with an OC, the
    largest FMM distance (cells) from it."""
    _, regions = ndimage.label(grid.free)  # default structure: 4-connectivity
    mask, dropped = mission_space(grid.free, oc)
    out: dict[str, object] = {
        "name": grid.name,
        "path": None if grid.source is None else str(grid.source),
        "rows": grid.rows,
        "cols": grid.cols,
        "resolution": grid.resolution,
        "free_cells": grid.free_cells,
        "regions": int(regions),
        "oc": None if oc is None else [int(oc[0]), int(oc[1])],
        "mission_cells": int(mask.sum()),
        "dropped_cells": int(dropped),
    }
    if oc is not None:
        t = fmm.travel_time(mask, oc)
        out["max_distance"] = round(float(t[np.isfinite(t)].max()), 3)
    return out
