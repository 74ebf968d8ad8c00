"""``gatherzoo bench NAME [--json]``: benchmark scripts that print figures (never tests).

Each benchmark is a module of :mod:`gatherzoo.bench` with ``main(json_out, quick) -> dict``,
imported when it is asked for (``train`` and ``rllib`` need the optional extras).
"""

from __future__ import annotations

import argparse
from types import ModuleType

BENCHES = ("fmm", "env", "plan", "expert", "train", "rllib")


def _module(name: str) -> ModuleType:
    if name == "fmm":
        from gatherzoo.bench import fmm

        return fmm
    if name == "env":
        from gatherzoo.bench import env

        return env
    if name == "plan":
        from gatherzoo.bench import plan

        return plan
    if name == "expert":
        from gatherzoo.bench import expert

        return expert
    if name == "train":
        from gatherzoo.bench import train

        return train
    if name == "rllib":
        from gatherzoo.bench import rllib

        return rllib
    raise ValueError(f"benchmark {name!r}: expected one of {list(BENCHES)}")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHES), help="which benchmark")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--quick", action="store_true", help="tiny budget (smoke tests)")


def run(args: argparse.Namespace) -> int:
    _module(args.name).main(json_out=args.json, quick=args.quick)
    return 0
