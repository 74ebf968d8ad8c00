"""``gatherzoo policies``: the published learned policies, one row each, from their model cards.

``gatherzoo policies [--json]`` lists every policy that ``--policy NAME`` and
``make_policy("NAME")`` load by its bare name (:func:`gatherzoo.policies.published_policies`:
in a source checkout every committed policy of ``policies/``, in an installed wheel those it
ships), from any working folder. Each row is read from the policy's card
(:mod:`gatherzoo.policies.cards`): its scenario, algorithm, action mode and roles, and its
headline, the env return with its 95% interval, deliveries and ``T_refresh`` per episode on the
scenario it was trained on. Nothing is loaded or unpickled. ``--json`` prints the rows as a list
of objects (``name``, ``policy`` -- the saved spelling -- ``scenario``, ``algorithm``,
``action_mode``, ``roles``, ``library``, ``return``, ``return_ci95``, ``deliveries``,
``t_refresh_s``, ``card``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gatherzoo.utils.io import fmt, print_json

__all__ = ["configure", "policy_rows", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")


def policy_rows() -> list[dict[str, Any]]:
    """One row per published policy, read from its card (see the module docstring)."""
    from gatherzoo.policies import published_policies
    from gatherzoo.policies.cards import headline, read_card

    rows = []
    for name, saved in published_policies().items():
        card = Path(saved.removeprefix("rllib:")).with_suffix(".md")
        meta = read_card(card)
        top = headline(meta)
        rows.append(
            {
                "name": name,
                "policy": saved,
                "scenario": meta["scenario"],
                "algorithm": meta["algorithm"],
                "action_mode": meta["action_mode"],
                "roles": meta["roles"],
                "library": meta["library_name"],
                "return": top["return"],
                "return_ci95": top["return_ci95"],
                "deliveries": top["deliveries"],
                "t_refresh_s": top.get("t_refresh_s"),
                "card": str(card),
            }
        )
    return rows


def run(args: argparse.Namespace) -> int:
    rows = policy_rows()
    if args.json:
        print_json(rows)
        return 0
    if not rows:
        print("no published policies (policies/NAME.zip with its card NAME.md)")
        return 0
    head = ["name", "scenario", "algorithm", "mode", "roles", "return (95% CI)", "deliv."]
    head.append("T_refresh (s)")
    table = [
        [
            r["name"],
            r["scenario"],
            # RLlib's algorithm field carries its details; its PPO is not SB3's
            r["algorithm"].split(" (")[0] + (" (RLlib)" if r["library"] == "rllib" else ""),
            r["action_mode"],
            r["roles"],
            f"{r['return']:.3f} ± {r['return_ci95']:.3f}",
            fmt(r["deliveries"]),
            fmt(r["t_refresh_s"]),
        ]
        for r in rows
    ]
    widths = [max(len(str(c)) for c in col) for col in zip(head, *table)]
    for line in (head, *table):
        print("  ".join(str(c).ljust(w) for c, w in zip(line, widths)).rstrip())
    print("load one with --policy NAME or gatherzoo.policies.make_policy('NAME')")
    return 0
