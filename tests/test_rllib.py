"""RLlib: role mapping, policy directories under the trust rule, training, evaluation, Tune.

The fast tests need no Ray runtime (the mapping, the manifest). The slow ones start a local
2-CPU Ray: one iteration of ``train/rllib_ppo.py`` on ``tiny`` (short missions), a resumed
second one, the checkpoint's round trip through ``gatherzoo evaluate --policy rllib:DIR``, and
a one-trial Tune sweep. Budgets are a few hundred env steps: they check the plumbing, not
learning.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

import gatherzoo
from gatherzoo.commands import cli
from gatherzoo.learning.rllib import (
    COLLECTOR_POLICY,
    SHARED_POLICY,
    WORKER_POLICY,
    agent_roles,
    policy_map,
    ppo_config,
)
from gatherzoo.learning.rllib_policy import MANIFEST, check_manifest, load_policy, write_manifest
from gatherzoo.policies import is_saved_policy, make_policy, run_episode
from gatherzoo.policies.cards import UntrustedPolicyError, write_card
from gatherzoo.scenario.config import load_scenario
from gatherzoo.scenario.roles import Role

ROOT = Path(__file__).resolve().parents[1]
SHORT = ["--scenario", "tiny", "--set", "t_mission=40"]
SMALL = ["--train-batch", "200", "--minibatch", "100", "--epochs", "1", "--num-cpus", "2"]


def script(name: str):
    spec = importlib.util.spec_from_file_location(f"train_{name}", ROOT / "train" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve string annotations through it
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


# ------------------------------------------------------------------------------ mapping
def test_role_mapping_gives_workers_and_collectors_their_own_policies():
    mapping = policy_map("tiny")  # n_collectors = 1: the last agent
    assert mapping == {
        "agent_0": WORKER_POLICY,
        "agent_1": WORKER_POLICY,
        "agent_2": WORKER_POLICY,
        "agent_3": COLLECTOR_POLICY,
    }
    env = gatherzoo.parallel_env("tiny")
    env.reset(seed=3)  # the env's default roles are the ones the mapping assumes
    assert [Role(int(r)) for r in env.world.role] == list(agent_roles("tiny").values())
    two = policy_map(load_scenario("small-rooms", n_collectors=2))
    assert [p for p in two.values()].count(COLLECTOR_POLICY) == 2
    assert two["agent_4"] == two["agent_5"] == COLLECTOR_POLICY
    assert set(policy_map("tiny", "shared").values()) == {SHARED_POLICY}
    with pytest.raises(ValueError, match="policies 'both'"):
        policy_map("tiny", "both")  # type: ignore[arg-type]


def test_ppo_config_has_one_module_per_role_and_maps_agents_by_role():
    config = ppo_config("gatherzoo-test-roles", policies="roles", scenario="tiny")
    assert set(config.policies) == {WORKER_POLICY, COLLECTOR_POLICY}
    specs = config.rl_module_spec.rl_module_specs
    assert set(specs) == {WORKER_POLICY, COLLECTOR_POLICY}
    fn = config.policy_mapping_fn
    assert [fn(f"agent_{i}", None) for i in range(4)] == ["worker"] * 3 + ["collector"]
    no_collectors = ppo_config(
        "gatherzoo-test-w", policies="roles", scenario="tiny", n_collectors=0
    )
    assert set(no_collectors.policies) == {WORKER_POLICY}
    shared = ppo_config("gatherzoo-test-shared", scenario="tiny")
    assert set(shared.policies) == {SHARED_POLICY}


# ----------------------------------------------------------------------------- manifest
def test_manifest_refuses_a_changed_added_or_missing_file_and_a_wrong_card(tmp_path):
    d = tmp_path / "pol"
    (d / "worker").mkdir(parents=True)
    (d / "worker" / "module_state.pkl").write_bytes(b"weights")
    (d / "gatherzoo.json").write_text("{}")
    digest = write_manifest(d)
    assert check_manifest(d) == digest
    (d / "worker" / "module_state.pkl").write_bytes(b"weightz")
    with pytest.raises(UntrustedPolicyError, match=r"changed \['worker/module_state.pkl'\]"):
        check_manifest(d)
    (d / "worker" / "module_state.pkl").write_bytes(b"weights")
    (d / "worker" / "evil.pkl").write_bytes(b"x")
    with pytest.raises(UntrustedPolicyError, match=r"added \['worker/evil.pkl'\]"):
        check_manifest(d)
    (d / "worker" / "evil.pkl").unlink()
    write_card(tmp_path / "pol.md", {"sha256": "0" * 64}, "a card")
    with pytest.raises(UntrustedPolicyError, match="model card"):
        check_manifest(d)
    write_card(tmp_path / "pol.md", {"sha256": digest}, "a card")
    assert check_manifest(d) == digest
    (d / MANIFEST).unlink()
    with pytest.raises(UntrustedPolicyError, match=r"no MANIFEST\.sha256"):
        load_policy(f"rllib:{d}")  # refused before any pickle is read


def test_saved_policy_names():
    assert is_saved_policy("rllib:runs/x") and is_saved_policy("policies/a.zip")
    assert not is_saved_policy("greedy")
    with pytest.raises(FileNotFoundError, match="no such directory"):
        make_policy("rllib:/nonexistent/policy")


# ------------------------------------------------------------------------------ training
@pytest.mark.slow
def test_one_iteration_resume_and_a_round_trip_through_evaluate(tmp_path, capsys, monkeypatch):
    rllib_ppo = script("rllib_ppo")
    out = tmp_path / "run"
    rllib_ppo.main([*SHORT, *SMALL, "--iterations", "1", "--env-runners", "1", "--out", str(out)])
    with (out / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["iteration"]) for r in rows] == [1]
    assert int(rows[0]["env_steps"]) >= 200 and int(rows[0]["agent_steps"]) >= 800
    assert float(rows[0]["agent_steps_per_s"]) > 0
    policy = out / "policy"
    assert sorted(p.name for p in policy.iterdir() if p.is_dir()) == ["collector", "worker"]
    settings = json.loads((policy / "gatherzoo.json").read_text())
    assert settings["policies"]["agent_3"] == "collector" and settings["action_mode"] == "macro"

    # Resume: the same command with more iterations continues from the checkpoint.
    rllib_ppo.main([*SHORT, *SMALL, "--iterations", "2", "--env-runners", "0", "--out", str(out)])
    assert "resumed from" in capsys.readouterr().out
    with (out / "progress.csv").open() as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [1, 2]
    assert json.loads((out / "run.json").read_text())["iterations"] == 2

    # The checkpoint through `gatherzoo evaluate --policy rllib:DIR`, and the same episodes
    # through make_policy and run_episode: same seeds, same reward, same summary.
    ev = tmp_path / "eval"
    argv = ["evaluate", *SHORT, "--policy", f"rllib:{out}", "--episodes", "2"]
    assert cli.main([*argv, "--processes", "1", "--out", str(ev), "--json"]) == 0
    with (ev / "episodes.csv").open() as f:
        episodes = list(csv.DictReader(f))
    monkeypatch.chdir(tmp_path)
    pol = make_policy("rllib:run")  # a relative path, as policies/NAME
    env = gatherzoo.parallel_env("tiny", t_mission=40.0)
    for row in episodes:
        s = run_episode(env, pol, seed=int(row["seed"]))
        assert s["deliveries"] == int(row["deliveries"])
        assert s["return"] == pytest.approx(float(row["return"]))
        assert s["masked_actions_total"] == 0
    summary = json.loads((ev / "summary.json").read_text())
    assert summary["episodes"] == 2

    # The trust rule: a changed weight file is refused, unless --trust.
    state = next(policy.glob("worker/**/*.pt"), None) or next(policy.glob("worker/*.pkl"))
    state.write_bytes(state.read_bytes() + b"\0")
    capsys.readouterr()
    assert cli.main([*argv, "--processes", "1", "--out", str(ev)]) == 2  # one line, no trace
    err = capsys.readouterr().err.strip()
    assert "does not match" in err and "\n" not in err and err.startswith("gatherzoo evaluate")
    with pytest.raises(UntrustedPolicyError):
        make_policy(f"rllib:{out}")
    assert make_policy(f"rllib:{policy}", trust=True).settings.action_mode == "macro"


@pytest.mark.slow
def test_tune_one_trial_writes_the_table_and_the_best_policy(tmp_path):
    tune = script("tune")
    out = tmp_path / "sweep"
    grid = ["--seeds", "1", "--lr", "3e-4", "--entropy", "0.01"]
    tune.main([*SHORT, *SMALL, *grid, "--iterations", "1", "--out", str(out)])
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["seed"] == "1"
    assert np.isfinite(float(rows[0]["return"]))
    table = (out / "results.md").read_text()
    assert table.startswith("| trial |") and "lr" in table
    best = make_policy(f"rllib:{out / 'best'}")
    summary = run_episode(gatherzoo.parallel_env("tiny", t_mission=20.0), best, seed=5)
    assert summary["masked_actions_total"] == 0


@pytest.mark.slow
def test_bench_rllib_quick_reports_both_runner_counts(capsys):
    assert cli.main(["bench", "rllib", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [c["env_runners"] for c in out["cases"]] == [1, 2]
    assert all(
        c["agent_steps_per_s_sampling"] > 0 and c["learner_update_s"] > 0 for c in out["cases"]
    )
    assert out["ratio_2_over_1_runners"]["primitive"] > 0


COMMITTED = sorted(p.parent for p in (ROOT / "policies").glob("*/gatherzoo.json"))


@pytest.mark.parametrize("path", COMMITTED, ids=[p.name for p in COMMITTED])
def test_committed_policies_pass_their_card_and_act_within_the_mask(path):
    policy = make_policy(f"rllib:{path}")  # manifest and card checked, no trust
    scenario = policy.settings.scenario
    summary = run_episode(gatherzoo.parallel_env(scenario), policy, seed=7, max_steps=60)
    assert summary["masked_actions_total"] == 0 and summary["steps"] == 60
