"""Third-party clients on ``DataGathering-v0`` with no adapter beyond what the package ships.

Each client runs a few hundred steps on ``tiny`` and the test checks that the mask was
respected where the client reads it (its sampled actions against the masks it saw, and the
env's own ``masked_actions`` count, which stays 0); plain PPO ignores the mask and the env
turns those picks into counted stays. Slow ones (RLlib starts a local Ray) are marked.
"""

from __future__ import annotations

import numpy as np
import pytest

import gatherzoo

STEPS = 256  # joint steps per client: a few hundred, within one 300-step tiny episode


# --------------------------------------------------------------------- stable-baselines3
def sb3_run(masked: bool) -> tuple[object, list[int]]:
    pytest.importorskip("sb3_contrib")
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from gatherzoo.learning.sb3 import ParallelVecEnv

    class MaskedCount(BaseCallback):
        """The largest ``masked_actions`` count seen in any sub-env's info, per step."""

        def __init__(self) -> None:
            super().__init__()
            self.counts: list[int] = []

        def _on_step(self) -> bool:
            self.counts.append(max(int(i["masked_actions"]) for i in self.locals["infos"]))
            return True

    venv = ParallelVecEnv(lambda: gatherzoo.parallel_env("tiny"), n_copies=2)
    algo = MaskablePPO if masked else PPO
    model = algo("MlpPolicy", venv, n_steps=STEPS // 2, batch_size=256, n_epochs=1, seed=0)
    cb = MaskedCount()
    model.learn(STEPS * venv.num_envs // 2, callback=cb)
    return model, cb.counts


def test_sb3_maskable_ppo_respects_the_mask():
    model, counts = sb3_run(masked=True)
    assert model.num_timesteps >= STEPS * 4 and len(counts) >= STEPS // 2
    assert max(counts) == 0


def test_sb3_plain_ppo_runs_and_masked_picks_are_counted_stays():
    model, counts = sb3_run(masked=False)
    assert model.num_timesteps >= STEPS * 4
    assert counts[-1] > 0 and counts == sorted(counts)  # cumulative within the episode


# ------------------------------------------------------------------------------- TorchRL
def test_torchrl_wrapper_specs_and_a_masked_random_rollout():
    pytest.importorskip("torchrl")
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = PettingZooWrapper(gatherzoo.parallel_env("tiny"), seed=0)
    check_env_specs(env)
    (group,) = env.group_map
    gen = torch.Generator().manual_seed(0)

    def masked_random(td):
        mask = td[group, "action_mask"]
        scores = torch.rand(mask.shape, generator=gen).masked_fill(~mask, -1.0)
        td[group, "action"] = scores.argmax(-1)
        return td

    td = env.rollout(STEPS, policy=masked_random, break_when_any_done=False)
    assert td.batch_size == torch.Size([STEPS])
    acts = td[group, "action"]
    picked = td[group, "action_mask"].gather(-1, acts.unsqueeze(-1))
    assert picked.all() and (acts > 0).any()
    info = td["next", group, "info"]
    assert (info["masked_actions"] == 0).all()
    assert torch.equal(info["step"][:, 0], torch.arange(1, STEPS + 1, dtype=info["step"].dtype))
    assert info["held"].shape[-1] == 4


# ------------------------------------------------------------------------------ Tianshou
def test_tianshou_random_and_dqn_through_the_collector():
    pytest.importorskip("tianshou")
    from tianshou.algorithm import (
        DQN,
        MARLRandomDiscreteMaskedOffPolicyAlgorithm,
        MultiAgentOffPolicyAlgorithm,
    )
    from tianshou.algorithm.modelfree.dqn import DiscreteQLearningPolicy
    from tianshou.algorithm.optim import AdamOptimizerFactory
    from tianshou.data import Collector, VectorReplayBuffer
    from tianshou.env import DummyVectorEnv, PettingZooEnv
    from tianshou.utils.net.common import Net
    from tianshou.utils.torch_utils import policy_within_training_step

    def make() -> PettingZooEnv:
        return PettingZooEnv(gatherzoo.env("tiny"))  # the AEC env

    env = make()
    n_obs = env.observation_space["observation"].shape[0]
    random_agent = MARLRandomDiscreteMaskedOffPolicyAlgorithm(action_space=env.action_space)

    def dqn() -> DQN:
        net = Net(state_shape=n_obs, action_shape=9, hidden_sizes=[64])
        policy = DiscreteQLearningPolicy(model=net, action_space=env.action_space, eps_training=0.2)
        return DQN(policy=policy, optim=AdamOptimizerFactory(lr=1e-3), target_update_freq=20)

    for algorithms in ([random_agent] * len(env.agents), [dqn() for _ in env.agents]):
        algo = MultiAgentOffPolicyAlgorithm(algorithms=algorithms, env=env)
        envs = DummyVectorEnv([make, make])
        buffer = VectorReplayBuffer(4 * STEPS, len(envs))
        collector = Collector(algo, envs, buffer, exploration_noise=True)
        stats = collector.collect(n_step=STEPS, reset_before_collect=True)
        assert stats.n_collected_steps >= STEPS
        batch, _ = buffer.sample(0)  # every stored transition
        assert len(batch) >= STEPS
        assert batch.obs.mask[np.arange(len(batch)), batch.act].all()  # only legal actions
        for w in envs.workers:
            assert w.env.env.unwrapped.episode_summary()["masked_actions_total"] == 0
        if isinstance(algorithms[0], DQN):
            with policy_within_training_step(algo.policy):
                algo.update(sample_size=64, buffer=buffer)


# -------------------------------------------------------------------------------- RLlib
def test_rllib_parallel_pettingzoo_env_in_rllib_keys():
    pytest.importorskip("ray.rllib")
    from gatherzoo.learning.rllib import env_creator

    env = env_creator({"scenario": "tiny", "t_mission": 20.0})
    obs, infos = env.reset(seed=0)
    rng = np.random.default_rng(0)
    space = env.observation_space
    steps = 0
    while True:
        for a, o in obs.items():
            assert set(o) == {"observations", "action_mask"} and space[a].contains(o)
        acts = {a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()}
        obs, _, _, truncs, infos = env.step(acts)
        steps += 1
        if truncs["__all__"]:
            break
    assert steps == 40 and all(i["masked_actions"] == 0 for i in infos.values())
    assert env.par_env.unwrapped.episode_summary()["ended"]


@pytest.mark.slow
def test_rllib_masked_ppo_one_iteration_on_the_new_api_stack():
    pytest.importorskip("ray.rllib")
    import ray

    from gatherzoo.learning.rllib import SHARED_POLICY, ppo_config

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        config = (
            ppo_config("gatherzoo-test", scenario="tiny")
            .env_runners(num_env_runners=0, rollout_fragment_length=STEPS)
            .training(train_batch_size_per_learner=STEPS, minibatch_size=128, num_epochs=1)
        )
        algo = config.build_algo()
        try:
            result = algo.train()
            (vector_env,) = algo.env_runner.env.envs  # one env, no remote runners
            env = vector_env.unwrapped.par_env.unwrapped
            summary = env.episode_summary()  # one tiny episode is 300 steps: still running
        finally:
            algo.stop()
    finally:
        ray.shutdown()
    assert result["training_iteration"] == 1
    assert result["num_env_steps_sampled_lifetime"] >= STEPS
    assert SHARED_POLICY in result["learners"]
    assert not summary["ended"] and summary["steps"] >= STEPS
    assert summary["masked_actions_total"] == 0


def test_terminate_illegal_wrapper_fails_at_the_first_masked_move_as_documented():
    """The limit the env's page states ("Wrappers"): the AEC env runs under PettingZoo's
    TerminateIllegalWrapper until a masked move, which needs ``_cumulative_rewards``."""
    from pettingzoo.utils.wrappers import TerminateIllegalWrapper

    env = TerminateIllegalWrapper(gatherzoo.env("tiny"), illegal_reward=-1)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(4000):
        obs, _, term, trunc, _ = env.last()
        if term or trunc:
            env.step(None)
            continue
        masked = np.flatnonzero(obs["action_mask"] == 0)
        if len(masked):
            with pytest.raises(AttributeError, match="_cumulative_rewards"):
                env.step(int(masked[0]))
            return
        env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
    pytest.fail("no masked move came up")
