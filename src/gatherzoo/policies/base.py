"""The one policy interface for scripted, expert and learned policies, and a rollout helper.

A :class:`Policy` is driven by :func:`run_episode` (or by any loop that follows the same
order)::

    options = policy.reset_options(env.scenario)     # 1. e.g. {"roles": [...]} (optional)
    obs, infos = env.reset(seed=seed, options=options)
    policy.reset(env, seed)                          # 2. sees the env and its scenario
    while env.agents:
        actions = policy.act(obs, infos)             # 3. {agent: int} for every live agent
        obs, rewards, terms, truncs, infos = env.step(actions)

Hooks: :meth:`Policy.act` is compulsory; :meth:`Policy.reset_options` (choose the roles, the
reset options in general) and :meth:`Policy.reset` (read the scenario, plan, seed an RNG) are
optional.

What a policy may read
----------------------
* **Observation** -- ``obs[agent]["observation"]`` and ``["action_mask"]``: each agent's own
  local sensing (egocentric window and features, :mod:`gatherzoo.mission.observation`). A
  decentralised learned policy reads only this.
* **Broadcast and telemetry** -- :meth:`DataGatheringEnv.snapshot() <gatherzoo.mission.
  data_gathering.DataGatheringEnv.snapshot>`: what the OC broadcasts (the M outstanding
  requests: cells, request times, ids, whether taken) and what the team reports (each
  agent's cell, role, enabled flag, in-transit flag, packages held, claimed request,
  transmission target), read-only. ``env.layout`` (mission mask, FMM field towards the OC
  and its descent actions, the OC's link area) and ``env.scenario`` are static knowledge
  that the paper's planner also has. Scripted policies (greedy) and the paper's planner as
  an expert (which executes its plan: segments, collector paths, the requests in each
  segment) read these; nothing else of the env's internals.
* **Infos** -- the team metrics (:mod:`gatherzoo.mission.data_gathering`, "Metrics").

A learned model fits the same interface through a small wrapper (for SB3 models:
:class:`gatherzoo.learning.sb3.ModelPolicy`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, ClassVar

from gatherzoo.mission.records import AgentObservation, EpisodeSummary, Info

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.scenario.config import Scenario

__all__ = ["Observations", "Policy", "RunSummary", "run_episode"]

Observations = Mapping[str, AgentObservation]


class RunSummary(EpisodeSummary):
    """What :func:`run_episode` returns: the env's episode summary, the policy's name and the
    shared reward summed over the steps run."""

    policy: str
    return_collected: float


class Policy(ABC):
    """Maps the agents' observations (and infos) to one action per live agent."""

    name: ClassVar[str] = "policy"

    def reset_options(self, scenario: Scenario) -> dict[str, object]:
        """Reset options this policy needs (e.g. ``{"roles": [...]}``); default none."""
        return {}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:  # noqa: B027
        """Called after ``env.reset``: read ``env.scenario``/``env.layout``, plan, seed."""

    @abstractmethod
    def act(self, observations: Observations, infos: Mapping[str, Info]) -> dict[str, int]:
        """One action (an int in 0..8 allowed by the agent's mask) per live agent."""


def run_episode(
    env: DataGatheringEnv,
    policy: Policy,
    seed: int | None = None,
    *,
    options: Mapping[str, object] | None = None,
    max_steps: int | None = None,
    on_step: Callable[[DataGatheringEnv], None] | None = None,
    check_invariants: bool = False,
) -> RunSummary:
    """Run one episode of ``policy`` in ``env``; return the episode summary.

    ``options`` are merged over :meth:`Policy.reset_options` (the caller wins). ``on_step`` is
    called after the reset and after every step (e.g. to record frames).
    ``check_invariants`` verifies the env's ledger after every step (for tests). ``max_steps``
    stops early; the summary then covers the steps run (its ``ended`` is False). The summary is
    the env's :meth:`~gatherzoo.mission.data_gathering.DataGatheringEnv.episode_summary`
    (deliveries, mean refresh time, return, masked actions ...) plus ``policy`` and
    ``return_collected`` (the shared reward summed over the steps run).
    """
    opts = dict(policy.reset_options(env.scenario))
    opts.update(options or {})
    obs, infos = env.reset(seed=seed, options=opts)
    policy.reset(env, seed)
    if on_step is not None:
        on_step(env)
    total = 0.0
    steps = 0
    while env.agents and (max_steps is None or steps < max_steps):
        actions = policy.act(obs, infos)
        obs, rewards, _, _, infos = env.step(actions)
        total += next(iter(rewards.values()))
        steps += 1
        if check_invariants:
            env.world.check_invariants()
        if on_step is not None:
            on_step(env)
    return {**env.episode_summary(), "policy": policy.name, "return_collected": total}
