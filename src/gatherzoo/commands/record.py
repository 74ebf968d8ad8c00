"""``gatherzoo record``: run one episode of a policy and save its ``rgb_array`` frames.

``gatherzoo record --scenario S --policy random|greedy|... [--seed X] [--set F=V ...]
--out FILE.gif|.mp4 [--fps 10] [--every 1] [--max-steps N] [--scale PX]``

GIF is written with Pillow (frames quantised to the renderer's fixed palette, so colours do
not flicker); MP4 with imageio and its ffmpeg plugin (extra ``video``). Policies are resolved
by name through :func:`gatherzoo.policies.make_policy`. Prints the episode summary as JSON.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from gatherzoo.commands.common import add_scenario_args, print_json, scenario_from_args

if TYPE_CHECKING:  # pragma: no cover
    from PIL import Image

FORMATS = (".gif", ".mp4")


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser)
    parser.add_argument(
        "--policy",
        default="greedy",
        help="a registered policy: random, greedy, expert ... (default greedy)",
    )
    parser.add_argument("--seed", type=int, default=None, help="episode seed (default: scenario)")
    parser.add_argument("--out", required=True, help="output file, .gif or .mp4")
    parser.add_argument("--fps", type=float, default=10.0, help="frames per second (10)")
    parser.add_argument("--every", type=int, default=1, help="keep one frame in EVERY (1)")
    parser.add_argument("--max-steps", type=int, default=None, help="stop after N steps")
    parser.add_argument("--scale", type=int, default=None, help="pixels per cell (auto)")


def _palette_image() -> Image.Image:
    from PIL import Image

    from gatherzoo.env.render import COLORS

    flat: list[int] = []
    for rgb in COLORS.values():
        flat += list(rgb)
    flat += flat[-3:] * (256 - len(COLORS))
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat)
    return pal


def write_gif(frames: list[np.ndarray], out: Path, fps: float) -> None:
    from PIL import Image

    pal = _palette_image()
    images = [Image.fromarray(f).quantize(palette=pal, dither=Image.Dither.NONE) for f in frames]
    duration = max(20, round(1000.0 / fps))
    images[0].save(out, save_all=True, append_images=images[1:], duration=duration, loop=0)


def write_mp4(frames: list[np.ndarray], out: Path, fps: float) -> None:
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise ValueError("--out .mp4 needs imageio and imageio-ffmpeg (extra 'video')") from exc
    h, w = frames[0].shape[:2]
    pad = ((0, h % 2), (0, w % 2), (0, 0))  # H.264 wants even sizes
    with imageio.get_writer(out, fps=fps, macro_block_size=1) as writer:
        for f in frames:
            writer.append_data(np.pad(f, pad, mode="edge"))


def run(args: argparse.Namespace) -> int:
    from gatherzoo.env.data_gathering import DataGatheringEnv
    from gatherzoo.env.render import rgb_frame
    from gatherzoo.policies import make_policy, run_episode

    out = Path(args.out)
    if out.suffix.lower() not in FORMATS:
        raise ValueError(f"--out {args.out!r}: expected a file ending in {' or '.join(FORMATS)}")
    if args.every < 1:
        raise ValueError(f"--every {args.every}: expected an integer >= 1")
    if args.fps <= 0:
        raise ValueError(f"--fps {args.fps}: expected a number > 0")
    if args.max_steps is not None and args.max_steps < 1:
        raise ValueError(f"--max-steps {args.max_steps}: expected an integer >= 1")
    if args.scale is not None and args.scale < 1:
        raise ValueError(f"--scale {args.scale}: expected an integer >= 1")
    env = DataGatheringEnv(scenario_from_args(args), render_mode="rgb_array")
    frames: list[np.ndarray] = []

    def grab(e: DataGatheringEnv) -> None:
        if e.world.k % args.every == 0 or not e.agents:
            frames.append(rgb_frame(e.world, args.scale))

    summary = run_episode(
        env, make_policy(args.policy), seed=args.seed, max_steps=args.max_steps, on_step=grab
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        write_gif(frames, out, args.fps)
    else:
        write_mp4(frames, out, args.fps)
    summary["frames"] = len(frames)
    summary["out"] = str(out)
    print_json(summary)
    return 0
