"""The paper's experiment (Sect. 7, Fig. 6 and 7): planned against executed, per configuration.

For a scenario (``paper-a`` or ``paper-d``: N = 20, M = 100, ``d_com`` = 10, 2 cells/s,
``t_gather`` 5 s, ``t_tx`` 1 s, a 1000 s mission) :func:`reproduce` runs Alg. 3 once, builds
the :class:`~gatherzoo.planner.plan.Plan` of EVERY feasible row (BAP, PAP, RAP x ``N_c = 0 ..
N/2``, :func:`gatherzoo.planner.configurations.build_plan`) and executes each with the expert
policy in
``trials`` episodes of random goals (reset seeds ``0 .. trials-1``; the same seeds for every
configuration). Per configuration it reports the planner's estimates (``T_refresh``,
``M_d``) and the executed values (mean, min and max over the trials of each episode's
``t_refresh`` -- the paper's measure, the mean upload period of the uploaders, averaged with
the planner's ``weighting`` (the env's page, "Refresh time") -- and deliveries, and the mean
of the per-request ``mean_tau`` beside them), and eq. (5) utilities: the estimated ones of
Alg. 3's table and the executed ones, eq. (5) over the executed means of ``t_refresh`` and
``M_d`` of all configurations (:func:`gatherzoo.scenario.utility.eq5_utilities`); ``tau_utility`` is
the same with ``mean_tau`` in place of ``t_refresh``, for comparison.

Outputs (:func:`write_outputs`): ``results.json`` (everything), ``episodes.csv`` (one row
per episode), ``table.md`` (the Markdown table), ``fig6.png`` and ``fig7.png`` (the paper's
Fig. 6 and 7, drawn by :mod:`gatherzoo.figures.experiment`).

Choices: each episode task carries the index of its configuration (the row of Alg. 3's
table), and executed values are grouped by it; the scenario's ``n_collectors`` pin is
ignored (the grid covers every ``N_c``); infeasible rows are listed with no values; episodes
are tasks of :func:`gatherzoo.utils.parallel.parallel_map` (``local`` or ``ray``); the overall best
is the row with the highest utility.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from gatherzoo.experiments.evaluation import EpisodeTask, run_task, write_episodes
from gatherzoo.scenario.config import Scenario
from gatherzoo.scenario.utility import eq5_utilities
from gatherzoo.utils.checks import integer
from gatherzoo.utils.io import OutputFolder
from gatherzoo.utils.parallel import Backend, parallel_map

__all__ = ["PAPER_FINDINGS", "reproduce", "table_markdown", "write_outputs"]

#: The paper's findings (Sect. 7) that ``docs/reproduction.md`` compares with.
PAPER_FINDINGS = {
    "paper-a": "best BAP with 2 collectors (1-3 similar); executed best BAP with 1",
    "paper-d": "best PAP with 2 collectors; executed matches the estimate",
    "gap": "executed worse than estimated on average by about 9 s of T_refresh, 10 goals",
}


def _mean(v: list[float]) -> float | None:
    v = [x for x in v if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else None


def reproduce(
    scenario: Scenario,
    *,
    trials: int = 20,
    processes: int | None = None,
    backend: Backend = "local",
    progress: bool = True,
) -> dict[str, Any]:
    """Run the experiment grid; returns the ``results.json`` dictionary."""
    from gatherzoo.planner.configurations import build_plan, search_configurations

    trials = integer("trials", trials, low=1)
    t0 = time.perf_counter()
    sc = scenario.replace(n_collectors=None)
    res = search_configurations(sc, processes=processes, backend=backend, progress=progress)
    t_plan = time.perf_counter() - t0
    rows_cfg: list[dict[str, Any]] = []
    tasks: list[EpisodeTask] = []
    for idx, c in enumerate(res.configurations):
        row: dict[str, Any] = {
            "index": idx,
            "partition": c.partition,
            "n_collectors": c.n_collectors,
            "feasible": bool(c.feasible and np.isfinite(res.utilities[idx])),
        }
        rows_cfg.append(row)
        if not row["feasible"]:
            continue
        plan = build_plan(sc, res.configurations, res.utilities, idx)
        row.update(
            estimated_t_refresh=float(plan.t_refresh),
            estimated_deliveries=float(plan.deliveries),
            estimated_utility=float(plan.utility),
        )
        tasks += [EpisodeTask(sc, "expert", k, k, plan, configuration=idx) for k in range(trials)]
    t1 = time.perf_counter()
    episodes = parallel_map(
        run_task,
        tasks,
        processes=processes,
        backend=backend,
        desc="episodes",
        progress=progress,
    )
    t_exec = time.perf_counter() - t1
    by_cfg: dict[int, list[dict[str, Any]]] = {}
    for e in episodes:
        by_cfg.setdefault(e["configuration"], []).append(e)
    feas = [r for r in rows_cfg if r["feasible"]]
    for r in feas:
        eps = by_cfg.get(r["index"], [])
        t = [e["t_refresh"] for e in eps if e["t_refresh"] is not None]
        tau = [e["mean_tau"] for e in eps if e["mean_tau"] is not None]
        m = [float(e["deliveries"]) for e in eps]
        r.update(
            trials=len(eps),
            t_refresh=_mean(t),
            t_refresh_min=min(t) if t else None,
            t_refresh_max=max(t) if t else None,
            mean_tau=_mean(tau),
            mean_tau_min=min(tau) if tau else None,
            mean_tau_max=max(tau) if tau else None,
            deliveries=_mean(m),
            deliveries_min=min(m) if m else None,
            deliveries_max=max(m) if m else None,
            return_mean=_mean([e["return"] for e in eps]),
        )
    ok = [r for r in feas if r.get("t_refresh") is not None]
    if ok:
        u = eq5_utilities(
            [r["t_refresh"] for r in ok], [r["deliveries"] for r in ok], sc.alpha, sc.beta
        )
        for r, x in zip(ok, u):
            r["executed_utility"] = float(x)
    with_tau = [r for r in feas if r.get("mean_tau") is not None]
    if with_tau:
        u_tau = eq5_utilities(
            [r["mean_tau"] for r in with_tau],
            [r["deliveries"] for r in with_tau],
            sc.alpha,
            sc.beta,
        )
        for r, x in zip(with_tau, u_tau):
            r["tau_utility"] = float(x)
    gaps_t = [r["t_refresh"] - r["estimated_t_refresh"] for r in ok]
    gaps_m = [r["estimated_deliveries"] - r["deliveries"] for r in ok]
    best_est = max(feas, key=lambda r: r["estimated_utility"]) if feas else None
    best_exe = max(ok, key=lambda r: r["executed_utility"]) if ok else None
    best_tau = max(with_tau, key=lambda r: r["tau_utility"]) if with_tau else None
    rows_c = [r for r in ok if r["n_collectors"] in (1, 2, 3)]
    rows_0 = [r for r in ok if r["n_collectors"] == 0]

    def name(r: dict[str, Any] | None) -> str | None:
        return None if r is None else f"{r['partition']} N_c={r['n_collectors']}"

    return {
        "scenario": sc.name,
        "fields": sc.to_dict(),
        "trials": trials,
        "seeds": list(range(trials)),
        "configurations": rows_cfg,
        "best_estimated": name(best_est),
        "best_executed": name(best_exe),
        "best_executed_by_tau": name(best_tau),
        "tx_mode": sc.tx_mode,
        "mean_executed_utility_nc0": _mean([r["executed_utility"] for r in rows_0]),
        "mean_executed_utility_nc1_3": _mean([r["executed_utility"] for r in rows_c]),
        "mean_estimated_utility_nc0": _mean([r["estimated_utility"] for r in rows_0]),
        "mean_estimated_utility_nc1_3": _mean([r["estimated_utility"] for r in rows_c]),
        "mean_gap_t_refresh": _mean(gaps_t),
        "mean_abs_gap_t_refresh": _mean([abs(x) for x in gaps_t]),
        "mean_gap_deliveries": _mean(gaps_m),
        "mean_abs_gap_deliveries": _mean([abs(x) for x in gaps_m]),
        "seconds_planning": round(t_plan, 1),
        "seconds_episodes": round(t_exec, 1),
        "episodes_run": len(episodes),
        "processes": processes,
        "backend": backend,
        "_episodes": episodes,
    }


def _f(x: float | None, nd: int = 1) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def table_markdown(results: dict[str, Any]) -> str:
    """The Markdown table: estimated vs executed ``T_refresh``, ``M_d`` and utilities."""
    lines = [
        f"Scenario `{results['scenario']}`, {results['trials']} trials per configuration "
        f"(seeds 0..{results['trials'] - 1}), transmission `{results.get('tx_mode', 'package')}`. "
        "Executed: mean [min, max] over the trials. `T_refresh` is the paper's measure (mean "
        "upload period of the uploaders); `mean tau` the per-request t_delivery - t_request, "
        "and `U tau` eq. (5) with it in place of `T_refresh`.",
        "",
        "| partition | N_c | T_refresh est. (s) | T_refresh exec. (s) | mean tau exec. (s) "
        "| M_d est. | M_d exec. | U est. | U exec. | U tau |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["configurations"]:
        if not r["feasible"]:
            lines.append(f"| {r['partition']} | {r['n_collectors']} | infeasible | | | | | | | |")
            continue
        lines.append(
            f"| {r['partition']} | {r['n_collectors']} | {_f(r['estimated_t_refresh'])} | "
            f"{_f(r.get('t_refresh'))} [{_f(r.get('t_refresh_min'))}, "
            f"{_f(r.get('t_refresh_max'))}] | {_f(r.get('mean_tau'))} | "
            f"{_f(r['estimated_deliveries'])} | "
            f"{_f(r.get('deliveries'))} [{_f(r.get('deliveries_min'), 0)}, "
            f"{_f(r.get('deliveries_max'), 0)}] | {_f(r['estimated_utility'], 3)} | "
            f"{_f(r.get('executed_utility'), 3)} | {_f(r.get('tau_utility'), 3)} |"
        )
    lines += [
        "",
        f"Best by eq. (5): estimated **{results['best_estimated']}**, executed "
        f"**{results['best_executed']}**. Mean gap executed - estimated: T_refresh "
        f"{_f(results['mean_gap_t_refresh'])} s (mean |gap| "
        f"{_f(results['mean_abs_gap_t_refresh'])} s); estimated - executed M_d "
        f"{_f(results['mean_gap_deliveries'])} (mean |gap| "
        f"{_f(results['mean_abs_gap_deliveries'])}). Mean executed U of the N_c = 0 rows "
        f"{_f(results.get('mean_executed_utility_nc0'), 3)}, of the N_c = 1..3 rows "
        f"{_f(results.get('mean_executed_utility_nc1_3'), 3)}; best by eq. (5) with mean tau: "
        f"**{results.get('best_executed_by_tau')}**.",
    ]
    return "\n".join(lines) + "\n"


def write_outputs(results: dict[str, Any], out: str | Path) -> list[Path]:
    """Write ``results.json``, ``episodes.csv``, ``table.md``, ``fig6.png``, ``fig7.png``, then
    the folder's ``COMPLETE`` marker (:class:`~gatherzoo.utils.io.OutputFolder`)."""
    from gatherzoo.figures.experiment import experiment_figures

    episodes = results.get("_episodes", [])
    clean = {k: v for k, v in results.items() if not k.startswith("_")}
    with OutputFolder(out) as folder:
        folder.write_text("results.json", json.dumps(clean, indent=1) + "\n")
        folder.add(write_episodes(episodes, folder.path / "episodes.csv"))
        folder.write_text("table.md", table_markdown(results))
        folder.add(*experiment_figures(results, folder.path))
    return list(folder.written)
