"""Evaluate the scripted policies once, on every column of the comparison table.

Reads top to bottom: the scenarios (the table's columns: the ``envs/`` ones, ``generated``
and the unseen-map files of ``train/scenarios/``), then for each the env return, deliveries
and refresh time of random, greedy, ``direct``, the expert and ``macro-nearest`` on the
evaluation seeds (200000 ... by default, those of ``train/publish.py``), written to
``policies/scripted.eval.json``. ``train/table.py`` takes its scripted rows from that file:
each policy's own ``NAME.eval.json`` keeps the baselines measured when it was published, which
go stale when the planner changes (``direct`` and the expert follow Alg. 3's estimate).

    python train/baselines.py [--scenario tiny --scenario paper-a ...] [--policy expert ...]
                              [--processes 2]
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gatherzoo.experiments.evaluation import card_figures, evaluate
from gatherzoo.learning.training import COMPARISON_COLUMNS, SCRIPTED, parse_args
from gatherzoo.scenario.config import parse_override
from gatherzoo.scenario.generated import load_source
from gatherzoo.utils.checks import fail

SCENARIOS = tuple(COMPARISON_COLUMNS.values())


@dataclass
class Args:
    scenario: list[str] = field(
        default_factory=list, metadata={"help": "scenario (repeatable; default: every column)"}
    )
    policy: list[str] = field(
        default_factory=list,
        metadata={"help": "scripted policy (repeatable; default: all); the others' figures stay"},
    )
    set: list[str] = field(
        default_factory=list, metadata={"help": "FIELD=VALUE overrides of every scenario"}
    )
    episodes: int = field(default=20, metadata={"help": "evaluation episodes"})
    seed: int = field(default=200_000, metadata={"help": "first evaluation seed"})
    processes: int = field(default=1, metadata={"help": "evaluation processes"})
    out: str = field(default="policies/scripted.eval.json", metadata={"help": "output file"})


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(Args, argv, description=__doc__.splitlines()[0])
    out = Path(args.out)
    saved: dict[str, Any] = json.loads(out.read_text()) if out.exists() else {}
    results: dict[str, dict[str, Any]] = saved.get("scenarios", {})
    unknown = sorted(set(args.policy) - set(SCRIPTED))
    if unknown:
        fail("--policy", unknown, f"some of {list(SCRIPTED)}", SystemExit)
    for name in args.scenario or SCENARIOS:
        source = load_source(name, **dict(parse_override(t) for t in args.set))
        figures: dict[str, Any] = dict(results.get(source.name, {})) if args.policy else {}
        for policy in args.policy or SCRIPTED:
            ev = evaluate(
                source,
                policy,
                episodes=args.episodes,
                seed=args.seed,
                processes=args.processes,
                progress=False,
            )
            figures[policy] = card_figures(ev.rows)
            print(source.name, policy, figures[policy], flush=True)
        results[source.name] = figures  # a scenario measured again replaces its old figures
        # (with --policy, only those policies' figures)
    seeds = f"{args.seed}..{args.seed + args.episodes - 1}"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"evaluation_seeds": seeds, "scenarios": results}, indent=2) + "\n")
    print(f"wrote {out}")
    return out


if __name__ == "__main__":
    main()
