"""Output helpers shared by the commands, the benchmarks and the experiments: numbers for
table cells, JSON on standard output (numpy scalars and arrays converted), and files and
output folders that a stopped run cannot leave half written.

**Atomic outputs.** Every file a command writes goes through :func:`atomic_path`: it is
written under a temporary name in its own folder (``.NAME.partial.SUFFIX``, the suffix kept so
that writers which choose the format by it still do) and renamed to ``NAME`` with
:func:`os.replace` once whole, so a file of that name is always a complete one, old or new.
A command that writes an output folder does so through :class:`OutputFolder`, which marks the
folder complete LAST: it removes ``COMPLETE`` before the first file is written and writes
it, listing the files of the run, after the last. A folder without ``COMPLETE`` is incomplete:
the run that wrote it was stopped (SIGINT, SIGTERM, an error) or is still going. The scheme is
per file plus a marker, not a temporary sibling folder renamed at the end, because an output
folder may hold other files (the user's, or another command's) that a rename would replace.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np


def fmt(x: float | None, digits: int = 1) -> str:
    """A number for a table cell, ``-`` when missing (None or NaN)."""
    return "-" if x is None or math.isnan(x) else f"{x:.{digits}f}"


def to_jsonable(o: Any) -> Any:
    """``json.dump``'s ``default``: numpy scalars and arrays to Python, anything else to str."""
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def print_json(obj: Any) -> None:
    """``obj`` as indented JSON on standard output."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False, default=to_jsonable)
    sys.stdout.write("\n")


#: The file :class:`OutputFolder` writes last: its presence means the folder is complete.
COMPLETE = "COMPLETE"


def partial_name(path: Path) -> Path:
    """Where :func:`atomic_path` writes ``path`` before renaming it: a hidden name beside it
    that keeps its suffix (``fig6.png`` -> ``.fig6.partial.png``)."""
    return path.with_name(f".{path.stem}.partial{path.suffix}")


#: The temporary files of :func:`atomic_path` being written now (for :func:`discard_partials`).
_IN_FLIGHT: set[Path] = set()


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path to write ``path``'s content to; when the block ends without an
    exception the file is renamed to ``path`` (:func:`os.replace`, atomic on one file
    system), otherwise it is removed. The folder is created."""
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = partial_name(final)
    _IN_FLIGHT.add(tmp)
    try:
        yield tmp
        os.replace(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)
        _IN_FLIGHT.discard(tmp)


def discard_partials() -> None:
    """Remove the temporary files of the writes in flight (for a process about to end at
    once, by a signal, without running their ``finally`` blocks)."""
    for tmp in list(_IN_FLIGHT):
        tmp.unlink(missing_ok=True)


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


class OutputFolder:
    """An output folder marked complete last (see the module docstring).

    Use it as a context manager around the writing (or call :meth:`begin` and
    :meth:`finish`); inside, write each file with :meth:`file` or :meth:`write_text` (or any
    writer of this package, all atomic) and name the others with :meth:`add`. ``COMPLETE`` is
    removed on entry and written on a clean exit.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.written: list[Path] = []

    def begin(self) -> OutputFolder:
        """Create the folder and remove its ``COMPLETE`` (before any file is written)."""
        self.path.mkdir(parents=True, exist_ok=True)
        (self.path / COMPLETE).unlink(missing_ok=True)
        return self

    def finish(self) -> Path:
        """Write ``COMPLETE``, listing the files of the run (after the last one)."""
        names = sorted({_relative(p, self.path) for p in self.written})
        return write_text(self.path / COMPLETE, "".join(f"{n}\n" for n in names))

    def __enter__(self) -> OutputFolder:
        return self.begin()

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        if kind is None:
            self.finish()

    def add(self, *paths: Path) -> list[Path]:
        """Count files written by other code into the folder; returns them."""
        self.written.extend(paths)
        return list(paths)

    @contextmanager
    def file(self, name: str | Path) -> Iterator[Path]:
        """:func:`atomic_path` for ``name`` inside the folder."""
        with atomic_path(self.path / name) as tmp:
            yield tmp
        self.written.append(self.path / name)

    def write_text(self, name: str | Path, text: str) -> Path:
        """Write ``text`` to ``name`` inside the folder, atomically."""
        return self.add(write_text(self.path / name, text))[0]


def _relative(path: Path, folder: Path) -> str:
    try:
        return path.relative_to(folder).as_posix()
    except ValueError:
        return str(path)
