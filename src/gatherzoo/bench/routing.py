"""Benchmark of the worker routing of Sect. 6.1 (``gatherzoo bench plan`` calls :func:`run`).

Random Euclidean instances (seeded, points uniform in a 100 x 100 square), open routes
start -> goals -> end as for a worker uploading to the OC (n = goals + 2 nodes). Times are
medians over instances x repeats of ``time.perf_counter`` around one call, after a warm-up
call (numba compilation / cache loading excluded). The NN+2O gap to the optimum is
reported where BF runs at 8, 10 and 12 goals. Run as ``python -m gatherzoo.bench.routing``.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from gatherzoo.planner.routing import Method, TimeWindow, best_route, best_route_tw

BF_GOALS = (8, 10, 12, 14)
NN_GOALS = (20, 50, 100)
GAP_GOALS = (8, 10, 12)
TARGET_MS = {"bf": 10.0, "nn2opt": 5.0}  # BF at 12 goals, NN+2O at 100 goals


def _instance(goals: int, seed: int) -> np.ndarray:
    p = np.random.default_rng(seed).uniform(0.0, 100.0, size=(goals + 2, 2))
    c: np.ndarray = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    return c


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def _row(method: Method, goals: int, instances: int, repeats: int) -> dict[str, Any]:
    times, gaps = [], []
    for seed in range(instances):
        c = _instance(goals, 1000 * goals + seed)
        end = goals + 1
        times.append(_median_ms(functools.partial(best_route, c, method, 0, end), repeats))
        if method == "nn2opt" and goals in GAP_GOALS:
            opt = best_route(c, "bf", 0, end)[1]
            gaps.append(100.0 * (best_route(c, "nn2opt", 0, end)[1] - opt) / opt)
    row: dict[str, Any] = {"method": method, "goals": goals, "nodes": goals + 2}
    row["median_ms"] = float(np.median(times))
    row["max_ms"] = float(np.max(times))
    if gaps:
        row["gap_mean_pct"] = float(np.mean(gaps))
        row["gap_max_pct"] = float(np.max(gaps))
    return row


def _tw_row(method: Method, goals: int, instances: int, repeats: int) -> dict[str, Any]:
    """Time-window variant: T_c allows roughly half of the goals (gather 5 s, tx 1 s)."""
    times, visited = [], []
    for seed in range(instances):
        c = _instance(goals, 7 + 1000 * goals + seed)
        tc = 0.5 * (best_route(c, "nn2opt", 0, goals + 1)[1] + 6.0 * goals)

        def call(c: np.ndarray = c, tc: float = tc) -> tuple[list[int], float]:
            return best_route_tw(c, 0, goals + 1, TimeWindow(tc, 1.0), 5.0, method)

        times.append(_median_ms(call, repeats))
        visited.append(len(call()[0]) - 2)
    return {
        "method": f"{method}-tw",
        "goals": goals,
        "nodes": goals + 2,
        "median_ms": float(np.median(times)),
        "max_ms": float(np.max(times)),
        "visited_mean": float(np.mean(visited)),
    }


def run(json_out: bool = False, instances: int = 5, repeats: int = 7) -> dict[str, Any]:
    """Time BF / NN+2O (and the TW variants); print a table (or JSON) and return the results."""
    rows = [_row("bf", m, instances, repeats) for m in BF_GOALS]
    rows += [_row("nn2opt", m, instances, repeats) for m in (*GAP_GOALS, *NN_GOALS)]
    rows += [_tw_row("bf", 12, instances, repeats), _tw_row("nn2opt", 100, instances, repeats)]
    result: dict[str, Any] = {
        "benchmark": "routing",
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        },
        "instances": instances,
        "repeats": repeats,
        "targets_ms": {"bf_12_goals": TARGET_MS["bf"], "nn2opt_100_goals": TARGET_MS["nn2opt"]},
        "rows": rows,
    }
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        print(f"routing benchmark ({os.cpu_count()} CPUs, {instances} instances x {repeats})")
        print(f"{'method':<11}{'goals':>6}{'median ms':>11}{'max ms':>9}{'gap % (mean/max)':>19}")
        for r in rows:
            gap = ""
            if "gap_mean_pct" in r:
                gap = f"{r['gap_mean_pct']:.2f} / {r['gap_max_pct']:.2f}"
            elif "visited_mean" in r:
                gap = f"visited {r['visited_mean']:.1f}"
            print(
                f"{r['method']:<11}{r['goals']:>6}{r['median_ms']:>11.3f}{r['max_ms']:>9.3f}"
                f"{gap:>19}"
            )
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--instances", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    run(json_out=args.json, instances=args.instances, repeats=args.repeats)


if __name__ == "__main__":
    main()
