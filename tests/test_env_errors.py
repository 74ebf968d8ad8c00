"""Bad input: each gets a clear error that names it, and the env state is left as it was."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from env_helpers import OPEN, ascii_scenario, masked_random
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.errors import ActionError, EpisodeEndedError, OptionError
from gatherzoo.mission.world import Action
from gatherzoo.scenario.config import ScenarioError


def fingerprint(env: DataGatheringEnv) -> dict:
    w = env.world
    arrays = {k: v.copy() for k, v in vars(w).items() if isinstance(v, np.ndarray)}
    return {
        "arrays": arrays,
        "k": w.k,
        "ledger": {k: list(v) for k, v in w.ledger.items()},
        "agents": list(env.agents),
        "rng": w._rng.bit_generator.state,
        "masks": env._masks.copy(),
    }


def same(a: object, b: object) -> bool:
    """Deep equality; NaN equals NaN (unset gathering times are NaN)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray):
        nan = a.dtype.kind == "f"
        return isinstance(b, np.ndarray) and np.array_equal(a, b, equal_nan=nan)
    return a == b


@pytest.fixture
def env() -> DataGatheringEnv:
    e = DataGatheringEnv("tiny", n_collectors=1)
    obs, _ = e.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(7):
        obs, *_ = e.step(masked_random(obs, rng))
    return e


def stay(env: DataGatheringEnv) -> dict:
    return dict.fromkeys(env.agents, 0)


BAD_ACTIONS = [
    ({"agent_9": 0}, "unknown agent key"),
    ({"nobody": 1}, "unknown agent key"),
    ("drop agent_1", "no action for live agent"),
    ({"agent_0": 9}, r"\[0, 8\]"),
    ({"agent_0": -1}, r"\[0, 8\]"),
    ({"agent_0": 1.0}, "float"),
    ({"agent_0": True}, "bool"),
    ({"agent_0": "N"}, "str"),
    ({"agent_0": np.array([1, 2])}, "ndarray"),
    ({"agent_0": np.array([1.0])}, "ndarray"),
    ({"agent_0": 2**70}, "out of range"),
]


@pytest.mark.parametrize(("change", "message"), BAD_ACTIONS, ids=[m for _, m in BAD_ACTIONS])
def test_bad_actions_raise_and_leave_the_state(env, change, message):
    acts = stay(env)
    if change == "drop agent_1":
        del acts["agent_1"]
    else:
        acts.update(change)
    before = fingerprint(env)
    with pytest.raises(ActionError, match=message):
        env.step(acts)
    assert same(before, fingerprint(env))


def test_actions_must_be_a_dict(env):
    with pytest.raises(ActionError, match="expected a dict"):
        env.step([0, 0, 0, 0])


def test_numpy_integer_and_size_one_array_actions_are_accepted(env):
    """np.int64, 0-d and shape-(1,) integer arrays (AgileRL's) act like the plain int."""
    moves = {a: int(np.flatnonzero(env._masks[i])[-1]) for i, a in enumerate(env.agents)}
    twin = DataGatheringEnv("tiny", n_collectors=1)  # the fixture's env, replayed
    obs, _ = twin.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(7):
        obs, *_ = twin.step(masked_random(obs, rng))
    assert same(fingerprint(twin), fingerprint(env))
    kinds = [np.int64, np.array, lambda v: np.array([v], dtype=np.int32), np.uint8]
    acts = {a: kinds[i](v) for i, (a, v) in enumerate(moves.items())}
    assert any(v > 0 for v in moves.values())
    out, _, _, _, infos = env.step(acts)
    ref, *_ = twin.step(moves)
    assert same(fingerprint(twin), fingerprint(env)) and same(out, ref)
    assert all(i["masked_actions"] == 0 for i in infos.values())


def masked_move(env: DataGatheringEnv) -> tuple[str, int]:
    for i, a in enumerate(env.possible_agents):
        blocked = np.flatnonzero(env._masks[i] == 0)
        if len(blocked):
            return a, int(blocked[0])
    raise AssertionError("no masked action in this state")


def test_masked_action_raises_when_strict(env):
    env.masked_action = "raise"
    agent, a = masked_move(env)
    before = fingerprint(env)
    with pytest.raises(ActionError, match=rf"{agent}.*is masked"):
        env.step({**stay(env), agent: a})
    assert same(before, fingerprint(env))


@pytest.mark.parametrize("policy", ["stay", "warn"])
def test_masked_action_is_a_counted_stay_by_default_and_warns_when_asked(policy):
    kw = {} if policy == "stay" else {"masked_action": policy}
    lenient = DataGatheringEnv("tiny", **kw)
    strict = DataGatheringEnv("tiny", masked_action="raise")
    for e in (lenient, strict):
        e.reset(seed=0, options={"positions": {"agent_0": (1, 1)}})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        *_, infos = lenient.step({**stay(lenient), "agent_0": Action.N})  # into the wall
    messages = [str(w.message) for w in caught]
    if policy == "warn":
        assert len(messages) == 1 and re.search(r"agent_0.*\(N\).*masked", messages[0])
    else:
        assert messages == []
    strict.step(stay(strict))
    assert same(fingerprint(lenient), fingerprint(strict))
    assert [infos[a]["masked_actions"] for a in lenient.agents] == [1, 0, 0, 0]
    assert lenient.episode_summary()["masked_actions"] == (1, 0, 0, 0)
    lenient.reset(seed=0)
    assert lenient.episode_summary()["masked_actions_total"] == 0  # counts are per episode


def test_in_transit_and_disabled_agents_are_named_in_the_error(tmp_path):
    e = DataGatheringEnv(ascii_scenario(tmp_path, OPEN, (3, 1), n_agents=2), masked_action="raise")
    e.reset(seed=0, options={"positions": [(2, 2), (2, 2)], "faults": {"agent_1": 0.0}})
    e.step({"agent_0": Action.SE, "agent_1": 0})
    with pytest.raises(ActionError, match=r"agent_0.*in transit"):
        e.step({"agent_0": Action.E, "agent_1": 0})
    with pytest.raises(ActionError, match=r"agent_1.*disabled"):
        e.step({"agent_0": 0, "agent_1": Action.E})


def test_step_before_reset_and_after_the_end():
    e = DataGatheringEnv("tiny", t_mission=1.0)
    with pytest.raises(EpisodeEndedError, match="before reset"):
        e.step({})
    with pytest.raises(EpisodeEndedError, match="before reset"):
        e.state()
    e.reset(seed=0)
    e.step(stay(e))
    e.step(stay(e))
    assert e.agents == []
    before = fingerprint(e)
    with pytest.raises(EpisodeEndedError, match="after the episode ended"):
        e.step({a: 0 for a in e.possible_agents})
    assert same(before, fingerprint(e))
    e.reset(seed=0)  # and a reset starts over
    assert e.agents == e.possible_agents


BAD_OPTIONS = [
    ({"roles": ["worker", "collector"]}, "expected 4 values"),
    ({"roles": ["worker", "pilot", "worker", "worker"]}, "pilot"),
    ({"roles": ["collector"] * 4}, "at least one worker"),
    ({"roles": {"agent_7": "collector"}}, "unknown agent 'agent_7'"),
    ({"roles": "worker"}, "sequence"),
    ({"roles": ["worker"] * 4, "n_collectors": 1}, "not both"),
    ({"n_collectors": 4}, r"n_collectors.*\[0, 3\]"),
    ({"n_collectors": -1}, "n_collectors"),
    ({"positions": {"agent_0": (0, 0)}}, r"\(0, 0\) is not a free cell"),
    ({"positions": {"agent_0": (99, 3)}}, "not a free cell"),
    ({"positions": {"agent_0": (1.5, 3)}}, r"\(row, col\) ints"),
    ({"positions": [(2, 2)]}, "expected 4 values"),
    ({"requests": [(2, 2), (2, 2)]}, "distinct"),
    ({"requests": [(0, 0)]}, "not a free cell"),
    ({"requests": 5}, "sequence"),
    ({"faults": {"agent_0": -1.0}}, r"time \(s\) -1.0: expected a number >= 0"),
    ({"faults": {"agent_0": float("nan")}}, "time .s. nan: expected a number >= 0"),
    ({"faults": {"agent_0": float("-inf")}}, "time .s. -inf: expected a number >= 0"),
    ({"faults": [("agent_1", 2.0), ("agent_1", 5.0)]}, "'agent_1': two fault times"),
    ({"faults": {"agent_x": 3.0}}, "unknown agent 'agent_x'"),
    ({"faults": [("agent_0",)]}, "agent, time_s"),
    ("not a dict", "expected a dict"),
]


@pytest.mark.parametrize(("options", "message"), BAD_OPTIONS, ids=[m for _, m in BAD_OPTIONS])
def test_bad_options_raise_and_leave_the_state(env, options, message):
    before = fingerprint(env)
    with pytest.raises(OptionError, match=message):
        env.reset(seed=1, options=options)
    assert same(before, fingerprint(env))
    env.step(stay(env))  # the episode goes on


@pytest.mark.parametrize("seed", [-1, 1.5, "1", True])
def test_bad_seed(env, seed):
    before = fingerprint(env)
    with pytest.raises(OptionError, match="seed"):
        env.reset(seed=seed)
    assert same(before, fingerprint(env))


def test_unknown_option_keys_warn_and_are_ignored():
    e = DataGatheringEnv("tiny")
    with pytest.warns(UserWarning, match=r"\['role'\] are not used"):
        e.reset(seed=0, options={"role": ["collector"] * 4})
    assert (e.world.role == 0).sum() == 3  # the scenario's n_collectors = 1 applies


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"render_mode": "video"}, ValueError, "render_mode 'video'"),
        ({"masked_action": "ignore"}, ValueError, r"masked_action 'ignore'.*'stay', 'warn'"),
        ({"mask_in_infos": 1}, ValueError, "mask_in_infos 1"),
        ({"max_cycles": 0}, ValueError, "max_cycles 0"),
        ({"n_agent": 3}, ScenarioError, "unknown scenario field"),
        ({"dt": 1.0}, ValueError, r"'dt' = 1.0.*at most 1/speed"),
        ({"n_goals": 10_000}, ValueError, "'n_goals' = 10000"),
        ({"oc": (0, 0)}, ScenarioError, "'oc'"),
    ],
)
def test_bad_constructor_arguments(kwargs, error, message):
    with pytest.raises(error, match=message):
        DataGatheringEnv("tiny", **kwargs)


def test_unknown_agent_in_space_lookup():
    e = DataGatheringEnv("tiny")
    with pytest.raises(KeyError, match="agent_4"):
        e.observation_space("agent_4")


def test_render_without_mode_warns():
    e = DataGatheringEnv("tiny")
    e.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert e.render() is None
    assert any("render_mode None" in str(w.message) for w in caught)
