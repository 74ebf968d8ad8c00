"""Batched macro envs for RLlib's env runners (optional extra ``ray``: ``ray[rllib]`` 2.60).

RLlib's ``MultiAgentEnvRunner`` (new API stack) steps a ``VectorMultiAgentEnv``: a list of
per-copy agent dicts in, a list of per-copy agent dicts out, and only the agents present in a
copy's observation dict act next. Its own ``SyncVectorMultiAgentEnv`` steps the copies one by
one in the runner's process. Here:

* :class:`MacroVectorEnv` -- a ``VectorMultiAgentEnv`` over
  :class:`~gatherzoo.learning.batched.BatchedMacroEnv` (B copies, 2 processes by default).
  **Only deciding agents observe**, so RLlib samples decisions only: an agent mid-macro is
  absent from the observation dict; it receives the team's reward every wrapper step, which
  RLlib adds up until it observes again. Observations are RLlib's masking form
  (:class:`gatherzoo.learning.rllib.RLlibObservations`: ``observations`` and a float32
  ``action_mask``). Auto-reset is RLlib's ``"next_step"``: the step that ends a copy returns
  every agent's last observation with ``__all__`` truncated, and the next step returns the
  new episode's first observation (the copy is held, not stepped, in that call). The copies
  discount by RLlib's ``gamma`` per own decision, not by elapsed time.
* :class:`MacroEnvRunner` -- ``MultiAgentEnvRunner`` whose env is a :class:`MacroVectorEnv`
  built from the algorithm's ``env_config`` (the keys of
  :func:`gatherzoo.learning.rllib.env_creator` in macro mode, plus ``processes``) with
  ``num_envs_per_env_runner`` copies: ``config.env_runners(env_runner_cls=MacroEnvRunner)``
  (:func:`batched_config`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from ray.rllib.env.multi_agent_env import MultiAgentEnv
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner
from ray.rllib.env.vector.vector_multi_agent_env import VectorMultiAgentEnv

from gatherzoo.learning.batched import BatchedMacroEnv, BatchStep, CopySpec
from gatherzoo.learning.macro.controller import MacroConfig
from gatherzoo.learning.rllib import _scenario_of, _split_config

__all__ = ["MacroAgents", "MacroEnvRunner", "MacroVectorEnv", "batched_config", "spec_of"]


def spec_of(env_config: Mapping[str, Any]) -> CopySpec:
    """The :class:`CopySpec` of an RLlib ``env_config`` in macro mode."""
    mode, macro, _, kw = _split_config({k: v for k, v in env_config.items() if k != "processes"})
    if mode != "macro":
        raise ValueError(f"env_config action_mode {mode!r}: batched RLlib envs are macro only")
    return CopySpec(_scenario_of(kw), MacroConfig(**macro))


class MacroAgents(MultiAgentEnv):
    """One copy's agents and spaces in RLlib's form; the copies themselves step in a
    :class:`MacroVectorEnv` (the runner reads only the spaces of ``envs[i].unwrapped``)."""

    def __init__(self, spec: CopySpec) -> None:
        super().__init__()  # type: ignore[no-untyped-call]
        n = spec.scenario.n_agents
        cfg = spec.macro
        space = spaces.Dict(
            {
                "observations": spaces.Box(-1.0, 1.0, (cfg.obs_size,), np.float32),
                "action_mask": spaces.Box(0.0, 1.0, (cfg.n_actions,), np.float32),
            }
        )
        self.ids = [f"agent_{i}" for i in range(n)]
        self.possible_agents = list(self.ids)
        self.agents = list(self.ids)
        self.space = space
        self.observation_spaces = dict.fromkeys(self.ids, space)
        self.action_spaces = {a: spaces.Discrete(cfg.n_actions) for a in self.ids}
        self.n_actions = cfg.n_actions


class MacroVectorEnv(VectorMultiAgentEnv):
    """The copies of ``batch`` for RLlib's env runners (see the module docstring)."""

    def __init__(self, batch: BatchedMacroEnv) -> None:
        super().__init__()
        self.batch = batch
        copies = batch.copies
        agents = MacroAgents(batch.spec)
        self.envs = [agents] * copies
        self.num_envs = copies
        self.agent_ids = list(agents.ids)
        self.metadata = {"autoreset_mode": "next_step"}
        obs_spaces: dict[str, spaces.Space[Any]] = dict.fromkeys(agents.ids, agents.space)
        act_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Discrete(agents.n_actions) for a in agents.ids
        }
        self.single_observation_spaces = dict(obs_spaces)
        self.single_observation_space = spaces.Dict(obs_spaces)
        self.single_action_spaces = dict(act_spaces)
        self.single_action_space = spaces.Dict(act_spaces)
        self._held = np.zeros(copies, dtype=bool)
        self._index = {a: i for i, a in enumerate(self.agent_ids)}

    def _observe(self, r: BatchStep, c: int, rows: np.ndarray, terminal: bool) -> dict[str, Any]:
        obs = r.terminal_obs if terminal else r.obs
        return {
            self.agent_ids[i]: {
                "observations": obs[c, i],
                "action_mask": r.masks[c, i].astype(np.float32),
            }
            for i in rows.tolist()
        }

    # RLlib types the batch as an "ArrayType" TypeVar; its sync vector env passes lists of
    # per-copy dicts, as this one does (hence the ignores of reset and step).
    def reset(  # type: ignore[override]
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        super().reset(seed=seed)
        r = self.batch.reset(seed)
        self._held[:] = False
        obs = [
            self._observe(r, c, np.flatnonzero(r.deciding[c]), False) for c in range(len(r.done))
        ]
        return obs, [{} for _ in obs]

    def step(  # type: ignore[override]
        self, actions: Sequence[Mapping[str, Any]]
    ) -> tuple[Any, Any, Any, Any, Any]:
        acts = np.zeros((self.num_envs, len(self.agent_ids)), dtype=np.int64)
        for c, row in enumerate(actions):
            for aid, a in row.items():
                acts[c, self._index[aid]] = int(a)
        held = self._held.copy()
        r = self.batch.step(acts, held)
        summaries = dict(r.episodes)
        obs, rewards, terms, truncs, infos = [], [], [], [], []
        everyone = np.arange(len(self.agent_ids))
        for c in range(self.num_envs):
            ended = bool(r.done[c])
            if held[c]:  # the new episode's first observation
                o = self._observe(r, c, np.flatnonzero(r.deciding[c]), False)
                info: dict[str, Any] = {}
            elif ended:  # every agent's last observation
                o = self._observe(r, c, everyone, True)
                info = {a: {"deliveries": summaries[c]["deliveries"]} for a in o}
            else:
                o = self._observe(r, c, np.flatnonzero(r.deciding[c]), False)
                info = {}
            obs.append(o)
            reward = 0.0 if held[c] else float(r.reward[c])
            rewards.append(dict.fromkeys(self.agent_ids, reward))
            terms.append({"__all__": False, **dict.fromkeys(o, False)})
            truncs.append({"__all__": ended, **dict.fromkeys(o, ended)})
            infos.append(info)
            self._held[c] = ended
        return obs, np.array(rewards), np.array(terms), np.array(truncs), np.array(infos)

    def close_extras(self, **kwargs: Any) -> None:
        self.batch.close()


class MacroEnvRunner(MultiAgentEnvRunner):
    """RLlib's multi-agent env runner on a :class:`MacroVectorEnv` (module docstring)."""

    def make_env(self) -> None:
        if self.env is not None:
            self.env.close()
        cfg = dict(self.config.env_config or {})
        scale = float(cfg.get("reward_scale", 1.0))
        seed = int(self.config.seed or 0) * 1000 + 100 * int(getattr(self, "worker_index", 0) or 0)
        copies = int(self.config.num_envs_per_env_runner)
        processes = min(int(cfg.get("processes", 2)), copies)
        self.env = MacroVectorEnv(BatchedMacroEnv(spec_of(cfg), copies, seed, processes, scale))
        self.num_envs = self.env.num_envs
        self._needs_initial_reset = True


def batched_config(config: Any, processes: int = 2, **env_kwargs: Any) -> Any:
    """An RLlib ``AlgorithmConfig`` in macro mode (:func:`gatherzoo.learning.rllib.train_config`)
    with :class:`MacroEnvRunner` env runners stepping their copies in ``processes``;
    ``env_kwargs`` are the env arguments it was registered with (``scenario``, ``macro``,
    ``reward_scale`` ..., ``action_mode="macro"``)."""
    env_config = {**env_kwargs, **dict(config.env_config or {}), "processes": int(processes)}
    return config.environment(env_config=env_config).env_runners(env_runner_cls=MacroEnvRunner)
