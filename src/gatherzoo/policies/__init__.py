"""Policies for ``DataGathering-v0``: one interface (:class:`Policy`), baselines, a registry.

Commands (``gatherzoo record --policy NAME``) resolve policies by name, or saved ones by
their ``.zip`` path, through :func:`make_policy`; a later policy (the paper's planner as
``expert``, a trained model) joins with :func:`register_policy`. Modules named in
:data:`PLUGIN_MODULES` register themselves on import; :func:`policy_names` and
:func:`make_policy` import them on first use (a module that is not installed is skipped).
"""

from __future__ import annotations

import importlib
from typing import Any

from gatherzoo.policies.base import Policy, run_episode
from gatherzoo.policies.baselines import GreedyPolicy, RandomPolicy
from gatherzoo.policies.registry import POLICIES, register_policy

__all__ = [
    "PLUGIN_MODULES",
    "POLICIES",
    "GreedyPolicy",
    "Policy",
    "RandomPolicy",
    "is_saved_policy",
    "make_policy",
    "policy_names",
    "register_policy",
    "run_episode",
]

#: Modules that call :func:`register_policy` when imported (loaded lazily, in this order).
PLUGIN_MODULES: tuple[str, ...] = ("gatherzoo.policies.expert", "gatherzoo.macro.policy")
_loaded = False


def _load_plugins() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    for module in PLUGIN_MODULES:
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise


def is_saved_policy(name: str) -> bool:
    """Whether ``name`` names a saved policy (``FILE.zip``, ``rllib:DIR``), not a registered one."""
    return str(name).endswith(".zip") or str(name).startswith("rllib:")


def policy_names() -> list[str]:
    _load_plugins()
    return sorted(POLICIES)


def make_policy(name: str, *, trust: bool = False, **kwargs: Any) -> Policy:
    """A policy by registered name, e.g. ``make_policy("greedy", batch=2)``, or a saved one.

    A name ending in ``.zip`` is a policy file (``policies/NAME.zip``), loaded by
    :func:`gatherzoo.learned.load_policy`, which checks the sha256 in its model card first
    unless ``trust`` is True; ``rllib:DIR`` is an RLlib policy directory, loaded by
    :func:`gatherzoo.rllib_policy.load_policy` under the same rule (its manifest).
    """
    if is_saved_policy(name) and str(name).startswith("rllib:"):
        from gatherzoo.rllib_policy import load_policy as load_rllib

        if kwargs:
            raise ValueError(f"policy {name!r}: takes no options, got {sorted(kwargs)}")
        return load_rllib(name, trust=trust)
    if str(name).endswith(".zip"):
        from gatherzoo.learned import load_policy

        if kwargs:
            raise ValueError(f"policy file {name!r}: takes no options, got {sorted(kwargs)}")
        return load_policy(name, trust=trust)
    _load_plugins()
    try:
        factory = POLICIES[name]
    except KeyError:
        raise ValueError(f"policy {name!r}: expected one of {policy_names()}") from None
    return factory(**kwargs)
