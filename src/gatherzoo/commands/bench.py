"""``gatherzoo bench NAME [--json]``: benchmark scripts that print figures (never tests)."""

from __future__ import annotations

import argparse
import importlib

#: name -> module with ``main(json_out: bool, quick: bool) -> dict``
BENCHES = {
    "fmm": "gatherzoo.bench.fmm",
    "env": "gatherzoo.bench.env",
    "plan": "gatherzoo.bench.plan",
    "expert": "gatherzoo.bench.expert",
    "train": "gatherzoo.bench.train",
    "rllib": "gatherzoo.bench.rllib",
}


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHES), help="which benchmark")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--quick", action="store_true", help="tiny budget (smoke tests)")


def run(args: argparse.Namespace) -> int:
    mod = importlib.import_module(BENCHES[args.name])
    mod.main(json_out=args.json, quick=args.quick)
    return 0
