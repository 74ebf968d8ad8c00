"""The registry of policies by name (``gatherzoo record --policy NAME``) and of saved formats.

Entries are factories or ``"module:attr"`` strings, loaded on first use as Gymnasium loads
its entry points: a policy defined in a higher layer (the macro baseline of
:mod:`gatherzoo.learning`) or one that needs an optional extra is named here without being
imported, so this layer imports nothing above it. :func:`gatherzoo.policies.make_policy`
reads it.

Saved policies are told apart by name: ``FILE.zip`` (an SB3 zip) or ``rllib:DIR`` (an RLlib
policy directory). :data:`SAVED_FORMATS` names, for each, the loader and the check that reads
the file's card or manifest without loading it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from gatherzoo.policies.base import Policy
from gatherzoo.policies.baselines import GreedyPolicy, RandomPolicy

__all__ = [
    "POLICIES",
    "SAVED_FORMATS",
    "SavedFormat",
    "factory",
    "load_entry",
    "register_policy",
    "saved_format",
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


def saved_format(name: str) -> SavedKind | None:
    """The kind of saved policy ``name`` names (``FILE.zip``, ``rllib:DIR``), or None."""
    text = str(name)
    if text.startswith("rllib:"):
        return "rllib"
    if text.endswith(".zip"):
        return "zip"
    return None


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
