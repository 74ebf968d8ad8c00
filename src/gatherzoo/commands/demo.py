"""``gatherzoo demo [--scenario S] [--set FIELD=VALUE ...] [--seed X] [--learned P] [--out D]``.

The main job (``make demo``) on the embedded default ``paper-a`` (the paper's experiment of
Sect. 7): plan with Alg. 3, execute one episode with the expert policy, print the table of
estimated against executed values, and write the figures, the episode's GIF (with the plan
overlay), the plan and ``summary.json`` into ``D``; the committed learned policy that scored
best on the scenario runs the same seed beside the expert (``--learned PATH|none``; GIF
``learned.gif``). The pipeline is :func:`gatherzoo.experiments.demo.run_demo`; ``--scenario
tiny`` runs it in a few seconds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gatherzoo.commands.common import add_scenario_args, scenario_from_args
from gatherzoo.utils.checks import integer

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser, default="paper-a")
    parser.add_argument(
        "--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)"
    )
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    parser.add_argument("--processes", type=int, default=None, help="processes for Alg. 3")
    parser.add_argument(
        "--every", type=int, default=None, help="GIF: one frame every N steps (auto)"
    )
    parser.add_argument(
        "--learned",
        default="auto",
        metavar="PATH",
        help="policy file to run beside the expert on the same seed: 'auto' (default: the "
        "committed policy with the best published return on the scenario) or 'none'",
    )


def run(args: argparse.Namespace) -> int:
    from gatherzoo.experiments.demo import run_demo

    if args.every is not None:
        integer("--every", args.every, low=1)
    run_demo(
        scenario_from_args(args),
        Path(args.out),
        seed=args.seed,
        every=args.every,
        processes=args.processes,
        log=print,
        learned={"auto": True, "none": False}.get(args.learned, Path(args.learned)),
    )
    return 0
