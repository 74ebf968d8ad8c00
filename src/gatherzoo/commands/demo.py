"""``gatherzoo demo [--scenario paper-a] [--set FIELD=VALUE ...] [--seed X] [--out DIR]``.

The main job (``make demo``) on the embedded default ``paper-a`` (the paper's experiment of
Sect. 7): plan with Alg. 3, execute one episode with the expert policy, print the table of
estimated against executed values, and write into ``DIR``:

* ``map.png`` -- the map, the OC and the FMM travel time from the OC
  (:mod:`gatherzoo.figures.maps`);
* ``collectors.png`` and ``utilities.png`` -- the plan (Fig. 4) and eq. (5) over Alg. 3's table
  (Fig. 7), from :mod:`gatherzoo.figures.plan`;
* ``episode.gif`` -- the episode, one frame every ``--every`` steps (default: about 150 frames);
* ``plan/`` (``plan.json``, ``segments.npy``) and ``summary.json`` (scenario, map, plan
  estimates, episode summary).

``--scenario tiny`` runs the same pipeline in a few seconds.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from gatherzoo import fmm
from gatherzoo.commands.common import add_scenario_args, fmt, scenario_from_args
from gatherzoo.commands.map import map_summary
from gatherzoo.scenario import Scenario

__all__ = ["configure", "run", "scenario_summary"]


def configure(parser: argparse.ArgumentParser) -> None:
    add_scenario_args(parser, default="paper-a")
    parser.add_argument(
        "--out", default="out/demo", metavar="DIR", help="output folder (default out/demo)"
    )
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    parser.add_argument("--processes", type=int, default=None, help="processes for Alg. 3")
    parser.add_argument(
        "--every", type=int, default=None, help="GIF: one frame every N steps (auto)"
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
    from gatherzoo.figures import plan as plan_figures
    from gatherzoo.figures.maps import save_map_figure
    from gatherzoo.io import write_gif
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.mission.render import rgb_frame
    from gatherzoo.planner.configurations import search_configurations
    from gatherzoo.policies import run_episode
    from gatherzoo.policies.expert import ExpertPolicy

    if args.every is not None and args.every < 1:
        raise ValueError(f"--every {args.every}: expected an integer >= 1")
    scenario = scenario_from_args(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mask, _ = scenario.mission
    times = fmm.travel_time(mask, scenario.oc, scenario.speed)
    summary = scenario_summary(scenario, times)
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
    written = [
        save_map_figure(
            out / "map.png",
            scenario.grid,
            oc=scenario.oc,
            field=times,
            mission=mask,
            field_label=f"FMM travel time from the OC (s at {scenario.speed:g} cells/s)",
            title=f"scenario {scenario.name}: {scenario.grid.name} ({scenario.grid.rows}x"
            f"{scenario.grid.cols}), OC {scenario.oc}",
        )
    ]
    t0 = time.perf_counter()
    res = search_configurations(scenario, processes=args.processes, progress=True)
    plan = res.plan
    t_plan = time.perf_counter() - t0
    print(
        f"plan (Alg. 3, {len(res.configurations)} configurations, {t_plan:.1f} s): "
        f"{plan.partition} with N_c = {plan.n_collectors}, U = {plan.utility:.3f}"
    )
    plan.save(out / "plan")
    written.append(plan_figures.collectors_figure(plan, out / "collectors.png"))
    written.append(
        plan_figures.utilities_figure(
            plan.configurations,
            out / "utilities.png",
            chosen=plan.chosen,
            title=f"{scenario.name}: eq. (5) over Alg. 3's table",
        )
    )
    env = DataGatheringEnv(scenario)
    n_steps = env.world.n_steps
    every = args.every or max(1, n_steps // 150)
    frames: list[np.ndarray] = []

    def grab(e: DataGatheringEnv) -> None:
        if e.world.k % every == 0 or not e.agents:
            frames.append(
                rgb_frame(e.world, 2 if max(e.layout.rows, e.layout.cols) > 100 else None)
            )

    policy = ExpertPolicy(plan)
    t1 = time.perf_counter()
    ep = run_episode(env, policy, seed=args.seed, on_step=grab)
    t_run = time.perf_counter() - t1
    write_gif(frames, out / "episode.gif", fps=10)
    written.append(out / "episode.gif")

    print(f"episode (seed {args.seed}, {scenario.t_mission:g} s, {t_run:.1f} s wall):")
    print(f"  {'':<22} {'estimated':>10} {'executed':>10}")
    print(f"  {'T_refresh (s)':<22} {fmt(plan.t_refresh):>10} {fmt(ep['mean_refresh']):>10}")
    print(f"  {'M_d (deliveries)':<22} {fmt(plan.deliveries):>10} {ep['deliveries']:>10}")
    print(f"  {'return (env reward)':<22} {'':>10} {fmt(ep['return'], 3):>10}")
    print(f"  relayed by collectors {ep['relayed']}, held at the end {ep['held_at_end']}")
    summary["plan"] = {
        "partition": plan.partition,
        "n_collectors": plan.n_collectors,
        "estimated_t_refresh": plan.t_refresh,
        "estimated_deliveries": plan.deliveries,
        "utility": plan.utility,
        "seconds": round(t_plan, 2),
    }
    summary["episode"] = {k: v for k, v in ep.items() if not isinstance(v, tuple)}
    summary["episode"]["seconds"] = round(t_run, 2)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    written.append(out / "summary.json")
    print("  wrote " + ", ".join(str(p) for p in written))
    return 0
