"""Policies that execute a plan of Alg. 3 (Sect. 5.2, 7), and where their plans come from.

The paper obtains the plan "with Alg. 3 and shared between the agents" before the mission.
A policy that executes such a plan derives from :class:`PlanPolicy`; that is the one place
where it is decided whether a policy needs a plan and which one:

* :meth:`PlanPolicy.scenario_plan` is the plan the policy class executes on a scenario when
  none is given (read through :func:`gatherzoo.planner.cache.plan_for`, so Alg. 3 runs once
  per scenario and process);
* :func:`planned_policy` tells, for a registered policy name, whether it executes a plan
  (the evaluation plans once for all episodes, then sends the plan with each task);
* :func:`policy_for_plan` gives the policy of a name for a plan, one per plan and process
  (:data:`POLICY_CACHE_SIZE` of them), so the distance fields a policy builds for its plan
  serve every episode of a process.

A plan-based policy is constructed as ``factory(plan=Plan)`` (or without a plan: it then
plans at reset).
"""

from __future__ import annotations

import json
from abc import abstractmethod
from typing import TYPE_CHECKING

from gatherzoo.policies import make_policy, policy_names
from gatherzoo.policies.base import Policy
from gatherzoo.policies.registry import factory as registered_factory
from gatherzoo.utils.caching import LRUCache
from gatherzoo.utils.checks import one_of

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.planner.plan import Plan
    from gatherzoo.scenario.config import Scenario

__all__ = ["POLICY_CACHE_SIZE", "PlanPolicy", "planned_policy", "policy_for_plan"]


class PlanPolicy(Policy):
    """A policy that executes a :class:`~gatherzoo.planner.plan.Plan` (the expert, direct)."""

    plan: Plan | None
    """The plan being executed (None until one is given or computed)."""

    @classmethod
    @abstractmethod
    def scenario_plan(cls, scenario: Scenario, *, processes: int | None = 1) -> Plan:
        """The plan this class executes on ``scenario`` when none is given."""


def planned_policy(name: str) -> type[PlanPolicy] | None:
    """The class of the registered policy ``name`` if it executes a plan, else None."""
    one_of("policy", name, policy_names())
    factory = registered_factory(name)
    if isinstance(factory, type) and issubclass(factory, PlanPolicy):
        return factory
    return None


#: Plan-based policies kept per process by :func:`policy_for_plan`; each keeps the distance
#: fields of its workers (full-map fields per worker and small per-goal fields).
POLICY_CACHE_SIZE = 4
_POLICIES: LRUCache[tuple[str, str, str, int, float], Policy] = LRUCache(
    POLICY_CACHE_SIZE, "plan-based policies"
)


def policy_for_plan(name: str, plan: Plan) -> Policy:
    """The policy ``name`` executing ``plan``, one per plan (equal plans share it)."""
    if planned_policy(name) is None:
        raise ValueError(f"policy {name!r} executes no plan; expected a plan-based policy")
    key = (
        name,
        json.dumps(plan.scenario, sort_keys=True, default=str),
        plan.partition,
        plan.n_collectors,
        plan.t_refresh,
    )
    return _POLICIES.get_or_compute(key, lambda: make_policy(name, plan=plan))
