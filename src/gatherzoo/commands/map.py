"""``gatherzoo map info|show PATH``: inspect and draw a map file (the grids of paper Sect. 3.1).

* ``gatherzoo map info PATH [--oc ROW,COL] [--downsample F] [--json]`` -- size, free cells and
  the mission space: the free region 4-connected to ``--oc``, or the largest region when no
  OC is given. ``--json`` prints one object with keys ``name``, ``path``, ``rows``, ``cols``,
  ``resolution``, ``free_cells``, ``regions`` (4-connected free regions), ``oc``,
  ``mission_cells``, ``dropped_cells`` and, with an OC, ``max_distance`` (cells, the largest
  FMM distance from the OC over the mission space).
* ``gatherzoo map show PATH [--oc ROW,COL] [--downsample F] --out FILE.png`` -- the map, the
  mission space, and the FMM travel-time field (cells) from the OC when one is given.

``PATH`` is a map file of any format :func:`gatherzoo.grid.maps.load_map` reads, or the name of a
map in ``maps/``. The OC is given in cells of the (downsampled) map.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gatherzoo.commands.common import parse_cell, positive_int
from gatherzoo.grid import fmm
from gatherzoo.grid.mapinfo import map_summary
from gatherzoo.grid.maps import GridMap, MapFormatError, load_map, mission_space, resolve_map_path
from gatherzoo.utils.io import print_json

__all__ = ["configure", "load_for_command", "map_summary", "run"]


def _cell(text: str) -> tuple[int, int]:
    return parse_cell(text, "--oc")


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="map_command", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="size, free cells and mission space of a map")
    show = sub.add_parser("show", help="draw a map and the travel-time field from the OC")
    for p in (info, show):
        p.add_argument("path", metavar="PATH", help="a map file, or the name of one in maps/")
        p.add_argument(
            "--oc", type=_cell, default=None, metavar="ROW,COL", help="operation centre cell"
        )
        p.add_argument(
            "--downsample", type=positive_int, default=1, metavar="F", help="coarsen by F first"
        )
    info.add_argument("--json", action="store_true", help="print one JSON object")
    show.add_argument("--out", required=True, metavar="FILE.png", help="image to write")


def load_for_command(path: str, downsample: int = 1) -> GridMap:
    """The map at ``path`` (or named in ``maps/``), coarsened by ``downsample``; a map without
    a free cell is refused, naming the file."""
    file = resolve_map_path(path)
    grid = load_map(file).downsample(downsample)
    if not grid.free.any():
        raise MapFormatError(
            f"map {str(file)!r}: every cell is an obstacle; expected a map with free cells "
            "(for an image or ROS map: check which grey levels count as free)"
        )
    return grid


def _print_human(summary: dict[str, Any]) -> None:
    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:<{width}}  {'-' if value is None else value}")


def run(args: argparse.Namespace) -> int:
    grid = load_for_command(args.path, args.downsample)
    if args.map_command == "info":
        summary = map_summary(grid, args.oc)
        if args.json:
            print_json(summary)
        else:
            _print_human(summary)
        return 0
    from gatherzoo.figures.maps import save_map_figure

    mask, _ = mission_space(grid.free, args.oc)
    field = None if args.oc is None else fmm.travel_time(mask, args.oc)
    out = save_map_figure(
        Path(args.out),
        grid,
        oc=args.oc,
        field=field,
        mission=mask,
        field_label="FMM distance from the OC (cells)",
    )
    print(f"wrote {out} ({grid.rows}x{grid.cols}, mission {int(mask.sum())} cells)")
    return 0
