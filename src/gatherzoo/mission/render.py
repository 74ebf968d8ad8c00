"""Drawing the world (Sect. 3.1, 6.2): ``rgb_array`` frames, ``ansi`` text, a ``human`` window.

Kept apart from the dynamics and imported lazily by the env (never on the step path).
``rgb_array`` never needs a display; ``human`` imports pygame only when the first frame is
shown (extra ``human``). The same frames go to ``rgb_array``, ``human``, ``gatherzoo record``
and the demo's GIF.

A frame has three bands (:func:`rgb_frame`):

* **heads-up line** on top (:func:`hud`, :func:`hud_items`): elapsed time over ``t_mission``,
  deliveries, mean refresh time (``-`` before the first delivery), packages held by the team
  (and how many are being sent), open requests over M. Each item has a fixed slot sized for
  its widest value, so nothing moves or wraps differently during an episode and the frame
  size stays constant.
* **the map**, ``scale`` pixels per cell (:func:`frame_scale`: the largest side at about 900
  px, 1 to 20 px per cell; paper-a's 220 x 300 cells at 3 px). Mission cells white, obstacles
  dark grey, free cells outside the mission light grey, the OC's link area (within ``d_com``
  with line of sight) pale amber, the OC a black square; open requests red squares (orange
  while being gathered); workers blue discs, collectors green discs with their ``d_com``
  ring, disabled agents grey; a gold centre marks an agent holding packages; magenta lines
  are transmissions in progress (sender to receiver; a magenta circle when both share a
  cell); a number beside a disc counts the agents sharing its cell. Markers have a minimum
  size in pixels (an agent is at least 11 px across), so they read on maps drawn at 1-3 px
  per cell.
* **legend** at the bottom, one entry per marker, flowed into rows that fit the width.

Optional **plan overlay** (:class:`~gatherzoo.mission.overlay.Overlay`, off by default; set
with :meth:`DataGatheringEnv.set_overlay <gatherzoo.mission.data_gathering.DataGatheringEnv.
set_overlay>`): worker segments tinted (adjacent segments in different tints), collector
paths as teal lines, workers' meeting cells as teal diamonds.
:func:`~gatherzoo.mission.overlay.overlay_from_plan` builds one from anything shaped like the
planner's ``Plan`` (the env does not import the planner).

Colours: every pixel of a frame is one of :data:`COLORS` (text is drawn without antialiasing,
shapes are not antialiased), so a GIF quantised to that palette keeps them exactly.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from gatherzoo.mission.layout import Layout
from gatherzoo.mission.overlay import (
    OVERLAY_LAYERS,
    Overlay,
    OverlayLayer,
    check_overlay,
    overlay_from_plan,
    tint_index,
)
from gatherzoo.mission.world import OC, RequestState, Role, World
from gatherzoo.utils.checks import integer

if TYPE_CHECKING:  # pragma: no cover
    from PIL import Image, ImageDraw, ImageFont

__all__ = [
    "COLORS",
    "OVERLAY_LAYERS",
    "Hud",
    "HumanWindow",
    "Overlay",
    "OverlayLayer",
    "ansi",
    "check_overlay",
    "frame_scale",
    "hud",
    "hud_items",
    "legend_entries",
    "overlay_from_plan",
    "rgb_frame",
]

Rgb = tuple[int, int, int]

COLORS: dict[str, Rgb] = {
    "free": (250, 250, 250),
    "obstacle": (60, 60, 60),
    "outside": (185, 185, 185),
    "oc_link": (255, 240, 200),
    "oc": (0, 0, 0),
    "request": (220, 30, 30),
    "claimed": (255, 140, 0),
    "worker": (30, 90, 220),
    "collector": (20, 150, 60),
    "ring": (70, 170, 95),
    "disabled": (130, 130, 130),
    "held": (240, 190, 0),
    "link": (200, 0, 200),
    "panel": (232, 232, 232),
    "text": (20, 20, 20),
    "path": (0, 128, 128),
    "tint0": (255, 222, 222),
    "tint1": (214, 230, 255),
    "tint2": (220, 245, 214),
    "tint3": (238, 220, 250),
    "tint4": (210, 243, 243),
    "tint5": (250, 228, 240),
}
_TINTS = tuple(k for k in COLORS if k.startswith("tint"))
_FONT_SIZE = 13
_LINE = 18  # text line height in px
_PAD = 6  # margins and gaps in px
_MIN_PANEL_WIDTH = 320  # a frame is at least this wide (narrow maps get a wider panel)


def frame_scale(rows: int, cols: int) -> int:
    """Pixels per cell: the largest map side drawn at about 900 px (1 to 20 px per cell)."""
    return max(1, min(20, 900 // max(rows, cols)))


@dataclass(frozen=True)
class _Sizes:
    """Marker sizes in pixels at ``scale`` px per cell (with a floor, so they read)."""

    scale: int

    @property
    def agent(self) -> int:
        return max(5, round(0.42 * self.scale))

    @property
    def held(self) -> int:
        return max(2, round(0.42 * self.agent))

    @property
    def request(self) -> int:
        return max(3, round(0.3 * self.scale))

    @property
    def oc(self) -> int:
        return max(5, round(0.55 * self.scale))

    @property
    def line(self) -> int:
        return max(2, self.scale // 5)


# ------------------------------------------------------------------------------- the map
def _rgb(name: str) -> Rgb:
    return COLORS[name]


@functools.lru_cache(maxsize=8)
def _map_background(layout: Layout, scale: int, overlay: Overlay | None) -> Image.Image:
    """The static picture: cells, tints, OC link area, overlay paths and meeting cells."""
    from PIL import Image, ImageDraw

    img = np.empty((layout.rows, layout.cols, 3), dtype=np.uint8)
    img[:] = _rgb("outside")
    img[~layout.grid.free] = _rgb("obstacle")
    img[layout.mission] = _rgb("free")
    if overlay is not None and overlay.segments is not None:
        seg = overlay.segments
        table = np.array([COLORS[t] for t in _TINTS], dtype=np.uint8)
        tint = tint_index(seg, len(_TINTS))
        on = layout.mission & (seg >= 0)
        idx = np.zeros(seg.shape, dtype=np.int64)
        for label, k in tint.items():
            idx[seg == label] = k
        img[on] = table[idx[on]]
    img[layout.oc_link] = _rgb("oc_link")
    big = Image.fromarray(np.repeat(np.repeat(img, scale, axis=0), scale, axis=1))
    if overlay is not None:
        draw = ImageDraw.Draw(big)
        sz = _Sizes(scale)
        for path in overlay.paths:
            pts = [_xy(c, scale) for c in path]
            if len(pts) > 1:
                draw.line(pts, fill=_rgb("path"), width=sz.line)
        if overlay.meetings is not None:
            for cell in overlay.meetings:
                _diamond(draw, _xy(cell, scale), sz.request + 2, _rgb("path"))
    return big


def _xy(cell: Sequence[int] | np.ndarray, s: int) -> tuple[int, int]:
    """Pixel (x, y) of a cell's centre."""
    return int(cell[1]) * s + s // 2, int(cell[0]) * s + s // 2


def _disc(draw: ImageDraw.ImageDraw, xy: tuple[int, int], r: int, fill: Rgb) -> None:
    x, y = xy
    draw.ellipse((x - r, y - r, x + r, y + r), fill=fill)


def _square(draw: ImageDraw.ImageDraw, xy: tuple[int, int], h: int, fill: Rgb) -> None:
    x, y = xy
    draw.rectangle((x - h, y - h, x + h, y + h), fill=fill)


def _diamond(draw: ImageDraw.ImageDraw, xy: tuple[int, int], h: int, color: Rgb) -> None:
    x, y = xy
    draw.polygon([(x, y - h), (x + h, y), (x, y + h), (x - h, y)], outline=color, width=2)


def _draw_world(draw: ImageDraw.ImageDraw, world: World, s: int) -> None:
    """The moving parts, bottom to top: rings, links, OC, requests, agents, held marks, then a
    link circle where sender and receiver share a cell and the count of agents sharing one."""
    lay = world.layout
    sz = _Sizes(s)
    en = world.enabled
    col = world.role == Role.COLLECTOR
    ring = max(1, round(lay.d_com * s))
    ring_w = 1 if s < 3 else 2
    for p in world.pos[col & en]:
        x, y = _xy(p, s)
        draw.ellipse((x - ring, y - ring, x + ring, y + ring), outline=_rgb("ring"), width=ring_w)
    same_cell: list[tuple[int, int]] = []  # a link of length 0 has no line to draw
    for i in np.flatnonzero(world.tx_slot >= 0):
        j = int(world.tx_to[i])
        a, b = _xy(world.pos[i], s), _xy(lay.oc if j == OC else world.pos[j], s)
        if a == b:
            same_cell.append(a)
        else:
            draw.line([a, b], fill=_rgb("link"), width=sz.line)
    _square(draw, _xy(lay.oc, s), sz.oc, _rgb("oc"))
    open_ = world.slot_state == RequestState.OPEN
    claimed = world.slot_claim >= 0
    for k in np.flatnonzero(open_):
        color = _rgb("claimed") if claimed[k] else _rgb("request")
        _square(draw, _xy(world.slot_cell[k], s), sz.request, color)
    for agent in range(world.n):
        name = "disabled" if not en[agent] else ("collector" if col[agent] else "worker")
        _disc(draw, _xy(world.pos[agent], s), sz.agent, _rgb(name))
    for i in np.flatnonzero(world.held > 0):
        _disc(draw, _xy(world.pos[i], s), sz.held, _rgb("held"))
    r = sz.agent + 3
    for x, y in same_cell:
        draw.ellipse((x - r, y - r, x + r, y + r), outline=_rgb("link"), width=2)
    cells, counts = np.unique(world.pos, axis=0, return_counts=True)
    for cell, k in zip(cells[counts > 1], counts[counts > 1]):
        x, y = _xy(cell, s)
        draw.text((x + r, y - r - _LINE // 2), str(k), fill=_rgb("text"), font=_font())


# ---------------------------------------------------------------------------- the panels
@dataclass(frozen=True)
class Hud:
    """The heads-up line's numbers, computed from the world's arrays and ledger."""

    t: float
    t_mission: float
    deliveries: int
    t_refresh: float
    """The executed ``T_refresh`` (s): mean upload period of the uploaders; NaN without one."""
    mean_tau: float
    """Mean ``tau = t_delivery - t_request`` (s) of the deliveries so far; NaN before the first."""
    held: int
    """Packages held by the team (gathered, not yet at the OC)."""
    sending: int
    """Packages in a transmission in progress."""
    open_requests: int
    n_goals: int


def hud(world: World) -> Hud:
    """The heads-up numbers of ``world`` now."""
    taus = world.ledger["tau"]
    return Hud(
        t=float(world.t),
        t_mission=float(world.scenario.t_mission),
        deliveries=len(taus),
        t_refresh=_nan_if_none(world.t_refresh()),
        mean_tau=float(sum(taus) / len(taus)) if taus else math.nan,
        held=int(world.held.sum()),
        sending=int((world.tx_slot >= 0).sum()),
        open_requests=int((world.slot_state == RequestState.OPEN).sum()),
        n_goals=int(world.m),
    )


def _nan_if_none(x: float | None) -> float:
    return math.nan if x is None else float(x)


def hud_items(h: Hud) -> tuple[str, ...]:
    """The heads-up line's items, in drawing order."""
    period = "-" if math.isnan(h.t_refresh) else f"{h.t_refresh:.1f} s"
    mean = "-" if math.isnan(h.mean_tau) else f"{h.mean_tau:.1f} s"
    return (
        f"t {h.t:.1f} s / {h.t_mission:g} s",
        f"deliveries {h.deliveries}",
        f"T_refresh {period}",
        f"mean tau {mean}",
        f"held {h.held} ({h.sending} sending)",
        f"open requests {h.open_requests} / {h.n_goals}",
    )


def _hud_slots(t_mission: float, n_goals: int) -> tuple[str, ...]:
    """The widest text each item can take in an episode (its slot), digits as '0'."""
    widest = Hud(
        t_mission, t_mission, 99_999, t_mission, t_mission, n_goals, n_goals, n_goals, n_goals
    )
    return tuple("".join("0" if ch.isdigit() else ch for ch in s) for s in hud_items(widest))


_LegendIcon = Literal[
    "worker", "collector", "disabled", "held", "request", "claimed", "oc", "oc_link", "ring",
    "link", "segments", "path", "meeting",
]  # fmt: skip


def legend_entries(layers: Collection[OverlayLayer] = ()) -> tuple[tuple[_LegendIcon, str], ...]:
    """``(icon, label)`` per legend entry; the overlay's ``layers`` add theirs."""
    base: list[tuple[_LegendIcon, str]] = [
        ("worker", "worker"),
        ("collector", "collector"),
        ("held", "holding data"),
        ("disabled", "disabled"),
        ("request", "request"),
        ("claimed", "being gathered"),
        ("oc", "OC"),
        ("oc_link", "OC link area"),
        ("ring", "collector d_com"),
        ("link", "transmission"),
    ]
    extra: dict[OverlayLayer, tuple[_LegendIcon, str]] = {
        "segments": ("segments", "worker segments"),
        "paths": ("path", "collector path"),
        "meetings": ("meeting", "meeting cell"),
    }
    return tuple(base + [extra[k] for k in OVERLAY_LAYERS if k in layers])


def _draw_icon(draw: ImageDraw.ImageDraw, icon: _LegendIcon, x: int, y: int) -> None:
    """A legend icon in the ``_LINE`` x ``_LINE`` box at ``(x, y)``."""
    c = (x + _LINE // 2, y + _LINE // 2)
    r = _LINE // 2 - 3
    if icon in ("worker", "collector", "disabled"):
        _disc(draw, c, r, _rgb(icon))
    elif icon == "held":
        _disc(draw, c, r, _rgb("worker"))
        _disc(draw, c, max(2, round(0.42 * r)), _rgb("held"))
    elif icon in ("request", "claimed", "oc"):
        _square(draw, c, r - 1, _rgb(icon))
    elif icon == "oc_link":
        draw.rectangle((c[0] - r, c[1] - r, c[0] + r, c[1] + r), fill=_rgb("oc_link"))
        draw.rectangle((c[0] - r, c[1] - r, c[0] + r, c[1] + r), outline=_rgb("outside"))
    elif icon == "ring":
        draw.ellipse((c[0] - r, c[1] - r, c[0] + r, c[1] + r), outline=_rgb("ring"), width=2)
    elif icon in ("link", "path"):
        draw.line([(x + 1, c[1]), (x + _LINE - 2, c[1])], fill=_rgb(icon), width=3)
    elif icon == "segments":
        w = (2 * r + 1) // 3
        for k in range(3):
            x0 = c[0] - r + k * w
            draw.rectangle((x0, c[1] - r, x0 + w - 1, c[1] + r), fill=COLORS[_TINTS[k]])
        draw.rectangle(
            (c[0] - r, c[1] - r, c[0] - r + 3 * w - 1, c[1] + r), outline=_rgb("outside")
        )
    else:  # meeting
        _diamond(draw, c, r, _rgb("path"))


@functools.lru_cache(maxsize=1)
def _font() -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    """Pillow's own default font (no font files needed): its scalable one where FreeType is
    available (Pillow >= 10.1), else its fixed bitmap one."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=_FONT_SIZE)
    except TypeError:  # pragma: no cover - Pillow 10.0 takes no size
        return ImageFont.load_default()


def _text_width(text: str) -> int:
    return math.ceil(_font().getlength(text))


def _flow(widths: Sequence[int], width: int) -> list[tuple[int, int]]:
    """Left-to-right rows: ``(x, row)`` of each box of ``widths`` within ``width`` px."""
    out: list[tuple[int, int]] = []
    x, row = _PAD, 0
    for w in widths:
        if x > _PAD and x + w > width - _PAD:
            x, row = _PAD, row + 1
        out.append((x, row))
        x += w + 2 * _PAD
    return out


@dataclass(frozen=True)
class _Chrome:
    """The frame without the world: panel bands, legend, and where the HUD items go."""

    image: Image.Image
    map_top: int
    hud_at: tuple[tuple[int, int], ...]


@functools.lru_cache(maxsize=8)
def _chrome(
    map_w: int, map_h: int, t_mission: float, n_goals: int, layers: tuple[OverlayLayer, ...]
) -> _Chrome:
    from PIL import Image, ImageDraw

    width = max(map_w, _MIN_PANEL_WIDTH)
    slots = _flow([_text_width(s) for s in _hud_slots(t_mission, n_goals)], width)
    hud_h = (1 + max(r for _, r in slots)) * _LINE + _PAD
    entries = legend_entries(layers)
    boxes = _flow([_LINE + 3 + _text_width(label) for _, label in entries], width)
    legend_h = (1 + max(r for _, r in boxes)) * _LINE + _PAD
    img = Image.new("RGB", (width, hud_h + map_h + legend_h), _rgb("panel"))
    draw = ImageDraw.Draw(img)
    draw.fontmode = "1"  # no antialiasing: text pixels stay in the palette
    top = hud_h + map_h + _PAD // 2
    for (icon, label), (x, row) in zip(entries, boxes):
        y = top + row * _LINE
        _draw_icon(draw, icon, x, y)
        draw.text((x + _LINE + 3, y + 2), label, fill=_rgb("text"), font=_font())
    hud_at = tuple((x, _PAD // 2 + row * _LINE + 2) for x, row in slots)
    return _Chrome(img, hud_h, hud_at)


def rgb_frame(
    world: World,
    scale: int | None = None,
    overlay: Overlay | None = None,
    *,
    panels: bool = True,
) -> np.ndarray:
    """The world as an ``(H, W, 3)`` uint8 image: the heads-up line, the map at ``scale`` px
    per cell (default :func:`frame_scale`) with ``overlay`` under the agents, and the legend.
    ``panels=False`` gives the map alone (``rows * scale`` x ``cols * scale``)."""
    from PIL import ImageDraw

    lay = world.layout
    scale = integer("scale", scale, low=1, optional=True)
    s = frame_scale(lay.rows, lay.cols) if scale is None else scale
    if overlay is not None:
        check_overlay(overlay, lay)
    img = _map_background(lay, s, overlay).copy()
    draw = ImageDraw.Draw(img)
    draw.fontmode = "1"  # no antialiasing: text pixels stay in the palette
    _draw_world(draw, world, s)
    if not panels:
        return np.array(img)
    layers = overlay.layers if overlay is not None else ()
    ch = _chrome(img.width, img.height, float(world.scenario.t_mission), world.m, layers)
    frame = ch.image.copy()
    frame.paste(img, (0, ch.map_top))
    draw = ImageDraw.Draw(frame)
    draw.fontmode = "1"
    for text, xy in zip(hud_items(hud(world)), ch.hud_at):
        draw.text(xy, text, fill=_rgb("text"), font=_font())
    return np.array(frame)


# --------------------------------------------------------------------------------- text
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
    h = hud(world)
    period = "-" if math.isnan(h.t_refresh) else f"{h.t_refresh:.1f}s"
    mean = "-" if math.isnan(h.mean_tau) else f"{h.mean_tau:.1f}s"
    head = (
        f"t={h.t:.1f}s step={world.k} deliveries={h.deliveries} t_refresh={period} "
        f"mean_tau={mean} "
        f"held={h.held} in_flight={h.sending} open={h.open_requests}"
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
        self._screen: Any = None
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
