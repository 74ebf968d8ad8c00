"""Drawing the world: ``rgb_array`` frames in numpy, ``ansi`` text, and a ``human`` window.

Kept apart from the dynamics and imported lazily by the env. ``rgb_array`` never needs a
display; ``human`` imports pygame only when the first frame is shown (extra ``human``).

Legend of the frames: mission cells white, obstacles dark grey, free cells outside the mission
light grey, the OC's link area (within ``d_com`` with line of sight) pale amber, the OC a
black square; open requests red squares (orange while being gathered); workers blue discs,
collectors green discs with their ``d_com`` ring, disabled agents grey; a gold centre marks
an agent holding packages; magenta lines are transmissions in progress.
"""

from __future__ import annotations

import functools

import numpy as np

from gatherzoo.mission.layout import Layout
from gatherzoo.mission.world import OC, RequestState, Role, World

__all__ = ["COLORS", "HumanWindow", "ansi", "frame_scale", "rgb_frame"]

COLORS = {
    "free": (250, 250, 250),
    "obstacle": (60, 60, 60),
    "outside": (185, 185, 185),
    "oc_link": (255, 240, 200),
    "oc": (0, 0, 0),
    "request": (220, 30, 30),
    "claimed": (255, 140, 0),
    "worker": (30, 90, 220),
    "collector": (20, 150, 60),
    "ring": (150, 215, 160),
    "disabled": (130, 130, 130),
    "held": (240, 190, 0),
    "link": (200, 0, 200),
}


def frame_scale(rows: int, cols: int) -> int:
    """Pixels per cell: the largest map side drawn at about 600 px (1 to 20 px per cell)."""
    return max(1, min(20, 600 // max(rows, cols)))


def _color(name: str) -> np.ndarray:
    return np.array(COLORS[name], dtype=np.uint8)


@functools.lru_cache(maxsize=8)
def _background(layout: Layout, scale: int) -> np.ndarray:
    img = np.empty((layout.rows, layout.cols, 3), dtype=np.uint8)
    img[:] = _color("outside")
    img[~layout.grid.free] = _color("obstacle")
    img[layout.mission] = _color("free")
    img[layout.oc_link] = _color("oc_link")
    big = np.repeat(np.repeat(img, scale, axis=0), scale, axis=1)
    big.setflags(write=False)
    return big


@functools.lru_cache(maxsize=32)
def _offsets(kind: str, radius: float) -> np.ndarray:
    r = int(np.ceil(radius))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    d = np.hypot(yy, xx)
    if kind == "disc":
        keep = d <= radius + 1e-9
    elif kind == "ring":
        keep = np.abs(d - radius) <= 0.5
    else:  # square
        keep = np.ones_like(d, dtype=bool)
    return np.stack([yy[keep], xx[keep]], axis=1)


def _stamp(img: np.ndarray, centres: np.ndarray, offsets: np.ndarray, color: np.ndarray) -> None:
    if len(centres) == 0:
        return
    pts = (centres[:, None, :] + offsets[None, :, :]).reshape(-1, 2)
    ok = (pts[:, 0] >= 0) & (pts[:, 0] < img.shape[0]) & (pts[:, 1] >= 0)
    ok &= pts[:, 1] < img.shape[1]
    img[pts[ok, 0], pts[ok, 1]] = color


def _line(img: np.ndarray, a: np.ndarray, b: np.ndarray, color: np.ndarray) -> None:
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
    yy = np.rint(np.linspace(a[0], b[0], n)).astype(np.int64)
    xx = np.rint(np.linspace(a[1], b[1], n)).astype(np.int64)
    img[yy, xx] = color


def rgb_frame(world: World, scale: int | None = None) -> np.ndarray:
    """An ``(rows * s, cols * s, 3)`` uint8 image of the world (``s`` = :func:`frame_scale`)."""
    lay = world.layout
    s = frame_scale(lay.rows, lay.cols) if scale is None else int(scale)
    if s < 1:
        raise ValueError(f"scale {scale!r}: expected an integer >= 1")
    img = _background(lay, s).copy()

    def centre(cells: np.ndarray) -> np.ndarray:
        return np.asarray(cells, dtype=np.int64).reshape(-1, 2) * s + s // 2

    en = world.enabled
    col = world.role == Role.COLLECTOR
    _stamp(img, centre(world.pos[col & en]), _offsets("ring", lay.d_com * s), _color("ring"))
    for i in np.flatnonzero(world.tx_slot >= 0):
        j = world.tx_to[i]
        dest = np.asarray(lay.oc) if j == OC else world.pos[j]
        _line(img, centre(world.pos[i])[0], centre(dest)[0], _color("link"))
    half = max(1.0, 0.35 * s) if s > 2 else 1.0
    _stamp(img, centre(np.asarray([lay.oc])), _offsets("square", max(2.0, 0.6 * s)), _color("oc"))
    open_ = world.slot_state == RequestState.OPEN
    claimed = open_ & (world.slot_claim >= 0)
    sq = _offsets("square", half)
    _stamp(img, centre(world.slot_cell[open_ & ~claimed]), sq, _color("request"))
    _stamp(img, centre(world.slot_cell[claimed]), sq, _color("claimed"))
    disc = _offsets("disc", max(2.5, 0.45 * s))
    _stamp(img, centre(world.pos[~col & en]), disc, _color("worker"))
    _stamp(img, centre(world.pos[col & en]), disc, _color("collector"))
    _stamp(img, centre(world.pos[~en]), disc, _color("disabled"))
    held_r = 0.18 * s if s >= 8 else 0.5  # one pixel on small frames
    _stamp(img, centre(world.pos[world.held > 0]), _offsets("disc", held_r), _color("held"))
    return img


def ansi(world: World) -> str:
    """A text picture: ``#`` obstacle, ``:`` free off-mission, ``.`` mission, ``O`` the OC,
    ``*`` open request (``+`` being gathered), ``w``/``c`` worker/collector (capital when
    holding packages), ``x`` disabled, a digit when several agents share a cell."""
    lay = world.layout
    grid = np.full((lay.rows, lay.cols), ":", dtype="<U1")
    grid[~lay.grid.free] = "#"
    grid[lay.mission] = "."
    grid[lay.oc] = "O"
    for s in np.flatnonzero(world.slot_state == RequestState.OPEN):
        r, c = world.slot_cell[s]
        grid[r, c] = "+" if world.slot_claim[s] >= 0 else "*"
    count: dict[tuple[int, int], int] = {}
    for i in range(world.n):
        cell = (int(world.pos[i, 0]), int(world.pos[i, 1]))
        count[cell] = count.get(cell, 0) + 1
        if count[cell] > 1:
            grid[cell] = str(min(count[cell], 9))
            continue
        ch = "x" if not world.enabled[i] else ("c" if world.role[i] == Role.COLLECTOR else "w")
        grid[cell] = ch.upper() if (world.held[i] > 0 and ch != "x") else ch
    m = world.metrics()
    mean = f"{m['mean_refresh']:.1f}s" if m["deliveries"] else "-"
    head = (
        f"t={m['t']:.1f}s step={m['step']} deliveries={m['deliveries']} mean_refresh={mean} "
        f"held={m['held_total']} in_flight={m['in_flight']}"
    )
    return head + "\n" + "\n".join("".join(row) for row in grid) + "\n"


class HumanWindow:
    """A pygame window showing frames at ``fps`` (pygame is imported on first use)."""

    def __init__(self, fps: int) -> None:
        try:
            import pygame
        except ImportError as exc:  # pragma: no cover - depends on the extra
            raise ImportError(
                "render_mode='human' needs pygame: pip install 'gatherzoo[human]'"
            ) from exc
        self._pg = pygame
        self.fps = fps
        self._screen = None
        self._clock = pygame.time.Clock()

    def show(self, frame: np.ndarray) -> None:
        pg = self._pg
        if self._screen is None:
            pg.init()
            pg.display.set_caption("gatherzoo DataGathering-v0")
            self._screen = pg.display.set_mode((frame.shape[1], frame.shape[0]))
        pg.event.pump()
        surf = pg.surfarray.make_surface(np.ascontiguousarray(frame.transpose(1, 0, 2)))
        self._screen.blit(surf, (0, 0))
        pg.display.flip()
        self._clock.tick(self.fps)

    def close(self) -> None:
        if self._screen is not None:
            self._pg.display.quit()
            self._screen = None
