"""Smoke runs of the commands through ``gatherzoo.commands.cli.main``, and how it reports errors."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from PIL import Image

from gatherzoo.commands import cli
from gatherzoo.grid.maps import MAPS_DIR, load_map, mission_space


def run_json(capsys, argv: list[str]) -> dict:
    assert cli.main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_map_info_json_on_a_project_map(capsys):
    out = run_json(capsys, ["map", "info", str(MAPS_DIR / "small-rooms.map"), "--json"])
    g = load_map(MAPS_DIR / "small-rooms.map")
    assert {"rows", "cols", "free_cells", "mission_cells", "dropped_cells"} <= set(out)
    assert (out["rows"], out["cols"], out["free_cells"]) == (g.rows, g.cols, g.free_cells)
    assert out["mission_cells"] + out["dropped_cells"] == out["free_cells"]
    assert out["oc"] is None and "max_distance" not in out


def test_map_info_with_oc_and_downsample(tmp_path, capsys):
    p = tmp_path / "two.txt"
    p.write_text("....#....\n" * 4)  # two 4x4 rooms split by a wall
    g = load_map(p)
    mask, dropped = mission_space(g.free, (0, 0))
    out = run_json(capsys, ["map", "info", str(p), "--oc", "0,0", "--json"])
    assert (out["rows"], out["cols"]) == (4, 9) and out["oc"] == [0, 0]
    assert out["mission_cells"] == mask.sum() == 16 and out["dropped_cells"] == dropped == 16
    assert out["regions"] == 2 and out["max_distance"] == pytest.approx(np.hypot(3, 3), abs=0.35)
    out = run_json(capsys, ["map", "info", "paper-a", "--downsample", "2", "--json"])
    assert (out["rows"], out["cols"]) == (110, 150)


def test_map_info_human_output(capsys):
    assert cli.main(["map", "info", "tiny", "--oc", "2,2"]) == 0
    text = capsys.readouterr().out
    assert "mission_cells" in text and "24" in text and "max_distance" in text


def test_map_info_cumberland_reports_the_building(shared_maps, manifest, capsys):
    out = run_json(
        capsys, ["map", "info", str(shared_maps / "cumberland.yaml"), "--oc", "300,500", "--json"]
    )
    assert out["mission_cells"] == manifest["cumberland"].largest == 171_703
    assert out["free_cells"] == manifest["cumberland"].free
    assert out["dropped_cells"] == out["free_cells"] - 171_703
    assert out["resolution"] == 0.075


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["map", "info", "tiny", "--oc", "0,0"], "(0, 0) is on an obstacle"),
        (["map", "info", "tiny", "--oc", "99,1"], "(99, 1) is outside the 24x32 grid"),
        (["map", "info", "no-such-map"], "'no-such-map' not found"),
        (["demo", "--set", "n_agents=0"], "'n_agents' = 0"),
    ],
)
def test_errors_exit_2_with_a_message(capsys, argv, message):
    assert cli.main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["map", "info", "tiny", "--oc", "1;2"],
        ["map", "show", "tiny"],
        ["map", "info", "tiny", "--no-such-flag"],
    ],
)
def test_bad_arguments_are_usage_errors(capsys, argv):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2


def test_map_show_writes_a_png(tmp_path, capsys):
    out = tmp_path / "fig" / "tiny.png"
    assert cli.main(["map", "show", "tiny", "--oc", "2,2", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    with Image.open(out) as img:
        assert img.format == "PNG" and img.width > 200 and img.height > 100
    plain = tmp_path / "plain.png"
    assert cli.main(["map", "show", "paper-d", "--downsample", "2", "--out", str(plain)]) == 0
    assert plain.stat().st_size > 1000


def test_demo_writes_its_figure_and_summary(tmp_path, capsys):
    argv = [
        "demo",
        "--scenario",
        "tiny",
        "--out",
        str(tmp_path),
        "--set",
        "n_agents=5",
        "--set",
        "t_mission=40",
        "--processes",
        "1",
    ]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "scenario tiny" in text and "mission space 606" in text
    with Image.open(tmp_path / "map.png") as img:
        assert img.format == "PNG"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_agents"] == 5 and summary["map"]["mission_cells"] == 606
    assert 0 < summary["oc_travel_time_s"]["mean"] < summary["oc_travel_time_s"]["max"]


def test_bench_fmm_quick_json(capsys):
    out = run_json(capsys, ["bench", "fmm", "--quick", "--json"])
    assert out["machine"]["cpus"] >= 1 and out["maps"]
    for row in out["maps"]:
        for key in ("tt_ms", "raw_ms", "part20_ms", "single20_ms", "descend_us", "los_long_ms"):
            assert row[key] > 0, (row["map"], key)
        assert row["mission_cells"] > 0
    assert {r["map"] for r in out["maps"]} >= {"maps/tiny", "rooms-128"}


def test_bench_fmm_quick_table(capsys):
    assert cli.main(["bench", "fmm", "--quick"]) == 0
    text = capsys.readouterr().out
    assert "part/tt" in text and "rooms-128" in text and "targets:" in text


# --------------------------------------------------------------------------- error reporting
def test_a_scenario_check_exits_2_naming_the_field(tmp_path, capsys):
    out = tmp_path / "plan"
    assert cli.main(["plan", "--scenario", "tiny", "--set", "dt=10", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gatherzoo plan: error: scenario field 'dt' = 10.0: expected at most")
    assert not out.exists()
    missing = tmp_path / "missing.toml"
    assert cli.main(["plan", "--scenario", str(missing), "--out", str(out)]) == 2
    assert f"scenario file {str(missing)!r} not found" in capsys.readouterr().err
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nheight 2\nwidth 2\nmap\n..\n")
    assert cli.main(["map", "info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gatherzoo map: error: ") and "bad.map" in err


def _command_module(tmp_path, monkeypatch, name: str, source: str) -> None:
    (tmp_path / f"{name}.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(cli.COMMANDS, "extra", (name, "a command for this test"))
    monkeypatch.delitem(sys.modules, name, raising=False)


def test_a_command_that_fails_to_import_is_reported_not_dropped(tmp_path, monkeypatch, capsys):
    _command_module(tmp_path, monkeypatch, "gz_cmd_broken", "raise RuntimeError('boom')\n")
    assert cli.main(["extra", "--any", "args"]) == 1
    err = capsys.readouterr().err
    assert "gatherzoo extra: error: cannot import gz_cmd_broken: RuntimeError: boom" in err
    assert "Traceback" in err  # a bug in a command: its traceback is shown
    with pytest.raises(SystemExit) as info:
        cli.main(["--help"])
    assert info.value.code == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert "extra a command for this test [unavailable: cannot import gz_cmd_broken]" in help_text
    assert cli.main(["map", "info", "tiny", "--json"]) == 0  # the other commands still work


def test_a_missing_dependency_of_a_command_names_the_package(tmp_path, monkeypatch, capsys):
    _command_module(tmp_path, monkeypatch, "gz_cmd_needs", "import gz_no_such_package\n")
    assert cli.main(["extra"]) == 1
    err = capsys.readouterr().err
    assert (
        "cannot import gz_cmd_needs: ModuleNotFoundError: No module named 'gz_no_such_package'"
        in err
    )
    assert "install the package, or the gatherzoo extra that provides it" in err
    assert "Traceback" not in err


def test_a_command_module_without_its_hooks_is_reported(tmp_path, monkeypatch, capsys):
    _command_module(tmp_path, monkeypatch, "gz_cmd_hookless", "def configure(parser):\n    pass\n")
    assert cli.main(["extra"]) == 1
    assert "AttributeError: module 'gz_cmd_hookless' has no function run()" in (
        capsys.readouterr().err
    )


def test_a_bug_in_a_command_is_not_an_input_error(tmp_path, monkeypatch):
    source = "def configure(parser):\n    pass\n\ndef run(args):\n    raise RuntimeError('bug')\n"
    _command_module(tmp_path, monkeypatch, "gz_cmd_buggy", source)
    with pytest.raises(RuntimeError, match="bug"):
        cli.main(["extra"])
