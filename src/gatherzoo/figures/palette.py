"""The one palette of the project's figures (maps, plans, the reproduction of Sect. 7).

Colours and marks that mean the same thing in every figure:

* the partition methods of Sect. 4: BAP blue circles, PAP orange squares, RAP green triangles
  (Fig. 3, 6 and 7);
* estimated values (the planner's) dashed, executed values (the env's) solid (Fig. 6, 7);
* the OC a red square with a black edge, as in the paper's figures;
* worker segments from a 12-colour pastel set (neighbours differ), collectors from a
  10-colour saturated set (collector ``j`` keeps its colour in every figure of a plan);
* on maps, obstacles black, free cells white, free cells outside the mission space light
  grey; in plan figures, cells outside the mission space dark grey.

The module needs no matplotlib. The env's own frames (:mod:`gatherzoo.mission.render`) are
RGB arrays drawn without matplotlib and keep their colours there.
"""

from __future__ import annotations

from typing import Any, Literal

__all__ = [
    "BLOCKED",
    "COLLECTORS",
    "MAP_CELLS",
    "METHODS",
    "OC_STYLE",
    "SEGMENTS",
    "SERIES_STYLE",
    "method_style",
    "to_rgb",
]

RGB = tuple[float, float, float]


def to_rgb(hex_colour: str) -> RGB:
    """``"#rrggbb"`` as floats in [0, 1] (no matplotlib needed to read the palette)."""
    h = hex_colour.lstrip("#")
    if len(h) != 6:
        raise ValueError(f"colour {hex_colour!r}: expected '#rrggbb'")
    r, g, b = (int(h[i : i + 2], 16) / 255.0 for i in range(0, 6, 2))
    return (r, g, b)


Series = Literal["estimated", "executed", "tau"]

#: Partition method -> (colour, marker).
METHODS: dict[str, tuple[str, str]] = {
    "BAP": ("tab:blue", "o"),
    "PAP": ("tab:orange", "s"),
    "RAP": ("tab:green", "^"),
}
#: Line style of the planner's estimates and of the executed values.
SERIES_STYLE: dict[Series, str] = {"estimated": "--", "executed": "-", "tau": ":"}
#: Keyword arguments of ``Axes.plot`` for the OC.
OC_STYLE: dict[str, Any] = {
    "marker": "s",
    "color": "red",
    "markeredgecolor": "black",
    "markersize": 8,
    "linestyle": "none",
}
#: Map cells: obstacle, free outside the mission space, free in it.
MAP_CELLS: tuple[str, str, str] = ("black", "0.8", "white")
#: Cells outside the mission space in plan figures.
BLOCKED: RGB = (0.25, 0.25, 0.25)
#: Worker segments (pastel).
SEGMENTS: list[RGB] = [
    to_rgb(c)
    for c in (
        "#8dd3c7",
        "#ffffb3",
        "#bebada",
        "#fb8072",
        "#80b1d3",
        "#fdb462",
        "#b3de69",
        "#fccde5",
        "#bc80bd",
        "#ccebc5",
        "#ffed6f",
        "#d9d9d9",
    )
]
#: Collectors (saturated), indexed by collector modulo the length.
COLLECTORS: list[RGB] = [
    to_rgb(c)
    for c in (
        "#1f77b4",
        "#ff7f0e",
        "#2ca02c",
        "#9467bd",
        "#8c564b",
        "#e377c2",
        "#17becf",
        "#bcbd22",
        "#d62728",
        "#7f7f7f",
    )
]


def method_style(method: str) -> tuple[str, str]:
    """(colour, marker) of a partition method; black circles for any other name."""
    return METHODS.get(method, ("black", "o"))
