"""One episode of a policy as frames (the pictures of Sect. 7's missions): ``gatherzoo record``
and the demo's GIF.

Frames come from ``env.render()`` (``render_mode="rgb_array"``): the heads-up line, the map
and the legend of :mod:`gatherzoo.mission.render`. A policy that executes a planner's ``Plan``
(it has a ``plan`` attribute holding one after its reset: ``expert``, ``direct``) gets the
plan overlay (segments, collector paths, meeting cells) unless ``overlay=False``; the env
keeps the overlay after the episode. A frame is kept after the reset, after every ``every``-th
step and after the last step.

:func:`write_video` writes frames as a GIF (Pillow, quantised to the renderer's fixed palette
so colours do not flicker) or an MP4 (imageio with its ffmpeg plugin, extra ``video``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gatherzoo.mission.overlay import overlay_from_plan
from gatherzoo.planner.plan import Plan
from gatherzoo.policies.base import Policy, RunSummary, run_episode
from gatherzoo.utils.checks import integer
from gatherzoo.utils.io import atomic_path

if TYPE_CHECKING:  # pragma: no cover
    from PIL import Image

    from gatherzoo.mission.data_gathering import DataGatheringEnv

__all__ = ["VIDEO_FORMATS", "Recording", "plan_of", "record_episode", "write_gif", "write_video"]

VIDEO_FORMATS = (".gif", ".mp4")


@dataclass
class Recording:
    """The frames of one episode and its summary (:func:`gatherzoo.policies.run_episode`)."""

    frames: list[np.ndarray]
    summary: RunSummary
    overlay: bool
    """Whether the frames carry a plan overlay."""


def plan_of(policy: Policy) -> Plan | None:
    """The plan a policy executes (``policy.plan``), or None for a policy without one."""
    plan = getattr(policy, "plan", None)
    return plan if isinstance(plan, Plan) else None


def record_episode(
    env: DataGatheringEnv,
    policy: Policy,
    *,
    seed: int | None = None,
    every: int = 1,
    max_steps: int | None = None,
    overlay: bool = True,
) -> Recording:
    """Run one episode of ``policy`` in ``env`` and keep its ``env.render()`` frames."""
    if env.render_mode != "rgb_array":
        raise ValueError(
            f"record_episode: env render_mode {env.render_mode!r}, expected 'rgb_array'"
        )
    every = integer("every", every, low=1)
    frames: list[np.ndarray] = []
    calls = 0
    shown = False

    def grab(e: DataGatheringEnv) -> None:
        nonlocal calls, shown
        if calls == 0 and overlay:
            plan = plan_of(policy)  # known once the policy has been reset
            if plan is not None:
                e.set_overlay(overlay_from_plan(plan))
                shown = True
        if calls % every == 0 or not e.agents or calls == max_steps:
            frame = e.render()
            assert isinstance(frame, np.ndarray)
            frames.append(frame)
        calls += 1

    summary = run_episode(env, policy, seed=seed, max_steps=max_steps, on_step=grab)
    return Recording(frames=frames, summary=summary, overlay=shown)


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
    with atomic_path(out) as tmp:
        images[0].save(tmp, save_all=True, append_images=images[1:], duration=duration, loop=0)


def write_mp4(frames: Sequence[np.ndarray], out: Path, fps: float) -> None:
    """Frames as an H.264 MP4 (sizes padded to even numbers)."""
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise ValueError("an .mp4 output needs imageio and imageio-ffmpeg (extra 'video')") from exc
    h, w = frames[0].shape[:2]
    pad = ((0, h % 2), (0, w % 2), (0, 0))  # H.264 wants even sizes
    with atomic_path(out) as tmp, imageio.get_writer(tmp, fps=fps, macro_block_size=1) as writer:
        for f in frames:
            writer.append_data(np.pad(f, pad, mode="edge"))  # type: ignore[attr-defined, unused-ignore]


def write_video(frames: Sequence[np.ndarray], out: Path, fps: float) -> None:
    """GIF or MP4 by the suffix of ``out`` (its folder is created)."""
    suffix = out.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise ValueError(f"{out}: expected a file ending in {' or '.join(VIDEO_FORMATS)}")
    if not frames:
        raise ValueError(f"{out}: no frames to write")
    out.parent.mkdir(parents=True, exist_ok=True)
    (write_gif if suffix == ".gif" else write_mp4)(frames, out, fps)
