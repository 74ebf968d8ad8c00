"""The main job (``gatherzoo demo``, ``make demo``): the paper's pipeline end to end (Sect. 7).

:func:`run_demo` plans a scenario with Alg. 3 (the embedded default ``paper-a``), executes one
episode with the expert policy on that plan, compares the plan's estimates with the executed
refresh time and deliveries, and writes into ``out``:

* ``map.png`` -- the map, the OC and the FMM travel time from the OC
  (:mod:`gatherzoo.figures.maps`);
* ``collectors.png`` and ``utilities.png`` -- the plan (Fig. 4) and eq. (5) over Alg. 3's table
  (Fig. 7), from :mod:`gatherzoo.figures.plan`;
* ``episode.gif`` -- the episode's ``env.render()`` frames with the plan overlay
  (:func:`gatherzoo.experiments.recording.record_episode`), one every ``every`` steps
  (default: about 150 frames);
* ``plan/`` (``plan.json``, ``segments.npy``) and ``summary.json`` (scenario, map, plan
  estimates, episode summary);
* ``learned.gif`` -- the same episode seed run by the committed learned policy that scored
  best on the scenario (:func:`default_learned_policy`, from the policies' published
  evaluations; hash-checked against its card), whose deliveries, refresh time and env return
  are printed beside the expert's. It is skipped, with a line saying why, when there is
  no such file (an installed wheel carries no policies) or torch is not installed (the
  ``train`` extra);
* ``COMPLETE`` -- written last, listing the files above: a folder without it is from a run
  that did not finish (:class:`gatherzoo.utils.io.OutputFolder`).

Its report lines (the scenario, the plan, the table of estimated against executed values, the
files written) go to ``log`` as each stage ends; the command prints them.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gatherzoo.grid import fmm
from gatherzoo.grid.mapinfo import map_summary
from gatherzoo.planner.plan import PLAN_FILE, SEGMENTS_FILE, Plan
from gatherzoo.policies.base import RunSummary
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.checks import integer
from gatherzoo.utils.io import OutputFolder, fmt, write_text

__all__ = ["DemoResult", "default_learned_policy", "run_demo", "scenario_summary"]


def default_learned_policy(scenario: Scenario) -> Path | None:
    """The committed learned policy that scored best on ``scenario``, or None.

    Among the source checkout's ``policies/NAME.zip`` files, the one whose published
    evaluation (``NAME.eval.json``, 20 held-out seeds, ``train/publish.py``) has the highest
    mean env return on the scenario's name; None without a checkout or such an evaluation."""
    from gatherzoo.policies.cards import read_card, read_evaluations
    from gatherzoo.utils.project_files import checkout_root

    root = checkout_root()
    if root is None:
        return None
    best: tuple[float, Path] | None = None
    for ev in sorted((root / "policies").glob("*.eval.json")):
        path = ev.with_name(ev.name[: -len(".eval.json")] + ".zip")
        card = path.with_suffix(".md")
        if not (path.is_file() and card.is_file()):
            continue  # scripted figures, or an RLlib directory
        own = read_evaluations(ev, read_card(card)["scenario"]).get(scenario.name, {})
        figures = own.get("this policy")
        if figures is not None and (best is None or figures["return"] > best[0]):
            best = (float(figures["return"]), path)
    return None if best is None else best[1]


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


@dataclass
class DemoResult:
    """What :func:`run_demo` computed and wrote."""

    scenario: Scenario
    plan: Plan
    episode: RunSummary
    """The episode summary (:func:`gatherzoo.policies.run_episode`)."""
    learned: RunSummary | None
    """The learned policy's episode on the same seed (None when it was skipped)."""
    summary: dict[str, Any]
    """What ``summary.json`` holds."""
    frames: int
    written: list[Path]
    plan_seconds: float
    episode_seconds: float


def run_demo(
    scenario: Scenario,
    out: Path,
    *,
    seed: int = 0,
    every: int | None = None,
    processes: int | None = None,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    learned: Path | bool | None = True,
) -> DemoResult:
    """Plan ``scenario``, run the expert on the plan, write the figures, GIF and summaries.

    ``learned``: a policy file to run beside the expert on the same seed, True for
    :func:`default_learned_policy`, False or None for none."""
    from gatherzoo.experiments.recording import record_episode, write_gif
    from gatherzoo.figures import plan as plan_figures
    from gatherzoo.figures.maps import save_map_figure
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.planner.configurations import search_configurations
    from gatherzoo.policies.expert import ExpertPolicy

    every = integer("every", every, low=1, optional=True)
    lp, why = _learned_path(scenario, learned)  # a missing file fails before any work
    say = log or (lambda _line: None)
    folder = OutputFolder(out).begin()  # COMPLETE goes last, after summary.json
    out = folder.path
    mask, _ = scenario.mission
    times = fmm.travel_time(mask, scenario.oc, scenario.speed)
    summary = scenario_summary(scenario, times)
    m = summary["map"]
    tt = summary["oc_travel_time_s"]
    say(f"scenario {scenario.name}: map {m['name']} {m['rows']}x{m['cols']} cells")
    say(
        f"  free {m['free_cells']} cells, mission space {m['mission_cells']} "
        f"(dropped {m['dropped_cells']}), OC {scenario.oc}"
    )
    say(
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
    res = search_configurations(scenario, processes=processes, progress=progress)
    plan = res.plan
    t_plan = time.perf_counter() - t0
    say(
        f"plan (Alg. 3, {len(res.configurations)} configurations, {t_plan:.1f} s): "
        f"{plan.partition} with N_c = {plan.n_collectors}, U = {plan.utility:.3f}"
    )
    plan.save(out / "plan")
    folder.add(out / "plan" / PLAN_FILE, out / "plan" / SEGMENTS_FILE)
    written.append(plan_figures.collectors_figure(plan, out / "collectors.png"))
    written.append(
        plan_figures.utilities_figure(
            plan.configurations,
            out / "utilities.png",
            chosen=plan.chosen,
            title=f"{scenario.name}: eq. (5) over Alg. 3's table",
        )
    )
    env = DataGatheringEnv(scenario, render_mode="rgb_array")
    every = every or max(1, env.world.n_steps // 150)
    t1 = time.perf_counter()
    rec = record_episode(env, ExpertPolicy(plan), seed=seed, every=every)
    t_run = time.perf_counter() - t1
    ep = rec.summary
    write_gif(rec.frames, out / "episode.gif", fps=10)
    written.append(out / "episode.gif")

    lep: RunSummary | None = None
    t_learned = 0.0
    runs: list[tuple[str, RunSummary]] = [("expert", ep)]  # the executed columns
    if lp is not None:
        from gatherzoo.policies import make_policy

        t2 = time.perf_counter()
        lenv = DataGatheringEnv(scenario, render_mode="rgb_array")
        lrec = record_episode(lenv, make_policy(str(lp)), seed=seed, every=every)
        t_learned = time.perf_counter() - t2
        lep = lrec.summary
        runs.append((lp.stem, lep))
        write_gif(lrec.frames, out / "learned.gif", fps=10)
        written.append(out / "learned.gif")

    say(f"episode (seed {seed}, {scenario.t_mission:g} s, {t_run:.1f} s wall):")
    heads = ["estimated"] + [name for name, _ in runs]
    width = max(10, *(len(h) for h in heads))
    say(f"  {'':<22}" + "".join(f" {h:>{width}}" for h in heads))
    rows: list[tuple[str, str, Callable[[RunSummary], str]]] = [
        ("T_refresh (s)", fmt(plan.t_refresh), lambda e: fmt(e["t_refresh"])),
        ("mean tau (s)", "", lambda e: fmt(e["mean_tau"])),
        ("M_d (deliveries)", fmt(plan.deliveries), lambda e: str(e["deliveries"])),
        ("return (env reward)", "", lambda e: fmt(e["return"], 3)),
    ]
    for label, est, val in rows:
        cells = [est] + [val(e) for _, e in runs]
        say(f"  {label:<22}" + "".join(f" {c:>{width}}" for c in cells))
    say(f"  expert: relayed by collectors {ep['relayed']}, held at the end {ep['held_at_end']}")
    if lp is not None and lep is not None:
        say(f"  {lp.name}: {t_learned:.1f} s wall, its roles {lep['n_collectors']} collectors")
    else:
        say(f"  no learned policy run: {why}")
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
    if lp is not None and lep is not None:
        summary["learned"] = {k: v for k, v in lep.items() if not isinstance(v, tuple)}
        summary["learned"].update(policy=str(lp), seconds=round(t_learned, 2))
    written.append(
        write_text(out / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")
    )
    folder.add(*written)
    folder.finish()
    say("  wrote " + ", ".join(str(p) for p in written))
    return DemoResult(
        scenario=scenario,
        plan=plan,
        episode=ep,
        learned=lep,
        summary=summary,
        frames=len(rec.frames),
        written=written,
        plan_seconds=t_plan,
        episode_seconds=t_run,
    )


def _learned_path(scenario: Scenario, learned: Path | bool | None) -> tuple[Path | None, str]:
    """The policy file to run beside the expert, or None and the reason why not."""
    if learned is False or learned is None:
        return None, "not asked for"
    path = default_learned_policy(scenario) if learned is True else Path(learned)
    if path is None:
        return None, f"no committed policy of this checkout was evaluated on {scenario.name!r}"
    if not path.is_file():
        raise FileNotFoundError(f"learned policy {str(path)!r}: no such file")
    try:
        import torch  # noqa: F401
    except ImportError:
        return None, "torch is not installed (pip install 'gatherzoo[train]')"
    from gatherzoo.policies import check_saved_policy

    check_saved_policy(str(path), scenario=scenario)  # its card, and that it fits
    return path, ""
