"""Arguments shared by commands: ``--scenario NAME|PATH`` and repeated ``--set FIELD=VALUE``."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import TYPE_CHECKING

from gatherzoo.scenario.config import Scenario, load_scenario, parse_overrides
from gatherzoo.utils.checks import integer
from gatherzoo.utils.io import fmt as fmt  # the commands' table formatter lives in io

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.scenario.generated import EpisodeSource


def add_scenario_args(
    parser: argparse.ArgumentParser, default: str = "tiny", families: bool = False
) -> None:
    """``--scenario`` and ``--set``; with ``families``, ``--scenario generated`` is offered too."""
    also = ", 'generated' (a new generated map per episode seed)" if families else ""
    parser.add_argument(
        "--scenario",
        default=default,
        help=f"name in envs/ or a TOML path{also} (default {default})",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field (repeatable), e.g. --set n_agents=12 --set oc=120,80",
    )


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    return load_scenario(args.scenario, **parse_overrides(args.overrides))


def source_from_args(args: argparse.Namespace) -> EpisodeSource:
    """A scenario, or a family of :mod:`gatherzoo.scenario.generated` by name (``generated``)."""
    from gatherzoo.scenario.generated import load_source

    return load_source(args.scenario, **parse_overrides(args.overrides))


def parse_cell(text: str, what: str = "--oc") -> tuple[int, int]:
    try:
        r, c = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} {text!r}: expected ROW,COL integers") from None
    return r, c


def int_at_least(lo: int) -> Callable[[str], int]:
    """An argparse ``type`` accepting integers >= ``lo`` (the error names what was expected)."""

    def parse(text: str) -> int:
        try:
            value: object = int(text)
        except ValueError:
            value = text
        return integer("", value, low=lo, error=argparse.ArgumentTypeError)

    return parse


positive_int = int_at_least(1)
non_negative_int = int_at_least(0)
