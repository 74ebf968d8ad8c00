"""SMDP discounting (gatherzoo.learning.smdp): GAE by elapsed seconds, the buffer and the
callback."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

import torch as th
from gymnasium import spaces
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.buffers import MaskableRolloutBuffer

from gatherzoo.learning.saved import PolicySettings
from gatherzoo.learning.smdp import ElapsedTime, SMDPRolloutBuffer, smdp_gae
from gatherzoo.learning.training import macro_settings, make_vec_env
from gatherzoo.scenario.config import load_scenario


def _filled(cls, rewards, values, starts, gamma=0.9, lam=0.8):
    t, n = rewards.shape
    buf = cls(t, spaces.Box(-1, 1, (2,)), spaces.Discrete(3), gamma=gamma, gae_lambda=lam, n_envs=n)
    for k in range(t):
        buf.add(
            np.zeros((n, 2), np.float32),
            np.zeros((n, 1)),
            rewards[k],
            starts[k],
            th.tensor(values[k]),
            th.zeros(n),
        )
    return buf


def test_one_second_durations_give_sb3s_gae():
    rng = np.random.default_rng(0)
    r, v = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    starts = (rng.random((6, 3)) < 0.2).astype(np.float32)
    last, dones = th.tensor(rng.normal(size=3)), np.array([False, True, False])
    ours, sb3 = (_filled(c, r, v, starts) for c in (SMDPRolloutBuffer, MaskableRolloutBuffer))
    for b in (ours, sb3):
        b.compute_returns_and_advantage(last, dones)
    np.testing.assert_allclose(ours.advantages, sb3.advantages, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ours.returns, sb3.returns, rtol=1e-5, atol=1e-6)


def test_hand_placed_two_transitions_discount_by_their_seconds():
    # r = (1, 2), V = (0.5, 0.25), V(last) = 4, durations 2 s and 3 s, gamma 0.5, lambda 1
    adv = smdp_gae(
        np.array([[1.0], [2.0]], np.float32),
        np.array([[0.5], [0.25]], np.float32),
        np.zeros((2, 1), np.float32),
        np.array([[2.0], [3.0]], np.float32),
        np.array([4.0], np.float32),
        np.array([False]),
        gamma=0.5,
        gae_lambda=1.0,
    )
    d1 = 2.0 + 0.5**3 * 4.0 - 0.25  # 2.25
    d0 = 1.0 + 0.5**2 * 0.25 - 0.5  # 0.5625
    np.testing.assert_allclose(adv[:, 0], [d0 + 0.5**2 * d1, d1], rtol=1e-6)
    # an episode start at t = 1 cuts the bootstrap from t = 0
    cut = smdp_gae(
        np.array([[1.0], [2.0]], np.float32),
        np.array([[0.5], [0.25]], np.float32),
        np.array([[0.0], [1.0]], np.float32),
        np.array([[2.0], [3.0]], np.float32),
        np.array([4.0], np.float32),
        np.array([False]),
        gamma=0.5,
        gae_lambda=1.0,
    )
    assert cut[0, 0] == pytest.approx(1.0 - 0.5)


def test_the_callback_records_each_macro_steps_elapsed_seconds():
    sc = load_scenario("tiny", t_mission=60)
    settings = PolicySettings(
        action_mode="macro", scenario="tiny", macro=macro_settings(4, 2.0), roles="workers"
    )
    venv = make_vec_env(sc, settings, 1, seed=1)
    model = MaskablePPO(
        "MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu",
        rollout_buffer_class=SMDPRolloutBuffer,
    )  # fmt: skip
    model.learn(total_timesteps=16 * venv.num_envs, callback=ElapsedTime())
    dur = model.rollout_buffer.durations
    assert dur.shape == (16, venv.num_envs)
    assert np.all(dur == dur[:, :1])  # every agent of a copy lives the same macro step
    steps = dur[:, 0] / sc.step_seconds
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-5)
    assert (steps >= 1).all() and (steps > 1).any()
    with pytest.raises(TypeError, match="SMDPRolloutBuffer"):
        plain = MaskablePPO("MlpPolicy", venv, n_steps=8, batch_size=8, device="cpu")
        plain.learn(total_timesteps=8 * venv.num_envs, callback=ElapsedTime())


def test_ppo_script_trains_and_resumes_with_smdp(tmp_path):
    from test_train import PPO_EVAL, PPO_SMALL, script

    ppo = script("ppo")
    out = tmp_path / "run"
    args = ["--action-mode", "macro", "--smdp", *PPO_SMALL, *PPO_EVAL, "--out", str(out)]
    assert ppo.main([*args, "--total-steps", "64", "--eval-every", "32"]).exists()
    resume = ["--total-steps", "128", "--resume", str(out / "last.zip"), "--trust"]
    ppo.main([*args, *resume])
    with pytest.raises(ValueError, match="pass --smdp and --rollouts as the run did"):
        ppo.main([a for a in args if a != "--smdp"] + resume)
    with pytest.raises(ValueError, match="--smdp: only for --action-mode macro"):
        ppo.main(["--action-mode", "primitive", "--smdp", *PPO_SMALL, *PPO_EVAL, "--out",
                  str(tmp_path / "p")])  # fmt: skip
