"""Scenarios (paper Sect. 3.1 and 7): one frozen, keyword-only config, validated when built;
TOML files in envs/."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from gatherzoo.grid.maps import MAPS_DIR
from gatherzoo.scenario.config import (
    ENVS_DIR,
    Scenario,
    ScenarioError,
    list_scenarios,
    load_scenario,
    parse_override,
)

TINY = {"map": "tiny", "oc": (2, 2)}


def test_every_scenario_in_envs_loads():
    names = list_scenarios()
    assert {"tiny", "small-rooms", "small-halls", "paper-a", "paper-d"} <= set(names)
    for name in names:
        s = load_scenario(name)
        assert s.name == name and s.source == (ENVS_DIR / f"{name}.toml").resolve()
        assert s.grid.free[s.oc]


def test_defaults_are_the_papers():
    s = Scenario(**TINY)
    assert (s.n_agents, s.n_goals, s.n_collectors) == (20, 100, None)
    assert (s.d_com, s.speed, s.t_gather, s.t_tx, s.t_mission) == (10, 2, 5, 1, 1000)
    assert (s.alpha, s.beta, s.seed) == (0.5, 0.5, 0)
    assert s.step_seconds == 0.5 and s.window_radius == 10
    a, d = load_scenario("paper-a"), load_scenario("paper-d")
    for p in (a, d):
        assert (p.n_agents, p.n_goals, p.d_com, p.speed, p.t_gather, p.t_tx, p.t_mission) == (
            20, 100, 10, 2, 5, 1, 1000,
        )  # fmt: skip
    assert a.grid.shape == (220, 300) and d.grid.shape == (250, 350)


def test_frozen_and_keyword_only():
    s = Scenario(**TINY)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.n_agents = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        Scenario("tiny", (2, 2))  # type: ignore[misc]


def test_derived_properties():
    s = load_scenario("tiny", dt=0.25, obs_radius=3, d_com=4.5)
    assert s.step_seconds == 0.25 and s.window_radius == 3
    assert load_scenario("tiny", d_com=4.5).window_radius == 5
    mask, dropped = s.mission
    assert mask.sum() == s.grid.free_cells and dropped == 0
    assert not mask.flags.writeable


def test_replace_validates_and_rejects_unknown_fields():
    s = load_scenario("tiny")
    t = s.replace(n_agents=8, oc=[3, 3])
    assert t.n_agents == 8 and t.oc == (3, 3) and s.n_agents == 4
    with pytest.raises(ScenarioError, match="'n_agents' = 0"):
        s.replace(n_agents=0)
    with pytest.raises(ScenarioError, match=r"unknown scenario field\(s\) \['agents'\]"):
        s.replace(agents=3)


def test_to_dict_round_trip():
    s = load_scenario("small-rooms")
    d = s.to_dict()
    assert "source" not in d and d["oc"] == list(s.oc)
    assert Scenario(**d) == s


def test_downsample_coarsens_the_map():
    s = load_scenario("paper-a", downsample=2, oc=(55, 5))
    assert s.grid.shape == (110, 150)


# Each case: overrides, and pieces the message must contain (field, value, allowed range).
BAD = [
    ({"n_agents": 0}, ["'n_agents'", "= 0", "an integer >= 1"]),
    ({"n_agents": 2.5}, ["'n_agents'", "2.5", "an integer >= 1"]),
    ({"n_agents": True}, ["'n_agents'", "True", "an integer"]),
    ({"n_goals": -1}, ["'n_goals'", "-1", "an integer >= 1"]),
    ({"n_collectors": 4}, ["'n_collectors'", "= 4", "[0, 3]"]),
    ({"n_agents": 1, "n_collectors": 1}, ["'n_collectors'", "= 1", "[0, 0]"]),
    ({"d_com": 0}, ["'d_com'", "= 0", "> 0.0"]),
    ({"speed": -2.0}, ["'speed'", "-2.0", "> 0.0"]),
    ({"speed": float("nan")}, ["'speed'", "nan", "finite"]),
    ({"t_gather": -1}, ["'t_gather'", "-1", ">= 0.0"]),
    ({"t_tx": "1"}, ["'t_tx'", "'1'", "a finite number"]),
    ({"t_mission": 0}, ["'t_mission'", "= 0", "> 0.0"]),
    ({"dt": 0.0}, ["'dt'", "0.0", "> 0.0"]),
    ({"alpha": 1.5, "beta": -0.5}, ["'alpha'", "1.5", "in [0.0, 1.0]"]),
    ({"alpha": 0.3}, ["'alpha' = 0.3", "'beta' = 0.5", "alpha + beta = 1"]),
    ({"seed": -1}, ["'seed'", "-1", "an integer >= 0"]),
    ({"t_ref": 0}, ["'t_ref'", "= 0", "> 0.0"]),
    ({"obs_radius": 0}, ["'obs_radius'", "= 0", "None or an integer in [1, 64]"]),
    ({"k_requests": 65}, ["'k_requests'", "65", "[0, 64]"]),
    ({"tx_mode": "stream"}, ["'tx_mode'", "'stream'", "'package'", "'batch'"]),
    ({"downsample": 0}, ["'downsample'", "= 0", "[1, 64]"]),
    ({"oc": (2,)}, ["'oc'", "(2,)", "(row, col) pair"]),
    ({"oc": (2.5, 2)}, ["'oc'", "2.5", "(row, col) pair of integers"]),
    ({"oc": 7}, ["'oc'", "7", "(row, col)"]),
    ({"oc": (0, 0)}, ["'oc'", "(0, 0)", "a free cell", "obstacle"]),
    ({"oc": (24, 2)}, ["'oc'", "(24, 2)", "inside the 24x32 map"]),
    ({"map": ""}, ["'map'", "''", "a path to a map file"]),
    ({"map": "no-such-map"}, ["'map'", "'no-such-map'", "not found"]),
    ({"name": ""}, ["'name'", "non-empty string"]),
    # Checks that combine fields or read the map (tiny: speed 2 cells/s, 606 mission cells).
    ({"dt": 10.0}, ["'dt' = 10.0", "at most 1/speed = 0.5 s", "one cell per step"]),
    ({"dt": 0.6}, ["'dt' = 0.6", "at most 1/speed = 0.5 s"]),
    ({"speed": 4.0, "dt": 0.5}, ["'dt' = 0.5", "at most 1/speed = 0.25 s", "4 cells/s"]),
    ({"n_goals": 607}, ["'n_goals' = 607", "at most the 606 cells of the mission space"]),
    ({"n_agents": 607}, ["'n_agents' = 607", "at most the 606 cells", "N_c = 0"]),
]


@pytest.mark.parametrize(("overrides", "pieces"), BAD)
def test_bad_values_name_field_value_and_range(overrides, pieces):
    with pytest.raises(ScenarioError) as info:
        load_scenario("tiny", **overrides)
    for piece in pieces:
        assert piece in str(info.value), (piece, str(info.value))


def test_oc_in_a_one_cell_region_is_rejected(tmp_path):
    m = tmp_path / "island.map"
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n..@@@\n..@.@\n..@@@\n")
    with pytest.raises(ScenarioError, match="at least 2 cells"):
        Scenario(map=str(m), oc=(1, 3), n_agents=1, n_goals=1)
    assert Scenario(map=str(m), oc=(1, 1), n_agents=2, n_goals=6).mission[0].sum() == 6


def test_limits_at_the_boundary_are_accepted(tmp_path):
    m = tmp_path / "island.map"
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n..@@@\n..@.@\n..@@@\n")
    s = Scenario(map=str(m), oc=(1, 1), n_agents=6, n_goals=6, speed=2.0, dt=0.5)
    assert (s.n_agents, s.n_goals, s.step_seconds) == (6, 6, 0.5)
    # The defaults (20 agents, 100 goals) do not fit the 6 cells: the goals are named first.
    with pytest.raises(ScenarioError, match=r"'n_goals' = 100: expected at most the 6 cells"):
        Scenario(map=str(m), oc=(1, 1))
    with pytest.raises(ScenarioError, match=r"'n_agents' = 7: expected at most the 6 cells"):
        Scenario(map=str(m), oc=(1, 1), n_agents=7, n_goals=1)
    # Only the mission space counts: the free cells cut off from the OC hold no request.
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n")
    with pytest.raises(ScenarioError, match=r"'n_goals' = 7: expected at most the 6 cells"):
        Scenario(map=str(m), oc=(1, 1), n_agents=1, n_goals=7)


def test_a_map_file_that_cannot_be_read_names_the_field(tmp_path):
    m = tmp_path / "broken.map"
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n..@@@\n")
    with pytest.raises(ScenarioError, match=r"scenario field 'map' = '.*broken\.map': .*broken"):
        Scenario(map=str(m), oc=(0, 0), n_agents=1, n_goals=1)


def test_a_scenario_the_env_refuses_fails_when_built():
    import gatherzoo

    with pytest.raises(ScenarioError, match="'dt' = 10"):
        gatherzoo.parallel_env("tiny", dt=10.0)
    with pytest.raises(ScenarioError, match="'n_goals' = 1000"):
        load_scenario("tiny").replace(n_goals=1000)


def test_unknown_fields_in_overrides_and_files(tmp_path):
    with pytest.raises(ScenarioError, match=r"unknown scenario field\(s\) \['n_robots'\]"):
        load_scenario("tiny", n_robots=3)
    p = tmp_path / "bad.toml"
    p.write_text('map = "tiny"\noc = [2, 2]\nwidth = 3\n')
    with pytest.raises(ScenarioError, match=r"\['width'\]"):
        load_scenario(p)
    p.write_text('map = "tiny"\noc = [2, 2]\nsource = "x"\n')
    with pytest.raises(ScenarioError, match=r"\['source'\]"):
        load_scenario(p)


def test_bad_files_and_names(tmp_path):
    with pytest.raises(ScenarioError, match=r"scenario 'nope' not found.*tiny"):
        load_scenario("nope")
    p = tmp_path / "broken.toml"
    p.write_text("map = \n")
    with pytest.raises(ScenarioError, match=r"broken\.toml': invalid TOML"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match=r"scenario file '.*missing\.toml' not found"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match=r"scenario file 'nowhere\.toml' not found \(looked"):
        load_scenario("nowhere.toml")
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(ScenarioError, match=r"folder\.toml' is not a file"):
        load_scenario(tmp_path / "folder.toml")


def test_map_path_relative_to_the_toml_file(tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "mine.map").write_text(
        "type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n"
    )
    p = tmp_path / "mine.toml"
    p.write_text('map = "maps/mine.map"\noc = [0, 0]\nn_agents = 2\n')
    s = load_scenario(p, n_goals=3)
    assert s.name == "mine" and s.grid.shape == (3, 4) and s.n_goals == 3
    assert s.map_path == (tmp_path / "maps" / "mine.map").resolve()


def test_map_by_name_path_or_path_object():
    a = Scenario(map="tiny", oc=(2, 2))
    b = Scenario(map=str(MAPS_DIR / "tiny.map"), oc=(2, 2))
    c = Scenario(map=Path(MAPS_DIR / "tiny.map"), oc=(2, 2))  # type: ignore[arg-type]
    assert a.grid == b.grid == c.grid and c.map == str(MAPS_DIR / "tiny.map")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("n_agents=12", ("n_agents", 12)),
        ("oc=120,80", ("oc", (120, 80))),
        ("map=path/to/file.map", ("map", "path/to/file.map")),
        ("d_com = 7.5", ("d_com", 7.5)),
        ("n_collectors=none", ("n_collectors", None)),
        ("dt=None", ("dt", None)),
        ("name=my run", ("name", "my run")),
    ],
)
def test_parse_override(text, expected):
    assert parse_override(text) == expected


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("n_agents", "expected FIELD=VALUE"),
        ("agents=3", r"unknown scenario field\(s\) \['agents'\]"),
        ("n_agents=many", "n_agents='many'.*integer"),
        ("speed=fast", "speed='fast'.*number"),
        ("oc=1;2", "oc='1;2'.*ROW,COL"),
        ("n_agents=none", "n_agents='none'.*integer"),
    ],
)
def test_parse_override_errors(text, match):
    with pytest.raises(ScenarioError, match=match):
        parse_override(text)


def test_overrides_from_the_command_line_form():
    s = load_scenario("tiny", **dict(parse_override(t) for t in ["n_agents=6", "oc=3,4"]))
    assert s.n_agents == 6 and s.oc == (3, 4)


def test_tx_mode_defaults_to_package_and_the_paper_scenarios_use_batch():
    from gatherzoo.scenario.config import transmission_time

    assert load_scenario("tiny").tx_mode == "package"
    assert load_scenario("paper-a").tx_mode == load_scenario("paper-d").tx_mode == "batch"
    assert load_scenario("tiny", tx_mode="batch").tx_mode == "batch"
    assert transmission_time(4, 1.5, "package") == 6.0
    assert transmission_time(4, 1.5, "batch") == 1.5 and transmission_time(0, 1.5, "batch") == 0
