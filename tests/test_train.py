"""Smoke runs of the training scripts with tiny budgets, and behaviour cloning's own checks.

No test trains for real: budgets of a few hundred agent-steps check that each script runs,
writes its files, resumes, and that ``ppo.py --init`` takes what ``bc.py`` saved.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

from gatherzoo.learning.saved import load_policy, read_settings
from gatherzoo.scenario.config import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def script(name: str):
    spec = importlib.util.spec_from_file_location(f"train_{name}", ROOT / "train" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve string annotations through it
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def curve(out: Path) -> list[dict]:
    with (out / "curve.csv").open() as f:
        return list(csv.DictReader(f))


PPO_SMALL = ["--n-copies", "1", "--n-steps", "16", "--batch-size", "32", "--n-epochs", "1"]
PPO_EVAL = ["--eval-episodes", "1", "--no-baselines", "--set", "t_mission=30"]


@pytest.mark.parametrize("mode", ["macro", "primitive"])
def test_ppo_smoke_resume(tmp_path, mode):
    ppo = script("ppo")
    out = tmp_path / "run"
    shaping = ["--shaping", "0.05"] if mode == "primitive" else []
    # TensorBoard logs only when asked for (the macro run), into the folder given.
    tb = ["--tensorboard", str(tmp_path / "tb")] if mode == "macro" else []
    args = ["--action-mode", mode, *PPO_SMALL, *PPO_EVAL, *shaping, *tb, "--out", str(out)]
    best = ppo.main([*args, "--total-steps", "64", "--eval-every", "32"])
    assert best.exists() and read_settings(best).action_mode == mode
    for name in ("last.zip", "curve.png", "run.json", "baselines.json"):
        assert (out / name).exists(), name
    logs = list(tmp_path.rglob("events.out.tfevents*"))
    assert (len(logs) > 0) == (mode == "macro")
    assert all(p.is_relative_to(tmp_path / "tb") for p in logs)
    first = curve(out)
    assert float(first[0]["agent_steps"]) == 0 and len(first) >= 2
    run = json.loads((out / "run.json").read_text())
    assert run["env_steps"] >= 64 and run["args"]["action_mode"] == mode
    # Hyperparameters: the file's sections for tiny in this mode, the flags given winning.
    hyper = run["hyperparameters"]
    assert hyper["file"] == "train/hyperparams/ppo.yml" and run["algorithm"] == "MaskablePPO"
    assert hyper["sections"] == ["default", *(["tiny-primitive"] if mode == "primitive" else [])]
    assert hyper["values"]["batch_size"] == 32 and hyper["values"]["n_copies"] == 1  # flags
    assert hyper["values"]["learning_rate"] == 3e-4  # the default section
    # Resume: the step count continues and the curve grows.
    ppo.main([*args, "--total-steps", "128", "--eval-every", "32", "--resume",
              str(out / "last.zip"), "--trust"])  # fmt: skip
    again = curve(out)
    assert len(again) > len(first)
    assert float(again[-1]["agent_steps"]) >= 128
    assert json.loads((out / "run.json").read_text())["env_steps"] >= 128


def test_bc_loss_falls_agreement_and_ppo_init(tmp_path):
    bc = script("bc")
    out = tmp_path / "bc"
    best = bc.main(
        ["--episodes", "4", "--epochs", "6", "--batch-size", "128", "--eval-every", "6",
         "--eval-episodes", "1",
         "--no-baselines", "--set", "t_mission=60", "--out", str(out)]
    )  # fmt: skip
    run = json.loads((out / "run.json").read_text())
    # train/hyperparams/bc.yml's tiny section (episodes 60, epochs 40) under the flags given
    hyper = run["hyperparameters"]
    assert hyper["sections"] == ["default", "tiny"] and run["algorithm"] == "BC"
    assert (hyper["values"]["episodes"], hyper["values"]["epochs"]) == (4, 6)
    assert hyper["values"]["learning_rate"] == 1e-3
    assert not list(tmp_path.rglob("events.out.tfevents*"))  # no --tensorboard, no logs
    losses = [r["loss"] for r in run["bc"]]
    assert losses[-1] < losses[0]
    # Held-out agreement with the expert's actions: measured 0.56 on this budget (seeded); an
    # untrained network sits at the share of its favourite action, 0.33 here.
    assert run["bc"][-1]["heldout_agreement"] > 0.45
    assert read_settings(best).action_mode == "primitive"
    pol = load_policy(best, trust=True)
    assert pol.settings.scenario == load_scenario("tiny").name
    # ppo.py --init fine-tunes the cloned weights.
    ppo = script("ppo")
    init_out = tmp_path / "ft"
    ppo.main(
        ["--action-mode", "primitive", *PPO_SMALL, *PPO_EVAL, "--total-steps", "32",
         "--eval-every", "32", "--init", str(best), "--trust", "--out", str(init_out)]
    )  # fmt: skip
    import torch

    start = load_policy(best, trust=True).model.policy.state_dict()
    tuned = load_policy(init_out / "last.zip", trust=True).model.policy.state_dict()
    key = next(k for k in start if k.endswith("weight"))
    # Started from the cloned weights: close to them after one small update, far from a new net.
    diff = float(torch.abs(start[key] - tuned[key]).mean())
    assert diff < 0.01
    assert np.isfinite(diff)


def test_plain_ppo_treats_masked_moves_as_no_ops_and_names_itself(tmp_path):
    """--algo PPO: SB3's PPO without masks in primitive mode; the file and run name it."""
    ppo = script("ppo")
    out = tmp_path / "ppo"
    best = ppo.main(
        ["--algo", "PPO", "--action-mode", "primitive", *PPO_SMALL, *PPO_EVAL,
         "--total-steps", "32", "--eval-every", "32", "--out", str(out)]
    )  # fmt: skip
    assert read_settings(best).algorithm == "PPO"
    assert json.loads((out / "run.json").read_text())["algorithm"] == "PPO"
    policy = load_policy(best, trust=True)
    assert type(policy.model).__name__ == "PPO"
    import gatherzoo
    from gatherzoo.policies import run_episode

    summary = run_episode(gatherzoo.parallel_env("tiny", t_mission=20.0), policy, seed=1)
    assert summary["masked_actions_total"] == 0  # a masked pick is replaced by stay
    with pytest.raises(ValueError, match="--algo PPO: only with --action-mode primitive"):
        ppo.main(["--algo", "PPO", "--action-mode", "macro", "--out", str(out)])


@pytest.mark.parametrize("name", ["ppo", "bc"])
def test_every_section_of_the_committed_hyperparameters_parses(name):
    """Each section of train/hyperparams/NAME.yml holds arguments of the script, of their type,
    and a run of its scenario and mode reads it."""
    import yaml

    from gatherzoo.learning.training import parse_run_args

    mod = script(name)
    sections = yaml.safe_load(mod.HYPERPARAMS.read_text())
    assert "default" in sections
    modes = ("macro", "primitive")
    for section in sections:
        head, _, tail = section.rpartition("-")
        scenario, mode = (head, tail) if tail in modes else (section, "")
        scenario = "tiny" if section == "default" else scenario
        mode = mode or ("macro" if name == "ppo" else "primitive")
        argv = ["--scenario", scenario] + (["--action-mode", mode] if name == "ppo" else [])
        fixed = None if name == "ppo" else "primitive"
        args, hp = parse_run_args(mod.Args, argv, "", mod.HYPERPARAMS, mod.HYPERPARAMETERS, fixed)
        assert section in hp.sections
        for key in sections[section]:
            assert getattr(args, key) == hp.values[key], (section, key)


def test_help_lists_the_arguments(capsys):
    with pytest.raises(SystemExit):
        script("ppo").main(["--help"])
    text = capsys.readouterr().out
    assert "--action-mode {macro,primitive}" in text and "--init INIT" in text
    assert "--algo {MaskablePPO,PPO}" in text and "--tensorboard TENSORBOARD" in text
    assert "--hyperparams FILE" in text and "off if empty" in " ".join(text.split())


def test_bench_train_quick_prints_every_rate(capsys):
    from gatherzoo.bench.train import main as bench

    out = bench(json_out=True, quick=True)
    assert '"ppo_macro"' in capsys.readouterr().out
    for key in ("env_agent_steps_per_s", "bridge_agent_steps_per_s"):
        assert out[key] > 0
    assert out["ppo_primitive_agent_steps_per_s"] > 0
    for part in ("macro_random", "macro_random_paper_a", "macro_random_fmm", "ppo_macro"):
        # Every decision is one sample, and samples also count mid-macro "continue" steps.
        assert 0 < out[part]["decisions_per_s"] <= out[part]["samples_per_s"]
    for part, procs in (
        ("ppo_macro_batched", 2), ("ppo_macro_batched_1p", 1), ("ppo_macro_batched_paper_a", 2)
    ):  # fmt: skip
        # decision samples only: a rollout drops at most the open ones, one per agent
        b = out[part]
        assert 0 < b["samples_per_s"] <= b["decisions_per_s"] and b["processes"] == procs
    ev = out["eval_episode"]
    assert min(ev["learned_s"], ev["learned_grid_s"], ev["expert_s"]) > 0 and ev["learned_policy"]


@pytest.mark.parametrize("shaping", [0.0, 0.05])
def test_macro_vec_env_reports_the_env_episode(shaping):
    """SB3's episode statistics in macro mode come from the env's own summary (never shaped)."""
    from gatherzoo.learning.saved import PolicySettings
    from gatherzoo.learning.training import make_vec_env

    scenario = load_scenario("tiny").replace(t_mission=30.0)
    settings = PolicySettings(action_mode="macro")
    venv = make_vec_env(scenario, settings, n_copies=1, seed=0, shaping=shaping)
    n_steps = venv.envs[0].unwrapped.world.n_steps
    venv.reset()
    rng = np.random.default_rng(0)
    total = 0.0
    for _ in range(n_steps):
        masks = venv.action_masks()
        _, rewards, dones, infos = venv.step(np.argmax(rng.random(masks.shape) * masks, axis=1))
        total += float(rewards[0])
        if dones.all():
            break
    else:
        pytest.fail("the macro episode did not end within its inner steps")
    assert all(i["episode"]["l"] == n_steps for i in infos)  # inner steps, not macro steps
    if shaping == 0.0:
        assert infos[0]["episode"]["r"] == pytest.approx(total, rel=1e-5, abs=1e-6)


def test_generalist_smoke_publish_on_several_scenarios_and_table(tmp_path):
    """ppo.py on generated maps, then publish.py on held-out maps, tiny and (when ../shared is
    there) an unseen map, then table.py's columns and row."""
    from conftest import have_shared_maps

    ppo = script("ppo")
    run = tmp_path / "run"
    ppo.main(
        ["--scenario", "generated", "--roles", "workers", *PPO_SMALL, *PPO_EVAL,
         "--total-steps", "64", "--eval-every", "64", "--out", str(run)]
    )  # fmt: skip
    assert read_settings(run / "best.zip").scenario == "generated"
    dest = tmp_path / "policies"
    scenarios = ["generated", "tiny"]
    if have_shared_maps():
        scenarios.append(str(ROOT / "train" / "scenarios" / "unseen-move_base_arena.toml"))
    publish = script("publish")
    argv = ["--run", str(run), "--name", "generalist", "--dest", str(dest), "--episodes", "2",
            "--set", "t_mission=15"]  # fmt: skip
    for sc in scenarios:
        argv += ["--scenario", sc]
    card = publish.main(argv)
    # The card: the one schema, a model-index of every scenario, the frame beside it.
    from gatherzoo.policies.cards import check_card

    meta = check_card(card)
    assert [r["dataset"]["name"] for r in meta["model-index"][0]["results"]] == list(
        meta["results"]
    )
    assert meta["algorithm"] == "MaskablePPO" and meta["hyperparameters"]["sections"] == [
        "default", "generated-macro"
    ]  # fmt: skip
    assert (dest / "generalist.png").read_bytes().startswith(b"\x89PNG")
    assert "](generalist.png)" in card.read_text()
    saved = json.loads((dest / "generalist.eval.json").read_text())["scenarios"]
    names = ["generated", "tiny"] + (["unseen-move_base_arena"] if have_shared_maps() else [])
    assert list(saved) == names
    for figures in saved.values():
        assert {"this policy", "expert", "direct", "greedy", "random", "macro-nearest"} <= set(
            figures
        )
    text = script("table").main(["--dest", str(dest)])
    header = text.splitlines()[0]
    assert "generated (held-out)" in header and "| tiny |" in header
    assert header.index("tiny") < header.index("generated (held-out)")
    assert any(line.startswith("| generalist | generated: ") for line in text.splitlines())
    # Scripted rows: today's figures of train/baselines.py win over the publish-time ones.
    script("baselines").main(["--scenario", "tiny", "--episodes", "1", "--set", "t_mission=15",
                              "--out", str(dest / "scripted.eval.json")])  # fmt: skip
    fresh = json.loads((dest / "scripted.eval.json").read_text())["scenarios"]["tiny"]
    assert set(fresh) == {"expert", "direct", "greedy", "random", "macro-nearest"}
    # --policy measures those again and keeps the others' figures
    script("baselines").main(["--scenario", "tiny", "--policy", "random", "--episodes", "1",
                              "--set", "t_mission=15",
                              "--out", str(dest / "scripted.eval.json")])  # fmt: skip
    again = json.loads((dest / "scripted.eval.json").read_text())["scenarios"]["tiny"]
    assert {k: v for k, v in again.items() if k != "random"} == {
        k: v for k, v in fresh.items() if k != "random"
    }
    with pytest.raises(SystemExit, match="--policy"):
        script("baselines").main(["--policy", "nobody", "--out", str(dest / "x.json")])
    table = script("table")
    rows = {ln.split(" | ")[0][2:]: ln for ln in table.main(["--dest", str(dest)]).splitlines()}
    column = header.split(" | ").index("tiny")
    assert rows["direct"].split(" | ")[column] == table.cell(fresh["direct"])
    assert "scripted" not in rows  # the file is no policy
