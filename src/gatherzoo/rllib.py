"""``DataGathering-v0`` in RLlib's conventions (optional extra ``ray``: ``ray[rllib]``).

RLlib steps a PettingZoo ``ParallelEnv`` through its ``ParallelPettingZooEnv`` as it is, but
its action-masking module (``ActionMaskingTorchRLModule``, shipped with RLlib's examples)
reads dict observations keyed ``observations`` (plural) and ``action_mask`` (a float mask),
and the default PPO module has no encoder for a ``Dict`` space at all. This module closes
that gap so that a user writes no wrapper:

* :class:`RLlibObservations` -- a PettingZoo parallel wrapper that renames ``observation`` to
  ``observations`` and gives the mask as ``float32`` (the spaces follow, cached per agent);
  everything else (infos, rewards, ``state()``, ``unwrapped.episode_summary()``) passes
  through.
* :func:`env_creator` -- ``config -> ParallelPettingZooEnv`` (the config holds env arguments
  and scenario overrides, as :func:`gatherzoo.parallel_env` takes them).
* :func:`register` -- registers that creator with Ray Tune under a name.
* :func:`ppo_config` -- a ``PPOConfig`` on the new API stack with one policy shared by all
  agents (parameter sharing, as in :mod:`gatherzoo.sb3`) and the action-masking module, so
  masked actions are never sampled.

Ray is imported only inside the functions: importing this module needs neither ray nor torch.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper

__all__ = ["SHARED_POLICY", "RLlibObservations", "env_creator", "ppo_config", "register"]

#: The id of the one policy that :func:`ppo_config` maps every agent to.
SHARED_POLICY = "shared"


class RLlibObservations(BaseParallelWrapper):
    """Observations ``{"observations": Box, "action_mask": Box(0, 1, (9,), float32)}``."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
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
        return self._convert(obs), rewards, terms, truncs, infos

    def state(self) -> np.ndarray:
        return self.env.state()


def env_creator(config: Mapping[str, Any] | None = None) -> Any:
    """A ``ParallelPettingZooEnv`` of ``gatherzoo.parallel_env(**config)`` in RLlib's keys.

    ``config`` (RLlib's ``env_config``) takes ``scenario`` and any other argument of
    :func:`gatherzoo.parallel_env`; RLlib's own ``EnvContext`` attributes are not keys, so
    it can be passed as it is.
    """
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    import gatherzoo

    kw = dict(config or {})
    return ParallelPettingZooEnv(RLlibObservations(gatherzoo.parallel_env(**kw)))


def register(name: str = "gatherzoo", **env_kwargs: Any) -> str:
    """Register ``DataGathering-v0`` with Ray Tune as ``name``; returns ``name``.

    ``env_kwargs`` (``scenario="tiny"``, ``t_mission=...``) are defaults that the algorithm
    config's ``env_config`` overrides key by key.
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
    name: str = "gatherzoo", hiddens: tuple[int, ...] = (64, 64), **env_kwargs: Any
) -> Any:
    """A masked, parameter-sharing ``PPOConfig`` for the env registered as ``name``.

    Registers ``name`` with ``env_kwargs`` first (see :func:`register`), maps every agent to
    :data:`SHARED_POLICY`, and uses RLlib's ``ActionMaskingTorchRLModule`` with an MLP head of
    ``hiddens``. Set the budget (``.training(...)``, ``.env_runners(...)``) on the result.
    """
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.examples.rl_modules.classes.action_masking_rlm import (
        ActionMaskingTorchRLModule,
    )

    register(name, **env_kwargs)
    module = RLModuleSpec(
        module_class=ActionMaskingTorchRLModule,
        model_config={"head_fcnet_hiddens": list(hiddens), "head_fcnet_activation": "relu"},
    )
    return (
        PPOConfig()
        .environment(env=name)
        .multi_agent(
            policies={SHARED_POLICY},
            policy_mapping_fn=lambda agent_id, episode, **kw: SHARED_POLICY,
        )
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={SHARED_POLICY: module}))
    )
