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

A policy whose ``observes`` is False reads only the keys of ``observations`` (the live agents),
never their values: the macro policies, which keep their own news and candidates in a
controller. :func:`run_episode` then steps the env with
:meth:`~gatherzoo.mission.data_gathering.DataGatheringEnv.advance` and builds no observation
(a value read anyway is built on demand); such a policy's actions must be allowed by the masks,
and the episode is the one ``step()`` plays.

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
from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING, ClassVar

import numpy as np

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
    observes: bool = True
    """Whether :meth:`act` reads the observations' values (module docstring)."""

    def reset_options(self, scenario: Scenario) -> dict[str, object]:
        """Reset options this policy needs (e.g. ``{"roles": [...]}``); default none."""
        return {}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:  # noqa: B027
        """Called after ``env.reset``: read ``env.scenario``/``env.layout``, plan, seed."""

    @abstractmethod
    def act(self, observations: Observations, infos: Mapping[str, Info]) -> dict[str, int]:
        """One action (an int in 0..8 allowed by the agent's mask) per live agent."""


class _Unobserved(Mapping[str, AgentObservation]):
    """The live agents of ``env`` as observation keys; a value is built only when read."""

    def __init__(self, env: DataGatheringEnv) -> None:
        self._env = env
        self._keys = tuple(env.agents)
        self._built: Mapping[str, AgentObservation] | None = None

    def __getitem__(self, agent: str) -> AgentObservation:
        if agent not in self._keys:
            raise KeyError(agent)
        if self._built is None:
            self._built = self._env.observations()
        return self._built[agent]

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)

    def __contains__(self, agent: object) -> bool:
        return agent in self._keys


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
    obs: Observations
    obs, infos = env.reset(seed=seed, options=opts)
    policy.reset(env, seed)
    if on_step is not None:
        on_step(env)
    total = 0.0
    steps = 0
    quiet = not policy.observes
    names = env.possible_agents
    while env.agents and (max_steps is None or steps < max_steps):
        actions = policy.act(obs, infos)
        if quiet:
            agents = env.agents
            reward, _ = env.advance(np.array([actions.get(a, 0) for a in names], np.int64))
            infos = env.infos(agents)
            obs = _Unobserved(env)
            total += reward
        else:
            obs, rewards, _, _, infos = env.step(actions)
            total += next(iter(rewards.values()))
        steps += 1
        if check_invariants:
            env.world.check_invariants()
        if on_step is not None:
            on_step(env)
    return {**env.episode_summary(), "policy": policy.name, "return_collected": total}
