"""``gatherzoo reproduce``: the paper's experiment of Sect. 7 (Fig. 6 and 7).

``gatherzoo reproduce --scenario paper-a|paper-d [--trials 20] [--set FIELD=VALUE ...]
[--processes P] [--backend local|ray] --out DIR``

Runs Alg. 3 once, then every feasible configuration (BAP, PAP, RAP x N_c = 0 .. N/2) with the
expert in ``trials`` episodes of random goals, and writes ``DIR/results.json``,
``DIR/episodes.csv``, ``DIR/table.md``, ``DIR/fig6.png`` and ``DIR/fig7.png``
(:mod:`gatherzoo.experiments.reproduction`), then ``DIR/COMPLETE`` (written last: a folder
without it is incomplete, :class:`gatherzoo.utils.io.OutputFolder`). Prints the Markdown table
and the wall time.
"""

from __future__ import annotations

import argparse

from gatherzoo.commands.common import add_scenario_args, positive_int, scenario_from_args
from gatherzoo.utils.parallel import BACKENDS


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser, default="paper-a")
    parser.add_argument("--trials", type=positive_int, default=20, help="trials per config (20)")
    parser.add_argument("--processes", type=positive_int, default=None, help="processes (CPUs)")
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="local or ray")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")


def run(args: argparse.Namespace) -> int:
    import time

    from gatherzoo.experiments.reproduction import reproduce, table_markdown, write_outputs

    t0 = time.perf_counter()
    results = reproduce(
        scenario_from_args(args),
        trials=args.trials,
        processes=args.processes,
        backend=args.backend,
    )
    results["seconds_total"] = round(time.perf_counter() - t0, 1)
    paths = write_outputs(results, args.out)
    print(table_markdown(results))
    print(
        f"{results['episodes_run']} episodes; planning {results['seconds_planning']} s, "
        f"episodes {results['seconds_episodes']} s, total {results['seconds_total']} s"
    )
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
