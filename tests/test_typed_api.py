"""The typed records of the public API say what the env, the scenario and ``run_episode``
really hand out: the same keys, and values of the declared types, on a real episode."""

from __future__ import annotations

import inspect
import types
import typing
from dataclasses import fields

import numpy as np
import pytest

import gatherzoo
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.records import (
    AgentObservation,
    EnvArguments,
    EpisodeSummary,
    Info,
    InfoWithMask,
    WorldSummary,
)
from gatherzoo.policies import GreedyPolicy, run_episode
from gatherzoo.policies.base import RunSummary
from gatherzoo.scenario.config import Scenario, ScenarioFields


def conforms(value: object, hint: object) -> bool:
    """Whether ``value`` is of type ``hint`` (the hints these records use)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is type(None):
        return value is None
    if origin in (typing.Union, types.UnionType):
        return any(conforms(value, a) for a in args)
    if origin is np.ndarray:
        dtype = typing.get_args(args[1])[0]
        return isinstance(value, np.ndarray) and value.dtype == np.dtype(dtype)
    if origin is tuple:
        assert args[1] is Ellipsis, hint
        return isinstance(value, tuple) and all(conforms(v, args[0]) for v in value)
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    assert isinstance(hint, type), f"conforms() does not know {hint!r}"
    return isinstance(value, hint)


def check_record(record: object, kind: type) -> None:
    assert isinstance(record, dict)
    hints = typing.get_type_hints(kind)
    assert set(record) == set(hints), (
        f"{kind.__name__}: extra {set(record) - set(hints)}, missing {set(hints) - set(record)}"
    )
    for key, hint in hints.items():
        assert conforms(record[key], hint), f"{kind.__name__}[{key!r}] = {record[key]!r}: {hint}"


def test_conforms_can_fail():
    assert not conforms(1.5, int)
    assert not conforms(True, int)
    assert not conforms(np.zeros(2, dtype=np.int32), typing.get_type_hints(Info)["held"])
    assert not conforms((1, 2.5), tuple[int, ...])
    assert conforms(None, float | None)
    with pytest.raises(AssertionError, match="extra"):
        check_record({"observation": 0, "action_mask": 0, "more": 0}, AgentObservation)


def test_scenario_fields_are_the_scenarios_fields():
    """``ScenarioFields`` (the typed keyword overrides) mirrors the dataclass, type for type."""
    declared = {k: v for k, v in typing.get_type_hints(Scenario).items() if k != "source"}
    assert typing.get_type_hints(ScenarioFields) == declared
    assert set(ScenarioFields.__optional_keys__) == {f.name for f in fields(Scenario)} - {"source"}


def test_env_arguments_are_scenario_fields_and_env_options():
    params = inspect.signature(DataGatheringEnv.__init__).parameters.values()
    options = {p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY}
    assert (
        set(typing.get_type_hints(EnvArguments))
        == set(typing.get_type_hints(ScenarioFields)) | options
    )


@pytest.mark.parametrize("mask_in_infos", [False, True])
def test_observations_and_infos_are_typed_records(mask_in_infos):
    env = gatherzoo.parallel_env("tiny", t_mission=30.0, mask_in_infos=mask_in_infos)
    info_kind = InfoWithMask if mask_in_infos else Info
    obs, infos = env.reset(seed=3)
    for a in env.possible_agents:
        check_record(obs[a], AgentObservation)
        check_record(infos[a], info_kind)
    policy = GreedyPolicy()
    policy.reset(env, 3)
    while env.agents:
        obs, rewards, _, _, infos = env.step(policy.act(obs, infos))
        for a in env.possible_agents:
            check_record(obs[a], AgentObservation)
            check_record(infos[a], info_kind)
            assert isinstance(rewards[a], float)
    check_record(env.episode_summary(), EpisodeSummary)


def test_summaries_are_typed_records():
    summary = run_episode(gatherzoo.parallel_env("tiny", t_mission=60.0), GreedyPolicy(), seed=1)
    assert summary["deliveries"] > 0  # mean_tau and max_tau are floats, not None
    check_record(summary, RunSummary)
    world = {k: summary[k] for k in typing.get_type_hints(WorldSummary)}
    check_record(world, WorldSummary)
    empty = gatherzoo.parallel_env("tiny")
    empty.reset(seed=0)
    before = empty.episode_summary()
    assert before["mean_tau"] is None and before["t_refresh"] is None
    check_record(before, EpisodeSummary)
