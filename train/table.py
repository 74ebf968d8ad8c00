"""Print the comparison table of ``docs/learning.md`` from the published evaluations.

Reads every ``policies/NAME.eval.json`` (written by ``train/publish.py``: the policy and the
scripted ones on the same evaluation seeds, on one scenario or several) with its card, and
prints one Markdown table: a row per policy (a learned variant is its name without the
scenario it was trained on: ``ppo-macro-tiny-workers`` is ``ppo-macro-workers``; the policy
trained on ``generated`` is named ``generalist``), a column per scenario (the ``envs/`` ones,
then ``generated (held-out)`` and the unseen maps), each cell the mean env return ± the
half-width of its 95% confidence interval, then deliveries and mean refresh time per episode.

The scripted rows come from ``policies/scripted.eval.json`` (``train/baselines.py``: measured
once with today's planner, on every column) where it has the scenario, else from the policy
files' own baselines.

    python train/table.py [--dest policies]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from gatherzoo.learning.training import COMPARISON_COLUMNS, SCRIPTED, parse_args
from gatherzoo.policies.cards import read_card, read_evaluations

COLUMNS = tuple(COMPARISON_COLUMNS)
#: The scripted policies' figures on every column (``train/baselines.py``).
SCRIPTED_FILE = "scripted.eval.json"
#: Column headers that say more than the scenario's name.
HEADERS = {"generated": "generated (held-out)"}


@dataclass
class Args:
    dest: str = field(default="policies", metadata={"help": "folder of the policy files"})


def cell(v: dict | None) -> str:
    if v is None:
        return ""
    tau = "-" if v["refresh_s"] is None else f"{v['refresh_s']:.0f} s"
    return f"{v['return']:.3f} ± {v['return_ci95']:.3f} ({v['deliveries']:.0f}; {tau})"


def main(argv: list[str] | None = None) -> str:
    args = parse_args(Args, argv, description=__doc__.splitlines()[0])
    rows: dict[str, dict[str, dict]] = {}
    budgets: dict[str, list[str]] = {}
    scenarios: list[str] = []
    scripted_file = Path(args.dest) / SCRIPTED_FILE
    for ev in sorted(Path(args.dest).glob("*.eval.json")):
        if ev == scripted_file:
            continue
        name = ev.name[: -len(".eval.json")]
        card = read_card(ev.with_name(f"{name}.md"))
        sc = card["scenario"]
        per_scenario = read_evaluations(ev, sc)  # one scenario or several
        variant = name.replace(f"-{sc}", "")  # ppo-macro-tiny-workers -> ppo-macro-workers
        for column, results in per_scenario.items():
            if column not in scenarios:
                scenarios.append(column)
            for k, v in results.items():
                key = variant if k == "this policy" else k
                rows.setdefault(key, {})[column] = v
        budgets.setdefault(variant, []).append(
            f"{sc}: {card['env_steps'] / 1e6:.2f} M samples, {card['wall_seconds'] / 60:.0f} min"
        )
    if scripted_file.exists():  # today's scripted figures over the publish-time ones
        for column, results in read_evaluations(scripted_file, "").items():
            if column in scenarios:
                for k, v in results.items():
                    rows.setdefault(k, {})[column] = v
    scenarios.sort(key=lambda sc: (COLUMNS.index(sc) if sc in COLUMNS else len(COLUMNS), sc))
    order = [k for k in SCRIPTED if k in rows] + sorted(k for k in rows if k not in SCRIPTED)
    lines = [
        "| policy | budget | " + " | ".join(HEADERS.get(sc, sc) for sc in scenarios) + " |",
        "|---|---|" + "---|" * len(scenarios),
    ]
    for k in order:
        lines.append(
            f"| {k} | {'; '.join(budgets.get(k, ['scripted']))} | "
            + " | ".join(cell(rows[k].get(sc)) for sc in scenarios)
            + " |"
        )
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    main()
