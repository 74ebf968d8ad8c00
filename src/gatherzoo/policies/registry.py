"""The registry of policies by name (``gatherzoo record --policy NAME``) and of saved formats.

Entries are factories or ``"module:attr"`` strings, loaded on first use as Gymnasium loads
its entry points: a policy defined in a higher layer (the macro baseline of
:mod:`gatherzoo.learning`) or one that needs an optional extra is named here without being
imported, so this layer imports nothing above it. :func:`gatherzoo.policies.make_policy`
reads it.

Saved policies are told apart by name: ``FILE.zip`` (an SB3 zip) or ``rllib:DIR`` (an RLlib
policy directory). :data:`SAVED_FORMATS` names, for each, the loader and the check that reads
the file's card or manifest without loading it.

**Published policies** are named by their bare ``NAME`` (``make_policy("generalist")``): a
saved policy of the project's ``policies/`` folder (:func:`gatherzoo.utils.project_files.
project_folder`; in a source checkout every committed one, in an installed wheel those it
ships), ``NAME.zip`` or the RLlib directory ``NAME/``, with its card ``NAME.md`` beside it.
:func:`saved_path` gives the saved spelling of such a name, which is then loaded and checked as
that file, its sha256 against its card as for any other. A registered name wins over a
published one of the same name.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from gatherzoo.policies.base import Policy
from gatherzoo.policies.baselines import GreedyPolicy, RandomPolicy
from gatherzoo.utils.project_files import project_folder

__all__ = [
    "POLICIES",
    "SAVED_FORMATS",
    "SavedFormat",
    "factory",
    "load_entry",
    "published_policies",
    "published_policy",
    "register_policy",
    "saved_format",
    "saved_path",
]

Factory = Callable[..., Policy]

#: name -> factory taking keyword arguments and returning a :class:`Policy`, or its
#: ``"module:attr"`` entry point.
POLICIES: dict[str, Factory | str] = {
    "random": RandomPolicy,
    "greedy": GreedyPolicy,
    "expert": "gatherzoo.policies.expert:ExpertPolicy",
    "direct": "gatherzoo.policies.expert:DirectPolicy",
    "macro-nearest": "gatherzoo.learning.macro.policy:NearestMacro",
}

SavedKind = Literal["zip", "rllib"]


@dataclass(frozen=True)
class SavedFormat:
    """How a saved policy of one kind is loaded (``load(path, trust=...)``) and checked
    before any work (``check(path, trust=...)``: its hash; ``fits(path, scenario)``: its
    observation and action sizes or team against a scenario's; both without loading it)."""

    load: str
    check: str
    fits: str


SAVED_FORMATS: dict[SavedKind, SavedFormat] = {
    "zip": SavedFormat(
        "gatherzoo.learning.saved:load_policy",
        "gatherzoo.learning.saved:check_policy",
        "gatherzoo.learning.saved:check_fits",
    ),
    "rllib": SavedFormat(
        "gatherzoo.learning.rllib_policy:load_policy",
        "gatherzoo.learning.rllib_policy:check_policy",
        "gatherzoo.learning.rllib_policy:check_fits",
    ),
}


#: What a published policy's bare name may be: no path separator, no leading dot.
_PUBLISHED_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def _spelled_format(text: str) -> SavedKind | None:
    if text.startswith("rllib:"):
        return "rllib"
    if text.endswith(".zip"):
        return "zip"
    return None


def published_policy(name: str) -> str | None:
    """The saved spelling of the published policy ``name`` (``DIR/NAME.zip`` or
    ``rllib:DIR/NAME``), or None when ``name`` is registered, spelled as a saved policy, or not
    a policy of the project's ``policies/`` folder with a card."""
    text = str(name)
    if text in POLICIES or _spelled_format(text) or not _PUBLISHED_NAME.fullmatch(text):
        return None
    folder = project_folder("policies")
    if not (folder / f"{text}.md").is_file():
        return None
    if (folder / f"{text}.zip").is_file():
        return str(folder / f"{text}.zip")
    if (folder / text / "gatherzoo.json").is_file():
        return f"rllib:{folder / text}"
    return None


def published_policies() -> dict[str, str]:
    """Every published policy: its name -> its saved spelling, sorted by name."""
    folder = project_folder("policies")
    cards = sorted(folder.glob("*.md")) if folder.is_dir() else []
    found = {c.stem: published_policy(c.stem) for c in cards}
    return {name: path for name, path in found.items() if path is not None}


def saved_path(name: str) -> str:
    """``name`` as the saved policy's spelling: a published name's file, else ``name`` itself."""
    return published_policy(name) or str(name)


def saved_format(name: str) -> SavedKind | None:
    """The kind of saved policy ``name`` names (``FILE.zip``, ``rllib:DIR`` or a published
    ``NAME``), or None."""
    text = str(name)
    return _spelled_format(text) or _spelled_format(published_policy(text) or "")


def load_entry(entry: str) -> Any:
    """The object a ``"module:attr"`` entry point names (its module imported now)."""
    module, sep, attr = entry.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"entry point {entry!r}: expected 'module:attr'")
    return getattr(importlib.import_module(module), attr)


def factory(name: str) -> Factory:
    """The factory registered as ``name``, its entry point loaded on first use."""
    entry = POLICIES[name]
    if isinstance(entry, str):
        loaded: Factory = load_entry(entry)
        POLICIES[name] = loaded
        return loaded
    return entry


def register_policy(name: str, entry: Factory | str, *, replace: bool = False) -> None:
    """Add a policy factory, or its ``"module:attr"`` entry point, under ``name`` (an error
    if taken, unless ``replace``)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"policy name {name!r}: expected a non-empty string")
    if name in POLICIES and not replace:
        raise ValueError(f"policy {name!r} is already registered; pass replace=True")
    POLICIES[name] = entry
