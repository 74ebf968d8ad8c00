"""``DataGathering-v0`` in RLlib's conventions (optional extra ``ray``: ``ray[rllib]``).

RLlib steps a PettingZoo ``ParallelEnv`` through its ``ParallelPettingZooEnv`` as it is, but
its action-masking module (``ActionMaskingTorchRLModule``, shipped with RLlib's examples)
reads dict observations keyed ``observations`` (plural) and ``action_mask`` (a float mask),
and the default PPO module has no encoder for a ``Dict`` space at all. This module closes
that gap so that a user writes no wrapper:

* :class:`RLlibObservations` -- a PettingZoo parallel wrapper that renames ``observation`` to
  ``observations`` and gives the mask as ``float32`` (the spaces follow, cached per agent),
  and optionally scales the training reward; everything else (infos, ``state()``,
  ``unwrapped.episode_summary()``) passes through.
* :func:`env_creator` -- ``config -> ParallelPettingZooEnv`` (the config holds env arguments
  and scenario overrides, as :func:`gatherzoo.parallel_env` takes them, plus ``action_mode``:
  primitive moves or the macro-actions of :mod:`gatherzoo.learning.macro`, an SMDP whose step runs
  to the next decision point).
* :func:`register` -- registers that creator with Ray Tune under a name.
* :func:`init_ray` -- the cluster of an address (or ``RAY_ADDRESS``), else a local Ray sized
  to the machine; :func:`log_deliveries` (an episode-end callback) and :func:`progress` (one
  iteration's return, length, deliveries and throughput) for the training scripts.
* :func:`train_config` -- :func:`ppo_config` with the budget and hyperparameters of the
  training scripts (``train/rllib_ppo.py``, ``train/tune.py``) set.
* :func:`ppo_config` -- a ``PPOConfig`` on the new API stack with the action-masking module,
  so masked actions are never sampled, and either one policy shared by all agents
  (parameter sharing, as in :mod:`gatherzoo.learning.sb3`) or one policy per role (Sect. 3.1:
  workers gather, collectors relay), ``worker`` and ``collector``.

Roles and policies. RLlib maps an agent to its policy once, when the agent first appears, from
its id alone; the mission fixes each agent's role at reset. The mapping here is therefore the
scenario's: the env's default roles make the last ``n_collectors`` agents collectors
(:func:`agent_roles`), and every episode of training and of evaluation
(:class:`gatherzoo.learning.rllib_policy.RLlibPolicy` passes those roles as reset options) keeps
them.

Ray is imported only inside the functions: importing this module needs neither ray nor torch.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper

from gatherzoo.scenario.config import Scenario, load_scenario
from gatherzoo.scenario.roles import Role
from gatherzoo.utils.checks import number, one_of

__all__ = [
    "ACTION_MODES",
    "COLLECTOR_POLICY",
    "POLICY_MAPPINGS",
    "SHARED_POLICY",
    "WORKER_POLICY",
    "ActionMode",
    "PolicyMapping",
    "RLlibObservations",
    "agent_roles",
    "env_creator",
    "init_ray",
    "log_deliveries",
    "policy_map",
    "ppo_config",
    "progress",
    "register",
    "train_config",
]

#: The id of the one policy that every agent maps to with ``policies="shared"``.
SHARED_POLICY = "shared"
#: The ids of the two role policies (``policies="roles"``).
WORKER_POLICY = Role.WORKER.label
COLLECTOR_POLICY = Role.COLLECTOR.label

ActionMode = Literal["primitive", "macro"]
ACTION_MODES: tuple[ActionMode, ...] = ("primitive", "macro")
PolicyMapping = Literal["roles", "shared"]
POLICY_MAPPINGS: tuple[PolicyMapping, ...] = ("roles", "shared")


class RLlibObservations(BaseParallelWrapper):
    """Observations ``{"observations": Box, "action_mask": Box(0, 1, (A,), float32)}``.

    ``reward_scale`` multiplies the rewards the learner sees (1: the env's own reward).
    """

    def __init__(self, env: Any, reward_scale: float = 1.0) -> None:
        super().__init__(env)
        self.reward_scale = number(
            "RLlibObservations reward_scale", reward_scale, positive=True, finite=False
        )
        self._spaces: dict[str, spaces.Dict] = {}
        for agent in env.possible_agents:
            space = env.observation_space(agent)
            if not (isinstance(space, spaces.Dict) and set(space.spaces) >= {"observation"}):
                raise ValueError(
                    f"RLlibObservations: the observation space of {agent!r} must be a Dict "
                    f"with keys 'observation' and 'action_mask', got {space}"
                )
            n = int(env.action_space(agent).n)
            self._spaces[agent] = spaces.Dict(
                {
                    "observations": space["observation"],
                    "action_mask": spaces.Box(0.0, 1.0, (n,), np.float32),
                }
            )

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._spaces[agent]

    @staticmethod
    def _convert(obs: Mapping[str, Mapping[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
        return {
            a: {
                "observations": o["observation"],
                "action_mask": o["action_mask"].astype(np.float32),
            }
            for a, o in obs.items()
        }

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        return self._convert(obs), infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        if self.reward_scale != 1.0:
            rewards = {a: r * self.reward_scale for a, r in rewards.items()}
        return self._convert(obs), rewards, terms, truncs, infos

    def state(self) -> np.ndarray:
        return self.env.state()


def agent_roles(scenario: Scenario | str | Path) -> dict[str, Role]:
    """Each agent's role under the env's default: the last ``n_collectors`` are collectors."""
    sc = load_scenario(scenario) if not isinstance(scenario, Scenario) else scenario
    n, k = int(sc.n_agents), int(sc.n_collectors or 0)
    return {f"agent_{i}": Role.COLLECTOR if i >= n - k else Role.WORKER for i in range(n)}


def policy_map(
    scenario: Scenario | str | Path, policies: PolicyMapping = "roles"
) -> dict[str, str]:
    """Agent id -> policy id: by role (``worker``, ``collector``) or one ``shared`` policy."""
    one_of("policies", policies, POLICY_MAPPINGS)
    roles = agent_roles(scenario)
    if policies == "shared":
        return dict.fromkeys(roles, SHARED_POLICY)
    return {a: r.label for a, r in roles.items()}


def _scenario_of(env_kwargs: Mapping[str, Any]) -> Scenario:
    """The scenario an env config describes (its ``scenario`` and any field overrides)."""
    names = {f.name for f in dataclasses.fields(Scenario)}
    overrides = {k: v for k, v in env_kwargs.items() if k in names}
    return load_scenario(env_kwargs.get("scenario", "tiny"), **overrides)


def _split_config(config: Mapping[str, Any]) -> tuple[ActionMode, dict[str, Any], float, dict]:
    kw = dict(config)
    mode = one_of("env_config action_mode", kw.pop("action_mode", "primitive"), ACTION_MODES)
    macro = dict(kw.pop("macro", None) or {})
    scale = kw.pop("reward_scale", 1.0)
    return mode, macro, scale, kw


def env_creator(config: Mapping[str, Any] | None = None) -> Any:
    """A ``ParallelPettingZooEnv`` of the env described by ``config``, in RLlib's keys.

    ``config`` (RLlib's ``env_config``) takes ``scenario`` and any other argument of
    :func:`gatherzoo.parallel_env`, and three keys of its own: ``action_mode``
    (``"primitive"``, the default, or ``"macro"``: :class:`gatherzoo.learning.macro.MacroEnv`),
    ``macro`` (:class:`~gatherzoo.learning.macro.controller.MacroConfig` fields) and
    ``reward_scale`` (multiplies the training reward, default 1). RLlib's own ``EnvContext``
    attributes are not keys, so it can be passed as it is.
    """
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    import gatherzoo

    mode, macro, scale, kw = _split_config(config or {})
    if mode == "macro":
        from gatherzoo.learning.macro import MacroConfig, MacroEnv

        scenario = kw.pop("scenario", "tiny")
        env: Any = MacroEnv(scenario, MacroConfig(**macro), **kw)
    else:
        if macro:
            raise ValueError("env_config macro: only with action_mode 'macro'")
        env = gatherzoo.parallel_env(**kw)
    return ParallelPettingZooEnv(RLlibObservations(env, scale))


def register(name: str = "gatherzoo", **env_kwargs: Any) -> str:
    """Register ``DataGathering-v0`` with Ray Tune as ``name``; returns ``name``.

    ``env_kwargs`` (``scenario="tiny"``, ``t_mission=...``, ``action_mode="macro"``) are
    defaults that the algorithm config's ``env_config`` overrides key by key.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"register: name {name!r}, expected a non-empty string")
    from ray.tune.registry import register_env

    defaults = dict(env_kwargs)

    def make(config: Mapping[str, Any]) -> Any:
        return env_creator({**defaults, **dict(config or {})})

    register_env(name, make)
    return name


def ppo_config(
    name: str = "gatherzoo",
    hiddens: tuple[int, ...] = (64, 64),
    policies: PolicyMapping = "shared",
    **env_kwargs: Any,
) -> Any:
    """A masked ``PPOConfig`` for the env registered as ``name``.

    Registers ``name`` with ``env_kwargs`` first (see :func:`register`). ``policies="shared"``
    maps every agent to :data:`SHARED_POLICY`; ``"roles"`` makes :data:`WORKER_POLICY` and
    :data:`COLLECTOR_POLICY` (the latter only if the scenario has collectors) and maps each
    agent by its role (:func:`policy_map`). Every policy is RLlib's
    ``ActionMaskingTorchRLModule`` with an MLP head of ``hiddens``. Set the budget
    (``.training(...)``, ``.env_runners(...)``) on the result.
    """
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.examples.rl_modules.classes.action_masking_rlm import (
        ActionMaskingTorchRLModule,
    )

    mapping = policy_map(_scenario_of(env_kwargs), policies)
    ids = sorted(set(mapping.values()))
    register(name, **env_kwargs)
    model_config = {"head_fcnet_hiddens": list(hiddens), "head_fcnet_activation": "relu"}
    specs = {
        pid: RLModuleSpec(module_class=ActionMaskingTorchRLModule, model_config=model_config)
        for pid in ids
    }

    def policy_mapping_fn(agent_id: Any, episode: Any, **kw: Any) -> str:
        return mapping[str(agent_id)]

    return (
        PPOConfig()
        # RLlib's env check steps random actions without the mask; the macro env refuses a
        # masked macro (the primitive one counts it as a stay), so the check is off there.
        .environment(env=name, disable_env_checking=_split_config(env_kwargs)[0] == "macro")
        .multi_agent(policies=set(ids), policy_mapping_fn=policy_mapping_fn)
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs=specs))
    )


def init_ray(address: str = "", num_cpus: int = 0) -> str:
    """Connect to the cluster at ``address`` (else ``RAY_ADDRESS``; one that does not answer
    is a :class:`gatherzoo.utils.parallel.RayClusterError`) or start a local Ray.

    A local Ray gets ``num_cpus`` (0: every CPU of the machine). Its workers run at the
    driver's priority (Ray starts them at niceness 15, which on a machine shared with other
    work starves the env runners) with one OpenMP/torch thread each (a small MLP runs up to
    ten times slower with more threads than free cores). Returns a description for logs.
    """
    from gatherzoo.utils.parallel import connect_ray

    address = address or os.environ.get("RAY_ADDRESS", "")
    if address:
        connect_ray(address)
        return address
    cpus = num_cpus or os.cpu_count() or 1
    os.environ.setdefault("RAY_worker_niceness", "0")
    connect_ray(num_cpus=cpus, runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}})
    return f"local ({cpus} CPUs)"


def log_deliveries(*, episode: Any, metrics_logger: Any = None, **kw: Any) -> None:
    """Episode-end callback: the team's deliveries (a team metric in every agent's info)."""
    infos = episode.get_infos(-1)
    if infos and metrics_logger is not None:
        value = next(iter(infos.values())).get("deliveries")
        if value is not None:
            metrics_logger.log_value("deliveries", float(value), reduce="mean", window=100)


def progress(result: Mapping[str, Any], reward_scale: float = 1.0) -> dict[str, float]:
    """One ``algo.train()`` result as the figures the scripts print and write.

    ``return``: the env's return of the team (the shared reward summed over an episode; the
    training reward divided by ``reward_scale``), mean over recent episodes; ``length``:
    episode steps; ``deliveries``: per episode (:func:`log_deliveries`); ``agent_steps``:
    sampled so far; ``agent_steps_per_s``: sampled in this iteration per second of it
    (sampling and update); ``sample_s`` and ``learn_s``: the iteration's two phases.
    """
    nan = float("nan")
    er = result.get("env_runners", {})
    per_agent = er.get("agent_episode_returns_mean") or {}
    ret = sum(per_agent.values()) / len(per_agent) / reward_scale if per_agent else nan
    steps = sum(er.get("num_agent_steps_sampled", {}).values())
    dt = float(result.get("time_this_iter_s", 0.0))
    timers = result.get("timers", {})
    return {
        "iteration": int(result["training_iteration"]),
        "env_steps": int(result.get("num_env_steps_sampled_lifetime", 0)),
        "agent_steps": int(sum(er.get("num_agent_steps_sampled_lifetime", {}).values())),
        "return": float(ret),
        "length": float(er.get("episode_len_mean", nan)),
        "deliveries": float(er.get("deliveries", nan)),
        "agent_steps_per_s": steps / dt if dt > 0 else nan,
        "sample_s": float(timers.get("env_runner_sampling_timer", nan)),
        "learn_s": float(timers.get("learner_update_timer", nan)),
        "iteration_s": dt,
    }


def train_config(
    scenario: Scenario,
    *,
    action_mode: ActionMode = "macro",
    policies: PolicyMapping = "roles",
    hidden: int = 128,
    macro: Mapping[str, Any] | None = None,
    reward_scale: float = 1.0,
    env_runners: int = 1,
    envs_per_runner: int = 1,
    train_batch: int = 1000,
    minibatch: int = 256,
    epochs: int = 4,
    lr: float = 3e-4,
    entropy: float = 0.01,
    gamma: float = 0.99,
    seed: int = 1,
    name: str = "gatherzoo-train",
) -> Any:
    """The PPO config of the training scripts: :func:`ppo_config` plus budget and settings.

    ``train_batch`` counts env steps (each holds one step of every live agent: RLlib's
    multi-agent default), ``minibatch`` agent-steps of one module. Episodes report their
    deliveries (:func:`log_deliveries`); ``seed`` seeds RLlib (modules, env runners' resets).
    """
    return (
        ppo_config(
            name,
            hiddens=(hidden, hidden),
            policies=policies,
            scenario=scenario,
            action_mode=action_mode,
            macro=dict(macro or {}),
            reward_scale=reward_scale,
        )
        .env_runners(
            num_env_runners=env_runners,
            num_envs_per_env_runner=envs_per_runner,
            num_cpus_per_env_runner=1,
        )
        .training(
            train_batch_size_per_learner=train_batch,
            minibatch_size=minibatch,
            num_epochs=epochs,
            lr=lr,
            entropy_coeff=entropy,
            gamma=gamma,
        )
        .callbacks(on_episode_end=log_deliveries)
        .debugging(seed=seed)
    )
