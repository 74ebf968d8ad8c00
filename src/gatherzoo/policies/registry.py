"""The registry of policies by name (``gatherzoo record --policy NAME``).

A module of its own, below :mod:`gatherzoo.policies` and the plugins that register into it
(the expert, the macro policies), so that a plugin imports the registry and not the package
that loads the plugins. :func:`gatherzoo.policies.make_policy` reads it.
"""

from __future__ import annotations

from collections.abc import Callable

from gatherzoo.policies.base import Policy
from gatherzoo.policies.baselines import GreedyPolicy, RandomPolicy

__all__ = ["POLICIES", "register_policy"]

#: name -> factory taking keyword arguments and returning a :class:`Policy`.
POLICIES: dict[str, Callable[..., Policy]] = {
    "random": RandomPolicy,
    "greedy": GreedyPolicy,
}


def register_policy(name: str, factory: Callable[..., Policy], *, replace: bool = False) -> None:
    """Add a policy factory under ``name`` (an error if taken, unless ``replace``)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"policy name {name!r}: expected a non-empty string")
    if name in POLICIES and not replace:
        raise ValueError(f"policy {name!r} is already registered; pass replace=True")
    POLICIES[name] = factory
