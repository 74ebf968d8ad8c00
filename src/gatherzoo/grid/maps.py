"""Grid maps: the mission's workspace (paper Sect. 3.1, "a grid representation").

A :class:`GridMap` is a frozen boolean ``free`` mask indexed ``[row, col]`` (row 0 is the top
of the image), with a name, the resolution in metres per cell when the file says it, and the
path it came from.

Formats, chosen by file suffix (:func:`load_map`):

* ``.yaml`` / ``.yml`` -- ROS ``map_server``: the YAML names an image (path relative to the
  YAML file), ``negate``, ``occupied_thresh``, ``free_thresh``. The map_server rule is
  ``p = (255 - pixel) / 255`` (``pixel / 255`` when ``negate`` is 1); a cell is free when
  ``p < free_thresh``, occupied when ``p > occupied_thresh``, unknown otherwise. Unknown cells
  are **not** traversable. ``mode`` ``trinary`` (the default) and ``scale`` share this rule
  for traversability; ``raw`` is rejected. Colour images are reduced to grey by PIL's ``L``
  conversion; the alpha channel is ignored.
* ``.map`` -- MovingAI (``type octile``, ``height``, ``width``, ``map``); ``.``, ``G`` and ``S``
  are free, every other character is blocked.
* ``.png`` / ``.pgm`` / ``.bmp`` -- a grey image: a pixel is free when it is at least
  ``threshold`` (default 128, so white is free).
* ``.txt`` -- the ASCII form used by tests and hand-written maps: ``.`` free, ``#`` obstacle
  (``@``, ``T``, ``O`` and ``W`` are read as obstacles, ``G`` and ``S`` as free, as in
  MovingAI); all rows of equal length; whitespace around a row and blank lines are ignored.

Writers (:func:`save_map`): ``.map`` (MovingAI, ``.`` and ``@``), ``.png`` / ``.pgm`` (white
free, black blocked) and ``.txt``.

Mission space (:func:`mission_space`): the free region 4-connected to the operation centre (the
FMM stencil is 4-neighbour, so anything else is unreachable for the wavefront). Other free
cells, such as the free space outside a building in a real ROS map, are treated as obstacles
and counted as dropped.

Downsampling (:meth:`GridMap.downsample`): a coarse cell is free when strictly more than half
of its ``factor x factor`` block is free (a block cut by the map edge counts its missing cells
as blocked). A :class:`UserWarning` is raised when the coarse map splits the largest
4-connected free region of the fine map into pieces, i.e. when a passage that connected the
mission space was closed.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from gatherzoo.utils.checks import integer, number, one_of
from gatherzoo.utils.project_files import project_folder

__all__ = [
    "MAPS_DIR",
    "GridMap",
    "MapFormatError",
    "from_ascii",
    "load_map",
    "mission_space",
    "resolve_map_path",
    "save_map",
]

#: Maps made by this project: the top-level ``maps/`` of the repository, or its copy inside an
#: installed package (see :mod:`gatherzoo.utils.project_files`).
MAPS_DIR = project_folder("maps")

_FOUR = ndimage.generate_binary_structure(2, 1)
_MAP_SUFFIXES = (".map", ".yaml", ".yml", ".png", ".pgm", ".bmp", ".txt")
_FREE_CHARS = frozenset(".GS")
_MAP_CHARS = frozenset(".GS#@TOW")


class MapFormatError(ValueError):
    """A map file that cannot be read; the message names the file and what was expected."""


@dataclass(frozen=True, eq=False)
class GridMap:
    """A frozen occupancy grid: ``free[row, col]`` is True where a robot may stand."""

    free: np.ndarray
    name: str = "map"
    resolution: float | None = None
    source: Path | None = None
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        free = np.array(self.free, dtype=bool, copy=True)
        if free.ndim != 2 or free.shape[0] < 1 or free.shape[1] < 1:
            raise ValueError(f"GridMap.free: expected a non-empty 2-D array, got {free.shape}")
        number("GridMap.resolution (m/cell)", self.resolution, positive=True, optional=True)
        free.setflags(write=False)
        object.__setattr__(self, "free", free)
        if self.source is not None:
            object.__setattr__(self, "source", Path(self.source))
        object.__setattr__(self, "_hash", hash((free.shape, free.tobytes())))

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.free.shape[0]), int(self.free.shape[1]))

    @property
    def rows(self) -> int:
        return self.shape[0]

    @property
    def cols(self) -> int:
        return self.shape[1]

    @property
    def free_cells(self) -> int:
        return int(self.free.sum())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, GridMap) and np.array_equal(self.free, other.free)

    def __hash__(self) -> int:
        return self._hash

    def is_free(self, cell: tuple[int, int]) -> bool:
        r, c = cell
        return 0 <= r < self.rows and 0 <= c < self.cols and bool(self.free[r, c])

    def downsample(self, factor: int) -> GridMap:
        """Coarsen by ``factor``: a coarse cell is free when more than half its block is free.

        Blocks cut by the right or bottom edge count their missing cells as blocked. Warns
        (``UserWarning``) when the largest 4-connected free region falls into several pieces.
        """
        factor = integer("downsample factor", factor, low=1)
        if factor == 1:
            return self
        rows = -(-self.rows // factor)
        cols = -(-self.cols // factor)
        padded = np.zeros((rows * factor, cols * factor), dtype=np.int32)
        padded[: self.rows, : self.cols] = self.free
        counts = padded.reshape(rows, factor, cols, factor).sum(axis=(1, 3))
        coarse = counts * 2 > factor * factor
        fine_labels, n_fine = ndimage.label(self.free, structure=_FOUR)
        if n_fine:
            largest = np.argmax(np.bincount(fine_labels.ravel())[1:]) + 1
            fine_big = np.zeros(padded.shape, dtype=bool)
            fine_big[: self.rows, : self.cols] = fine_labels == largest
            hit = fine_big.reshape(rows, factor, cols, factor).any(axis=(1, 3)) & coarse
            coarse_labels, _ = ndimage.label(coarse, structure=_FOUR)
            pieces = np.unique(coarse_labels[hit])
            pieces = pieces[pieces > 0]
            if len(pieces) > 1:
                warnings.warn(
                    f"downsample({factor}) of map {self.name!r} splits its largest free "
                    f"region into {len(pieces)} pieces: a passage narrower than the block "
                    "was closed",
                    UserWarning,
                    stacklevel=2,
                )
        res = None if self.resolution is None else self.resolution * factor
        return GridMap(coarse, name=f"{self.name}/{factor}", resolution=res, source=self.source)

    def to_ascii(self) -> str:
        return "\n".join("".join("." if f else "#" for f in row) for row in self.free) + "\n"


def mission_space(free: np.ndarray, oc: tuple[int, int] | None = None) -> tuple[np.ndarray, int]:
    """The free region 4-connected to ``oc`` (the largest region when ``oc`` is None).

    ``free`` is a boolean grid or a :class:`GridMap`.

    Returns ``(mask, dropped)``: the mission mask and the number of free cells left out.
    Raises ``ValueError`` naming the cell when ``oc`` is outside the grid or not free.
    """
    free = np.asarray(getattr(free, "free", free), dtype=bool)
    if free.ndim != 2:
        raise ValueError(f"mission_space: expected a 2-D grid, got shape {free.shape}")
    labels, n = ndimage.label(free, structure=_FOUR)
    if n == 0:
        raise ValueError("mission_space: the map has no free cell")
    if oc is None:
        target = int(np.argmax(np.bincount(labels.ravel())[1:]) + 1)
    else:
        r, c = int(oc[0]), int(oc[1])
        if not (0 <= r < free.shape[0] and 0 <= c < free.shape[1]):
            raise ValueError(f"oc {(r, c)} is outside the {free.shape[0]}x{free.shape[1]} grid")
        if not free[r, c]:
            raise ValueError(f"oc {(r, c)} is on an obstacle (not a free cell)")
        target = int(labels[r, c])
    mask = labels == target
    return mask, int(free.sum() - mask.sum())


# --------------------------------------------------------------------------- readers


def from_ascii(text: str, name: str = "ascii") -> GridMap:
    """Parse the ASCII form: ``.`` free, ``#`` obstacle (see the module docstring)."""
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln != ""]
    if not lines:
        raise MapFormatError(f"{name}: empty ASCII map")
    width = len(lines[0])
    for i, ln in enumerate(lines):
        if len(ln) != width:
            raise MapFormatError(
                f"{name}: ASCII row {i} has {len(ln)} characters, expected {width}"
            )
        bad = set(ln) - _MAP_CHARS
        if bad:
            raise MapFormatError(
                f"{name}: ASCII row {i} has characters {sorted(bad)}; expected '.' or '#'"
            )
    return GridMap(_chars_to_free(lines), name=name)


def _chars_to_free(lines: list[str]) -> np.ndarray:
    codes = np.frombuffer("".join(lines).encode("ascii"), dtype=np.uint8)
    free = np.isin(codes, np.frombuffer("".join(sorted(_FREE_CHARS)).encode(), dtype=np.uint8))
    return free.reshape(len(lines), len(lines[0]))


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise MapFormatError(
            f"{path}: not a text map file ({exc.reason} at byte {exc.start})"
        ) from None


def _read_movingai(path: Path) -> GridMap:
    lines = _read_text(path).splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise MapFormatError(f"{path}: bad MovingAI header line {i + 1}: {lines[i]!r}")
        i += 1
    if i == len(lines):
        raise MapFormatError(f"{path}: MovingAI file without a 'map' line")
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError) as exc:
        raise MapFormatError(f"{path}: MovingAI header needs integer height and width") from exc
    if header.get("type", "octile") != "octile":
        raise MapFormatError(f"{path}: MovingAI type {header['type']!r}, expected 'octile'")
    if height < 1 or width < 1:
        raise MapFormatError(f"{path}: MovingAI height {height} and width {width} must be >= 1")
    body = [r.rstrip() for r in lines[i + 1 :]]
    while body and body[-1] == "":
        body.pop()
    if len(body) != height:
        raise MapFormatError(f"{path}: header says {height} rows, the map has {len(body)}")
    for k, r in enumerate(body):
        if len(r) != width:
            raise MapFormatError(
                f"{path}: map row {k} has {len(r)} characters, header says width {width}"
            )
        if not r.isascii():
            raise MapFormatError(f"{path}: map row {k} has non-ASCII characters")
    return GridMap(_chars_to_free(body), name=path.stem, source=path)


def _read_image(path: Path, threshold: int = 128) -> np.ndarray:
    from PIL import Image

    try:
        with Image.open(path) as img:
            return np.asarray(img.convert("L"), dtype=np.uint8)
    except (OSError, ValueError) as exc:
        raise MapFormatError(f"{path}: cannot read image ({exc})") from exc


def _read_ros(path: Path) -> GridMap:
    import yaml

    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8", errors="replace"))
    except yaml.YAMLError as exc:
        raise MapFormatError(f"{path}: invalid YAML ({exc})") from exc
    if not isinstance(meta, dict) or "image" not in meta:
        raise MapFormatError(f"{path}: ROS map YAML needs an 'image' field")
    try:
        negate = int(meta.get("negate", 0))
        occ = float(meta.get("occupied_thresh", 0.65))
        free_t = float(meta.get("free_thresh", 0.196))
        res = float(meta["resolution"]) if "resolution" in meta else None
    except (TypeError, ValueError) as exc:
        raise MapFormatError(
            f"{path}: negate, occupied_thresh, free_thresh, resolution must be numbers"
        ) from exc
    one_of(f"{path}: negate =", negate, (0, 1), MapFormatError)
    if not 0.0 <= free_t <= occ <= 1.0:
        raise MapFormatError(
            f"{path}: expected 0 <= free_thresh ({free_t}) <= occupied_thresh ({occ}) <= 1"
        )
    if res is not None:
        number(f"{path}: resolution (m/cell) =", res, positive=True, error=MapFormatError)
    mode = str(meta.get("mode", "trinary")).lower()
    one_of(f"{path}: mode", mode, ("trinary", "scale"), MapFormatError)
    image = (path.parent / str(meta["image"])).resolve()
    if not image.exists():
        raise MapFormatError(f"{path}: image file {image} not found")
    try:
        pix = _read_image(image).astype(np.float64)
    except MapFormatError as exc:
        raise MapFormatError(f"{path}: {exc}") from None
    p = pix / 255.0 if negate else (255.0 - pix) / 255.0
    free = p < free_t
    return GridMap(free, name=path.stem, resolution=res, source=path)


def load_map(path: str | Path, *, threshold: int = 128) -> GridMap:
    """Load a map, choosing the reader by suffix (see the module docstring)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"map file {p} not found")
    integer("load_map threshold", threshold, low=0, high=256)
    suffix = one_of(f"{p}: unknown map suffix", p.suffix.lower(), _MAP_SUFFIXES, MapFormatError)
    if suffix in (".yaml", ".yml"):
        return _read_ros(p)
    if suffix == ".map":
        return _read_movingai(p)
    if suffix in (".png", ".pgm", ".bmp"):
        arr = _read_image(p)
        return GridMap(arr >= threshold, name=p.stem, source=p)
    gm = from_ascii(_read_text(p), name=f"{p}")  # the one suffix left: .txt
    return GridMap(gm.free, name=p.stem, source=p)


def resolve_map_path(name: str | Path, base: Path | None = None) -> Path:
    """A path as given, relative to ``base``, or a name in ``maps/`` (suffix optional)."""
    p = Path(name)
    candidates = [p] if p.is_absolute() else []
    if not p.is_absolute():
        if base is not None:
            candidates.append(base / p)
        candidates += [Path.cwd() / p, MAPS_DIR / p]
        if p.suffix == "":
            candidates += [MAPS_DIR / f"{p}{s}" for s in _MAP_SUFFIXES]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    folder = next((c for c in candidates if c.is_dir()), None)
    if folder is not None:
        inside = sorted(str(f) for f in folder.iterdir() if f.suffix.lower() in _MAP_SUFFIXES)
        hint = f": give the map file, e.g. {inside[0]!r}" if inside else ""
        raise MapFormatError(
            f"map {str(name)!r}: {str(folder)!r} is a folder; expected a map file "
            f"({', '.join(_MAP_SUFFIXES)}){hint}"
        )
    raise FileNotFoundError(
        f"map {str(name)!r} not found (looked at {', '.join(str(c) for c in candidates)})"
    )


# --------------------------------------------------------------------------- writers


def save_map(grid: GridMap, path: str | Path) -> Path:
    """Write ``.map`` (MovingAI octile), ``.png`` (white free, black blocked) or ``.txt``."""
    p = Path(path)
    suffix = p.suffix.lower()
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    if suffix == ".map":
        rows = "\n".join("".join("." if f else "@" for f in row) for row in grid.free)
        tmp.write_text(f"type octile\nheight {grid.rows}\nwidth {grid.cols}\nmap\n{rows}\n")
    elif suffix == ".txt":
        tmp.write_text(grid.to_ascii())
    elif suffix in (".png", ".pgm"):
        from PIL import Image

        Image.fromarray(np.where(grid.free, 255, 0).astype(np.uint8)).save(
            tmp, format="PNG" if suffix == ".png" else "PPM"
        )
    else:
        raise MapFormatError(
            f"{p}: cannot write suffix {suffix!r}; expected .map, .png, .pgm or .txt"
        )
    tmp.replace(p)
    return p
