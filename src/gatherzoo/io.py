"""Output helpers shared by the commands, the benchmarks and the experiments.

Numbers for table cells, JSON on standard output (numpy scalars and arrays converted), and
episode frames to GIF (Pillow, quantised to the renderer's fixed palette so colours do not
flicker) or MP4 (imageio with its ffmpeg plugin, extra ``video``).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from PIL import Image

VIDEO_FORMATS = (".gif", ".mp4")


def fmt(x: float | None, digits: int = 1) -> str:
    """A number for a table cell, ``-`` when missing (None or NaN)."""
    return "-" if x is None or math.isnan(x) else f"{x:.{digits}f}"


def to_jsonable(o: Any) -> Any:
    """``json.dump``'s ``default``: numpy scalars and arrays to Python, anything else to str."""
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def print_json(obj: Any) -> None:
    """``obj`` as indented JSON on standard output."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False, default=to_jsonable)
    sys.stdout.write("\n")


def _palette_image() -> Image.Image:
    from PIL import Image

    from gatherzoo.mission.render import COLORS

    flat: list[int] = []
    for rgb in COLORS.values():
        flat += list(rgb)
    flat += flat[-3:] * (256 - len(COLORS))
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat)
    return pal


def write_gif(frames: Sequence[np.ndarray], out: Path, fps: float) -> None:
    """Frames as a looping GIF at ``fps`` frames per second."""
    from PIL import Image

    pal = _palette_image()
    images = [Image.fromarray(f).quantize(palette=pal, dither=Image.Dither.NONE) for f in frames]
    duration = max(20, round(1000.0 / fps))
    images[0].save(out, save_all=True, append_images=images[1:], duration=duration, loop=0)


def write_mp4(frames: Sequence[np.ndarray], out: Path, fps: float) -> None:
    """Frames as an H.264 MP4 (sizes padded to even numbers)."""
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise ValueError("an .mp4 output needs imageio and imageio-ffmpeg (extra 'video')") from exc
    h, w = frames[0].shape[:2]
    pad = ((0, h % 2), (0, w % 2), (0, 0))  # H.264 wants even sizes
    with imageio.get_writer(out, fps=fps, macro_block_size=1) as writer:
        for f in frames:
            writer.append_data(np.pad(f, pad, mode="edge"))  # type: ignore[attr-defined]


def write_video(frames: Sequence[np.ndarray], out: Path, fps: float) -> None:
    """GIF or MP4 by the suffix of ``out`` (its folder is created)."""
    suffix = out.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise ValueError(f"{out}: expected a file ending in {' or '.join(VIDEO_FORMATS)}")
    if not frames:
        raise ValueError(f"{out}: no frames to write")
    out.parent.mkdir(parents=True, exist_ok=True)
    (write_gif if suffix == ".gif" else write_mp4)(frames, out, fps)
