"""Published policies by their bare name from any folder, ``gatherzoo policies``, and the one-line
error naming the extra to install when a learned policy cannot run."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from gatherzoo.commands import cli
from gatherzoo.policies import is_saved_policy, make_policy, published_policies
from gatherzoo.policies.cards import read_card
from gatherzoo.policies.registry import published_policy, saved_path
from gatherzoo.utils import extras
from gatherzoo.utils.extras import MissingExtraError, require

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "policies"


def test_every_committed_card_is_a_published_name():
    cards = {p.stem for p in POLICIES.glob("*.md")} - {"README"}
    assert set(published_policies()) == cards
    assert published_policies()["generalist"] == str(POLICIES / "generalist.zip")
    rllib = POLICIES / "rllib-ppo-macro-tiny"
    assert published_policies()["rllib-ppo-macro-tiny"] == f"rllib:{rllib}"


@pytest.mark.parametrize(
    "name",
    ["greedy", "expert", "generalist.zip", "rllib:generalist", "../policies/generalist",
     "policies/generalist", ".generalist", "nonesuch", "README", "scripted"],
)  # fmt: skip
def test_names_that_are_not_published(name):
    """Registered names, saved spellings, paths, and files without a policy or a card."""
    assert published_policy(name) is None
    assert saved_path(name) == name


def test_a_published_name_is_a_saved_policy():
    assert is_saved_policy("generalist") and not is_saved_policy("greedy")


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """A working folder outside the checkout."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_make_policy_by_name_from_any_folder(elsewhere):
    pytest.importorskip("sb3_contrib")
    import gatherzoo
    from gatherzoo.policies import run_episode

    policy = make_policy("generalist")  # its card's sha256 checked, no trust
    assert policy.name == "generalist" and policy.settings.action_mode == "macro"
    summary = run_episode(gatherzoo.parallel_env("tiny"), policy, seed=3, max_steps=40)
    assert summary["masked_actions_total"] == 0 and summary["steps"] == 40


def test_evaluate_by_name_from_any_folder(elsewhere, capsys):
    pytest.importorskip("sb3_contrib")
    argv = ["evaluate", "--scenario", "tiny", "--set", "t_mission=20", "--policy", "generalist",
            "--episodes", "1", "--processes", "1", "--out", "E", "--json"]  # fmt: skip
    assert cli.main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["policy"] == "generalist" and summary["episodes"] == 1
    assert (elsewhere / "E" / "episodes.csv").is_file()


def test_policies_lists_every_published_policy_from_its_card(elsewhere, capsys):
    assert cli.main(["policies", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert set(rows) == set(published_policies())
    card = read_card(POLICIES / "ppo-macro-smdp-tiny-workers.md")
    row = rows["ppo-macro-smdp-tiny-workers"]
    assert (row["scenario"], row["algorithm"]) == ("tiny", "MaskablePPO")
    assert row["return"] == card["results"]["tiny"]["this policy"]["return"]
    assert row["t_refresh_s"] == card["results"]["tiny"]["this policy"]["t_refresh_s"]
    assert rows["generalist"]["scenario"] == "generated"
    assert cli.main(["policies"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split()[:3] == ["name", "scenario", "algorithm"]
    line = next(ln for ln in table if ln.startswith("generalist "))
    mine = read_card(POLICIES / "generalist.md")["results"]["generated"]["this policy"]
    assert f"{mine['return']:.3f} ± {mine['return_ci95']:.3f}" in line


def test_policies_with_none_published(monkeypatch, tmp_path, capsys):
    from gatherzoo.policies import registry

    monkeypatch.setattr(registry, "project_folder", lambda kind: tmp_path)
    assert cli.main(["policies"]) == 0
    assert "no published policies" in capsys.readouterr().out


# ------------------------------------------------------------------ a missing extra
def block(monkeypatch, *modules: str) -> None:
    """Make ``modules`` fail to import, as when the extra is not installed."""
    for module in modules:
        monkeypatch.setitem(sys.modules, module, None)


def test_require_names_the_extra_and_the_pip_line(monkeypatch):
    require("x", "train")  # installed here: nothing raised
    block(monkeypatch, "sb3_contrib")
    with pytest.raises(MissingExtraError) as err:
        require("policy 'p'", "train")
    assert str(err.value) == (
        "policy 'p' needs the train extra (sb3_contrib is not installed): "
        "pip install 'gatherzoo[train]'"
    )
    assert err.value.name == "sb3_contrib"
    assert isinstance(err.value, ModuleNotFoundError) and isinstance(err.value, ValueError)
    assert extras.missing_module(("ray",)) in (None, "ray")
    with pytest.raises(ValueError, match="extra 'video': expected one of"):
        require("x", "video")  # type: ignore[arg-type]


@pytest.mark.parametrize("module", ["torch", "stable_baselines3", "sb3_contrib"])
def test_a_learned_policy_without_the_train_extra_is_one_line(monkeypatch, elsewhere, module):
    block(monkeypatch, module)
    with pytest.raises(MissingExtraError, match=r"pip install 'gatherzoo\[train\]'$"):
        make_policy("generalist")


def test_evaluate_without_the_train_extra_exits_2_on_one_line(monkeypatch, elsewhere, capsys):
    block(monkeypatch, "torch")
    argv = ["evaluate", "--policy", "generalist", "--episodes", "1", "--out", "E"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err == (
        "gatherzoo evaluate: error: policy 'generalist' needs the train extra (torch is not "
        "installed): pip install 'gatherzoo[train]'\n"
    )
    assert not (elsewhere / "E").exists()


def test_an_rllib_policy_names_both_extras(monkeypatch):
    block(monkeypatch, "ray")
    with pytest.raises(MissingExtraError, match=r"pip install 'gatherzoo\[train,ray\]'"):
        make_policy("rllib-ppo-macro-tiny")
