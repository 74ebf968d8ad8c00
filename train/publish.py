"""Publish a trained policy: copy it to ``policies/NAME.zip`` and write its model card.

Reads top to bottom: the run's ``run.json`` (arguments, hyperparameters, budget, machine),
then the evaluation of the policy and of the expert, ``direct``, greedy, random and the
scripted macro policy ``macro-nearest`` on the same seeds through
:func:`gatherzoo.experiments.evaluation.evaluate` (the env's own reward), the last frame of
the policy's episode on the first seed (``NAME.png``,
:func:`gatherzoo.experiments.recording.record_frame`), then the card ``policies/NAME.md``
(Hugging Face form, the schema of :mod:`gatherzoo.policies.cards`: YAML front matter with
``license``, ``pipeline_tag`` and a ``model-index`` of every evaluated scenario, then prose)
with the zip's sha256, and ``NAME.eval.json`` beside it with every figure.

    python train/publish.py --run runs/ppo-macro-tiny --name ppo-macro-tiny

``--scenario`` (repeatable) evaluates on other scenarios too, each with the same baselines:
``generated`` (the held-out generated maps of seeds 200000 ...), scenario files such as
``train/scenarios/unseen-1r5.toml``, or any name in ``envs/``; the default is the scenario the
policy was trained on, with the run's ``--set`` overrides. ``NAME.eval.json`` holds
``{"scenarios": {SCENARIO: {POLICY: figures}}}``, the shape of the card's ``results``
(``train/table.py`` reads it).

Evaluation seeds start at 200000 by default: disjoint from training (seeds ``1000 * s + c``
and their own sequences) and from the evaluations during training (100000 ...).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from gatherzoo.experiments.evaluation import card_figures, evaluate
from gatherzoo.experiments.recording import record_frame
from gatherzoo.learning.saved import load_policy, read_settings
from gatherzoo.learning.training import BASELINES, parse_args
from gatherzoo.policies.cards import card_meta, check_card, read_evaluations, sha256_of, write_card
from gatherzoo.scenario.config import parse_override
from gatherzoo.scenario.generated import load_source, scenario_for


@dataclass
class Args:
    run: str = field(default="", metadata={"help": "the training output folder"})
    name: str = field(default="", metadata={"help": "policy name: policies/NAME.zip"})
    checkpoint: str = field(default="best.zip", metadata={"help": "file in the run folder"})
    scenario: list[str] = field(
        default_factory=list,
        metadata={"help": "evaluate on this scenario too (repeatable; default: the training one)"},
    )
    set: list[str] = field(
        default_factory=list,
        metadata={"help": "FIELD=VALUE overrides of every evaluated scenario (quick checks)"},
    )
    episodes: int = field(default=20, metadata={"help": "evaluation episodes"})
    seed: int = field(default=200_000, metadata={"help": "first evaluation seed"})
    processes: int = field(default=1, metadata={"help": "evaluation processes"})
    dest: str = field(default="policies", metadata={"help": "destination folder"})
    algorithm: str = field(
        default="", metadata={"help": "for the card (default: the run's --algo, or BC)"}
    )
    notes: str = field(default="", metadata={"help": "a paragraph for the card"})
    machine: str = field(default="", metadata={"help": "the training machine, in words"})
    reuse: bool = field(default=False, metadata={"help": "reuse NAME.eval.json (card only)"})


def row(name: str, v: dict) -> str:
    refresh = "-" if v["refresh_s"] is None else f"{v['refresh_s']:.1f}"
    return (
        f"| {name} | {v['return']:.3f} ± {v['return_ci95']:.3f} | {v['deliveries']:.1f} | "
        f"{refresh} |"
    )


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(Args, argv, description=__doc__.splitlines()[0])
    if not args.run or not args.name:
        raise SystemExit("publish.py: --run and --name are required")
    run_dir = Path(args.run)
    run = json.loads((run_dir / "run.json").read_text())
    # The command as a reader reruns it: the output folder under runs/, whatever it was (and a
    # resumed run's checkpoint in it).
    words = run["command"].split()
    for flag, value in (("--out", f"runs/{args.name}"), ("--resume", f"runs/{args.name}/last.zip")):
        if flag in words:
            words[words.index(flag) + 1] = value
    run["command"] = " ".join(words)
    if args.machine:
        run["machine"] = args.machine
    src = run_dir / args.checkpoint
    settings = read_settings(src)
    dest = Path(args.dest)
    dest.mkdir(parents=True, exist_ok=True)
    zip_path = dest / f"{args.name}.zip"
    shutil.copyfile(src, zip_path)
    over = dict(parse_override(t) for t in run["args"].get("set", []))
    extra = dict(parse_override(t) for t in args.set)
    names = args.scenario or [settings.scenario]
    # The run's --set overrides belong to the training scenario, not to the others.
    sources = [
        load_source(n, **{**(over if n == settings.scenario else {}), **extra}) for n in names
    ]

    saved = dest / f"{args.name}.eval.json"
    results: dict[str, dict[str, dict]] = {}
    if args.reuse and saved.exists():
        results = read_evaluations(saved, settings.scenario)
    for source in sources:
        if source.name in results:
            continue
        figures = results.setdefault(source.name, {})
        for name in (str(zip_path), *BASELINES, "macro-nearest"):
            ev = evaluate(
                source,
                name,
                episodes=args.episodes,
                seed=args.seed,
                processes=args.processes,
                progress=False,
                trust=True,  # our own file, just written
            )
            key = "this policy" if name == str(zip_path) else name
            figures[key] = card_figures(ev.rows)
            print(source.name, key, figures[key], flush=True)
    seeds = f"{args.seed}..{args.seed + args.episodes - 1}"
    # The picture beside the card: the last frame of the policy's episode on the first seed.
    shown = scenario_for(sources[0], args.seed)
    frame = dest / f"{args.name}.png"
    record_frame(shown, load_policy(zip_path, trust=True), frame, seed=args.seed)
    algorithm = args.algorithm or run.get("algorithm") or "MaskablePPO"
    project = {
        "scenario": settings.scenario,
        "algorithm": algorithm,
        "action_mode": settings.action_mode,
        "roles": settings.roles,
        "seed": run["args"]["seed"],
        "env_steps": run["env_steps"],
        "wall_seconds": run["wall_seconds"],
        "machine": run["machine"],
        "sha256": sha256_of(zip_path),
        "command": run["command"],
        **({"hyperparameters": run["hyperparameters"]} if run.get("hyperparameters") else {}),
        "evaluation_seeds": seeds,
    }
    tags = ["gatherzoo", "multi-agent", "pettingzoo", "reinforcement-learning"]
    meta = card_meta(args.name, "stable-baselines3", tags, project, results)
    mode = settings.action_mode
    reads = (
        "the macro observation of `gatherzoo.learning.macro`: its own telemetry, the OC's "
        "broadcast of open unclaimed requests (its K candidates, FMM travel time and age), and "
        "teammates as last heard through the OC or a link, with the age of that news"
        if mode == "macro"
        else "the env's primitive observation (egocentric window and features)"
    )
    samples = (
        "PPO samples (one per agent per macro step, mid-macro 'continue' samples included)"
        if mode == "macro"
        else ("demonstration samples" if algorithm.startswith("BC") else "agent-steps")
    )
    tables = []
    for sc, figures in results.items():
        best = max(figures[b]["return"] for b in ("expert", "direct"))
        verdict = "at or above" if figures["this policy"]["return"] >= best else "below"
        rows = "\n".join(row(k, v) for k, v in figures.items())
        tables.append(
            f"On `{sc}` it is {verdict} the best scripted policy (expert or direct).\n\n"
            f"| policy | return | deliveries | refresh (s) |\n|---|---|---|---|\n{rows}"
        )
    table = "\n\n".join(tables)
    hyper = run.get("hyperparameters") or {}
    hyper_line = (
        f"Hyperparameters from `{hyper['file']}` (sections {', '.join(hyper['sections'])}), "
        "then the command line; the card's `hyperparameters` holds the values used."
        if hyper
        else ""
    )
    body = f"""# {args.name}

![The last frame of its episode on {shown.name}, seed {args.seed}]({frame.name})

A {algorithm} policy for `gatherzoo/DataGathering-v0` on the `{settings.scenario}`
scenario, in **{mode}** mode, one network shared by every agent (the role is a feature).

**What it reads.** Only {reads}. Nothing of the other agents' intents or of a plan.

**How it was trained.** `{run["command"]}`: {run["env_steps"]:,} {samples} in
{run["wall_seconds"]:.0f} s of wall time (evaluations included) on {run["machine"]}. The best
checkpoint of the periodic evaluations (10 episodes, seeds 100000 ...) was kept. {hyper_line}

**Results** on evaluation seeds {seeds} (disjoint from training; on `generated`, each seed
is a held-out map), env return with a 95% confidence interval, deliveries and mean tau per
episode (the card's `model-index` also holds T_refresh). Roles: the expert's are its plan's
N_c, direct and greedy use workers only, macro-nearest (the scripted macro baseline) the
scenario's.

{table}

{args.notes}

Load it with `gatherzoo.policies.make_policy("{zip_path}")`, or
`gatherzoo evaluate --scenario {settings.scenario} --policy {zip_path} --out DIR`. Loading
checks the sha256 above first: an SB3 zip holds pickled objects.
"""
    card = write_card(dest / f"{args.name}.md", meta, body)
    check_card(card)  # the schema every committed card follows
    saved.write_text(json.dumps({"scenarios": results}, indent=2) + "\n")
    print(f"wrote {zip_path} and {card}")
    return card


if __name__ == "__main__":
    main()
