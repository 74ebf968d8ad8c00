"""PettingZoo conformance (its own test utilities on every scenario), infos and the episode
summary, masked actions, spaces, truncation, registration, state and multi-step determinism."""

from __future__ import annotations

import contextlib
import functools
import math
import types
import warnings

import numpy as np
import pettingzoo
import pytest
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)

import gatherzoo
from env_helpers import masked_random, reference_observation
from gatherzoo import data_gathering_v0
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.errors import EpisodeEndedError
from gatherzoo.mission.observation import CHANNELS, ObservationSpec
from gatherzoo.policies import GreedyPolicy
from gatherzoo.scenario.config import list_scenarios, load_scenario

SCENARIOS = list_scenarios()


def test_every_scenario_is_tested():
    assert {"tiny", "paper-a", "paper-d"} <= set(SCENARIOS)


# PettingZoo's own test utilities on default settings, on every scenario of envs/. They run
# for CYCLES steps, enough for tiny's whole episode (150 s at dt = 0.5 s: 300 steps); the
# larger scenarios (small-* 600 steps, paper-* 2000) get tiny's t_mission so that their
# episode ends within CYCLES too and every utility sees a truncation and a fresh reset.
TINY = load_scenario("tiny")
TINY_STEPS = math.ceil(TINY.t_mission / TINY.step_seconds - 1e-9)
CYCLES = TINY_STEPS + 5


def short(name: str) -> dict:
    """Overrides that end ``name``'s episode within CYCLES steps (none for tiny)."""
    sc = load_scenario(name)
    return {} if sc.t_mission <= TINY.t_mission else {"t_mission": TINY.t_mission}


def test_cycles_reach_the_end_of_every_short_episode():
    assert TINY_STEPS == 300
    for name in SCENARIOS:
        env = DataGatheringEnv(name, **short(name))
        env.reset(seed=0)
        steps = 0
        while env.agents:
            env.step(dict.fromkeys(env.agents, 0))
            steps += 1
        assert TINY_STEPS - 1 <= steps <= CYCLES, name


@contextlib.contextmanager
def options_warning_ignored():
    """The utilities pass ``{"options": 1}`` to reset; the env warns about the unknown key."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r"reset options \['options'\]", UserWarning)
        yield


@pytest.mark.parametrize("name", SCENARIOS)
def test_parallel_api_and_seed_tests_on_every_scenario(name):
    kw = short(name)
    with options_warning_ignored():
        parallel_api_test(DataGatheringEnv(name, **kw), num_cycles=CYCLES)
        parallel_seed_test(lambda: DataGatheringEnv(name, **kw), num_cycles=CYCLES)


@pytest.mark.parametrize("name", SCENARIOS)
def test_aec_api_seed_and_state_tests_on_every_scenario(name):
    kw = short(name)
    with options_warning_ignored():
        api_test(data_gathering_v0.env(name, **kw), num_cycles=CYCLES)
        seed_test(lambda: data_gathering_v0.env(name, **kw), num_cycles=CYCLES)
        state_test(
            data_gathering_v0.env(name, **kw),
            data_gathering_v0.parallel_env(name, **kw),
            num_cycles=CYCLES,
        )


def test_raw_env_is_the_aec_env_and_env_adds_the_usual_wrappers():
    from pettingzoo.utils.conversions import parallel_to_aec_wrapper
    from pettingzoo.utils.wrappers import AssertOutOfBoundsWrapper, OrderEnforcingWrapper

    raw = data_gathering_v0.raw_env("tiny")
    assert isinstance(raw, pettingzoo.AECEnv) and isinstance(raw, parallel_to_aec_wrapper)
    wrapped = data_gathering_v0.env("tiny")
    assert isinstance(wrapped, OrderEnforcingWrapper)
    assert isinstance(wrapped.env, AssertOutOfBoundsWrapper)
    assert isinstance(wrapped.unwrapped, DataGatheringEnv)
    with pytest.raises(AssertionError, match="reset"):  # order enforced: step needs a reset
        wrapped.step(0)
    wrapped.reset(seed=0)
    with pytest.raises(AssertionError, match="not in action space"):
        wrapped.step(9)
    api_test(data_gathering_v0.raw_env("tiny", max_cycles=20), num_cycles=20)


def test_max_cycles_test_on_the_module():
    max_cycles_test(data_gathering_v0)  # what a user runs: the module, scenario tiny


@pytest.mark.parametrize("name", SCENARIOS)
def test_max_cycles_test_on_every_scenario(name):
    bound = types.SimpleNamespace(
        env=functools.partial(data_gathering_v0.env, name),
        parallel_env=functools.partial(data_gathering_v0.parallel_env, name),
    )
    max_cycles_test(bound)


@pytest.mark.parametrize("name", SCENARIOS)
def test_render_test_on_every_scenario(name, monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # "human" opens a window: none on CI
    kw = short(name)
    render_test(lambda render_mode=None: data_gathering_v0.env(name, render_mode, **kw))


def test_default_masked_actions_are_counted_stays():
    """What the utilities rely on: an unmasked sampler runs, and each masked pick is a stay."""
    env = DataGatheringEnv("tiny")
    obs, infos = env.reset(seed=3)
    assert all(i["masked_actions"] == 0 for i in infos.values())
    twin = DataGatheringEnv("tiny", masked_action="raise")
    twin.reset(seed=3)
    rng = np.random.default_rng(0)
    expected = dict.fromkeys(env.possible_agents, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the default path never warns
        while env.agents:
            acts = {a: int(rng.integers(9)) for a in env.agents}
            legal = {a: v if obs[a]["action_mask"][v] else 0 for a, v in acts.items()}
            for a in env.agents:
                expected[a] += int(legal[a] != acts[a])
            obs, _, _, _, infos = env.step(acts)
            out = twin.step(legal)
            assert data_equivalence(obs, out[0])
            for a in infos:
                assert infos[a]["masked_actions"] == expected[a]
                assert out[4][a]["masked_actions"] == 0
    summary = env.episode_summary()
    assert summary["ended"] and summary["masked_actions"] == tuple(expected.values())
    assert summary["masked_actions_total"] == sum(expected.values()) > 100
    assert summary["return"] == twin.episode_summary()["return"]


def is_plain(value: object) -> bool:
    """A Python number or bool, or a small numpy array: what tensor-building clients take."""
    if isinstance(value, np.ndarray):
        return value.size <= 64 and value.dtype.kind in "iuf"
    return type(value) in (int, float, bool)


@pytest.mark.parametrize("mask_in_infos", [False, True])
def test_infos_keep_one_layout_of_plain_values_for_the_whole_episode(mask_in_infos):
    env = DataGatheringEnv("tiny", t_mission=40.0, mask_in_infos=mask_in_infos)
    obs, infos = env.reset(seed=2)
    keys = {
        "t", "step", "deliveries", "t_refresh", "mean_tau", "open_requests", "open_age_mean",
        "outstanding_age_mean", "held", "held_total", "in_flight", "masked_actions",
    } | ({"action_mask"} if mask_in_infos else set())  # fmt: skip
    assert set(infos["agent_0"]) == keys
    assert infos["agent_0"]["mean_tau"] == 0.0 and infos["agent_0"]["deliveries"] == 0
    assert infos["agent_0"]["t_refresh"] == 0.0
    greedy = GreedyPolicy()
    greedy.reset(env, 2)
    deliveries = []
    while True:
        for a, info in infos.items():
            assert set(info) == keys and all(map(is_plain, info.values())), (a, info)
            assert info["held"].shape == (env.scenario.n_agents,)
            assert info["held_total"] == int(info["held"].sum())
            if mask_in_infos:
                assert info["action_mask"].dtype == np.int8
                np.testing.assert_array_equal(info["action_mask"], obs[a]["action_mask"])
        d = infos["agent_0"]["deliveries"]
        assert (infos["agent_0"]["mean_tau"] > 0) == (d > 0)
        deliveries.append(d)
        if not env.agents:
            break
        obs, _, _, _, infos = env.step(greedy.act(obs, infos))
    assert deliveries[0] == 0 < deliveries[-1]
    s = env.episode_summary()
    assert s["ended"] and s["deliveries"] == deliveries[-1]
    assert s["mean_tau"] == pytest.approx(infos["agent_0"]["mean_tau"])
    assert s["t_refresh"] == pytest.approx(infos["agent_0"]["t_refresh"])


def test_episode_summary_at_any_time():
    env = DataGatheringEnv("tiny", t_mission=2.0)
    with pytest.raises(EpisodeEndedError, match="before reset"):
        env.episode_summary()
    env.reset(seed=0)
    s = env.episode_summary()
    assert s["ended"] is False and s["steps"] == 0 and s["mean_tau"] is None
    assert s["t_refresh"] is None and s["uploaders"] == ()
    for _ in range(4):
        env.step(dict.fromkeys(env.agents, 0))
    s = env.episode_summary()
    assert s["ended"] is True and s["steps"] == 4 and s["masked_actions_total"] == 0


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
        assert not env.episode_summary()["ended"]
    assert steps == 21 and env.world.t == 10.5 and all(trunc.values())
    assert env.agents == [] and set(obs) == set(env.possible_agents)
    summary = env.episode_summary()
    assert summary["ended"] and summary["steps"] == 21 and summary["t"] == 10.5
    assert "summary" not in infos["agent_0"]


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
    a, b = run_twice(seed=7, steps=700, t_mission=150.0)  # 300-step episodes: two resets
    assert len(a) == len(b) == 701
    for k, (x, y) in enumerate(zip(a, b)):
        assert data_equivalence(x, y), f"runs differ at step {k}"
    info = [step[-1]["agent_0"] for step in a]
    assert [i["step"] for i in info].count(0) == 3  # the first reset and the two crossed
    moved = [not data_equivalence(step[0], a[1][0]) for step in a[2:300]]
    assert sum(moved) > 250  # the compared steps are not a frozen state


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
