"""The ``gatherzoo`` console script.

Each command lives in ``gatherzoo.commands.<name>`` with ``configure(parser)`` and
``run(args) -> int``. Exit codes:

* 0 -- done;
* 2 -- bad input: a usage error (argparse), or one of :data:`INPUT_ERRORS` raised by the
  command (a scenario field, a map file, an option, a path), printed as
  ``gatherzoo CMD: error: MESSAGE`` without a traceback;
* 1 -- the command's module could not be imported. The other commands stay usable; ``--help``
  marks the broken one, and running it says why (with the traceback, unless the cause is a
  missing third-party package).

Any other exception is a bug and propagates with its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from dataclasses import dataclass
from types import ModuleType

COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("gatherzoo.commands.demo", "run the main job on the embedded default scenario"),
    "map": ("gatherzoo.commands.map", "inspect and draw map files"),
    "plan": ("gatherzoo.commands.plan", "run the paper's planner (Alg. 3) on a scenario"),
    "record": ("gatherzoo.commands.record", "record an episode of a policy as a GIF or MP4"),
    "evaluate": ("gatherzoo.commands.evaluate", "evaluate a policy over seeded episodes"),
    "reproduce": ("gatherzoo.commands.reproduce", "run the paper's experiment (Sect. 7)"),
    "bench": ("gatherzoo.commands.bench", "print benchmark figures"),
    "policies": ("gatherzoo.commands.policies", "list the published learned policies"),
}

#: The commands that run Alg. 3 (``bench`` only for ``bench plan``). With local processes
#: (the default) their worker starts first, :func:`start_planner_pool`.
PLANNING_COMMANDS: tuple[tuple[str, ...], ...] = (
    ("plan",),
    ("demo",),
    ("evaluate",),
    ("reproduce",),
    ("bench", "plan"),
)
#: What that worker imports as soon as it is up: all that Alg. 3's tasks need.
PLANNER_MODULES = ("gatherzoo.planner.configurations",)

#: Exceptions that mean bad input rather than a bug. The project's own input errors
#: (``ScenarioError``, ``MapFormatError``, the env's ``OptionError`` and ``ActionError``) are
#: ValueError subclasses whose message names the field or file and what was expected, as are
#: the planner's and the commands' checks; the others are file-system errors on a path given.
INPUT_ERRORS: tuple[type[Exception], ...] = (
    ValueError,
    FileNotFoundError,
    FileExistsError,
    IsADirectoryError,
    NotADirectoryError,
    PermissionError,
)


@dataclass(frozen=True)
class BrokenCommand:
    """A command whose module failed to import: the error, kept to report when it is run."""

    module: str
    error: BaseException

    @property
    def missing_package(self) -> str | None:
        """The third-party package whose absence caused the failure, if that was the cause."""
        e = self.error
        if isinstance(e, ModuleNotFoundError) and e.name and not e.name.startswith("gatherzoo"):
            return e.name
        return None

    def report(self, command: str) -> str:
        head = f"gatherzoo {command}: error: cannot import {self.module}: "
        head += f"{type(self.error).__name__}: {self.error}"
        if self.missing_package is not None:
            return head + "\n(install the package, or the gatherzoo extra that provides it)"
        trace = "".join(traceback.format_exception(self.error))
        return f"{trace}{head}"


def _load(module: str) -> ModuleType | BrokenCommand:
    try:
        mod = importlib.import_module(module)
        for hook in ("configure", "run"):
            if not callable(getattr(mod, hook, None)):
                raise AttributeError(f"module {module!r} has no function {hook}()")
    except Exception as exc:  # any failure of an in-tree command is reported, not dropped
        return BrokenCommand(module, exc)
    return mod


def build_parser() -> argparse.ArgumentParser:
    from gatherzoo import __version__

    parser = argparse.ArgumentParser(prog="gatherzoo", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_text) in COMMANDS.items():
        mod = _load(module)
        if isinstance(mod, BrokenCommand):
            p = sub.add_parser(name, help=f"{help_text} [unavailable: cannot import {module}]")
            p.set_defaults(_broken=mod)
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


def start_planner_pool(argv: list[str]) -> bool:
    """Start Alg. 3's worker now if ``argv`` is a planning command on local processes.

    The worker then imports the planner while this process builds the parser, loads the
    scenario and its own planner modules, so Alg. 3 waits less for it, or not at all
    (:func:`gatherzoo.utils.parallel.start_pool`). Only the default ``--processes`` (or an
    explicit count up to the CPU count) and ``--backend local`` qualify, and never
    ``--help``; a failed guess costs an idle worker, never a result. Returns whether it
    started one (which the command then closes when it ends).
    """
    words = [a for a in argv if not a.startswith("-")]
    if not any(tuple(words[: len(c)]) == c for c in PLANNING_COMMANDS):
        return False
    options: dict[str, str] = {}
    for i, a in enumerate(argv):
        if a in ("-h", "--help"):
            return False
        key, eq, value = a.partition("=")
        if key in ("--processes", "--backend"):
            options[key] = value if eq else (argv[i + 1] if i + 1 < len(argv) else "")
    if options.get("--backend", "local") != "local":
        return False
    processes = options.get("--processes")
    if processes is not None and not (processes.isdigit() and int(processes) >= 1):
        return False  # the parser reports it
    if processes is not None and int(processes) > (os.cpu_count() or 1):
        return False  # more than the CPUs: Alg. 3's map (at most one per task) would not fit
    from gatherzoo.utils.parallel import start_pool

    return start_pool(None if processes is None else int(processes), preload=PLANNER_MODULES)


def main(argv: list[str] | None = None) -> int:
    started = start_planner_pool(sys.argv[1:] if argv is None else argv)
    try:
        return _main(argv)
    finally:
        if started:  # the pool was this command's
            from gatherzoo.utils.parallel import close_pool

            close_pool()


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    broken: BrokenCommand | None = getattr(args, "_broken", None)
    if broken is not None:  # whatever its arguments: they cannot be checked
        print(broken.report(args.command), file=sys.stderr)
        return 1
    if unknown:
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        return int(args._run(args) or 0)
    except INPUT_ERRORS as exc:
        print(f"gatherzoo {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
