"""Batched macro envs for SB3: a ``VecEnv`` and a PPO whose rollouts hold decisions only.

:class:`MacroVecEnv` is a ``stable_baselines3`` ``VecEnv`` over
:class:`~gatherzoo.learning.batched.BatchedMacroEnv` (B copies of the macro env, stepped in 2
processes by default): sub-env ``c * N + i`` is agent ``i`` of copy ``c`` (parameter sharing,
as in :class:`gatherzoo.learning.sb3.ParallelVecEnv`). Through ``step`` every agent of every
copy is a sample each wrapper step, "continue" included (``infos[k]["deciding"]`` tells which
are real choices), so any SB3 algorithm runs on it.

:class:`DecisionPPO` is sb3-contrib's ``MaskablePPO`` with its own rollout collection on that
env: **only agents at a decision point produce samples**; "continue" samples are not emitted
at all (rather than masked out of the loss). Each batched step makes one forward pass for all
deciding agents of all copies. A sample of agent ``i`` opens when ``i`` decides and closes
when ``i`` decides next (or its copy's mission ends); it is an SMDP transition (Bradtke and
Duff, NIPS 1994; :mod:`gatherzoo.learning.smdp`):

* its reward is the team's reward over the macro, discounted inside it by the time elapsed
  since the decision, ``R = sum_j gamma ** (t_j - t_0) r_j`` (``gamma`` per second of mission
  time; ``t_j`` the start of wrapper step ``j``), so that chaining the agent's "continue"
  steps with the SMDP discount gives the same return;
* its discount is ``gamma ** d`` with ``d`` the macro's duration in seconds, and GAE runs
  along each agent's own decisions (``lambda`` per decision), as in
  :func:`~gatherzoo.learning.smdp.smdp_gae`;
* at the mission's end the env truncates and, as SB3 does with ``TimeLimit.truncated``, the
  value of the last observation is bootstrapped (``gamma ** d * V(s_end)``).

A rollout closes once ``n_steps * num_envs`` samples are complete. Samples still open then
(one per agent at most, its macro under way) are dropped, and the sample before each of them
bootstraps from its value: the usual truncation of a rollout, at the price of one sample per
agent and rollout. ``num_timesteps`` counts complete samples, that is decisions.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.buffers import MaskableRolloutBuffer, MaskableRolloutBufferSamples
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

from gatherzoo.grid.arrays import IntArray
from gatherzoo.learning.batched import BatchedMacroEnv, BatchStep

__all__ = ["DecisionBuffer", "DecisionPPO", "MacroVecEnv"]


class MacroVecEnv(VecEnv):
    """The copies of ``batch`` x N agents as SB3 sub-envs (see the module docstring); closing
    it closes ``batch``."""

    def __init__(self, batch: BatchedMacroEnv) -> None:
        self.batch = batch
        self.copies, self.n_agents = batch.copies, batch.n_agents
        cfg = batch.spec.macro
        obs_space = spaces.Box(-1.0, 1.0, (cfg.obs_size,), np.float32)
        self.render_mode = None
        super().__init__(self.copies * self.n_agents, obs_space, spaces.Discrete(cfg.n_actions))
        self.last: BatchStep | None = None
        self._actions = np.zeros(self.num_envs, dtype=np.int64)
        self._seed: int | None = None

    @property
    def decisions(self) -> int:
        """Choices made by deciding agents in all copies so far."""
        return self.batch.decisions

    @property
    def current(self) -> BatchStep:
        if self.last is None:
            raise RuntimeError("MacroVecEnv used before reset()")
        return self.last

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Copy ``c`` is reset with ``seed + c`` at the next :meth:`reset`."""
        self._seed = None if seed is None else int(seed)
        return [None] * self.num_envs

    def reset(self) -> np.ndarray:
        self.last = self.batch.reset(self._seed)
        self._seed = None
        obs: np.ndarray = self.last.obs.reshape(self.num_envs, -1).copy()
        return obs

    def batch_step(self, actions: IntArray) -> BatchStep:
        """One batched step on ``(B, N)`` macros: the stacked arrays, no per-agent dicts."""
        self.current  # noqa: B018 - raises before a reset
        self.last = self.batch.step(actions)
        return self.last

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        n = self.n_agents
        r = self.batch_step(self._actions.reshape(self.copies, n))
        rewards = np.repeat(r.reward, n).astype(np.float32)
        dones = np.repeat(r.done, n)
        dec = r.deciding.reshape(-1).tolist()
        el = r.elapsed_s.tolist()
        infos: list[dict[str, Any]] = [
            {"elapsed_s": el[k // n], "deciding": dec[k], "TimeLimit.truncated": bool(dones[k])}
            for k in range(self.num_envs)
        ]
        summaries = dict(r.episodes)
        for c in np.flatnonzero(r.done).tolist():
            s = summaries[c]
            for i in range(n):
                info = infos[c * n + i]
                info["terminal_observation"] = r.terminal_obs[c, i].copy()
                info["episode"] = {"r": float(s["return"]), "l": int(s["steps"]), "t": 0.0}
        return r.obs.reshape(self.num_envs, -1).copy(), rewards, dones, infos

    def action_masks(self) -> np.ndarray:
        """``(num_envs, n_actions)`` bool masks of the current observations."""
        masks: np.ndarray = self.current.masks.reshape(self.num_envs, -1).astype(bool)
        return masks

    # ------------------------------------------------------------------ VecEnv plumbing
    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        if attr_name == "action_masks":
            masks = self.action_masks()
            return [lambda k=k: masks[k] for k in self._get_indices(indices)]
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise AttributeError(f"MacroVecEnv: the copies live in worker processes ({attr_name})")

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list[Any]:
        if method_name == "action_masks":
            masks = self.action_masks()
            return [masks[k] for k in self._get_indices(indices)]
        raise AttributeError(f"MacroVecEnv: no env method {method_name!r} across processes")

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> list[Any]:
        return []

    def close(self) -> None:
        self.batch.close()


class DecisionBuffer(MaskableRolloutBuffer):
    """A flat buffer of SMDP decision samples, each linked to its agent's next one.

    Samples are opened at a decision and closed at the agent's next decision (or its copy's
    end); :meth:`finish` keeps the closed ones and computes GAE backwards along the links.
    Holds up to ``(buffer_size + 2) * n_envs`` samples, ``buffer_size * n_envs`` closed ones
    and one open one per agent beside them.
    """

    def reset(self) -> None:
        cap = (self.buffer_size + 2) * self.n_envs
        self.mask_dims = int(self.action_space.n)  # type: ignore[attr-defined]
        self.observations = np.zeros((cap, *self.obs_shape), dtype=np.float32)
        self.actions = np.zeros(cap, dtype=np.int64)
        self.values = np.zeros(cap, dtype=np.float32)
        self.log_probs = np.zeros(cap, dtype=np.float32)
        self.action_masks = np.zeros((cap, self.mask_dims), dtype=np.float32)
        self.rewards = np.zeros(cap, dtype=np.float32)
        self.discounts = np.zeros(cap, dtype=np.float32)
        self.next_values = np.zeros(cap, dtype=np.float32)
        self.next_slot = np.full(cap, -1, dtype=np.int64)
        self.closed = np.zeros(cap, dtype=bool)
        self.advantages = np.zeros(cap, dtype=np.float32)
        self.returns = np.zeros(cap, dtype=np.float32)
        self.opened = 0
        self.n_closed = 0
        self.pos, self.full, self.generator_ready = 0, False, False

    def open(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        values: np.ndarray,
        log_probs: np.ndarray,
        masks: np.ndarray,
    ) -> IntArray:
        """Store new samples; returns their slots."""
        n = len(actions)
        s = np.arange(self.opened, self.opened + n)
        if self.opened + n > len(self.actions):
            raise RuntimeError("DecisionBuffer: full (more open samples than agents)")
        self.observations[s] = obs
        self.actions[s] = actions
        self.values[s] = values
        self.log_probs[s] = log_probs
        self.action_masks[s] = masks
        self.opened += n
        return s

    def close(
        self,
        slots: IntArray,
        rewards: np.ndarray,
        discounts: np.ndarray,
        next_values: np.ndarray,
        next_slots: IntArray,
    ) -> None:
        """Close samples: their reward, ``gamma ** duration``, the value they bootstrap from,
        and the slot of the agent's next sample (-1: none, the mission ended)."""
        self.rewards[slots] = rewards
        self.discounts[slots] = discounts
        self.next_values[slots] = next_values
        self.next_slot[slots] = next_slots
        self.closed[slots] = True
        self.n_closed += len(slots)

    def finish(self) -> None:
        """GAE backwards over the closed samples, then keep only those (module docstring)."""
        n = self.opened
        adv = np.zeros(n + 1, dtype=np.float32)  # adv[n] = 0: "no next sample"
        closed = self.closed[:n]
        nxt = self.next_slot[:n].copy()
        nxt[nxt < 0] = n
        still_open = nxt < n
        still_open[still_open] = ~closed[nxt[still_open]]
        nxt[still_open] = n  # the next sample is still open: bootstrap from its value only
        delta = self.rewards[:n] + self.discounts[:n] * self.next_values[:n] - self.values[:n]
        lam_disc = self.gae_lambda * self.discounts[:n]
        for t in range(n - 1, -1, -1):  # a successor's slot is always above its own
            if closed[t]:
                adv[t] = delta[t] + lam_disc[t] * adv[nxt[t]]
        keep = np.flatnonzero(closed)
        self.advantages = adv[keep]
        self.returns = self.advantages + self.values[keep]
        for name in ("observations", "actions", "values", "log_probs", "action_masks"):
            setattr(self, name, getattr(self, name)[keep])
        self.pos, self.full, self.generator_ready = len(keep), True, True

    def get(  # type: ignore[override]
        self, batch_size: int | None = None
    ) -> Generator[MaskableRolloutBufferSamples, None, None]:
        """Minibatches of at least ``batch_size`` samples (the rest is spread over them: the
        number of closed samples overshoots ``buffer_size * n_envs`` by a few)."""
        size = self.pos
        indices = np.random.permutation(size)
        parts = max(1, size // (size if batch_size is None else batch_size))
        for part in np.array_split(indices, parts):
            yield self._get_samples(part)

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: Any = None
    ) -> MaskableRolloutBufferSamples:
        data = (
            self.observations[batch_inds],
            self.actions[batch_inds].reshape(-1, 1),
            self.values[batch_inds],
            self.log_probs[batch_inds],
            self.advantages[batch_inds],
            self.returns[batch_inds],
            self.action_masks[batch_inds],
        )
        return MaskableRolloutBufferSamples(*map(self.to_torch, data))


class DecisionPPO(MaskablePPO):
    """MaskablePPO on a :class:`MacroVecEnv` with decision-only SMDP rollouts (module doc).

    ``gamma`` is per second of mission time. Takes MaskablePPO's arguments; the rollout
    buffer is a :class:`DecisionBuffer`.
    """

    rollout_buffer: DecisionBuffer

    def __init__(self, policy: Any, env: MacroVecEnv | None, **kw: Any) -> None:
        if env is not None and not isinstance(env, MacroVecEnv):  # None: SB3's ``load``
            raise TypeError(f"DecisionPPO: env must be a MacroVecEnv, got {type(env).__name__}")
        kw["rollout_buffer_class"] = DecisionBuffer
        super().__init__(policy, env, **kw)  # type: ignore[arg-type]

    def _act(self, obs: np.ndarray, masks: np.ndarray) -> tuple[np.ndarray, ...]:
        with th.no_grad():
            obs_t = th.as_tensor(obs, device=self.device)
            actions, values, log_probs = self.policy(obs_t, action_masks=masks)
        return actions.cpu().numpy(), values.cpu().numpy().reshape(-1), log_probs.cpu().numpy()

    def _values(self, obs: np.ndarray) -> np.ndarray:
        with th.no_grad():
            v = self.policy.predict_values(th.as_tensor(obs, device=self.device))
        return v.cpu().numpy().reshape(-1)

    def collect_rollouts(  # type: ignore[override]
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: DecisionBuffer,
        n_rollout_steps: int,
        use_masking: bool = True,
    ) -> bool:
        if not isinstance(env, MacroVecEnv):
            raise TypeError(f"DecisionPPO: its env must be a MacroVecEnv, got {type(env).__name__}")
        self.policy.set_training_mode(False)
        buf = rollout_buffer
        buf.reset()
        callback.on_rollout_start()
        target = n_rollout_steps * env.num_envs
        n, b, gamma = env.n_agents, env.copies, float(self.gamma)
        k = env.num_envs
        pend = np.full(k, -1, dtype=np.int64)  # the open sample of each agent (-1: none)
        acc = np.zeros(k)  # its discounted reward so far
        age = np.zeros(k)  # seconds since its decision
        r = env.current
        while buf.n_closed < target:
            closed_before = buf.n_closed
            dec = np.flatnonzero(r.deciding.reshape(-1))
            acts = np.zeros(k, dtype=np.int64)
            if len(dec):
                obs = r.obs.reshape(k, -1)[dec]
                masks = r.masks.reshape(k, -1)[dec]
                a, v, lp = self._act(obs, masks.astype(bool))
                slots = buf.open(obs, a, v, lp, masks)
                prev = pend[dec]
                has = prev >= 0
                if has.any():
                    s = dec[has]
                    buf.close(prev[has], acc[s], gamma ** age[s], v[has], slots[has])
                pend[dec], acc[dec], age[dec] = slots, 0.0, 0.0
                acts[dec] = a
            r = env.batch_step(acts.reshape(b, n))
            rew, el = np.repeat(r.reward, n), np.repeat(r.elapsed_s, n)
            live = pend >= 0
            acc[live] += gamma ** age[live] * rew[live]
            age[live] += el[live]
            if r.done.any():
                ended = np.flatnonzero(np.repeat(r.done, n) & live)
                if len(ended):
                    v_end = self._values(r.terminal_obs.reshape(k, -1)[ended])
                    none = np.full(len(ended), -1, dtype=np.int64)
                    buf.close(pend[ended], acc[ended], gamma ** age[ended], v_end, none)
                pend[np.repeat(r.done, n)] = -1
                for _, s_ep in r.episodes:
                    self.ep_info_buffer.extend(  # type: ignore[union-attr]
                        [{"r": float(s_ep["return"]), "l": int(s_ep["steps"]), "t": 0.0}]
                    )
            self.num_timesteps += buf.n_closed - closed_before
            callback.update_locals(locals())
            if not callback.on_step():
                return False
        buf.finish()
        callback.on_rollout_end()
        return True
