"""``gatherzoo plan``: run the paper's planner (Alg. 3) on a scenario and write the plan.

``gatherzoo plan --scenario S [--set FIELD=VALUE ...] --out DIR [--json] [--processes P]
[--backend local|ray]`` evaluates every configuration (BAP, PAP, RAP x N_c = 0 .. N/2) in
parallel processes with a progress bar on stderr, chooses one by eq. (5), and writes

* ``DIR/plan.json`` -- the :class:`~gatherzoo.planner.plan.Plan` (``"configurations"``: one
  row per configuration with ``partition``, ``n_collectors``, ``t_refresh``, ``deliveries``,
  ``utility``; ``"chosen"``: ``partition``, ``n_collectors``, ``index``);
* ``DIR/segments.npy`` -- the chosen worker segments (int64, ``-1`` off the mission space);
* ``DIR/segmentations.png`` (Fig. 3), ``DIR/collectors.png`` (Fig. 4),
  ``DIR/utilities.png`` (Fig. 7);
* ``DIR/COMPLETE`` -- written last (:class:`gatherzoo.utils.io.OutputFolder`): a folder
  without it is incomplete.

It prints the table of configurations; with ``--json`` it prints ``plan.json``'s content on
stdout and nothing else. A scenario that pins ``n_collectors`` restricts the choice to that
``N_c`` (``--set n_collectors=none`` lets eq. 5 choose it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from gatherzoo.commands.common import add_scenario_args, scenario_from_args
from gatherzoo.utils.checks import integer
from gatherzoo.utils.io import OutputFolder, print_json

FIGURES = {
    "segmentations": "segmentations.png",
    "collectors": "collectors.png",
    "utilities": "utilities.png",
}


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser, default="tiny")
    parser.add_argument("--out", required=True, type=Path, help="output folder (created)")
    parser.add_argument("--json", action="store_true", help="print plan.json on stdout")
    parser.add_argument(
        "--processes", type=int, default=None, help="worker processes (default: CPU count)"
    )
    parser.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local process pool or Ray tasks (RAY_ADDRESS, else a local Ray)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def table(rows: list[dict[str, Any]], chosen: int) -> str:
    """The configurations as a fixed-width text table (the chosen row marked with ``*``)."""

    def f(x: Any, fmt: str) -> str:
        width = int(fmt.split(".")[0])
        return f"{'-':>{width}}" if x is None else format(x, fmt)

    head = f"  {'partition':<9} {'N_c':>3} {'N_w':>3} {'T_refresh s':>11} {'M_d':>8} {'U':>6}"
    head += f" {'level':>5} {'converged':>9}"
    lines = [head]
    for i, r in enumerate(rows):
        mark = "*" if i == chosen else " "
        lines.append(
            f"{mark} {r['partition']:<9} {r['n_collectors']:>3} {r['n_workers']:>3} "
            f"{f(r['t_refresh'], '11.1f')} {f(r['deliveries'], '8.1f')} "
            f"{f(r['utility'], '6.3f')} {r['direct_level']:>5} {r['converged']!s:>9}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from gatherzoo.figures.plan import (
        collectors_figure,
        segmentations_figure,
        utilities_figure,
    )
    from gatherzoo.planner.configurations import search_configurations
    from gatherzoo.planner.plan import PLAN_FILE, SEGMENTS_FILE

    if args.processes is not None:
        integer("--processes", args.processes, low=1)
    sc = scenario_from_args(args)
    result = search_configurations(
        sc, processes=args.processes, backend=args.backend, progress=not args.no_progress
    )
    plan = result.plan
    chosen = result.configurations[result.chosen]
    same_nc = {
        c.partition: (c.segmentation.labels, c.segmentation.centroids)
        for c in result.configurations
        if c.n_collectors == chosen.n_collectors and c.segmentation is not None
    }
    with OutputFolder(args.out) as folder:  # COMPLETE last
        out = plan.save(folder.path)
        folder.add(out / PLAN_FILE, out / SEGMENTS_FILE)
        folder.add(
            segmentations_figure(
                same_nc,
                sc.oc,
                out / FIGURES["segmentations"],
                title=f"{sc.name}: segmentations for N_w = {chosen.n_workers} workers",
            ),
            collectors_figure(plan, out / FIGURES["collectors"]),
            utilities_figure(
                plan.configurations,
                out / FIGURES["utilities"],
                chosen=plan.chosen,
                title=f"{sc.name}: utilities, eq. (5) (alpha {sc.alpha}, beta {sc.beta})",
            ),
        )
    if args.json:
        import json

        print_json(json.loads((out / PLAN_FILE).read_text()))
        return 0
    print(
        f"Alg. 3 on {sc.name} ({sc.grid.rows}x{sc.grid.cols}, N = {sc.n_agents}, "
        f"M = {sc.n_goals}): {len(result.configurations)} configurations in "
        f"{result.seconds:.1f} s"
    )
    print(table(plan.configurations, plan.chosen))
    pinned = "" if sc.n_collectors is None else f" (N_c pinned to {sc.n_collectors})"
    print(
        f"chosen: {plan.partition} with N_c = {plan.n_collectors}{pinned}; "
        f"T_refresh {plan.t_refresh:.1f} s, M_d {plan.deliveries:.1f}, U {plan.utility:.3f}"
    )
    print(
        f"wrote {out / PLAN_FILE}, {out / 'segments.npy'} and {', '.join(FIGURES.values())}",
        file=sys.stdout,
    )
    return 0
