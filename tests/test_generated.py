"""The generated family (a new map per episode seed), its env, its evaluation, the unseen maps."""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import have_shared_maps
from gatherzoo.commands import cli
from gatherzoo.experiments.evaluation import evaluate
from gatherzoo.grid import mapgen
from gatherzoo.grid.maps import MapFormatError
from gatherzoo.learning.macro.env import MacroEnv
from gatherzoo.learning.redrawn import RedrawnEnv
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.layout import get_layout
from gatherzoo.policies import make_policy, run_episode
from gatherzoo.scenario.config import MAP_SPEC_PREFIX, Scenario, ScenarioError, load_scenario
from gatherzoo.scenario.generated import (
    TRAIN_SEED_LIMIT,
    ScenarioFamily,
    load_source,
    scenario_for,
)

ROOT = Path(__file__).resolve().parents[1]
UNSEEN = sorted((ROOT / "train" / "scenarios").glob("unseen-*.toml"))
SHORT = ScenarioFamily().replace(t_mission=20.0)


def macro(sc: Scenario) -> MacroEnv:
    return MacroEnv(DataGatheringEnv(sc))


def rollout(env: RedrawnEnv, seed: int) -> tuple[str, list[float], list[np.ndarray]]:
    """Reset with ``seed`` and play masked random actions drawn from the same seed."""
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    rewards, seen = [], []
    while env.agents:
        acts = {}
        for a in env.agents:
            allowed = np.flatnonzero(obs[a]["action_mask"])
            acts[a] = int(rng.choice(allowed))
        obs, rew, *_ = env.step(acts)
        rewards.append(sum(rew.values()))
        seen.append(np.stack([o["observation"] for o in obs.values()]))
    return env.scenario.map, rewards, seen


# ------------------------------------------------------------------------------ map specs
def test_a_spec_names_the_map_its_generator_makes():
    spec = mapgen.map_spec("halls", 37, 44, 9, n_halls=4, corridor=2, pillars_per_hall=0.5)
    assert spec.startswith(mapgen.SPEC_PREFIX) and mapgen.SPEC_PREFIX == MAP_SPEC_PREFIX
    assert mapgen.parse_spec(spec) == (
        "halls",
        37,
        44,
        9,
        {"corridor": 2, "n_halls": 4, "pillars_per_hall": 0.5},
    )
    made = mapgen.halls(37, 44, 9, n_halls=4, corridor=2, pillars_per_hall=0.5)
    assert np.array_equal(mapgen.from_spec(spec).free, made.free)
    sc = Scenario(map=spec, oc=tuple(np.argwhere(made.free)[0]))
    assert sc.grid.shape == (37, 44) and pickle.loads(pickle.dumps(sc)) == sc
    assert sc.to_dict()["map"] == spec


@pytest.mark.parametrize(
    "spec",
    [
        "mapgen:caves:30x30:1",
        "mapgen:rooms:30x30",
        "mapgen:rooms:30by30:1",
        "mapgen:rooms:30x30:-1",
        "mapgen:rooms:30x30:1?min_room=big",
        "mapgen:rooms:30x30:1?colour=2",
        "mapgen:rooms:8x8:1",
    ],
)
def test_a_bad_spec_is_refused_naming_the_map_field(spec):
    with pytest.raises(MapFormatError, match="map spec"):
        mapgen.from_spec(spec)
    with pytest.raises(ScenarioError, match="scenario field 'map'"):
        Scenario(map=spec, oc=(1, 1))


# --------------------------------------------------------------------------------- family
def test_same_seed_same_scenario_and_different_seeds_different_maps():
    fam = ScenarioFamily()
    a, b = fam.draw(123), ScenarioFamily().draw(123)
    assert a == b and np.array_equal(a.grid.free, b.grid.free) and a.oc == b.oc
    draws = [fam.draw(s) for s in range(200_000, 200_020)]
    assert len({d.map for d in draws}) == 20
    assert {d.map.split(":")[1] for d in draws} == {"rooms", "halls"}
    for d in draws:
        assert 30 <= d.grid.rows <= 60 and 30 <= d.grid.cols <= 60
        assert d.mission[0][d.oc] and d.n_agents == 6 and d.n_goals == 30
        assert d.t_mission == 300.0 and d.name == f"generated-s{d.seed}"


@pytest.mark.parametrize("rule", ["corner", "centre"])
def test_the_oc_rule_picks_the_free_cell_nearest_its_point(rule):
    sc = ScenarioFamily(oc_rule=rule).draw(4)
    free = sc.grid.free
    cells = np.argwhere(free)
    point = np.zeros(2) if rule == "corner" else (np.asarray(free.shape) - 1) / 2
    best = np.hypot(*(cells - point).T).min()
    assert np.hypot(*(np.asarray(sc.oc) - point)) == pytest.approx(best)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"kinds": ()}, "'kinds'"),
        ({"kinds": ("rooms", "caves")}, "'kinds'"),
        ({"kinds": ("rooms", "rooms")}, "'kinds'"),
        ({"rows": (10, 40)}, "'rows'"),
        ({"cols": (50, 40)}, "'cols'"),
        ({"n_halls": (0, 3)}, "'n_halls'"),
        ({"oc_rule": "middle"}, "'oc_rule'"),
        ({"name": ""}, "'name'"),
        ({"fields": {"map": "tiny"}}, "the family sets"),
        ({"fields": {"colour": 3}}, "'fields'"),
        ({"fields": {"n_agents": 0}}, "'n_agents'"),
    ],
)
def test_a_bad_family_is_refused_naming_the_field(kw, match):
    with pytest.raises(ScenarioError, match=match):
        ScenarioFamily(**kw)


def test_overrides_reach_every_draw_and_sources_resolve_by_name():
    fam = load_source("generated", n_collectors=0, t_mission=50.0)
    assert isinstance(fam, ScenarioFamily)
    sc = scenario_for(fam, 7)
    assert sc.n_collectors == 0 and sc.t_mission == 50.0 and fam.value("t_mission") == 50.0
    assert fam.value("alpha") == 0.5  # a Scenario default
    tiny = load_source("tiny")
    assert isinstance(tiny, Scenario) and scenario_for(tiny, 7) is tiny


# ------------------------------------------------------------------------------------ env
def test_same_seed_same_episode_whatever_came_before():
    env = RedrawnEnv(SHORT, macro)
    first = rollout(env, 11)
    rollout(env, 12)
    env.reset()
    again = rollout(env, 11)
    assert first[0] == again[0] and first[1] == again[1]
    assert all(np.array_equal(x, y) for x, y in zip(first[2], again[2], strict=True))
    assert rollout(env, 12)[0] != first[0]


def test_unseeded_resets_follow_a_stream_of_training_seeds():
    env = RedrawnEnv(SHORT, DataGatheringEnv)
    env.reset(seed=5)
    seeds = []
    for _ in range(5):
        env.reset()
        seeds.append(env.episode_seed)
        assert env.scenario == SHORT.draw(env.episode_seed)
    assert all(0 <= s < TRAIN_SEED_LIMIT for s in seeds) and len(set(seeds)) == 5
    env.reset(seed=5)
    env.reset()
    assert env.episode_seed == seeds[0]


def test_the_api_test_passes_in_both_modes():
    from pettingzoo.test import parallel_api_test

    for build in (macro, DataGatheringEnv):
        with pytest.warns(UserWarning, match="reset options"):  # the test passes {"options": 1}
            parallel_api_test(RedrawnEnv(SHORT, build), num_cycles=30)


def test_caches_stay_bounded_over_many_maps():
    env = RedrawnEnv(SHORT, DataGatheringEnv)
    for s in range(80):
        env.reset(seed=s)
    from gatherzoo.scenario import config as scenario
    from gatherzoo.scenario import generated

    caches = (mapgen.from_spec, generated._draw, scenario._spec_grid, scenario._mission, get_layout)
    for cached in caches:
        info = cached.cache_info()
        assert 0 < info.currsize <= info.maxsize < 80, cached


def test_training_copies_play_a_new_map_after_each_episode():
    from gatherzoo.learning.saved import PolicySettings
    from gatherzoo.learning.training import make_vec_env

    venv = make_vec_env(SHORT, PolicySettings(action_mode="macro", roles="workers"), 2, seed=3)
    venv.reset()
    maps = [{e.scenario.map} for e in venv.envs]
    assert all(e.scenario.n_collectors == 0 for e in venv.envs)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        masks = venv.action_masks()
        venv.step(np.argmax(rng.random(masks.shape) * masks, axis=1))
        for c, e in enumerate(venv.envs):
            maps[c].add(e.scenario.map)
        if all(len(m) >= 3 for m in maps):
            break
    assert all(len(m) >= 3 for m in maps)
    assert {e.episode_seed for e in venv.envs} <= set(range(TRAIN_SEED_LIMIT))


# ----------------------------------------------------------------------------- evaluation
def test_evaluation_plays_the_map_of_each_seed():
    ev = evaluate(SHORT, "greedy", episodes=2, seed=200_000, processes=1, progress=False)
    assert [r["seed"] for r in ev.rows] == [200_000, 200_001]
    for r in ev.rows:
        sc = SHORT.draw(r["seed"])
        s = run_episode(DataGatheringEnv(sc), make_policy("greedy"), seed=r["seed"])
        assert s["return"] == pytest.approx(r["return"])
    assert ev.summary["scenario"] == "generated" and ev.summary["family"]["fields"]
    # The expert plans each map in its own task.
    ex = evaluate(SHORT, "expert", episodes=2, seed=200_000, processes=1, progress=False)
    assert len({r["partition"] for r in ex.rows}) >= 1 and "estimated_t_refresh" not in ex.summary
    with pytest.raises(ValueError, match="planned per episode"):
        evaluate(SHORT, "expert", episodes=1, plan=object(), progress=False)


def test_the_evaluate_command_takes_generated(tmp_path, capsys):
    argv = ["evaluate", "--scenario", "generated", "--policy", "random", "--episodes", "2",
            "--seed", "200000", "--set", "t_mission=10", "--processes", "1",
            "--out", str(tmp_path), "--json"]  # fmt: skip
    assert cli.main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["scenario"] == "generated" and s["seeds"] == [200_000, 200_001]
    assert s["t_mission"] == 10.0


# ---------------------------------------------------------------------------- unseen maps
def test_there_are_two_unseen_maps():
    assert [p.stem for p in UNSEEN] == ["unseen-1r5", "unseen-move_base_arena"]


@pytest.mark.skipif(not have_shared_maps(), reason="../shared/maps is absent")
@pytest.mark.parametrize("path", UNSEEN, ids=lambda p: p.stem)
def test_an_unseen_map_loads_downsampled_with_the_family_team(path):
    sc = load_scenario(path)
    rows = np.argwhere(sc.mission[0])
    extent = rows.max(axis=0) - rows.min(axis=0) + 1
    assert all(40 <= e <= 70 for e in extent), extent
    assert sc.grid.free[sc.oc] and sc.downsample > 1
    family = ScenarioFamily()
    for name in ("n_agents", "n_goals", "n_collectors", "d_com", "t_gather", "t_mission"):
        assert getattr(sc, name) == family.value(name), name
    s = run_episode(DataGatheringEnv(sc.replace(t_mission=20.0)), make_policy("greedy"), seed=1)
    assert s["ended"]


def test_an_unseen_map_without_shared_says_which_file_is_missing(tmp_path, monkeypatch):
    import gatherzoo.grid.maps

    # A checkout with no ../shared beside it: nothing to find relative to the file, the
    # working folder or maps/.
    copy = tmp_path / "repo" / "train" / "scenarios" / "unseen-1r5.toml"
    copy.parent.mkdir(parents=True)
    shutil.copyfile(UNSEEN[0], copy)
    monkeypatch.setattr(gatherzoo.grid.maps, "MAPS_DIR", tmp_path / "repo" / "maps")
    monkeypatch.chdir(copy.parent)
    with pytest.raises(ScenarioError, match=r"'map' = '\.\./\.\./\.\./shared/maps/1r5\.yaml' \(in"):
        load_scenario(copy)
