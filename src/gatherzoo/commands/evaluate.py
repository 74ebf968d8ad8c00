"""``gatherzoo evaluate``: K seeded episodes of a policy, a per-episode CSV and a summary.

``gatherzoo evaluate --scenario S|generated
--policy expert|direct|greedy|random|FILE.zip|rllib:DIR [--trust] [--episodes K] [--seed X]
[--set FIELD=VALUE ...] [--processes P] [--backend local|ray] --out DIR [--json]``

Writes ``DIR/episodes.csv`` and ``DIR/summary.json`` (:mod:`gatherzoo.experiments.evaluation`),
then ``DIR/COMPLETE`` (:class:`gatherzoo.utils.io.OutputFolder`: a folder without it is incomplete);
prints a short table, or with ``--json`` the summary and nothing else on stdout (the progress
bar goes to stderr). ``--backend ray`` runs the episodes as Ray tasks (the optional extra ``ray``):
on the cluster named by ``RAY_ADDRESS`` when set, else on a local Ray. ``--scenario generated``
plays each episode on the generated map of its seed (:mod:`gatherzoo.scenario.generated`; seeds from
200000 are the published held-out maps).
"""

from __future__ import annotations

import argparse

from gatherzoo.commands.common import (
    add_scenario_args,
    fmt,
    non_negative_int,
    positive_int,
    source_from_args,
)
from gatherzoo.utils.checks import fail
from gatherzoo.utils.io import print_json
from gatherzoo.utils.parallel import BACKENDS

POLICY_CHOICES = ("expert", "direct", "greedy", "random")


def policy_arg(text: str) -> str:
    """A registered policy name or a saved policy (``FILE.zip``, ``rllib:DIR``)."""
    from gatherzoo.policies import is_saved_policy, policy_names

    if is_saved_policy(text) or text in policy_names():
        return text
    what = f"one of {policy_names()}, a policy file FILE.zip or rllib:DIR"
    fail("", text, what, argparse.ArgumentTypeError)


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser, families=True)
    parser.add_argument(
        "--policy",
        required=True,
        type=policy_arg,
        help=f"{', '.join(POLICY_CHOICES)}, another registered name, FILE.zip or rllib:DIR",
    )
    parser.add_argument("--trust", action="store_true", help="load a saved policy unchecked")
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes (20)")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="first episode seed (0)")
    parser.add_argument("--processes", type=positive_int, default=None, help="processes (CPUs)")
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="local or ray")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--collectors",
        type=non_negative_int,
        default=None,
        metavar="K",
        help="the last K agents are collectors, whatever the policy's own roles (no plan)",
    )


def run(args: argparse.Namespace) -> int:
    from gatherzoo.experiments.evaluation import evaluate, write_outputs

    scenario = source_from_args(args)
    ev = evaluate(
        scenario,
        args.policy,
        episodes=args.episodes,
        seed=args.seed,
        processes=args.processes,
        backend=args.backend,
        progress=True,
        trust=args.trust,
        collectors=args.collectors,
    )
    csv_path, js = write_outputs(ev, args.out)
    s = ev.summary
    if args.json:
        print_json(s)
        return 0

    print(f"{args.policy} on {scenario.name}: {s['episodes']} episodes (seeds {args.seed}..)")
    print(f"{'':<14} {'executed':>10} {'estimated':>10}")
    print(f"{'deliveries':<14} {fmt(s['deliveries']):>10} {fmt(s.get('estimated_deliveries')):>10}")
    print(
        f"{'t_refresh (s)':<14} {fmt(s['t_refresh']):>10} {fmt(s.get('estimated_t_refresh')):>10}"
    )
    print(f"{'mean tau (s)':<14} {fmt(s['mean_tau']):>10}")
    print(f"{'return':<14} {fmt(s['return'], 3):>10}")
    print(f"wrote {csv_path} and {js}")
    return 0
