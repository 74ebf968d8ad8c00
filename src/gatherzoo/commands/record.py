"""``gatherzoo record``: run one episode of a policy and save its ``env.render()`` frames.

``gatherzoo record --scenario S --policy random|greedy|expert|... [--seed X] [--set F=V ...]
--out FILE.gif|.mp4 [--fps 10] [--every 1] [--max-steps N] [--scale PX] [--no-overlay]``

Frames are the env's ``rgb_array`` frames (heads-up line, map, legend; ``--scale`` is the
env's ``render_scale``); a policy that executes a plan (``expert``, ``direct``) draws its plan
overlay unless ``--no-overlay`` (:func:`gatherzoo.experiments.recording.record_episode`). GIF
is written with Pillow (quantised to the renderer's fixed palette, so colours do not flicker);
MP4 with imageio and its ffmpeg plugin (extra ``video``). Policies are resolved by name
through :func:`gatherzoo.policies.make_policy`. Prints the episode summary as JSON.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gatherzoo.commands.common import add_scenario_args, scenario_from_args
from gatherzoo.experiments.recording import VIDEO_FORMATS, write_video
from gatherzoo.utils.checks import integer, number
from gatherzoo.utils.io import print_json


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser)
    parser.add_argument(
        "--policy",
        default="greedy",
        help="a registered policy: random, greedy, expert ..., FILE.zip, rllib:DIR (greedy)",
    )
    parser.add_argument("--trust", action="store_true", help="load a saved policy unchecked")
    parser.add_argument("--seed", type=int, default=None, help="episode seed (default: scenario)")
    parser.add_argument("--out", required=True, help="output file, .gif or .mp4")
    parser.add_argument("--fps", type=float, default=10.0, help="frames per second (10)")
    parser.add_argument("--every", type=int, default=1, help="keep one frame in EVERY steps (1)")
    parser.add_argument("--max-steps", type=int, default=None, help="stop after N steps")
    parser.add_argument(
        "--scale", type=int, default=None, help="pixels per cell (auto: ~900 px wide)"
    )
    parser.add_argument(
        "--no-overlay", action="store_true", help="no plan overlay for plan-based policies"
    )


def run(args: argparse.Namespace) -> int:
    from gatherzoo.experiments.recording import record_episode
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.policies import check_saved_policy, is_saved_policy, make_policy

    out = Path(args.out)
    if out.suffix.lower() not in VIDEO_FORMATS:
        raise ValueError(
            f"--out {args.out!r}: expected a file ending in {' or '.join(VIDEO_FORMATS)}"
        )
    number("--fps", args.fps, positive=True)
    for flag, value in (
        ("--every", args.every),
        ("--max-steps", args.max_steps),
        ("--scale", args.scale),
    ):
        if value is not None:
            integer(flag, value, low=1)
    scenario = scenario_from_args(args)
    if is_saved_policy(args.policy):  # a refusal or a misfit before the episode starts
        check_saved_policy(args.policy, trust=args.trust, scenario=scenario)
    env = DataGatheringEnv(scenario, render_mode="rgb_array", render_scale=args.scale)
    rec = record_episode(
        env,
        make_policy(args.policy, trust=args.trust),
        seed=args.seed,
        every=args.every,
        max_steps=args.max_steps,
        overlay=not args.no_overlay,
    )
    write_video(rec.frames, out, args.fps)
    summary = dict(rec.summary)
    summary["frames"] = len(rec.frames)
    summary["overlay"] = rec.overlay
    summary["out"] = str(out)
    print_json(summary)
    return 0
