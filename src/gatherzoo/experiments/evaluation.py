"""Seeded evaluation of a policy over K episodes, in parallel processes or Ray tasks (Sect. 7).

The paper evaluates a plan's execution "based on 20 trials of randomly generated goals, in a
1000 seconds mission". :func:`evaluate` runs ``episodes`` such trials of one policy on one
scenario and :func:`write_outputs` writes ``DIR/episodes.csv`` (one row per episode) and
``DIR/summary.json`` (:func:`summarise`); :func:`write_episodes` is the one writer of
``episodes.csv``, shared with the reproduction.

Choices:

* Episode ``k`` uses reset seed ``seed + k`` (the env draws its request stream, "the random
  goals", from it), so a run of K episodes is a prefix of a run of more, and two policies
  evaluated with the same seed face the same request streams as long as their deliveries
  coincide (requests are re-issued on delivery, so the streams diverge afterwards).
* Plan-based policies (:class:`~gatherzoo.policies.planned.PlanPolicy`: ``expert``,
  ``direct``) are planned ONCE here (Alg. 3, with the requested processes) and the
  :class:`~gatherzoo.planner.plan.Plan` travels with each task; a process keeps one policy
  per plan (:func:`~gatherzoo.policies.planned.policy_for_plan`) so that its distance fields
  are built once.
* Episodes are independent tasks for :func:`gatherzoo.utils.parallel.parallel_map` (``local``
  processes or ``ray`` tasks, same code); results come back in episode order, so the output
  does not depend on the backend or the number of processes.
* A :class:`~gatherzoo.scenario.generated.ScenarioFamily` (``--scenario generated``) in place of a
  scenario gives each episode the map of its seed (``family.draw(seed + k)``): the same maps
  for every policy evaluated from the same seed. Plan-based policies then plan each episode's
  map in the task that runs it (Alg. 3 once per map and process, through
  :func:`gatherzoo.planner.cache.plan_for`), and the summary carries no plan estimates.
* ``t_refresh`` is the mean over episodes of each episode's executed ``T_refresh`` (the
  paper's mean upload period of the uploaders, the env's page "Refresh time"; episodes
  without an uploader are left out and counted in ``episodes_without_uploader``);
  ``mean_tau`` is the mean over episodes of each episode's mean ``tau = t_delivery -
  t_request`` (episodes without a delivery are counted in ``episodes_without_delivery``).
* ``collectors=K`` runs a policy without a plan (a saved policy, greedy, random) with the last
  K agents as collectors, whatever roles the policy itself would set (a learned policy's
  ``roles`` setting): on scenarios that leave ``N_c`` to the planner, a learned team can thus
  be measured with the expert's chosen ``N_c`` as well as with none. Plan-based policies take
  their roles from their plan and refuse it.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gatherzoo.scenario.config import Scenario
from gatherzoo.scenario.generated import EpisodeSource, ScenarioFamily, scenario_for
from gatherzoo.utils.caching import LRUCache
from gatherzoo.utils.checks import integer
from gatherzoo.utils.io import OutputFolder, atomic_path
from gatherzoo.utils.parallel import Backend, parallel_map

__all__ = [
    "CSV_FIELDS",
    "EpisodeTask",
    "Evaluation",
    "evaluate",
    "run_task",
    "summarise",
    "write_episodes",
    "write_outputs",
]

CSV_FIELDS = (
    "episode",
    "seed",
    "policy",
    "configuration",
    "partition",
    "n_collectors",
    "deliveries",
    "t_refresh",
    "mean_tau",
    "max_tau",
    "return",
    "relayed",
    "held_at_end",
    "open_at_end",
    "seconds",
)


@dataclass(frozen=True)
class EpisodeTask:
    """One episode to run: picklable, so it can go to a process or a Ray task."""

    scenario: Scenario
    policy: str
    seed: int
    episode: int = 0
    plan: Any = None
    """A :class:`~gatherzoo.planner.plan.Plan` for plan-based policies."""
    options: dict[str, Any] | None = None
    """Extra env reset options (e.g. ``faults``)."""
    configuration: int | None = None
    """Index of the Alg. 3 configuration (row of ``plan.configurations``) the episode executes;
    None: the plan's chosen row (``plan.chosen``), or no plan. The key on which results of
    several configurations are grouped."""
    trust: bool = False
    """Load a saved policy (``.zip``, ``rllib:DIR``) without checking its recorded sha256."""

    @property
    def configuration_index(self) -> int | None:
        if self.configuration is not None:
            return int(self.configuration)
        return None if self.plan is None else int(self.plan.chosen)


#: Saved policies (``.zip``, ``rllib:DIR``) loaded per process for the evaluation tasks, least
#: recently used evicted (a few MB each).
_SAVED_POLICIES: LRUCache[tuple[str, bool], Any] = LRUCache(4, "saved policies")


def _policy(task: EpisodeTask) -> Any:
    from gatherzoo.policies import is_saved_policy, make_policy
    from gatherzoo.policies.planned import policy_for_plan

    if is_saved_policy(task.policy):  # a saved policy: load once per process
        return _SAVED_POLICIES.get_or_compute(
            (task.policy, task.trust), lambda: make_policy(task.policy, trust=task.trust)
        )
    if task.plan is None:
        return make_policy(task.policy)
    return policy_for_plan(task.policy, task.plan)


def run_task(task: EpisodeTask) -> dict[str, Any]:
    """Run one episode; the row of ``episodes.csv`` plus the env's full summary."""
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.policies import run_episode

    t0 = time.perf_counter()
    env = DataGatheringEnv(task.scenario)
    pol = _policy(task)
    s = run_episode(env, pol, seed=task.seed, options=task.options)
    plan = getattr(pol, "plan", None)
    return {
        "episode": task.episode,
        "seed": task.seed,
        "policy": task.policy,
        "configuration": task.configuration_index,
        "partition": plan.partition if plan is not None else "",
        "n_collectors": s["n_collectors"],
        "deliveries": s["deliveries"],
        "t_refresh": s["t_refresh"],
        "mean_tau": s["mean_tau"],
        "max_tau": s["max_tau"],
        "return": s["return"],
        "relayed": s["relayed"],
        "held_at_end": s["held_at_end"],
        "open_at_end": s["open_at_end"],
        "seconds": round(time.perf_counter() - t0, 3),
    }


@dataclass(frozen=True)
class Evaluation:
    rows: list[dict[str, Any]]
    summary: dict[str, Any]


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    if not v:
        return {"mean": None, "min": None, "max": None, "std": None}
    a = np.asarray(v)
    return {
        "mean": float(a.mean()),
        "min": float(a.min()),
        "max": float(a.max()),
        "std": float(a.std()),
    }


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% confidence interval (Student t; NaN below 2 values)."""
    from scipy import stats

    a = np.asarray([float(v) for v in values])
    if len(a) < 2:
        return float(a.mean()) if len(a) else math.nan, math.nan
    half = float(stats.t.ppf(0.975, len(a) - 1) * a.std(ddof=1) / math.sqrt(len(a)))
    return float(a.mean()), half


def card_figures(rows: Sequence[dict[str, Any]]) -> dict[str, float | None]:
    """What a model card reports of a set of episodes: mean return with its 95% interval,
    deliveries and mean tau (over the episodes that delivered)."""
    ret, ci = mean_ci([r["return"] for r in rows])
    tau = [float(r["mean_tau"]) for r in rows if r["mean_tau"] is not None]
    return {
        "return": round(ret, 4),
        "return_ci95": round(ci, 4),
        "deliveries": round(sum(float(r["deliveries"]) for r in rows) / len(rows), 2),
        "refresh_s": round(sum(tau) / len(tau), 2) if tau else None,
    }


def summarise(
    rows: Sequence[dict[str, Any]], *, scenario: EpisodeSource, policy: str, plan: Any = None
) -> dict[str, Any]:
    """The summary of ``summary.json`` (means, with min/max/std) of episode rows (of a family:
    its fields under ``family``)."""
    d = _stats([r["deliveries"] for r in rows])
    t = _stats([r["t_refresh"] for r in rows])
    tau = _stats([r["mean_tau"] for r in rows])
    g = _stats([r["return"] for r in rows])
    out: dict[str, Any] = {
        "scenario": scenario.name,
        "policy": policy,
        "episodes": len(rows),
        "seeds": [r["seed"] for r in rows],
        "deliveries": d["mean"],
        "t_refresh": t["mean"],
        "mean_tau": tau["mean"],
        "return": g["mean"],
        "deliveries_stats": d,
        "t_refresh_stats": t,
        "mean_tau_stats": tau,
        "return_stats": g,
        "episodes_without_delivery": sum(1 for r in rows if r["mean_tau"] is None),
        "episodes_without_uploader": sum(1 for r in rows if r["t_refresh"] is None),
        "t_mission": (
            float(scenario.value("t_mission"))  # type: ignore[arg-type]
            if isinstance(scenario, ScenarioFamily)
            else scenario.t_mission
        ),
    }
    if isinstance(scenario, ScenarioFamily):
        out["family"] = scenario.to_dict()
    if plan is not None:
        out.update(
            {
                "estimated_t_refresh": float(plan.t_refresh),
                "estimated_deliveries": float(plan.deliveries),
                "partition": plan.partition,
                "n_collectors": int(plan.n_collectors),
                "estimated_utility": float(plan.utility),
            }
        )
    return out


def evaluate(
    scenario: EpisodeSource,
    policy: str,
    *,
    episodes: int = 20,
    seed: int = 0,
    processes: int | None = None,
    backend: Backend = "local",
    progress: bool = True,
    plan: Any = None,
    trust: bool = False,
    collectors: int | None = None,
) -> Evaluation:
    """Run ``episodes`` seeded episodes of ``policy`` on ``scenario`` (see the module docstring)."""
    from gatherzoo.policies import check_saved_policy, is_saved_policy
    from gatherzoo.policies.planned import planned_policy

    episodes = integer("episodes", episodes, low=1)
    seed = integer("seed", seed, low=0)
    if is_saved_policy(policy):
        # Fail here, with the card's error or the first episode's misfit, not in a task.
        check_saved_policy(policy, trust=trust, scenario=scenario_for(scenario, seed))
        planned = None
    else:
        planned = planned_policy(policy)  # an unknown name is an error that lists the names
    options = None
    if collectors is not None:
        n = scenario_for(scenario, seed).n_agents
        collectors = integer(f"collectors (of {n} agents)", collectors, low=0, high=n - 1)
        if planned is not None:
            raise ValueError(f"collectors: {policy!r} takes its roles from its plan")
        options = {"roles": ["worker"] * (n - collectors) + ["collector"] * collectors}
    family = isinstance(scenario, ScenarioFamily)
    if family and plan is not None:
        raise ValueError(
            f"plan: a family ({scenario.name!r}) is planned per episode, not given one"
        )
    t0 = time.perf_counter()
    if plan is None and planned is not None and not family:
        plan = planned.scenario_plan(scenario_for(scenario, seed), processes=processes)
    tasks = [
        EpisodeTask(
            scenario_for(scenario, seed + k),
            policy,
            seed + k,
            k,
            plan if planned is not None else None,
            options=options,
            trust=trust,
        )
        for k in range(episodes)
    ]
    rows = parallel_map(
        run_task,
        tasks,
        processes=processes,
        backend=backend,
        desc=f"{policy} episodes",
        progress=progress,
    )
    summary = summarise(rows, scenario=scenario, policy=policy, plan=plan)
    summary["seconds"] = round(time.perf_counter() - t0, 3)
    summary["backend"] = backend
    return Evaluation(rows, summary)


def write_episodes(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write ``episodes.csv``: the :data:`CSV_FIELDS` of each row (None as an empty cell)."""
    p = Path(path)
    with atomic_path(p) as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(CSV_FIELDS), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in CSV_FIELDS})
    return p


def write_outputs(ev: Evaluation, out: str | Path) -> tuple[Path, Path]:
    """Write ``episodes.csv`` and ``summary.json`` into ``out`` (created), then its
    ``COMPLETE`` marker (:class:`~gatherzoo.utils.io.OutputFolder`)."""
    with OutputFolder(out) as folder:
        csv_path = folder.add(write_episodes(ev.rows, folder.path / "episodes.csv"))[0]
        js = folder.write_text("summary.json", json.dumps(ev.summary, indent=2) + "\n")
    return csv_path, js
