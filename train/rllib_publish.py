"""Publish an RLlib run: copy its policy directory to ``policies/NAME/`` and write its model card.

Reads top to bottom: the run's ``run.json`` and ``progress.csv`` (arguments, budget, machine),
the copy of ``policy/`` (RLModules, settings, ``MANIFEST.sha256``) checked against its
manifest, the evaluation of the policy and of the expert, ``direct``, greedy and random on the
same seeds through :func:`gatherzoo.experiments.evaluation.evaluate` (the env's own reward),
the last frame of the policy's episode on the first seed (``NAME.png``), then the card
``policies/NAME.md`` (Hugging Face form, the schema of :mod:`gatherzoo.policies.cards`: YAML
front matter with ``license``, ``pipeline_tag`` and a ``model-index``, then prose) whose
``sha256`` is the manifest's, and ``NAME.eval.json`` beside it with every figure, as
``{"scenarios": {SCENARIO: {POLICY: figures}}}``.

    python train/rllib_publish.py --run runs/rllib-tiny --name rllib-ppo-macro-tiny

Evaluation seeds start at 200000 (as ``train/publish.py``): training episodes are seeded by
RLlib from the run's ``--seed`` and continue each env's own stream, so they never use these.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path
from typing import Any

from gatherzoo.experiments.evaluation import card_figures, evaluate
from gatherzoo.experiments.recording import record_frame
from gatherzoo.learning.rllib_policy import check_manifest, load_policy, read_settings
from gatherzoo.policies.cards import card_meta, check_card, write_card
from gatherzoo.scenario.config import load_scenario, parse_override

BASELINES = ("expert", "direct", "greedy", "random")


def main(argv: list[str] | None = None) -> Path:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", required=True, help="the output folder of train/rllib_ppo.py")
    p.add_argument("--name", required=True, help="policy name: policies/NAME/")
    p.add_argument("--episodes", type=int, default=20, help="evaluation episodes (20)")
    p.add_argument("--seed", type=int, default=200_000, help="first evaluation seed")
    p.add_argument("--processes", type=int, default=1, help="evaluation processes")
    p.add_argument("--dest", default="policies", help="destination folder")
    p.add_argument("--notes", default="", help="a paragraph for the card")
    args = p.parse_args(argv)

    run_dir = Path(args.run)
    run = json.loads((run_dir / "run.json").read_text())
    out = run["args"]["out"]  # where it ran is a local detail: the card says runs/NAME
    run["command"] = run["command"].replace(out, f"runs/{Path(out).name}")
    with (run_dir / "progress.csv").open() as f:
        last = list(csv.DictReader(f))[-1]
    dest = Path(args.dest)
    target = dest / args.name
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(run_dir / "policy", target)
    (dest / f"{args.name}.md").unlink(missing_ok=True)  # a stale card would refuse the copy
    digest = check_manifest(target)
    settings = read_settings(target)
    over = dict(parse_override(t) for t in run["args"]["set"])
    scenario = load_scenario(run["args"]["scenario"], **over)

    results: dict[str, Any] = {}
    name = f"rllib:{target}"
    for policy in (name, *BASELINES):
        ev = evaluate(
            scenario,
            policy,
            episodes=args.episodes,
            seed=args.seed,
            processes=args.processes,
            progress=False,
        )
        key = "this policy" if policy == name else policy
        results[key] = card_figures(ev.rows)
        print(key, results[key], flush=True)
    seeds = f"{args.seed}..{args.seed + args.episodes - 1}"
    frame = dest / f"{args.name}.png"
    record_frame(scenario, load_policy(target), frame, seed=args.seed)
    ids = sorted(set(settings.policies.values()))
    project = {
        "scenario": settings.scenario,
        "algorithm": "PPO (RLlib 2.60, new API stack, ActionMaskingTorchRLModule)",
        "action_mode": settings.action_mode,
        "policies": ids,
        "roles": "scenario",
        "seed": run["args"]["seed"],
        "env_steps": run["env_steps"],
        "agent_steps": run["agent_steps"],
        "iterations": run["iterations"],
        "wall_seconds": run["wall_seconds"],
        "machine": run["machine"],
        "sha256": digest,
        "manifest": "MANIFEST.sha256",
        "command": run["command"],
        **({"hyperparameters": run["hyperparameters"]} if run.get("hyperparameters") else {}),
        "evaluation_seeds": seeds,
    }
    tags = ["gatherzoo", "multi-agent", "pettingzoo", "reinforcement-learning", "ray"]
    meta = card_meta(args.name, "rllib", tags, project, {settings.scenario: results})
    mine, greedy = results["this policy"], results["greedy"]
    beats = mine["return"] > greedy["return"]
    apart = mine["return"] - mine["return_ci95"] > greedy["return"] + greedy["return_ci95"]
    verdict = (
        ("above greedy, the intervals apart" if apart else "above greedy in the mean, the "
         "95% intervals overlapping")
        if beats
        else "not above greedy"
    )  # fmt: skip
    table = "\n".join(
        f"| {k} | {v['return']:.3f} ± {v['return_ci95']:.3f} | {v['deliveries']:.1f} | "
        + ("-" if v["refresh_s"] is None else f"{v['refresh_s']:.1f}")
        + " |"
        for k, v in results.items()
    )
    mode = settings.action_mode
    reads = (
        "The macro observation of `gatherzoo.learning.macro`: its own telemetry, the OC's "
        "broadcast of open unclaimed requests (its K candidates with FMM travel time and age), "
        "and teammates as last heard through the OC or a link, with the age of that news."
        if mode == "macro"
        else "The env's primitive observation (egocentric window and features)."
    )
    kind = "macro decisions, forced continues included" if mode == "macro" else "primitive steps"
    modules = ", ".join(f"`{i}`" for i in ids)
    a = run["args"]
    body = f"""# {args.name}

![The last frame of its episode on {settings.scenario}, seed {args.seed}]({frame.name})

PPO policies trained with RLlib for `gatherzoo/DataGathering-v0` on the `{settings.scenario}`
scenario, in **{mode}** mode: one RLModule per role ({modules}),
each agent mapped to its role's module by the scenario's `n_collectors` (the last agents are
collectors).

**What it reads.** {reads} Nothing of the other agents' intents or of a plan.

**How it was trained.** `{run["command"]}`: {run["iterations"]} iterations,
{run["env_steps"]:,} env steps ({run["agent_steps"]:,} agent-steps, {kind}) in
{run["wall_seconds"]:.0f} s of wall time on {run["machine"]}, with one env runner, on a machine
shared with other work (other trainings and test suites). Training rewards were the
env's shared reward times {run["reward_scale"]:g} (M); PPO's defaults of RLlib otherwise
(GAE lambda 1.0, clip 0.3, KL loss), lr {a["lr"]:g}, entropy {a["entropy"]:g},
{a["epochs"]} epochs, minibatch {a["minibatch"]}, {a["train_batch"]} env steps per iteration,
two hidden layers of {a["hidden"]}. The last iteration's training return (sampled actions) was
{float(last["return"]):.3f}. The policy is the last checkpoint.

**Results** on evaluation seeds {seeds} (disjoint from training), deterministic (the masked
logits' argmax), under the env's own reward: mean return with a 95% confidence interval,
deliveries and mean refresh time (tau) per episode (the card's `model-index` also holds
T_refresh). It is {verdict}.

| policy | return | deliveries | refresh (s) |
|---|---|---|---|
{table}

{args.notes}

Load it with `gatherzoo.policies.make_policy("rllib:{target}")`, or
`gatherzoo evaluate --scenario {settings.scenario} --policy rllib:{target} --out DIR`.
Loading checks every file against `{target}/MANIFEST.sha256` and that manifest against the
`sha256` above first: an RLlib checkpoint holds pickled objects.
"""
    card = write_card(dest / f"{args.name}.md", meta, body)
    check_manifest(target)  # the card and the copy agree
    check_card(card)  # the schema every committed card follows
    evaluations = {"scenarios": {settings.scenario: results}}
    (dest / f"{args.name}.eval.json").write_text(json.dumps(evaluations, indent=2) + "\n")
    print(f"wrote {target}/ and {card}")
    return card


if __name__ == "__main__":
    main()
