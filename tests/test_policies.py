"""The policy interface, the registry, run_episode, and the random and greedy baselines."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.world import Role
from gatherzoo.policies import (
    POLICIES,
    GreedyPolicy,
    Policy,
    RandomPolicy,
    make_policy,
    policy_names,
    register_policy,
    run_episode,
)


def test_registry():
    assert {"random", "greedy"} <= set(policy_names())
    assert isinstance(make_policy("greedy", batch=2), GreedyPolicy)
    with pytest.raises(ValueError, match=r"policy 'nonesuch': expected one of \["):
        make_policy("nonesuch")
    with pytest.raises(ValueError, match="already registered"):
        register_policy("random", RandomPolicy)
    register_policy("random2", RandomPolicy)
    try:
        assert isinstance(make_policy("random2"), RandomPolicy)
    finally:
        del POLICIES["random2"]


class CollectorsFirst(Policy):
    """A policy that picks the roles (like the paper's expert will) and records its calls."""

    name = "collectors-first"

    def __init__(self) -> None:
        self.calls: list[str] = []

    def reset_options(self, scenario: Any) -> dict[str, Any]:
        self.calls.append("reset_options")
        return {"roles": ["collector"] + ["worker"] * (scenario.n_agents - 1)}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        self.calls.append(f"reset:{env.world.k}:{seed}")
        self.roles = env.snapshot().roles.copy()

    def act(self, observations: Any, infos: Any) -> dict[str, int]:
        assert set(infos) == set(observations)
        return dict.fromkeys(observations, 0)


def test_interface_hooks_order_and_roles():
    env = DataGatheringEnv("tiny", t_mission=5.0)
    p = CollectorsFirst()
    frames = []
    summary = run_episode(env, p, seed=4, on_step=lambda e: frames.append(e.world.k))
    assert p.calls == ["reset_options", "reset:0:4"]
    assert p.roles.tolist() == [Role.COLLECTOR, 0, 0, 0]
    assert frames == list(range(11)) and summary["steps"] == 10
    assert summary["policy"] == "collectors-first" and summary["n_collectors"] == 1


def test_caller_options_override_the_policy_and_max_steps():
    env = DataGatheringEnv("tiny")
    options = {"roles": ["worker"] * 4}
    summary = run_episode(env, CollectorsFirst(), seed=0, options=options, max_steps=7)
    assert summary["n_collectors"] == 0 and summary["steps"] == 7


def test_random_policy_respects_masks_and_is_seeded():
    env = DataGatheringEnv("small-rooms", masked_action="raise")
    paths: list[list] = []
    for seed in (3, 3, 4):
        paths.append([])
        run_episode(
            env, RandomPolicy(), seed=seed, on_step=lambda e: paths[-1].append(e.world.pos.tolist())
        )
    assert paths[0] == paths[1] and paths[0] != paths[2]
    p = RandomPolicy()
    obs, _ = env.reset(seed=0)
    p.reset(env, 0)
    counts = np.zeros(9)
    for _ in range(300):
        acts = p.act({"agent_0": obs["agent_0"]}, {})
        counts[acts["agent_0"]] += 1
    allowed = obs["agent_0"]["action_mask"].astype(bool)
    assert counts[~allowed].sum() == 0 and (counts[allowed] > 10).all()


def test_greedy_delivers_beats_random_and_is_deterministic():
    env = DataGatheringEnv("tiny")
    g1 = run_episode(env, GreedyPolicy(), seed=1, check_invariants=True)
    g2 = run_episode(env, GreedyPolicy(), seed=1)
    r = run_episode(env, RandomPolicy(), seed=1)
    assert g1 == g2
    assert g1["n_collectors"] == 0  # greedy is the N_c = 0 baseline
    assert g1["deliveries"] >= 15 and g1["return"] > r["return"]
    assert g1["relayed"] == 0
    # every delivered package came straight from its gatherer
    led = env.world.ledger
    assert all(h == 0 for h in led["hops"]) and led["gatherer"] == led["sender"]


def test_greedy_batches_and_keeps_scenario_collectors_on_the_oc():
    env = DataGatheringEnv("small-rooms")
    s = run_episode(env, GreedyPolicy(batch=3, use_collectors=True), seed=2)
    assert s["n_collectors"] == 1 and s["deliveries"] > 0
    oc = np.asarray(env.scenario.oc)
    collector = int(np.flatnonzero(env.world.role == Role.COLLECTOR)[0])
    assert np.abs(env.world.pos[collector] - oc).max() == 0
    with pytest.raises(ValueError, match="batch"):
        GreedyPolicy(batch=0)


def test_greedy_handles_disabled_agents():
    env = DataGatheringEnv("tiny")
    s = run_episode(env, GreedyPolicy(), seed=1, options={"faults": {"agent_0": 0.0}})
    assert s["gathered_by_agent"][0] == 0 and s["deliveries"] > 0 and s["disabled"] == (0,)
