"""SMDP discounting for PPO over macro-actions (the ``train`` extra: SB3, sb3-contrib).

A macro-action lasts a variable time, so the learner faces a semi-Markov decision process
(Bradtke and Duff, NIPS 1994; the options framework of Sutton, Precup and Singh, AIJ 1999;
MacDec-POMDPs, Amato et al., JAIR 2019). SB3's PPO discounts each transition by a fixed
``gamma``, so a 2 s wait and a 60 s trip across the map count alike. With this module the
discount of a transition that lasted ``d`` seconds is ``gamma ** d`` (``gamma`` per second of
mission time), and GAE becomes

    delta_t = r_t + gamma ** d_t * V(s_t+1) * (1 - done_t+1) - V(s_t)
    A_t     = delta_t + (gamma ** d_t) * lambda * (1 - done_t+1) * A_t+1

(``lambda`` stays per decision). ``r_t`` is the env's reward summed over the macro step, as
:class:`~gatherzoo.learning.macro.env.MacroEnv` reports it: rewards inside one macro step are not
discounted among themselves, which for the env's sparse delivery rewards (one macro step ends
at most a few seconds after a delivery) changes little.

* :class:`SMDPRolloutBuffer` -- sb3-contrib's ``MaskableRolloutBuffer`` plus a ``durations``
  array, and the GAE above;
* :class:`ElapsedTime` -- a callback that copies each transition's ``infos["elapsed_s"]`` into
  the buffer before SB3 adds the transition (``collect_rollouts`` calls the callback first).

A transition with no ``elapsed_s`` in its info (primitive mode, or a copy's first reset) keeps
a duration of one second. Left as SB3 does it: at the mission's end the env truncates, and SB3
adds ``gamma * V(terminal)`` to that last reward with the per-transition ``gamma``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from sb3_contrib.common.maskable.buffers import MaskableRolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["ElapsedTime", "SMDPRolloutBuffer", "smdp_gae"]


def smdp_gae(
    rewards: np.ndarray,
    values: np.ndarray,
    episode_starts: np.ndarray,
    durations: np.ndarray,
    last_values: np.ndarray,
    dones: np.ndarray,
    gamma: float,
    gae_lambda: float,
) -> np.ndarray:
    """GAE advantages ``(T, n_envs)`` with the discount ``gamma ** durations`` (module doc)."""
    n = rewards.shape[0]
    adv = np.zeros_like(rewards, dtype=np.float32)
    discount = np.power(gamma, durations, dtype=np.float64).astype(np.float32)
    last = np.zeros(rewards.shape[1:], dtype=np.float32)
    for t in reversed(range(n)):
        if t == n - 1:
            nonterminal = 1.0 - dones.astype(np.float32)
            next_values = last_values
        else:
            nonterminal = 1.0 - episode_starts[t + 1]
            next_values = values[t + 1]
        delta = rewards[t] + discount[t] * next_values * nonterminal - values[t]
        last = delta + discount[t] * gae_lambda * nonterminal * last
        adv[t] = last
    return adv


class SMDPRolloutBuffer(MaskableRolloutBuffer):
    """A masked rollout buffer whose GAE discounts by each transition's duration (seconds)."""

    durations: np.ndarray

    def reset(self) -> None:
        self.durations = np.ones((self.buffer_size, self.n_envs), dtype=np.float32)
        super().reset()

    def compute_returns_and_advantage(self, last_values: th.Tensor, dones: np.ndarray) -> None:
        self.advantages = smdp_gae(
            self.rewards,
            self.values,
            self.episode_starts,
            self.durations,
            last_values.clone().cpu().numpy().flatten(),
            dones,
            self.gamma,
            self.gae_lambda,
        )
        self.returns = self.advantages + self.values


class ElapsedTime(BaseCallback):
    """Copies ``infos[k]["elapsed_s"]`` into :class:`SMDPRolloutBuffer` ``durations``."""

    def _on_step(self) -> bool:
        buf: Any = getattr(self.model, "rollout_buffer", None)
        if not isinstance(buf, SMDPRolloutBuffer):
            raise TypeError(
                f"ElapsedTime needs the model's rollout buffer to be an SMDPRolloutBuffer, got "
                f"{type(buf).__name__}"
            )
        # SB3 calls the callback before it adds the step at ``pos``, which is then below
        # ``buffer_size``.
        buf.durations[buf.pos] = [float(i.get("elapsed_s", 1.0)) for i in self.locals["infos"]]
        return True
