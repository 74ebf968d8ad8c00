"""``gatherzoo bench plan``: wall time of Alg. 3 and of the worker routing methods.

* Alg. 3 on ``paper-a`` and ``paper-d`` (N = 20, M = 100; 3 x 11 configurations) with the
  default processes (one per CPU, the calling one included): wall time of
  :func:`search_configurations` including the pool start, the summed per-configuration wall
  (``compute``) and CPU (``cpu``) times, and the chosen configuration. The goal is at most
  10 s wall on a 2-core machine (the paper's C++: under a minute).
* The routing methods of Sect. 6.1 via :func:`gatherzoo.bench.routing.run` (BF at 8, 10, 12,
  14 goals; NN+2O at 20, 50, 100 with its gap to BF where BF runs; the TW variants).

``--quick`` (smoke tests): Alg. 3 on ``tiny`` in one process and one routing instance.
Timings are ``time.perf_counter`` wall times; they are figures to read, never asserted. The
1-minute load average before and after is printed: other work on the cores inflates them.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import platform
import time
from typing import Any

__all__ = ["main"]


def _alg3(name: str, processes: int | None) -> dict[str, Any]:
    from gatherzoo.planner.configurations import search_configurations
    from gatherzoo.scenario.config import load_scenario

    sc = load_scenario(name, n_collectors=None)
    t0 = time.perf_counter()
    result = search_configurations(sc, processes=processes, progress=False)
    wall = time.perf_counter() - t0
    configs = result.configurations
    slowest = max(configs, key=lambda c: c.seconds)
    return {
        "scenario": name,
        "shape": list(sc.grid.shape),
        "mission_cells": int(sc.mission[0].sum()),
        "n_agents": sc.n_agents,
        "n_goals": sc.n_goals,
        "configurations": len(configs),
        "processes": processes or os.cpu_count(),
        "wall_s": wall,
        "compute_s": float(sum(c.seconds for c in configs)),
        "cpu_s": float(sum(c.cpu_seconds for c in configs)),
        "slowest_s": float(slowest.seconds),
        "slowest": f"{slowest.partition} N_c={slowest.n_collectors}",
        "chosen": {"partition": result.plan.partition, "n_collectors": result.plan.n_collectors},
        "utility": result.plan.utility,
    }


def main(json_out: bool = False, quick: bool = False) -> dict[str, Any]:
    """Run the benchmark; print a table (or JSON) and return the figures."""
    from gatherzoo.bench import routing

    load_before = os.getloadavg()[0]
    names = ["tiny"] if quick else ["paper-a", "paper-d"]
    procs = 1 if quick else None
    plans = [_alg3(n, procs) for n in names]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        route = routing.run(json_out=False, instances=1 if quick else 5, repeats=1 if quick else 7)
    result: dict[str, Any] = {
        "benchmark": "plan",
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            # 1-minute load average before and after: above ~0.5 before, or well above the
            # CPU count after, other work shared the cores and the times are inflated.
            "load_before": load_before,
            "load_after": os.getloadavg()[0],
        },
        "alg3": plans,
        "alg3_target_wall_s": 10.0,
        "routing": route,
    }
    if json_out:
        print(json.dumps(result, indent=2))
        return result
    m = result["machine"]
    print(
        f"Alg. 3 ({m['cpus']} CPUs, load average {m['load_before']:.2f} before, "
        f"{m['load_after']:.2f} after; goal: at most 10 s wall for paper-a)"
    )
    print(
        f"{'scenario':<10}{'size':>9}{'cells':>8}{'configs':>8}{'procs':>6}{'wall s':>8}"
        f"{'compute s':>10}  chosen"
    )
    for p in plans:
        size = "x".join(str(v) for v in p["shape"])
        print(
            f"{p['scenario']:<10}{size:>9}{p['mission_cells']:>8}{p['configurations']:>8}"
            f"{p['processes']:>6}{p['wall_s']:>8.2f}{p['compute_s']:>10.2f}  "
            f"{p['chosen']['partition']} N_c={p['chosen']['n_collectors']}"
        )
    print()
    print(buf.getvalue().rstrip())
    return result
