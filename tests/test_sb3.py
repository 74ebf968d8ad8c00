"""The ParallelEnv -> SB3 VecEnv bridge: seeding, truncation, masks, and a MaskablePPO smoke run."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")

from gatherzoo.learning.sb3 import ModelPolicy, ParallelVecEnv
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.policies import run_episode


def make(n_copies=2, **kw) -> ParallelVecEnv:
    return ParallelVecEnv(lambda: DataGatheringEnv("tiny", **kw), n_copies=n_copies)


def requests_of(venv: ParallelVecEnv) -> list:
    return [env.world.slot_cell.tolist() for env in venv.envs]


def test_shapes_and_masks():
    venv = make()
    obs = venv.reset()
    env = venv.envs[0]
    assert venv.num_envs == 8 and obs.shape == (8, env.obs_spec.size)
    assert venv.observation_space.shape == (env.obs_spec.size,) and venv.action_space.n == 9
    masks = venv.action_masks()
    assert masks.shape == (8, 9) and masks.dtype == bool
    assert np.array_equal(masks[:4], env._masks.astype(bool))
    assert np.array_equal(np.stack(venv.env_method("action_masks")), masks)
    assert venv.has_attr("action_masks")
    assert venv.get_attr("render_mode") == [None] * 8


def test_copies_get_distinct_seeds_and_seed_replays():
    venv = make()
    venv.reset()
    a = requests_of(venv)
    assert a[0] != a[1]  # unseeded copies do not replay the same episode
    venv.seed(42)
    venv.reset()
    b = requests_of(venv)
    venv.seed(42)
    venv.reset()
    assert requests_of(venv) == b != a
    other = make()
    other.seed(42)
    other.reset()
    assert requests_of(other) == b


def test_truncation_is_flagged_and_terminal_observation_kept():
    venv = make(n_copies=1, t_mission=2.0)  # 4 steps
    venv.reset()
    zeros = np.zeros(4, dtype=np.int64)
    for _ in range(3):
        _, _, dones, infos = venv.step(zeros)
        assert not dones.any() and not any(i["TimeLimit.truncated"] for i in infos)
    before = venv.envs[0].world.slot_cell.tolist()
    obs, rewards, dones, infos = venv.step(zeros)
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert all(i["terminal_observation"].shape == obs[0].shape for i in infos)
    assert all(i["episode"]["l"] == 4 for i in infos)
    assert venv.envs[0].world.k == 0 and venv.envs[0].world.slot_cell.tolist() != before
    tl = venv.envs[0].obs_spec.index("time_left")
    assert obs[0, tl] == 1.0 and infos[0]["terminal_observation"][tl] == 0.0
    assert rewards.dtype == np.float32


def test_maskable_ppo_trains_and_acts_as_a_policy():
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO

    venv = make(n_copies=2)
    model = MaskablePPO(
        "MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=2, seed=0, device="cpu"
    )
    model.learn(4096)
    assert model.num_timesteps >= 4096
    summary = run_episode(DataGatheringEnv("tiny"), ModelPolicy(model), seed=0, max_steps=50)
    assert summary["steps"] == 50
    # plain PPO with seed= works too (SuperSuit's ConcatVecEnv crashed here)
    PPO("MlpPolicy", make(n_copies=1), n_steps=64, batch_size=64, seed=1, device="cpu")


def test_env_fn_must_build_new_envs():
    env = DataGatheringEnv("tiny")
    with pytest.raises(ValueError, match="same env twice"):
        ParallelVecEnv(lambda: env, n_copies=2)
    with pytest.raises(ValueError, match="n_copies"):
        ParallelVecEnv(lambda: DataGatheringEnv("tiny"), n_copies=0)
