"""PettingZoo conformance, spaces, truncation, registration, state and multi-step determinism."""

from __future__ import annotations

import warnings

import numpy as np
import pettingzoo
import pytest
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import api_test, parallel_api_test

import gatherzoo
from env_helpers import masked_random, reference_observation
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.observation import CHANNELS, ObservationSpec
from gatherzoo.scenario import list_scenarios

SCENARIOS = list_scenarios()


def test_every_scenario_is_tested():
    assert {"tiny", "paper-a", "paper-d"} <= set(SCENARIOS)


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_api_on_every_scenario(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the {"options": 1} of the test
        parallel_api_test(DataGatheringEnv(name), num_cycles=40)


def test_aec_api_on_tiny():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        api_test(gatherzoo.env("tiny"), num_cycles=30)


def test_truncation_at_t_mission():
    env = DataGatheringEnv("tiny", t_mission=10.2)  # dt = 0.5 s: 21 steps (t = 10.5)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    steps = 0
    while True:
        obs, _, term, trunc, infos = env.step(masked_random(obs, rng))
        steps += 1
        assert not any(term.values())
        if any(trunc.values()):
            break
        assert "summary" not in infos["agent_0"]
    assert steps == 21 and env.world.t == 10.5 and all(trunc.values())
    assert env.agents == [] and set(obs) == set(env.possible_agents)
    summary = infos["agent_0"]["summary"]
    assert summary["steps"] == 21 and summary == env.summary()


def test_max_cycles_truncates_early():
    env = DataGatheringEnv("tiny", max_cycles=5)
    env.reset(seed=0)
    for k in range(5):
        _, _, _, trunc, _ = env.step(dict.fromkeys(env.agents, 0))
        assert all(trunc.values()) == (k == 4)


def test_spaces_are_stable_and_observations_belong_to_them():
    env = DataGatheringEnv("small-rooms")
    obs, _ = env.reset(seed=4)
    rng = np.random.default_rng(1)
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
    for _ in range(60):
        for a in env.agents:
            assert env.observation_space(a).contains(obs[a]), a
            assert obs[a]["action_mask"].dtype == np.int8 and obs[a]["action_mask"][0] == 1
        assert env.state_space.contains(env.state())
        obs, *_ = env.step(masked_random(obs, rng))


def test_observation_layout_names_every_entry():
    spec = ObservationSpec(radius=3, k_requests=2)
    assert spec.size == len(CHANNELS) * 49 + 16 + 2 * 5 + 3
    assert len(spec.feature_names) == len(set(spec.feature_names))
    box = spec.box()
    assert box.low[spec.index("oc_dir_row")] == -1 and box.low[spec.index("request1_d_col")] == -1
    assert box.low[spec.index("held")] == 0 and box.low[: spec.window_size].max() == 0
    obs = np.arange(spec.size, dtype=np.float32)
    assert spec.window(obs).shape == (5, 7, 7) and spec.window(obs)[1, 0, 0] == 49


def test_observations_match_a_reference_on_a_non_square_map():
    """Kernel observations equal a plain-Python rebuild (catches row/col mix-ups)."""
    env = DataGatheringEnv("small-halls", n_agents=5, k_requests=3)  # 36 x 40
    roles = ["worker", "collector", "worker", "collector", "worker"]
    obs, _ = env.reset(seed=2, options={"roles": roles, "faults": {"agent_2": 20.0}})
    rng = np.random.default_rng(3)
    for step in range(120):
        if step % 10 == 0:
            for i, a in enumerate(env.possible_agents):
                np.testing.assert_allclose(
                    obs[a]["observation"], reference_observation(env, i), atol=1e-6, err_msg=a
                )
                np.testing.assert_array_equal(obs[a]["action_mask"], env.world.action_masks()[i])
        obs, *_ = env.step(masked_random(obs, rng, p_stay=0.3))


def test_window_is_centred_on_the_agent():
    env = DataGatheringEnv("tiny")
    obs, _ = env.reset(seed=0)
    win = env.obs_spec.window(obs["agent_0"]["observation"])
    r = env.obs_spec.radius
    assert win[CHANNELS.index("oc"), r, r] == 1.0  # everyone starts on the OC
    assert win[CHANNELS.index("workers"), r, r] == 1.0  # the other workers share the cell
    assert win[CHANNELS.index("blocked"), r, r] == 0.0


def test_state_vector():
    env = DataGatheringEnv("tiny")
    env.reset(seed=0)
    s = env.state()
    n, m = env.scenario.n_agents, env.scenario.n_goals
    assert s.shape == env.state_space.shape == (9 * n + 5 * m + 1,)
    assert s.dtype == np.float32 and env.state_space.contains(s)


def test_registration_and_overrides():
    from gatherzoo.mission import ENV_ID, register

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        register()  # idempotent: no "Overriding environment" warning
    par = pettingzoo.make("parallel", ENV_ID, scenario="tiny", n_agents=3)
    assert isinstance(par, DataGatheringEnv) and par.possible_agents[-1] == "agent_2"
    aec = pettingzoo.make("aec", ENV_ID, scenario="tiny")
    aec.reset(seed=0)
    assert aec.agent_selection == "agent_0"
    e = gatherzoo.parallel_env("tiny", map="small-rooms", oc=(2, 2), n_goals=3, d_com=4.0)
    assert e.layout.rows == 40 and e.scenario.n_goals == 3 and e.obs_spec.radius == 4
    with pytest.raises(ValueError, match="unknown scenario field"):
        gatherzoo.parallel_env("tiny", n_agent=3)


def run_twice(seed, steps, **kw):
    runs = []
    for _ in range(2):
        env = DataGatheringEnv("small-rooms", **kw)
        obs, infos = env.reset(seed=seed, options={"n_collectors": 2})
        rng = np.random.default_rng(99)
        trace = [(obs, infos)]
        for _ in range(steps):
            if not env.agents:
                obs, infos = env.reset()
                trace.append((obs, infos))
                continue
            out = env.step(masked_random(obs, rng, p_stay=0.4))
            obs = out[0]
            trace.append(out)
        runs.append(trace)
    return runs


def test_same_seed_same_episode_for_hundreds_of_steps():
    a, b = run_twice(seed=7, steps=700, t_mission=150.0)  # crosses one reset
    assert len(a) == len(b) == 701
    for k, (x, y) in enumerate(zip(a, b)):
        assert data_equivalence(x, y), f"runs differ at step {k}"
    assert a[-1][-1]["agent_0"]["deliveries"] >= 0


def test_different_seeds_and_unseeded_resets_differ_but_replay():
    env = DataGatheringEnv("tiny")
    cells = []
    for seed in (0, 1, None, None):
        env.reset(seed=seed)
        cells.append(env.world.slot_cell.tolist())
    assert cells[0] != cells[1] and cells[2] != cells[1] and cells[3] != cells[2]
    env2 = DataGatheringEnv("tiny")
    env2.reset(seed=1)
    env2.reset()
    assert env2.world.slot_cell.tolist() == cells[2]
    env3 = DataGatheringEnv("tiny")
    env3.reset()  # first unseeded reset: the scenario's seed (0)
    assert env3.world.slot_cell.tolist() == cells[0]


def test_action_spaces_are_seeded_by_reset():
    samples = []
    for _ in range(2):
        env = DataGatheringEnv("tiny")
        env.reset(seed=5)
        samples.append([int(env.action_space(a).sample()) for a in env.possible_agents * 3])
    assert samples[0] == samples[1]
