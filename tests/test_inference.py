"""Batched inference: one forward pass per step, observation-free stepping, same episodes."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest

from gatherzoo.learning.macro import NearestMacro
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.policies import run_episode
from gatherzoo.policies.base import Observations, Policy


def trace(policy: Policy, seed: int = 4, scenario: str = "tiny") -> tuple[dict, list]:
    env = DataGatheringEnv(scenario, t_mission=60.0)
    cells: list = []
    s = run_episode(env, policy, seed=seed, on_step=lambda e: cells.append(e.world.pos.tolist()))
    return s, cells


def test_an_unobserving_policy_plays_the_episode_step_plays():
    quiet = NearestMacro()
    assert not quiet.observes
    loud = NearestMacro()
    loud.observes = True  # the same policy stepped through env.step and its observations
    a, b = trace(quiet), trace(loud)
    assert a == b
    assert a[0]["deliveries"] > 0 and a[0]["masked_actions_total"] == 0


class Peeking(Policy):
    """Unobserving, but reads one value: it is built on demand, as step() builds it."""

    observes = False

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def act(self, observations: Observations, infos: Mapping[str, Any]) -> dict[str, int]:
        self.seen.append(np.array(observations["agent_0"]["observation"]))
        assert "agent_0" in observations and len(observations) == 4
        with pytest.raises(KeyError):
            observations["nobody"]
        return dict.fromkeys(observations, 0)


def test_a_value_read_anyway_is_the_one_step_builds():
    quiet, loud = Peeking(), Peeking()
    loud.observes = True
    env = DataGatheringEnv("tiny", t_mission=5.0)
    run_episode(env, quiet, seed=2)
    run_episode(env, loud, seed=2)
    assert len(quiet.seen) == len(loud.seen) == 10
    for x, y in zip(quiet.seen, loud.seen):
        np.testing.assert_array_equal(x, y)


sb3 = pytest.importorskip("sb3_contrib")


def test_learned_choice_is_model_predict_in_one_pass():
    import torch
    from sb3_contrib import MaskablePPO

    from gatherzoo.learning.saved import LearnedPolicy, PolicySettings
    from gatherzoo.learning.training import make_vec_env

    settings = PolicySettings(action_mode="macro", scenario="tiny")
    venv = make_vec_env(DataGatheringEnv("tiny").scenario, settings, n_copies=1, seed=0)
    model = MaskablePPO("MlpPolicy", venv, n_steps=8, batch_size=8, seed=0, device="cpu")
    pol = LearnedPolicy(model, settings)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (6, venv.observation_space.shape[0])).astype(np.float32)
    masks = rng.random((6, venv.action_space.n)) < 0.6
    masks[:, 1] = True  # wait is always allowed
    calls = []
    real = model.policy.get_distribution
    model.policy.get_distribution = lambda *a, **k: calls.append(1) or real(*a, **k)
    pol.reset(venv.envs[0].inner, seed=5)
    mine = pol._choose(obs, masks.astype(np.int8), np.arange(6))
    assert len(calls) == 1  # one forward pass for the six deciding agents
    model.policy.get_distribution = real
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(5)
        theirs, _ = model.predict(obs, action_masks=masks, deterministic=False)
    np.testing.assert_array_equal(mine, theirs)
    assert masks[np.arange(6), mine].all()
