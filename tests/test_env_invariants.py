"""Ledger invariants at every step of random and greedy rollouts on generated and real maps.

Every request is open, held or delivered, never two of these; exactly M are open or held; no
package is delivered twice; tau >= t_gather; held counts agree with the ledger; the request
map agrees with the open slots (:meth:`World.check_invariants`), and the observations stay in
their space.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from env_helpers import SHARED_MAPS, ChaosPolicy, masked_random
from gatherzoo.grid.mapgen import halls, rooms
from gatherzoo.grid.maps import load_map, mission_space, save_map
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.policies import GreedyPolicy, run_episode
from gatherzoo.scenario.config import Scenario

#: Real ROS maps (../shared/maps) and the downsampling that keeps each rollout quick.
REAL = {"example": 4, "grid": 6, "move_base_arena": 3}


def centre_cell(free: np.ndarray) -> tuple[int, int]:
    """The cell of the largest 4-connected free region nearest the map centre."""
    mask, _ = mission_space(free)
    cells = np.argwhere(mask)
    centre = np.array(free.shape) / 2
    r, c = cells[np.argmin(((cells - centre) ** 2).sum(axis=1))]
    return int(r), int(c)


def generated(tmp_path: Path, kind: str, seed: int) -> Scenario:
    grid = rooms(36, 52, seed) if kind == "rooms" else halls(40, 56, seed)
    path = save_map(grid, tmp_path / f"{kind}{seed}.map")
    return Scenario(
        map=str(path), oc=centre_cell(grid.free), name=f"{kind}{seed}", n_agents=6,
        n_goals=10, d_com=6.0, t_gather=1.0, t_tx=1.0, t_mission=120.0,
    )  # fmt: skip


def real(name: str) -> Scenario:
    path = SHARED_MAPS / f"{name}.yaml"
    if not path.is_file():
        pytest.skip(f"real map {path} not found")
    grid = load_map(path).downsample(REAL[name])
    return Scenario(
        map=str(path), downsample=REAL[name], oc=centre_cell(grid.free), name=name,
        n_agents=6, n_goals=10, d_com=8.0, t_gather=1.0, t_tx=1.0, t_mission=120.0,
    )  # fmt: skip


CASES = [
    ("envs", "tiny"),
    ("envs", "small-rooms"),
    ("envs", "small-halls"),
    ("gen", ("rooms", 1)),
    ("gen", ("halls", 2)),
    *[("real", name) for name in REAL],
]


def scenario_for(tmp_path: Path, kind: str, arg: object) -> Scenario:
    if kind == "envs":
        from gatherzoo.scenario.config import load_scenario

        return load_scenario(str(arg), t_mission=150.0, n_agents=6)
    if kind == "gen":
        gen_kind, seed = arg  # type: ignore[misc]
        return generated(tmp_path, gen_kind, seed)
    return real(str(arg))


def check_step(env: DataGatheringEnv, obs: dict) -> None:
    env.world.check_invariants()
    w = env.world
    led = w.ledger
    assert len(led["id"]) + w.m == w._next_id
    if led["tau"]:
        assert min(led["tau"]) >= env.scenario.t_gather - 1e-9
    for a in env.agents[:2]:
        assert env.observation_space(a).contains(obs[a])


@pytest.mark.parametrize(("kind", "arg"), CASES, ids=lambda v: str(v))
def test_random_rollout_keeps_the_ledger(tmp_path, kind, arg):
    env = DataGatheringEnv(scenario_for(tmp_path, kind, arg))
    n = env.scenario.n_agents
    roles = ["worker"] * (n - 2) + ["collector"] * 2
    obs, _ = env.reset(seed=11, options={"roles": roles, "faults": {"agent_1": 30.0}})
    rng = np.random.default_rng(5)
    check_step(env, obs)
    while env.agents:
        obs, *_ = env.step(masked_random(obs, rng, p_stay=0.5))
        check_step(env, obs)


@pytest.mark.parametrize(("kind", "arg"), CASES, ids=lambda v: str(v))
def test_chaos_rollout_keeps_the_ledger(tmp_path, kind, arg):
    """Epsilon-greedy workers and chasing collectors: gathering, relays, broken links."""
    env = DataGatheringEnv(scenario_for(tmp_path, kind, arg))
    steps = []
    summary = run_episode(
        env,
        ChaosPolicy(),
        seed=3,
        options={"n_collectors": 2, "faults": {"agent_0": 60.0, "agent_5": 90.0}},
        check_invariants=True,
        on_step=lambda e: steps.append(int(e.world.held.max())),
    )
    assert summary["deliveries"] > 0, summary
    assert summary["deliveries"] + env.scenario.n_goals == env.world._next_id
    assert max(steps) >= 2  # some agent held several packages at once
    assert summary["relayed"] > 0  # collectors relayed packages (seeded, so deterministic)


def test_greedy_baseline_delivers_everywhere(tmp_path):
    for kind, arg in CASES[:5]:
        env = DataGatheringEnv(scenario_for(tmp_path, kind, arg))
        summary = run_episode(env, GreedyPolicy(), seed=3, check_invariants=True)
        assert summary["deliveries"] > 0 and summary["n_collectors"] == 0, (arg, summary)
