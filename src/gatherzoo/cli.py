"""The ``gatherzoo`` console script.

Each command lives in ``gatherzoo.commands.<name>`` with ``configure(parser)`` and
``run(args) -> int``; a command whose module is not installed is simply not offered.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("gatherzoo.commands.demo", "run the main job on the embedded default scenario"),
    "map": ("gatherzoo.commands.map", "inspect and draw map files"),
    "plan": ("gatherzoo.commands.plan", "run the paper's planner (Alg. 3) on a scenario"),
    "record": ("gatherzoo.commands.record", "record an episode of a policy as a GIF or MP4"),
    "evaluate": ("gatherzoo.commands.evaluate", "evaluate a policy over seeded episodes"),
    "reproduce": ("gatherzoo.commands.reproduce", "run the paper's experiment (Sect. 7)"),
    "bench": ("gatherzoo.commands.bench", "print benchmark figures"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gatherzoo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_text) in COMMANDS.items():
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name == module:
                continue
            raise
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ValueError, FileNotFoundError) as exc:
        print(f"gatherzoo {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
