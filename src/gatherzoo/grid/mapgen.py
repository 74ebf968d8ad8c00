"""Seeded procedural maps of the two kinds the paper's experiment uses (Sect. 7, Fig. 6).

* :func:`rooms` -- "homogeneous rooms and obstacles" (in the spirit of scenario (a)): the
  rectangle is cut by recursive division into rooms; every dividing wall gets one door; each
  room may hold a few small box obstacles.
* :func:`halls` -- "large open areas joined by narrow corridors" (in the spirit of scenario
  (d)): large rectangular halls carved out of solid rock on a jittered layout, joined along a
  minimum spanning tree of their centres (plus the shortest other edge, one loop) by L-shaped
  corridors ``corridor`` cells wide; 2x2 pillars in each hall, ``pillars_per_hall`` per 400
  cells of hall on average.

The paper shows its two maps only as figures (Fig. 6a, 6d, taken from a patrolling
benchmark); these generators are our reading of "homogeneous obstacle distribution" and "large
diaphanous areas and narrow corridors". Both return a :class:`~gatherzoo.grid.maps.GridMap` whose
free cells form one 4-connected region (anything cut off is dropped), with an obstacle border.
Same arguments and seed, same map: all randomness comes from one ``numpy`` Generator.

**Map specs.** A generated map can also be named by a string, ``mapgen:KIND:ROWSxCOLS:SEED``
with the generator's keyword parameters as a query (``mapgen:halls:44x52:17?n_halls=4&
corridor=2``): :func:`map_spec` writes one, :func:`parse_spec` reads it back and
:func:`from_spec` makes the map. A scenario's ``map`` field takes such a string
(:mod:`gatherzoo.scenario.config`), so a scenario on a generated map stays a plain, frozen value
that pickles, compares and keys the caches by its text, with no file written. :func:`from_spec`
keeps the last :data:`SPEC_CACHE_SIZE` maps (a 60 x 60 map is 3.6 kB).
"""

from __future__ import annotations

import functools
import itertools
import sys
from pathlib import Path
from typing import Literal, get_args
from urllib.parse import parse_qsl, urlencode

import numpy as np
from scipy import ndimage
from scipy.sparse.csgraph import minimum_spanning_tree

from gatherzoo.grid.maps import GridMap, MapFormatError
from gatherzoo.utils.checks import integer, number, one_of

__all__ = [
    "MAP_KINDS",
    "SPEC_PREFIX",
    "MapKind",
    "from_spec",
    "generate",
    "halls",
    "is_spec",
    "map_spec",
    "parse_spec",
    "rooms",
    "write_project_maps",
]

MapKind = Literal["rooms", "halls"]
MAP_KINDS: tuple[MapKind, ...] = get_args(MapKind)


def _check(rows: int, cols: int, lo: int) -> None:
    integer("rows", rows)
    integer("cols", cols)
    if rows < lo or cols < lo:
        raise ValueError(f"map size {rows}x{cols}: expected at least {lo}x{lo} cells")


def _largest_region(free: np.ndarray) -> np.ndarray:
    labels, n = ndimage.label(free)
    if n <= 1:
        return free
    largest: np.ndarray = labels == (np.argmax(np.bincount(labels.ravel())[1:]) + 1)
    return largest


def _door_spans(lo: int, hi: int, every: int | None) -> list[tuple[int, int]]:
    """The stretches of a wall ``[lo, hi)`` that get one door each."""
    k = 1 if every is None else max(1, (hi - lo) // every)
    cuts = [lo + (hi - lo) * i // k for i in range(k + 1)]
    return list(itertools.pairwise(cuts))


def rooms(
    rows: int,
    cols: int,
    seed: int = 0,
    *,
    min_room: int = 12,
    wall: int = 1,
    door: int = 3,
    door_every: int | None = None,
    boxes_per_room: float = 1.5,
    box: int = 3,
) -> GridMap:
    """Rooms by recursive division, one door per wall, and small box obstacles.

    A region is split while both halves can be at least ``min_room`` cells across; walls are
    ``wall`` cells thick with one ``door``-wide gap (or, with ``door_every``, one gap in each
    ``door_every``-cell stretch of the wall, so long walls get several doors and the map is no
    maze); each room gets Poisson(``boxes_per_room``)
    square boxes of side ``box``, kept 3 cells clear of its walls so no door is blocked.
    """
    number("wall", wall, low=1)
    number("min_room", min_room, low=4)
    number("door", door, low=1)
    if door_every is not None:
        number("door_every", door_every, low=door + 1)
    number("box", box, low=1)
    number("boxes_per_room", boxes_per_room, low=0)
    if door > min_room:
        raise ValueError(f"door: expected at most min_room ({min_room}), got {door}")
    _check(rows, cols, min_room + 2 * wall)
    rng = np.random.default_rng(seed)
    free = np.zeros((rows, cols), dtype=bool)
    free[wall:-wall, wall:-wall] = True
    leaves: list[tuple[int, int, int, int]] = []

    def divide(r0: int, c0: int, r1: int, c1: int) -> None:
        h, w = r1 - r0, c1 - c0
        can_h = h >= 2 * min_room + wall
        can_v = w >= 2 * min_room + wall
        if not (can_h or can_v):
            leaves.append((r0, c0, r1, c1))
            return
        horizontal = can_h and (not can_v or (h > w) or (h == w and rng.random() < 0.5))
        if horizontal:
            cut = int(rng.integers(r0 + min_room, r1 - min_room - wall + 1))
            free[cut : cut + wall, c0:c1] = False
            for d0, d1 in _door_spans(c0, c1, door_every):
                d = int(rng.integers(d0, max(d0 + 1, d1 - door + 1)))
                free[cut : cut + wall, d : min(d1, d + door)] = True
            divide(r0, c0, cut, c1)
            divide(cut + wall, c0, r1, c1)
        else:
            cut = int(rng.integers(c0 + min_room, c1 - min_room - wall + 1))
            free[r0:r1, cut : cut + wall] = False
            for d0, d1 in _door_spans(r0, r1, door_every):
                d = int(rng.integers(d0, max(d0 + 1, d1 - door + 1)))
                free[d : min(d1, d + door), cut : cut + wall] = True
            divide(r0, c0, r1, cut)
            divide(r0, cut + wall, r1, c1)

    divide(wall, wall, rows - wall, cols - wall)
    for r0, c0, r1, c1 in leaves:
        for _ in range(int(rng.poisson(boxes_per_room))):
            if r1 - r0 < box + 6 or c1 - c0 < box + 6:
                break
            br = int(rng.integers(r0 + 3, r1 - box - 2))
            bc = int(rng.integers(c0 + 3, c1 - box - 2))
            free[br : br + box, bc : bc + box] = False
    return GridMap(_largest_region(free), name=f"rooms-{rows}x{cols}-s{seed}")


def halls(
    rows: int,
    cols: int,
    seed: int = 0,
    *,
    n_halls: int = 6,
    corridor: int = 2,
    pillars_per_hall: float = 2.0,
) -> GridMap:
    """Large open halls joined by narrow corridors along a spanning tree plus one loop."""
    number("n_halls", n_halls, low=1)
    number("corridor", corridor, low=1)
    number("pillars_per_hall", pillars_per_hall, low=0)
    _check(rows, cols, 16)
    rng = np.random.default_rng(seed)
    free = np.zeros((rows, cols), dtype=bool)
    # Halls on a jittered k x l layout so they rarely overlap.
    k = max(1, round(np.sqrt(n_halls * rows / cols)))
    grid_l = max(1, -(-n_halls // k))
    cell_h, cell_w = rows // k, cols // grid_l
    centres: list[tuple[int, int]] = []
    for i in range(k):
        for j in range(grid_l):
            if len(centres) == n_halls:
                break
            h = int(rng.integers(max(4, cell_h // 2), max(5, cell_h - 3)))
            w = int(rng.integers(max(4, cell_w // 2), max(5, cell_w - 3)))
            r0 = i * cell_h + 1 + int(rng.integers(0, max(1, cell_h - h - 1)))
            c0 = j * cell_w + 1 + int(rng.integers(0, max(1, cell_w - w - 1)))
            r1, c1 = min(rows - 1, r0 + h), min(cols - 1, c0 + w)
            free[r0:r1, c0:c1] = True
            area = (r1 - r0) * (c1 - c0)
            for _ in range(int(rng.poisson(pillars_per_hall * area / 400.0))):
                pr = int(rng.integers(r0 + 2, max(r0 + 3, r1 - 3)))
                pc = int(rng.integers(c0 + 2, max(c0 + 3, c1 - 3)))
                free[pr : pr + 2, pc : pc + 2] = False
            centres.append(((r0 + r1) // 2, (c0 + c1) // 2))
    pts = np.array(centres, dtype=float)
    dist = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    tree = minimum_spanning_tree(dist).toarray() > 0
    edges = [tuple(e) for e in np.argwhere(tree)]
    if len(pts) > 2:  # one extra loop: the shortest non-tree edge
        cand = np.where(tree | tree.T | np.eye(len(pts), dtype=bool), np.inf, dist)
        edges.append(tuple(np.unravel_index(np.argmin(cand), cand.shape)))
    for a, b in edges:
        (ra, ca), (rb, cb) = centres[a], centres[b]
        if rng.random() < 0.5:
            free[min(ra, rb) : max(ra, rb) + corridor, ca : ca + corridor] = True
            free[rb : rb + corridor, min(ca, cb) : max(ca, cb) + corridor] = True
        else:
            free[ra : ra + corridor, min(ca, cb) : max(ca, cb) + corridor] = True
            free[min(ra, rb) : max(ra, rb) + corridor, cb : cb + corridor] = True
    free[0, :] = free[-1, :] = False
    free[:, 0] = free[:, -1] = False
    return GridMap(_largest_region(free), name=f"halls-{rows}x{cols}-s{seed}")


def generate(kind: MapKind, rows: int, cols: int, seed: int = 0, **kw: object) -> GridMap:
    """Dispatch on ``kind`` (``"rooms"`` or ``"halls"``)."""
    if one_of("map kind", kind, MAP_KINDS) == "rooms":
        return rooms(rows, cols, seed, **kw)  # type: ignore[arg-type]
    return halls(rows, cols, seed, **kw)  # type: ignore[arg-type]


#: The prefix that marks a map spec (a generated map named by a string, not a file).
SPEC_PREFIX = "mapgen:"
#: Generated maps kept by :func:`from_spec` (least recently used evicted).
SPEC_CACHE_SIZE = 64

SpecParams = dict[str, int | float]


def is_spec(name: str | Path) -> bool:
    """Whether ``name`` is a map spec (``mapgen:...``) rather than a file or a name in maps/."""
    return isinstance(name, str) and name.startswith(SPEC_PREFIX)


def map_spec(kind: MapKind, rows: int, cols: int, seed: int, **params: int | float) -> str:
    """The spec string of ``generate(kind, rows, cols, seed, **params)`` (parameters sorted)."""
    one_of("map kind", kind, MAP_KINDS)
    for k, v in params.items():
        number(f"map spec parameter {k} =", v)
    query = urlencode(
        sorted(
            (k, str(int(v)) if isinstance(v, int | np.integer) else repr(float(v)))
            for k, v in params.items()
        )
    )
    return f"{SPEC_PREFIX}{kind}:{int(rows)}x{int(cols)}:{int(seed)}" + (
        f"?{query}" if query else ""
    )


def _number(spec: str, key: str, text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        raise MapFormatError(
            f"map spec {spec!r}: parameter {key}={text!r} is not a number"
        ) from None


def parse_spec(spec: str) -> tuple[MapKind, int, int, int, SpecParams]:
    """``(kind, rows, cols, seed, params)`` of a spec string; :class:`MapFormatError` if bad."""
    form = (
        f"expected {SPEC_PREFIX}KIND:ROWSxCOLS:SEED[?param=value&...], KIND one of "
        f"{list(MAP_KINDS)}"
    )
    if not is_spec(spec):
        raise MapFormatError(f"map spec {spec!r}: {form}")
    head, _, query = spec[len(SPEC_PREFIX) :].partition("?")
    parts = head.split(":")
    if len(parts) != 3 or parts[0] not in MAP_KINDS:
        raise MapFormatError(f"map spec {spec!r}: {form}")
    kind: MapKind = "rooms" if parts[0] == "rooms" else "halls"
    size = parts[1].split("x")
    try:
        rows, cols = (int(v) for v in size)
        seed = int(parts[2])
    except ValueError:
        raise MapFormatError(f"map spec {spec!r}: {form}") from None
    integer(f"map spec {spec!r}: seed", seed, low=0, error=MapFormatError)
    params = {k: _number(spec, k, v) for k, v in parse_qsl(query, keep_blank_values=True)}
    return kind, rows, cols, seed, params


@functools.lru_cache(maxsize=SPEC_CACHE_SIZE)
def from_spec(spec: str) -> GridMap:
    """The map a spec string names (see the module docstring); cached, read-only."""
    kind, rows, cols, seed, params = parse_spec(spec)
    try:
        grid = generate(kind, rows, cols, seed, **params)
    except (TypeError, ValueError) as exc:
        raise MapFormatError(f"map spec {spec!r}: {exc}") from None
    return GridMap(grid.free, name=spec)


#: How each map in ``maps/`` was made: name -> (kind, rows, cols, seed, parameters).
#: ``python -m gatherzoo.grid.mapgen`` writes them again; a test checks they match the files.
PROJECT_MAPS: dict[str, tuple[MapKind, int, int, int, dict[str, float]]] = {
    "paper-a": (
        "rooms",
        220,
        300,
        7,
        {"min_room": 22, "door": 4, "door_every": 35, "boxes_per_room": 2.0, "box": 4},
    ),
    "paper-d": ("halls", 250, 350, 3, {"n_halls": 7, "corridor": 3, "pillars_per_hall": 0.6}),
    "tiny": ("rooms", 24, 32, 1, {"min_room": 10, "door": 3, "boxes_per_room": 0.5, "box": 2}),
    "small-rooms": (
        "rooms",
        40,
        40,
        2,
        {"min_room": 11, "door": 3, "boxes_per_room": 1.0, "box": 2},
    ),
    "small-halls": ("halls", 36, 40, 4, {"n_halls": 4, "corridor": 2, "pillars_per_hall": 0.5}),
}


def project_map(name: str) -> GridMap:
    """Regenerate the map ``maps/NAME.map`` from its entry in :data:`PROJECT_MAPS`."""
    one_of("project map", name, sorted(PROJECT_MAPS))
    kind, rows, cols, seed, params = PROJECT_MAPS[name]
    grid = generate(kind, rows, cols, seed, **params)
    return GridMap(grid.free, name=name)


def write_project_maps(out: str | Path | None = None) -> list[Path]:
    """Write every map of :data:`PROJECT_MAPS` as ``NAME.map`` into ``out``.

    ``out`` defaults to the repository's ``maps/``, which exists only in a source checkout
    (an editable install or ``PYTHONPATH=src``); an installed wheel's copies are not rewritten.
    """
    from gatherzoo.grid.maps import save_map
    from gatherzoo.utils.project_files import checkout_root

    if out is None:
        root = checkout_root()
        if root is None:
            raise FileNotFoundError(
                "the project maps are written into the repository's maps/, and this gatherzoo "
                "is not run from a source checkout: give an output folder"
            )
        out = root / "maps"
    return [save_map(project_map(name), Path(out) / f"{name}.map") for name in PROJECT_MAPS]


def main(argv: list[str] | None = None) -> int:
    """``python -m gatherzoo.grid.mapgen [OUT_DIR]``: rewrite the project maps (default maps/)."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m gatherzoo.grid.mapgen",
        description="Write every project map (PROJECT_MAPS) as NAME.map.",
    )
    parser.add_argument(
        "out_dir",
        nargs="?",
        default=None,
        metavar="OUT_DIR",
        help="output folder (default: the source checkout's maps/)",
    )
    try:  # --help and usage errors end argparse's way, as exit statuses (0 and 2)
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as stop:
        return int(stop.code or 0)
    try:
        paths = write_project_maps(args.out_dir)
    except FileNotFoundError as exc:
        print(f"gatherzoo.grid.mapgen: error: {exc}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
