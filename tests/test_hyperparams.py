"""Hyperparameters per scenario and mode from train/hyperparams/*.yml: the order of the
sections, flags winning, unknown keys and bad values refused, and every committed file read."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from gatherzoo.learning.hyperparams import (
    add_hyperparams_flag,
    parse_with_hyperparams,
    read_hyperparams,
    scenario_key,
)

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted((ROOT / "train" / "hyperparams").glob("*.yml"))

TEXT = """
default: {lr: 1.0e-3, n: 16, fast: false}
tiny: {n: 8}
tiny-macro: {lr: 5.0e-4}
paper-a-primitive: {n: 2}
"""


def parser_for(path: Path) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser()
    p.add_argument("--scenario", default="tiny")
    p.add_argument("--action-mode", choices=("macro", "primitive"), default="macro")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--n", type=int, default=1)
    p.add_argument("--fast", action=argparse.BooleanOptionalAction, default=True)
    p.add_argument("--kind", choices=("a", "b"), default="a")
    add_hyperparams_flag(p, path)
    return p


NAMES = ("lr", "n", "fast", "kind")


@pytest.fixture
def hp_file(tmp_path: Path) -> Path:
    path = tmp_path / "hp.yml"
    path.write_text(TEXT)
    return path


def test_sections_apply_default_then_scenario_then_scenario_mode(hp_file):
    hp = read_hyperparams(hp_file, "tiny", "macro", NAMES)
    assert hp.sections == ["default", "tiny", "tiny-macro"]
    assert hp.values == {"lr": 5.0e-4, "n": 8, "fast": False}
    # another mode of the same scenario skips tiny-macro; a scenario without a section: default
    assert read_hyperparams(hp_file, "tiny", "primitive", NAMES).values["lr"] == 1.0e-3
    other = read_hyperparams(hp_file, "small-rooms", "macro", NAMES)
    assert other.sections == ["default"] and other.values["n"] == 16


def test_a_toml_path_is_named_by_its_stem():
    assert scenario_key("train/scenarios/unseen-1r5.toml") == "unseen-1r5"
    assert scenario_key("paper-a") == "paper-a"


def test_flags_win_over_the_file_and_the_record_holds_what_ran(hp_file):
    p = parser_for(hp_file)
    ns, hp = parse_with_hyperparams(p, ["--n", "3"], NAMES)
    assert (ns.n, ns.lr, ns.fast) == (3, 5.0e-4, False)
    rec = hp.record(ns, NAMES, root=hp_file.parent)
    assert rec == {
        "file": "hp.yml",
        "sections": ["default", "tiny", "tiny-macro"],
        "values": {"lr": 5.0e-4, "n": 3, "fast": False, "kind": "a"},
    }
    # --hyperparams '' reads none: the parser's own defaults
    ns, hp = parse_with_hyperparams(p, ["--hyperparams", ""], NAMES)
    assert (ns.n, ns.lr, hp.sections) == (1, 3e-4, [])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("default: {learning_rate: 1.0}", "key 'learning_rate': expected one of"),
        ("default: {n: many}", "n 'many': expected int"),
        ("default: {fast: 3}", "fast 3: expected"),
        ("default: {kind: c}", "kind 'c': expected one of ['a', 'b']"),
        ("default: [1, 2]", "section 'default' is not a mapping"),
        ("- 1", "expected a mapping of sections"),
    ],
)
def test_a_bad_file_is_a_usage_error_naming_the_key(tmp_path, capsys, text, message):
    path = tmp_path / "bad.yml"
    path.write_text(text)
    with pytest.raises(SystemExit) as stop:
        parse_with_hyperparams(parser_for(path), [], NAMES)
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_a_missing_file_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit):
        parse_with_hyperparams(parser_for(tmp_path / "none.yml"), [], NAMES)
    assert "no such file" in capsys.readouterr().err


def test_the_committed_files_exist_one_per_training_script():
    assert {p.stem for p in FILES} == {"ppo", "bc", "rllib_ppo"}
