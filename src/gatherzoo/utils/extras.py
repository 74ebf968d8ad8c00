"""The optional extras of ``pip install 'gatherzoo[EXTRA]'`` and the check that one is installed.

The base install runs the env, the planner and the scripted policies; a learned policy needs
the ``train`` extra (torch, stable-baselines3, sb3-contrib) and an RLlib one also ``ray``
(``pyproject.toml``, ``[project.optional-dependencies]``). :func:`require` checks before any
work that the modules of the extras are importable, and raises :class:`MissingExtraError`, one
line naming the ``pip install`` that fixes it, in place of a ``ModuleNotFoundError`` traceback
from deep inside a loader.

Choices: the check looks modules up (:func:`importlib.util.find_spec`) without importing
them, so that a parent process which only hands episodes to workers does not pay torch's
import; :class:`MissingExtraError` is a ``ModuleNotFoundError`` (code catching that still
works) and a ``ValueError`` (the command line reports it on one line, exit 2, as any other
input error of :data:`gatherzoo.commands.cli.INPUT_ERRORS`).
"""

from __future__ import annotations

import importlib.util
import sys
from typing import Literal

from gatherzoo.utils.checks import one_of

__all__ = ["EXTRAS", "Extra", "MissingExtraError", "install_line", "missing_module", "require"]

Extra = Literal["train", "ray"]

#: The top-level modules each extra provides that gatherzoo imports.
EXTRAS: dict[Extra, tuple[str, ...]] = {
    "train": ("torch", "stable_baselines3", "sb3_contrib"),
    "ray": ("ray",),
}


class MissingExtraError(ModuleNotFoundError, ValueError):
    """A module of an optional extra is not installed; the message says what to install."""


def install_line(extras: tuple[Extra, ...]) -> str:
    """The ``pip install`` command that adds ``extras``: ``pip install 'gatherzoo[train,ray]'``."""
    return f"pip install 'gatherzoo[{','.join(extras)}]'"


def _installed(module: str) -> bool:
    if module in sys.modules:  # a module set to None there cannot be imported
        return sys.modules[module] is not None
    return importlib.util.find_spec(module) is not None


def missing_module(extras: tuple[Extra, ...]) -> str | None:
    """The first module of ``extras`` that is not installed, or None."""
    for extra in extras:
        one_of("extra", extra, sorted(EXTRAS))
        for module in EXTRAS[extra]:
            if not _installed(module):
                return module
    return None


def require(what: str, *extras: Extra) -> None:
    """Raise :class:`MissingExtraError` if a module of ``extras`` is not installed; ``what``
    names what needs it (``"policy 'generalist'"``)."""
    module = missing_module(extras)
    if module is not None:
        raise MissingExtraError(
            f"{what} needs the {'/'.join(extras)} extra ({module} is not installed): "
            f"{install_line(extras)}",
            name=module,
        )
