"""Saved policies: the card's sha256 guards loading; committed policies load and beat random."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

pytest.importorskip("sb3_contrib")

from sb3_contrib import MaskablePPO

from gatherzoo.commands.cli import main as cli_main
from gatherzoo.learning.saved import (
    SETTINGS_MEMBER,
    LearnedPolicy,
    PolicySettings,
    load_policy,
    read_settings,
    save_model,
)
from gatherzoo.learning.training import make_vec_env
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.policies import make_policy, run_episode
from gatherzoo.policies.cards import UntrustedPolicyError, read_card, sha256_of, write_card
from gatherzoo.scenario.generated import load_source, scenario_for

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = sorted((ROOT / "policies").glob("*.zip"))


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    settings = PolicySettings(action_mode="macro", scenario="tiny")
    venv = make_vec_env(DataGatheringEnv("tiny").scenario, settings, n_copies=1, seed=0)
    model = MaskablePPO("MlpPolicy", venv, n_steps=8, batch_size=8, seed=0, device="cpu")
    path = tmp_path_factory.mktemp("pol") / "p.zip"
    save_model(model, path, settings)
    write_card(path.with_suffix(".md"), {"scenario": "tiny", "sha256": sha256_of(path)}, "# p")
    return path


def test_settings_travel_in_the_zip_and_the_card_round_trips(saved):
    assert read_settings(saved) == PolicySettings(action_mode="macro", scenario="tiny")
    with zipfile.ZipFile(saved) as z:
        assert SETTINGS_MEMBER in z.namelist()
    assert read_card(saved.with_suffix(".md"))["sha256"] == sha256_of(saved)


def test_loads_when_the_hash_matches_and_runs_an_episode(saved):
    pol = make_policy(str(saved))
    assert isinstance(pol, LearnedPolicy) and pol.settings.action_mode == "macro"
    s = run_episode(DataGatheringEnv("tiny", t_mission=20.0), pol, seed=3)
    assert s["steps"] == 40


def test_sampled_actions_replay_with_the_seed(saved):
    import torch

    pol = make_policy(str(saved))
    env = DataGatheringEnv("tiny", t_mission=30.0)

    def trajectory(seed: int) -> list:
        cells: list = []
        run_episode(env, pol, seed=seed, on_step=lambda e: cells.append(e.world.pos.tolist()))
        return cells

    before = torch.get_rng_state()
    a = trajectory(7)
    assert torch.equal(torch.get_rng_state(), before)  # the global torch RNG is untouched
    assert trajectory(7) == a
    assert trajectory(8) != a


def test_tampered_file_is_refused(saved, tmp_path):
    bad = tmp_path / "bad.zip"
    bad.write_bytes(saved.read_bytes() + b"\0")
    (tmp_path / "bad.md").write_text(saved.with_suffix(".md").read_text())
    with pytest.raises(UntrustedPolicyError, match="does not match"):
        load_policy(bad)
    assert isinstance(load_policy(bad, trust=True), LearnedPolicy)


def test_missing_card_or_hash_is_refused(saved, tmp_path):
    lone = tmp_path / "lone.zip"
    lone.write_bytes(saved.read_bytes())
    with pytest.raises(UntrustedPolicyError, match="no model card"):
        make_policy(str(lone))
    (tmp_path / "lone.md").write_text("---\nscenario: tiny\n---\n")
    with pytest.raises(UntrustedPolicyError, match="no 'sha256'"):
        make_policy(str(lone))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        make_policy(str(tmp_path / "absent.zip"))


def test_evaluate_command_takes_a_policy_file(saved, tmp_path, capsys):
    rc = cli_main(
        ["evaluate", "--scenario", "tiny", "--set", "t_mission=20", "--policy", str(saved),
         "--episodes", "1", "--processes", "1", "--out", str(tmp_path / "ev"), "--json"]
    )  # fmt: skip
    assert rc == 0 and (tmp_path / "ev" / "episodes.csv").exists()
    assert '"episodes": 1' in capsys.readouterr().out


@pytest.mark.parametrize("path", COMMITTED, ids=[p.stem for p in COMMITTED])
def test_committed_policy_loads_and_beats_random(path):
    pol = make_policy(str(path))
    card = read_card(path.with_suffix(".md"))
    assert card["sha256"] == sha256_of(path)
    assert path.stat().st_size < 5_000_000  # a few MB at most
    # a policy of the generated family plays the map that the seed draws
    env = DataGatheringEnv(scenario_for(load_source(card["scenario"]), 12345))
    mine = run_episode(env, pol, seed=12345)
    rnd = run_episode(env, make_policy("random"), seed=12345)
    assert mine["return"] > rnd["return"]
