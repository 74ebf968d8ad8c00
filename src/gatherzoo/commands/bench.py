"""``gatherzoo bench NAME [--json]``: benchmark scripts that print figures (never tests).

Each benchmark is a module of :mod:`gatherzoo.bench` with ``main(json_out, quick) -> dict``,
imported when it is asked for (``train`` and ``rllib`` need the optional extras).
"""

from __future__ import annotations

import argparse
import importlib
from types import ModuleType

from gatherzoo.utils.checks import one_of

BENCHES = ("fmm", "env", "plan", "expert", "size", "train", "rllib")


def _module(name: str) -> ModuleType:
    return importlib.import_module(f"gatherzoo.bench.{one_of('benchmark', name, BENCHES)}")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHES), help="which benchmark")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--quick", action="store_true", help="tiny budget (smoke tests)")


def run(args: argparse.Namespace) -> int:
    _module(args.name).main(json_out=args.json, quick=args.quick)
    return 0
