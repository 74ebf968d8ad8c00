"""Every expected failure of a command: exit 2 and one line on stderr, never a traceback.

Each case is built in a temporary folder (a copy of a committed policy, a scenario file, a
map) and driven through ``gatherzoo.commands.cli.main`` exactly as typed on a command line.
The line must say what was wrong (``what``) and name the thing at fault. One case runs in a
subprocess too, so that the exit status and the stderr the user sees are checked whole.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from gatherzoo.commands import cli

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "policies"
MACRO = "ppo-macro-tiny"  # an SB3 zip with its card, trained on tiny
PRIMITIVE = "bc-tiny"  # a primitive-action SB3 zip trained on tiny (884 observations)
RLLIB = "rllib-ppo-macro-tiny"  # an RLlib policy directory for tiny's 4 agents


def _copy_policy(tmp: Path, name: str = MACRO, card: bool = True) -> Path:
    zip_path = tmp / f"{name}.zip"
    shutil.copy(POLICIES / f"{name}.zip", zip_path)
    if card:
        shutil.copy(POLICIES / f"{name}.md", tmp / f"{name}.md")
    return zip_path


def _truncated(tmp: Path) -> list[str]:
    z = _copy_policy(tmp)
    z.write_bytes(z.read_bytes()[:10_000])
    return ["--policy", str(z)]


def _truncated_trusted(tmp: Path) -> list[str]:
    return [*_truncated(tmp), "--trust"]


def _tampered(tmp: Path) -> bytes:
    z = _copy_policy(tmp)
    data = bytearray(z.read_bytes())
    data[5000:5002] = bytes(255 - b for b in data[5000:5002])  # inside the first member
    z.write_bytes(bytes(data))
    return bytes(data)


def _tampered_untrusted(tmp: Path) -> list[str]:
    _tampered(tmp)
    return ["--policy", str(tmp / f"{MACRO}.zip")]


def _tampered_trusted(tmp: Path) -> list[str]:
    _tampered(tmp)
    return ["--policy", str(tmp / f"{MACRO}.zip"), "--trust"]


def _no_card(tmp: Path) -> list[str]:
    return ["--policy", str(_copy_policy(tmp, card=False))]


def _card_without_sha(tmp: Path) -> list[str]:
    z = _copy_policy(tmp)
    (tmp / f"{MACRO}.md").write_text("---\nlicense: mit\n---\nno hash\n", encoding="utf-8")
    return ["--policy", str(z)]


def _card_wrong_sha(tmp: Path) -> list[str]:
    z = _copy_policy(tmp)
    (tmp / f"{MACRO}.md").write_text(f"---\nsha256: '{'0' * 64}'\n---\n", encoding="utf-8")
    return ["--policy", str(z)]


def _card_broken_yaml(tmp: Path) -> list[str]:
    z = _copy_policy(tmp)
    (tmp / f"{MACRO}.md").write_text("---\nsha256: [unclosed\n---\nbody\n", encoding="utf-8")
    return ["--policy", str(z)]


def _rllib_tampered(tmp: Path) -> list[str]:
    d = tmp / RLLIB
    shutil.copytree(POLICIES / RLLIB, d)
    shutil.copy(POLICIES / f"{RLLIB}.md", tmp / f"{RLLIB}.md")
    state = sorted(d.glob("worker/*.pkl"))[0]
    state.write_bytes(state.read_bytes() + b"\0")
    return ["--policy", f"rllib:{d}"]


def _rllib_no_manifest(tmp: Path) -> list[str]:
    d = tmp / RLLIB
    shutil.copytree(POLICIES / RLLIB, d)
    (d / "MANIFEST.sha256").unlink()
    return ["--policy", f"rllib:{d}"]


def _scenario(tmp: Path, text: str | bytes) -> list[str]:
    p = tmp / "s.toml"
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return ["--scenario", str(p), "--policy", "greedy"]


def _folder_in_scenario(tmp: Path) -> list[str]:
    (tmp / "floor").mkdir()
    return _scenario(tmp, 'map = "floor"\noc = [1, 1]\n')


def _all_obstacles(tmp: Path) -> Path:
    p = tmp / "wall.map"
    p.write_text("type octile\nheight 4\nwidth 4\nmap\n" + "@@@@\n" * 4, encoding="utf-8")
    return p


Case = tuple[str, Callable[[Path], list[str]], tuple[str, ...]]
#: (id, the arguments after ``evaluate --episodes 1 --out DIR`` given a temporary folder,
#: pieces the one line must hold: what was wrong, the thing named, the way out).
EVALUATE_CASES: list[Case] = [
    ("truncated", _truncated, ("sha256", "does not match", "--trust")),
    ("truncated-trusted", _truncated_trusted, ("not a readable zip archive", "copying again")),
    ("tampered", _tampered_untrusted, ("sha256", "does not match", "--trust")),
    ("tampered-trusted", _tampered_trusted, ("member 'data' is damaged", "copy or download")),
    ("no-card", _no_card, ("no model card", "--trust")),
    ("card-without-sha256", _card_without_sha, ("no 'sha256'", "--trust")),
    ("card-wrong-sha256", _card_wrong_sha, ("does not match", "0" * 64)),
    ("card-broken-yaml", _card_broken_yaml, ("invalid YAML front matter at line 2", "fix")),
    ("rllib-tampered", _rllib_tampered, ("does not match MANIFEST.sha256", "--trust")),
    ("rllib-no-manifest", _rllib_no_manifest, ("no MANIFEST.sha256", "--trust")),
    (
        "primitive-misfit",
        lambda tmp: ["--scenario", "paper-a", "--policy", str(POLICIES / f"{PRIMITIVE}.zip")],
        ("observation size 2244: expected 884", "'tiny'", "k_requests"),
    ),
    (
        "rllib-team-misfit",
        lambda tmp: ["--scenario", "small-rooms", "--policy", f"rllib:{POLICIES / RLLIB}"],
        ("n_agents 6: expected 4", "--set n_agents=4"),
    ),
    ("empty-scenario", lambda t: _scenario(t, ""), ("no 'map' and no 'oc' field", "oc = [")),
    ("no-map", lambda t: _scenario(t, "oc = [2, 2]\n"), ("no 'map' field", "s.toml")),
    ("no-oc", lambda t: _scenario(t, 'map = "tiny"\n'), ("no 'oc' field", "s.toml")),
    (
        "binary-scenario",
        lambda t: _scenario(t, b"\x7fELF\x02\x01\x01\x00\xd0\xff\xfe"),
        ("s.toml", "not UTF-8 text", "TOML"),
    ),
    ("bad-toml", lambda t: _scenario(t, "map = \n"), ("s.toml", "invalid TOML")),
    (
        "folder-as-map",
        lambda t: ["--scenario", "tiny", "--policy", "greedy", "--set", f"map={t}"],
        ("is a folder", "expected a map file", "(an override)"),
    ),
    ("folder-in-scenario", _folder_in_scenario, ("is a folder", "expected a map file")),
    (
        "override-map-not-found",
        lambda t: ["--scenario", "tiny", "--policy", "greedy", "--set", "map=no-such-map"],
        ("'no-such-map' (an override)", "not found"),
    ),
    (
        "all-obstacle-map",
        lambda t: [
            *("--scenario", "tiny", "--policy", "greedy"),
            *("--set", f"map={_all_obstacles(t)}"),
        ],
        ("wall.map", "every cell of", "is an obstacle", "expected a map with free cells"),
    ),
]


def _one_error_line(capsys: pytest.CaptureFixture[str], command: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"gatherzoo {command}: error: "), lines[0]
    return lines[0]


@pytest.mark.parametrize(
    ("make", "pieces"), [c[1:] for c in EVALUATE_CASES], ids=[c[0] for c in EVALUATE_CASES]
)
def test_evaluate_fails_in_one_line_with_exit_2(tmp_path, capsys, make, pieces):
    out = tmp_path / "out"
    argv = ["evaluate", "--episodes", "1", "--processes", "1", "--out", str(out), *make(tmp_path)]
    if "--scenario" not in argv:
        argv += ["--scenario", "tiny"]
    assert cli.main(argv) == 2
    line = _one_error_line(capsys, "evaluate")
    for piece in pieces:
        assert piece in line, (piece, line)
    assert not out.exists()  # refused before any work


def test_record_refuses_a_misfit_before_the_episode(tmp_path, capsys):
    policy = str(POLICIES / f"{PRIMITIVE}.zip")
    argv = ["record", "--scenario", "paper-a", "--policy", policy, "--out", str(tmp_path / "a.gif")]
    assert cli.main(argv) == 2
    assert "observation size 2244: expected 884" in _one_error_line(capsys, "record")
    assert not (tmp_path / "a.gif").exists()


def test_map_info_names_an_all_obstacle_file(tmp_path, capsys):
    wall = _all_obstacles(tmp_path)
    assert cli.main(["map", "info", str(wall)]) == 2
    line = _one_error_line(capsys, "map")
    assert str(wall) in line and "every cell is an obstacle" in line


def test_map_info_says_a_folder_is_a_folder(tmp_path, capsys):
    (tmp_path / "floor.yaml").write_text("image: floor.pgm\n", encoding="utf-8")
    assert cli.main(["map", "info", str(tmp_path)]) == 2
    line = _one_error_line(capsys, "map")
    assert "is a folder" in line and "floor.yaml" in line and "not found" not in line


def test_an_override_map_is_found_from_the_working_folder(tmp_path, monkeypatch):
    """``--set map=FILE`` is a path as typed, not one relative to the scenario file."""
    beside, here = tmp_path / "beside", tmp_path / "here"
    for folder, rows in ((beside, 2), (here, 3)):
        folder.mkdir()
        (folder / "room.txt").write_text("......\n" * rows, encoding="utf-8")
    (beside / "s.toml").write_text('map = "room.txt"\noc = [1, 1]\nn_agents = 2\nn_goals = 2\n')
    monkeypatch.chdir(here)
    from gatherzoo.scenario.config import load_scenario

    assert load_scenario(beside / "s.toml").grid.rows == 2  # the file's own map: beside it
    sc = load_scenario(beside / "s.toml", map="room.txt")  # an override: from here
    assert sc.map_path == here / "room.txt" and sc.grid.rows == 3
    assert load_scenario("tiny", map="paper-a", oc=(40, 40)).map == "paper-a"  # a name stays


def test_a_refusal_seen_from_outside_is_one_line_and_exit_2(tmp_path):
    argv = _no_card(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(Path(cli.__file__).resolve().parents[2]))
    proc = subprocess.run(
        [sys.executable, "-m", "gatherzoo.commands.cli", "evaluate", "--scenario", "tiny",
         "--episodes", "1", "--out", str(tmp_path / "out"), *argv],
        capture_output=True, text=True, env=env, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "no model card" in proc.stderr
