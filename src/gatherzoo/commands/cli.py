"""The ``gatherzoo`` console script.

Each command lives in ``gatherzoo.commands.<name>`` with ``configure(parser)`` and
``run(args) -> int``. Exit codes:

* 0 -- done;
* 2 -- bad input: a usage error (argparse), or one of :func:`input_errors` raised by the
  command (a scenario field, a map file, an option, a path, a refused policy, a cluster
  address), printed as
  one line ``gatherzoo CMD: error: MESSAGE`` (line breaks in the message joined) without a
  traceback;
* 1 -- the command's module could not be imported. The other commands stay usable; ``--help``
  marks the broken one, and running it says why (with the traceback, unless the cause is a
  missing third-party package);
* 130 -- stopped by SIGINT (Ctrl-C), 143 -- stopped by SIGTERM: one line, no traceback.

On either signal the command stops at once (:func:`_stop_now`) rather than unwinding by an
exception: it terminates its worker processes, removes the temporary files of the writes in
flight (:func:`gatherzoo.utils.io.discard_partials`), releases multiprocessing's semaphores
(so that its resource tracker reports no leak), prints the line and exits. An exception raised
between two bytecodes of the main thread could leave a lock of ``concurrent.futures`` held
(``wait`` takes every pending future's lock in turn), and the executor's thread, then its
shutdown, would wait for that lock for ever. Output folders are marked complete last
(:class:`gatherzoo.utils.io.OutputFolder`), so a stopped run leaves none marked ``COMPLETE``
that is not.

Any other exception is a bug and propagates with its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import ModuleType
from typing import NoReturn

COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("gatherzoo.commands.demo", "run the main job on the embedded default scenario"),
    "map": ("gatherzoo.commands.map", "inspect and draw map files"),
    "plan": ("gatherzoo.commands.plan", "run the paper's planner (Alg. 3) on a scenario"),
    "record": ("gatherzoo.commands.record", "record an episode of a policy as a GIF or MP4"),
    "evaluate": ("gatherzoo.commands.evaluate", "evaluate a policy over seeded episodes"),
    "reproduce": ("gatherzoo.commands.reproduce", "run the paper's experiment (Sect. 7)"),
    "bench": ("gatherzoo.commands.bench", "print benchmark figures"),
}

#: Exceptions that mean bad input rather than a bug. The project's own input errors
#: (``ScenarioError``, ``MapFormatError``, the env's ``OptionError`` and ``ActionError``) are
#: ValueError subclasses whose message names the field or file and what was expected, as are
#: the planner's and the commands' checks; the others are file-system errors on a path given.
#: :func:`input_errors` adds the refusal of a saved policy.
INPUT_ERRORS: tuple[type[Exception], ...] = (
    ValueError,
    FileNotFoundError,
    FileExistsError,
    IsADirectoryError,
    NotADirectoryError,
    PermissionError,
    ConnectionError,  # a Ray cluster that does not answer (utils.parallel.RayClusterError)
)


#: Where :class:`~gatherzoo.policies.cards.UntrustedPolicyError` lives (a RuntimeError: a
#: policy refused by its card or manifest, whose message says how to proceed).
_REFUSAL_MODULE = "gatherzoo.policies.cards"


def input_errors() -> tuple[type[Exception], ...]:
    """:data:`INPUT_ERRORS`, and the policy refusal once its module is loaded (it is whenever
    one was raised; this module does not import it, to start fast)."""
    cards = sys.modules.get(_REFUSAL_MODULE)
    refusal = getattr(cards, "UntrustedPolicyError", None)
    return INPUT_ERRORS + ((refusal,) if refusal is not None else ())


def one_line(message: object) -> str:
    """``message`` on one line: its line breaks and runs of spaces joined by single spaces."""
    return " ".join(str(message).split())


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
    parser = argparse.ArgumentParser(prog="gatherzoo", description=__doc__.splitlines()[0])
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


#: Exit status of a command stopped by a signal: 128 + the signal's number, as a shell reports.
STOPPED_EXIT: dict[int, int] = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _stop_now(signum: int, command: str) -> NoReturn:
    """End the command at once on SIGINT or SIGTERM (see the module docstring)."""
    import multiprocessing
    import multiprocessing.util

    from gatherzoo.utils.io import discard_partials

    name = signal.Signals(signum).name
    print(
        f"\ngatherzoo {command}: stopped by {name}; an output folder without a COMPLETE file is "
        "incomplete: run the command again",
        file=sys.stderr,
        flush=True,
    )
    for child in multiprocessing.active_children():  # the worker processes
        child.terminate()
    discard_partials()
    # What multiprocessing runs first at a normal exit: among others, each semaphore's
    # finalizer, which unlinks it and tells the resource tracker (so it reports no leak).
    multiprocessing.util._run_finalizers(0)  # type: ignore[attr-defined]
    sys.stdout.flush()
    os._exit(STOPPED_EXIT[signum])


@contextmanager
def _stop_on_signals(command: str) -> Iterator[None]:
    """While active (main thread only): SIGINT and SIGTERM call :func:`_stop_now`, unless
    whoever started this process set them to be ignored."""
    previous: dict[int, object] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in list(STOPPED_EXIT):
            if signal.getsignal(sig) is not signal.SIG_IGN:
                previous[sig] = signal.signal(sig, lambda n, _f: _stop_now(n, command))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)  # type: ignore[arg-type]


def main(argv: list[str] | None = None) -> int:
    """Run the command in ``argv`` (default: the process's arguments); its exit status."""
    words = sys.argv[1:] if argv is None else argv
    command = next((w for w in words if not w.startswith("-")), "")
    with _stop_on_signals(command):
        return _main(argv)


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
    except Exception as exc:
        if not isinstance(exc, input_errors()):
            raise
        print(f"gatherzoo {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
