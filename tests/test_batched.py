"""Batched macro envs: same episodes as the plain env, processes, check_env, decision-only PPO."""

from __future__ import annotations

import numpy as np
import pytest

from gatherzoo.learning.batched import BatchedMacroEnv, CopySpec, CopyView, MacroBatch
from gatherzoo.learning.macro import Macro, MacroEnv
from gatherzoo.mission.errors import ActionError
from gatherzoo.scenario.config import load_scenario


def spec(scenario: str = "tiny", t_mission: float = 40.0) -> CopySpec:
    return CopySpec(load_scenario(scenario, t_mission=t_mission))


def random_rows(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One legal macro per agent (the last axis of ``masks``), drawn uniformly."""
    return np.argmax(rng.random(masks.shape) * (masks > 0), axis=-1)


def test_batch_of_one_plays_the_plain_envs_episode():
    sp = spec()
    plain = MacroEnv(sp.scenario, sp.macro)
    obs, _ = plain.reset(seed=7)
    batch = MacroBatch(sp, copies=1, base_seed=7)
    r = batch.reset()
    rng = np.random.default_rng(0)
    agents = plain.possible_agents
    steps = 0
    while True:
        stacked = np.stack([obs[a]["observation"] for a in agents])
        masks = np.stack([obs[a]["action_mask"] for a in agents])
        np.testing.assert_array_equal(r.obs[0], stacked)
        np.testing.assert_array_equal(r.masks[0], masks)
        acts = random_rows(masks, rng)
        obs, rew, _, trunc, infos = plain.step(dict(zip(agents, acts.tolist())))
        r = batch.step(acts[None])
        steps += 1
        assert r.reward[0] == rew["agent_0"]
        assert r.elapsed_s[0] == pytest.approx(infos["agent_0"]["elapsed_s"])
        if trunc["agent_0"]:
            break
        np.testing.assert_array_equal(r.deciding[0], [infos[a]["deciding"] for a in agents])
    assert r.done[0] and [c for c, _ in r.episodes] == [0]
    assert r.episodes[0][1] == plain.episode_summary()
    np.testing.assert_array_equal(
        r.terminal_obs[0], np.stack([obs[a]["observation"] for a in agents])
    )
    assert steps > 20
    # the copy was reset in the same call and continues its own seed sequence
    assert r.deciding[0].all() and r.elapsed_s[0] > 0


def test_copies_are_seeded_apart_and_reproduce():
    a, b = MacroBatch(spec(), 3, base_seed=11), MacroBatch(spec(), 3, base_seed=11)
    ra, rb = a.reset(), b.reset()
    np.testing.assert_array_equal(ra.obs, rb.obs)
    assert not np.array_equal(ra.obs[0], ra.obs[1])  # copies differ (different request streams)
    one = MacroBatch(spec(), 1, base_seed=12).reset()
    np.testing.assert_array_equal(one.obs[0], ra.obs[1])  # copy c has seed base_seed + c


def test_two_processes_step_the_same_copies_as_one():
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    local = MacroBatch(spec(t_mission=20.0), 4, base_seed=5)
    with BatchedMacroEnv(spec(t_mission=20.0), 4, base_seed=5, processes=2) as split:
        ra, rb = local.reset(), split.reset()
        ended = 0
        for _ in range(60):
            for f in ("obs", "masks", "deciding", "reward", "elapsed_s", "done", "terminal_obs"):
                np.testing.assert_array_equal(getattr(ra, f), getattr(rb, f), err_msg=f)
            assert [c for c, _ in ra.episodes] == [c for c, _ in rb.episodes]
            ended += int(ra.done.sum())
            ra = local.step(random_rows(ra.masks, rng_a))
            rb = split.step(random_rows(rb.masks, rng_b))
        assert ended >= 4  # every copy ended and was reset at least once
        assert split.decisions == local.decisions


def test_a_masked_macro_is_refused_in_the_batch_and_a_worker_error_surfaces():
    batch = MacroBatch(spec(), 1)
    r = batch.reset()
    acts = np.zeros((1, r.deciding.shape[1]), dtype=np.int64)  # continue while deciding
    with pytest.raises(ActionError, match="is masked"):
        batch.step(acts)
    with BatchedMacroEnv(spec(), 2, processes=2) as split:
        rs = split.reset()
        acts = random_rows(rs.masks, np.random.default_rng(0))
        acts[1] = 0  # the copy of the worker process
        with pytest.raises(RuntimeError, match=r"(?s)worker process failed.*is masked"):
            split.step(acts)


def test_copy_view_passes_sb3_check_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    view = CopyView(spec())
    check_env(view, warn=True)
    _, info = view.reset(seed=1)
    # any action is accepted: a masked one becomes wait (deciding) or continue (the others)
    _, _, _, _, info = view.step(np.full(len(info["deciding"]), int(Macro.CONTINUE)))
    assert info["elapsed_s"] > 0


sb3 = pytest.importorskip("sb3_contrib")


def test_macro_vec_env_runs_maskable_ppo_with_continue_samples():
    from sb3_contrib import MaskablePPO

    from gatherzoo.learning.sb3_batched import MacroVecEnv

    venv = MacroVecEnv(BatchedMacroEnv(spec(t_mission=20.0), copies=2, processes=1))
    try:
        model = MaskablePPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu")
        model.learn(160)
        assert model.num_timesteps >= 160
        venv.reset()
        masks = venv.action_masks()
        _, _, dones, infos = venv.step(np.argmax(masks, axis=1))
        assert {"elapsed_s", "deciding", "TimeLimit.truncated"} <= set(infos[0])
        assert not dones.any()
    finally:
        venv.close()


def learn_decisions(seed: int, steps: int = 600) -> tuple[object, object]:
    from gatherzoo.learning.sb3_batched import DecisionPPO, MacroVecEnv

    venv = MacroVecEnv(BatchedMacroEnv(spec(t_mission=20.0), 2, base_seed=seed, processes=1))
    model = DecisionPPO(
        "MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=seed, device="cpu",
        gamma=0.99,
    )  # fmt: skip
    model.learn(steps)
    return model, venv


def test_decision_ppo_stores_decisions_only_and_reproduces():
    import torch

    model, venv = learn_decisions(0)
    try:
        buf = model.rollout_buffer
        assert buf.pos >= 32 * venv.num_envs
        assert (buf.action_masks[:, int(Macro.CONTINUE)] == 0).all()  # no continue sample
        assert (buf.actions != int(Macro.CONTINUE)).all()
        assert model.num_timesteps >= 600 and venv.decisions >= model.num_timesteps
        assert len(model.ep_info_buffer) > 0  # 20 s missions end inside the budget
    finally:
        venv.close()
    again, venv2 = learn_decisions(0)
    venv2.close()
    for p, q in zip(model.policy.parameters(), again.policy.parameters()):
        assert torch.equal(p, q)


def test_decision_buffer_gae_follows_each_agents_own_decisions():
    """Two agents' samples interleaved; agent 0 ends at the mission's end, agent 1's last
    sample stays open (dropped, its value bootstraps the one before)."""
    from gymnasium import spaces

    from gatherzoo.learning.sb3_batched import DecisionBuffer

    buf = DecisionBuffer(
        2, spaces.Box(-1, 1, (1,)), spaces.Discrete(5), "cpu", gae_lambda=0.5, gamma=0.9,
        n_envs=2,
    )  # fmt: skip
    obs, masks = np.zeros((1, 1)), np.ones((1, 5))
    a0 = buf.open(obs, np.array([1]), np.array([1.0]), np.zeros(1), masks)  # slot 0, agent 0
    b0 = buf.open(obs, np.array([2]), np.array([2.0]), np.zeros(1), masks)  # slot 1, agent 1
    a1 = buf.open(obs, np.array([3]), np.array([3.0]), np.zeros(1), masks)  # slot 2, agent 0
    buf.close(a0, np.array([0.5]), np.array([0.8]), np.array([3.0]), a1)
    b1 = buf.open(obs, np.array([4]), np.array([4.0]), np.zeros(1), masks)  # slot 3, agent 1
    buf.close(b0, np.array([1.0]), np.array([0.9]), np.array([4.0]), b1)
    buf.close(a1, np.array([2.0]), np.array([0.5]), np.array([6.0]), np.array([-1]))  # end
    buf.finish()
    d_a1 = 2.0 + 0.5 * 6.0 - 3.0
    d_a0 = 0.5 + 0.8 * 3.0 - 1.0
    d_b0 = 1.0 + 0.9 * 4.0 - 2.0  # its successor (slot 3) is open: bootstrap only
    np.testing.assert_allclose(buf.advantages, [d_a0 + 0.8 * 0.5 * d_a1, d_b0, d_a1], rtol=1e-6)
    np.testing.assert_allclose(buf.returns, buf.advantages + np.array([1.0, 2.0, 3.0]), rtol=1e-6)
    np.testing.assert_array_equal(buf.actions, [1, 2, 3])
    assert buf.pos == 3


def test_ppo_script_trains_and_resumes_on_decisions(tmp_path):
    from gatherzoo.learning.saved import load_model
    from gatherzoo.learning.sb3_batched import DecisionPPO
    from test_train import PPO_EVAL, curve, script

    ppo = script("ppo")
    out = tmp_path / "run"
    args = ["--rollouts", "decisions", "--processes", "2", "--n-copies", "2", "--n-steps", "8",
            "--batch-size", "32", "--n-epochs", "1", *PPO_EVAL, "--out", str(out)]  # fmt: skip
    best = ppo.main([*args, "--total-steps", "64", "--eval-every", "32"])
    model, settings = load_model(best, trust=True)
    assert isinstance(model, DecisionPPO) and settings.action_mode == "macro"
    first = curve(out)
    ppo.main([*args, "--total-steps", "160", "--eval-every", "64", "--resume",
              str(out / "last.zip"), "--trust"])  # fmt: skip
    assert float(curve(out)[-1]["agent_steps"]) >= 160 and len(curve(out)) > len(first)
    with pytest.raises(ValueError, match="--rollouts"):
        plain = [a for a in args if a not in ("decisions", "--rollouts")]
        ppo.main([*plain, "--total-steps", "200", "--resume", str(out / "last.zip"), "--trust"])
