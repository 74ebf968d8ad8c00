"""A ParallelEnv -> Stable-Baselines3 ``VecEnv`` bridge with parameter sharing (optional extra).

:class:`ParallelVecEnv` runs ``n_copies`` copies of a PettingZoo ``ParallelEnv`` whose
observations are ``{"observation": Box, "action_mask": ...}`` dicts and exposes every
(copy, agent) pair as one SB3 sub-env: sub-env ``c * n_agents + i`` is agent ``i`` of copy
``c``. One policy then acts for all agents (parameter sharing, the standard bridge for SB3).
It replaces SuperSuit's ``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``, avoiding
the bugs seen with SuperSuit 3.11 and SB3 2.9 (``../shared/notes/stack.md``):

* ``seed(seed)`` exists (SB3's base method): copy ``c`` is reset with the seed of its first
  sub-env, ``seed + c * n_agents``; unseeded copies get ``base_seed + c`` at their first
  reset, so copies never replay the same episode;
* truncation sets ``infos[k]["TimeLimit.truncated"] = True`` (termination does not), so SB3
  bootstraps from ``infos[k]["terminal_observation"]``; the copy is then reset; at an
  episode's end the env's ``episode_summary()`` (when it has one) becomes Monitor-style
  ``infos[k]["episode"] = {"r", "l", "t"}`` (``t`` is 0: no wall clock is kept) so SB3 logs
  episode returns;
* everything runs in one process (no workers to leak; on a cheap env IPC dominates anyway);
* ``action_masks()`` (also through ``env_method("action_masks")``) gives the ``(num_envs, 9)``
  boolean masks for ``sb3_contrib.MaskablePPO``.

All agents of a copy must end together (true of ``DataGathering-v0``: truncation at
``t_mission``; disabled agents stay live). :class:`ModelPolicy` wraps a trained model into
the :class:`gatherzoo.policies.Policy` interface. This module imports SB3; the rest of the
package never does.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from gatherzoo.policies.base import Observations, Policy
from gatherzoo.utils.checks import integer

__all__ = ["ModelPolicy", "ParallelVecEnv"]


class ParallelVecEnv(VecEnv):
    """``n_copies`` copies of a ParallelEnv as ``n_copies * n_agents`` SB3 sub-envs."""

    def __init__(self, env_fn: Callable[[], Any], n_copies: int = 1, base_seed: int = 0) -> None:
        n_copies = integer("n_copies", n_copies, low=1)
        self.envs = [env_fn() for _ in range(n_copies)]
        if len({id(e) for e in self.envs}) != n_copies:
            raise ValueError("env_fn returned the same env twice: it must build a new one")
        self.agents = list(self.envs[0].possible_agents)
        self.n_agents = len(self.agents)
        space = self.envs[0].observation_space(self.agents[0])
        if not (isinstance(space, spaces.Dict) and "observation" in space.spaces):
            raise ValueError("ParallelVecEnv expects dict observations with key 'observation'")
        self.base_seed = int(base_seed)
        self._first_reset = [True] * n_copies
        num = n_copies * self.n_agents
        obs_space = space["observation"]
        act_space = self.envs[0].action_space(self.agents[0])
        if not (isinstance(obs_space, spaces.Box) and isinstance(act_space, spaces.Discrete)):
            raise ValueError("ParallelVecEnv expects a Box 'observation' and Discrete actions")
        super().__init__(num, obs_space, act_space)
        self._obs = np.zeros((num, *obs_space.shape), dtype=obs_space.dtype)
        self._masks = np.ones((num, int(act_space.n)), dtype=bool)
        self._actions = np.zeros(num, dtype=np.int64)

    def _store(self, c: int, obs: Mapping[str, Any]) -> None:
        base = c * self.n_agents
        for i, a in enumerate(self.agents):
            self._obs[base + i] = obs[a]["observation"]
            self._masks[base + i] = obs[a]["action_mask"]

    def _reset_copy(self, c: int) -> list[dict[str, Any]]:
        seed = self._seeds[c * self.n_agents]
        if seed is None and self._first_reset[c]:
            seed = self.base_seed + c
        self._first_reset[c] = False
        opts = self._options[c * self.n_agents] or None
        obs, infos = self.envs[c].reset(seed=seed, options=opts)
        self._store(c, obs)
        return [dict(infos[a]) for a in self.agents]

    def reset(self) -> np.ndarray:
        for c in range(len(self.envs)):
            self.reset_infos[c * self.n_agents : (c + 1) * self.n_agents] = self._reset_copy(c)
        self._reset_seeds()
        self._reset_options()
        obs: np.ndarray = self._obs.copy()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = []
        for c, env in enumerate(self.envs):
            base = c * self.n_agents
            acts = {a: int(self._actions[base + i]) for i, a in enumerate(self.agents)}
            obs, rew, term, trunc, info = env.step(acts)
            ended = [bool(term[a] or trunc[a]) for a in self.agents]
            if any(ended) and not all(ended):
                raise NotImplementedError(
                    "ParallelVecEnv: agents of one env ended at different steps"
                )
            copy_infos = []
            for i, a in enumerate(self.agents):
                rewards[base + i] = rew[a]
                d = dict(info[a])
                d["TimeLimit.truncated"] = bool(trunc[a] and not term[a])
                copy_infos.append(d)
            if all(ended):
                dones[base : base + self.n_agents] = True
                summary_fn = getattr(env.unwrapped, "episode_summary", None)
                summary = summary_fn() if summary_fn is not None else None
                for i, a in enumerate(self.agents):
                    copy_infos[i]["terminal_observation"] = np.array(obs[a]["observation"])
                    if summary is not None:  # Monitor-style statistics for SB3's logger
                        copy_infos[i]["episode"] = {
                            "r": float(summary["return"]),
                            "l": int(summary["steps"]),
                            "t": 0.0,
                        }
                self.reset_infos[base : base + self.n_agents] = self._reset_copy(c)
            else:
                self._store(c, obs)
            infos += copy_infos
        return self._obs.copy(), rewards, dones, infos

    def action_masks(self) -> np.ndarray:
        """``(num_envs, n_actions)`` bool masks of the current observations."""
        masks: np.ndarray = self._masks.copy()
        return masks

    # ------------------------------------------------------------------ VecEnv plumbing
    def _copies(self, indices: Any) -> list[int]:
        return [i // self.n_agents for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        if attr_name == "action_masks":
            masks = self._masks
            return [lambda k=k: masks[k].copy() for k in self._get_indices(indices)]
        return [getattr(self.envs[c], attr_name) for c in self._copies(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for c in sorted(set(self._copies(indices))):
            setattr(self.envs[c], attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list[Any]:
        if method_name == "action_masks":
            return [self._masks[k].copy() for k in self._get_indices(indices)]
        return [getattr(self.envs[c], method_name)(*args, **kw) for c in self._copies(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> list[Any]:
        return [self.envs[c].render() for c in self._copies(None)]

    def close(self) -> None:
        for env in self.envs:
            env.close()


class ModelPolicy(Policy):
    """An SB3 model (PPO, MaskablePPO ...) trained on :class:`ParallelVecEnv`, as a Policy.

    All live agents are batched into one ``model.predict`` call; masks are passed to models
    that accept ``action_masks`` (MaskablePPO) and any masked choice is replaced by stay.
    """

    name = "model"

    def __init__(self, model: Any, deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = bool(deterministic)
        import inspect

        self._masked = "action_masks" in inspect.signature(model.predict).parameters

    def act(self, observations: Observations, infos: Mapping[str, Any]) -> dict[str, int]:
        agents: Iterable[str] = list(observations)
        agents = list(agents)
        if not agents:
            return {}
        obs = np.stack([observations[a]["observation"] for a in agents])
        masks = np.stack([observations[a]["action_mask"] for a in agents]).astype(bool)
        kw = {"action_masks": masks} if self._masked else {}
        acts, _ = self.model.predict(obs, deterministic=self.deterministic, **kw)
        acts = np.asarray(acts, dtype=np.int64).reshape(len(agents))
        acts[~masks[np.arange(len(agents)), acts]] = 0
        return dict(zip(agents, acts.tolist()))
