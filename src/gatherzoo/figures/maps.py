"""Figures of a map: obstacles, mission space, the OC and an FMM field (paper Fig. 2a, 2c).

Drawing only; the fields come from :mod:`gatherzoo.grid.fmm`. matplotlib is imported lazily and
figures are plain ``matplotlib.figure.Figure`` objects (not pyplot), saved through the
headless Agg canvas: no display, no global backend switch.

Colours: obstacles black, free cells of the mission space white, free cells outside it (not
reachable from the OC, e.g. the outside of a building) light grey; a field is drawn over the
cells where it is finite with the ``viridis`` map and a colour bar; the OC is a red square
(as in the paper's Fig. 6). Colours from :mod:`gatherzoo.figures.palette`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from gatherzoo.figures import palette
from gatherzoo.grid.maps import GridMap
from gatherzoo.utils.io import atomic_path

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from typing_extensions import Unpack

__all__ = ["MapLayers", "draw_map", "map_figure", "save_map_figure"]

_MAX_INCHES = 10.0


class MapLayers(TypedDict, total=False):
    """What :func:`draw_map` draws over the map, as keywords of the figure functions."""

    oc: tuple[int, int] | None
    field: np.ndarray | None
    mission: np.ndarray | None
    field_label: str
    title: str | None


def draw_map(
    ax: Axes,
    grid: GridMap,
    *,
    oc: tuple[int, int] | None = None,
    field: np.ndarray | None = None,
    mission: np.ndarray | None = None,
    field_label: str = "travel time",
    title: str | None = None,
) -> Any:
    """Draw ``grid`` on ``ax``; returns the field's image (for a colour bar) or None.

    ``mission`` (bool, grid shape) greys out free cells outside it; ``field`` (float, grid
    shape, ``inf`` where undefined) is drawn over its finite cells.
    """
    from matplotlib.colors import ListedColormap

    free = grid.free
    for name, arr in (("mission", mission), ("field", field)):
        if arr is not None and np.shape(arr) != free.shape:
            raise ValueError(f"draw_map: {name} has shape {np.shape(arr)}, expected {free.shape}")
    base = np.where(free, 2, 0)
    if mission is not None:
        base = np.where(free & ~np.asarray(mission, dtype=bool), 1, base)
    cmap = ListedColormap(list(palette.MAP_CELLS))
    ax.imshow(base, cmap=cmap, vmin=0, vmax=2, interpolation="nearest")
    image = None
    if field is not None:
        f = np.asarray(field, dtype=np.float64)
        shown = np.ma.masked_invalid(np.where(np.isfinite(f), f, np.nan))
        if shown.count():
            image = ax.imshow(shown, cmap="viridis", interpolation="nearest")
    if oc is not None:
        ax.plot([oc[1]], [oc[0]], label="OC", **palette.OC_STYLE)
    ax.set_xlabel("col")
    ax.set_ylabel("row")
    ax.set_title(title if title is not None else f"{grid.name} ({grid.rows}x{grid.cols})")
    if image is not None:
        ax.figure.colorbar(image, ax=ax, label=field_label, shrink=0.8)
    return image


def map_figure(grid: GridMap, **layers: Unpack[MapLayers]) -> Figure:
    """A new figure (not attached to pyplot) sized to the map's aspect, with :func:`draw_map`."""
    from matplotlib.figure import Figure

    aspect = grid.cols / grid.rows
    width = _MAX_INCHES if aspect >= 1 else max(4.0, _MAX_INCHES * aspect)
    height = max(3.0, min(_MAX_INCHES, width / aspect))
    fig = Figure(figsize=(width + (1.5 if layers.get("field") is not None else 0.0), height))
    ax = fig.add_subplot()
    draw_map(ax, grid, **layers)
    fig.tight_layout()
    return fig


def save_map_figure(
    path: str | Path, grid: GridMap, *, dpi: int = 100, **layers: Unpack[MapLayers]
) -> Path:
    """Write :func:`map_figure` to ``path`` (format from the suffix, e.g. ``.png``)."""
    p = Path(path)
    with atomic_path(p) as tmp:
        map_figure(grid, **layers).savefig(tmp, dpi=dpi)
    return p
