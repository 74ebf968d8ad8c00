"""Policies for ``DataGathering-v0``: one interface (:class:`Policy`), baselines, a registry.

Commands (``gatherzoo record --policy NAME``) resolve policies by name, or saved ones by
their ``FILE.zip`` path or ``rllib:DIR``, through :func:`make_policy`; a policy joins with
:func:`register_policy`, as a factory or a ``"module:attr"`` entry point loaded on first use
(:mod:`gatherzoo.policies.registry`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from gatherzoo.policies.base import Policy, run_episode
from gatherzoo.policies.baselines import GreedyPolicy, RandomPolicy
from gatherzoo.policies.registry import (
    POLICIES,
    SAVED_FORMATS,
    factory,
    load_entry,
    register_policy,
    saved_format,
)
from gatherzoo.utils.checks import one_of

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.scenario.config import Scenario

__all__ = [
    "POLICIES",
    "GreedyPolicy",
    "Policy",
    "RandomPolicy",
    "check_saved_policy",
    "is_saved_policy",
    "make_policy",
    "policy_names",
    "register_policy",
    "run_episode",
]


def is_saved_policy(name: str) -> bool:
    """Whether ``name`` names a saved policy (``FILE.zip``, ``rllib:DIR``), not a registered one."""
    return saved_format(name) is not None


def policy_names() -> list[str]:
    return sorted(POLICIES)


def check_saved_policy(name: str, *, trust: bool = False, scenario: Scenario | None = None) -> None:
    """Fail now, with the card's or the manifest's error, if the saved policy ``name`` would
    be refused when loaded (a missing file, a hash that does not match unless ``trust``), or,
    given a ``scenario``, if it does not fit that scenario's observations, actions or team."""
    kind = saved_format(name)
    if kind is None:
        raise ValueError(f"policy {name!r}: not a saved policy (FILE.zip or rllib:DIR)")
    load_entry(SAVED_FORMATS[kind].check)(name, trust=trust)
    if scenario is not None:
        load_entry(SAVED_FORMATS[kind].fits)(name, scenario)


def make_policy(name: str, *, trust: bool = False, **kwargs: Any) -> Policy:
    """A policy by registered name, e.g. ``make_policy("greedy", batch=2)``, or a saved one.

    A name ending in ``.zip`` is a policy file (``policies/NAME.zip``), loaded by
    :func:`gatherzoo.learning.saved.load_policy`, which checks the sha256 in its model card
    first unless ``trust`` is True; ``rllib:DIR`` is an RLlib policy directory, loaded by
    :func:`gatherzoo.learning.rllib_policy.load_policy` under the same rule (its manifest).
    """
    kind = saved_format(name)
    if kind is not None:
        if kwargs:
            raise ValueError(
                f"policy {name!r}: a saved policy takes no options, got {sorted(kwargs)}"
            )
        policy: Policy = load_entry(SAVED_FORMATS[kind].load)(name, trust=trust)
        return policy
    one_of("policy", name, policy_names())
    return factory(name)(**kwargs)
