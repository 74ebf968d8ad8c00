"""``gatherzoo demo [--scenario tiny] [--set FIELD=VALUE ...] [--out DIR]``: the main job.

For now (issue 2): load the scenario (default ``tiny``, embedded in ``envs/``), summarise its
map and mission space, and write ``DIR/map.png`` (the map, the OC and the FMM travel-time
field from the OC, in seconds at the scenario's speed) and ``DIR/summary.json``. Later issues
extend this command to the full pipeline (plan, episode, figures).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from gatherzoo import fmm
from gatherzoo.commands.common import add_scenario_args, scenario_from_args
from gatherzoo.commands.map import map_summary
from gatherzoo.scenario import Scenario

__all__ = ["configure", "run", "scenario_summary"]


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser, default="tiny")
    parser.add_argument(
        "--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)"
    )


def scenario_summary(scenario: Scenario, times: np.ndarray) -> dict[str, Any]:
    """The scenario's fields, its map's figures and the OC travel times (s) of ``times``."""
    finite = times[np.isfinite(times)]
    return {
        "scenario": scenario.name,
        "map": map_summary(scenario.grid, scenario.oc),
        "n_agents": scenario.n_agents,
        "n_goals": scenario.n_goals,
        "speed": scenario.speed,
        "step_seconds": scenario.step_seconds,
        "oc_travel_time_s": {
            "mean": round(float(finite.mean()), 3),
            "max": round(float(finite.max()), 3),
        },
        "fields": scenario.to_dict(),
    }


def run(args: argparse.Namespace) -> int:
    from gatherzoo.figures_map import save_map_figure

    scenario = scenario_from_args(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mask, _ = scenario.mission
    times = fmm.travel_time(mask, scenario.oc, scenario.speed)
    summary = scenario_summary(scenario, times)
    png = save_map_figure(
        out / "map.png",
        scenario.grid,
        oc=scenario.oc,
        field=times,
        mission=mask,
        field_label=f"FMM travel time from the OC (s at {scenario.speed:g} cells/s)",
        title=f"scenario {scenario.name}: {scenario.grid.name} ({scenario.grid.rows}x"
        f"{scenario.grid.cols}), OC {scenario.oc}",
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    m = summary["map"]
    tt = summary["oc_travel_time_s"]
    print(f"scenario {scenario.name}: map {m['name']} {m['rows']}x{m['cols']} cells")
    print(
        f"  free {m['free_cells']} cells, mission space {m['mission_cells']} "
        f"(dropped {m['dropped_cells']}), OC {scenario.oc}"
    )
    print(
        f"  {scenario.n_agents} agents, {scenario.n_goals} goals, speed {scenario.speed:g} "
        f"cells/s: travel time from the OC mean {tt['mean']:.1f} s, max {tt['max']:.1f} s"
    )
    print(f"  wrote {png} and {out / 'summary.json'}")
    return 0
