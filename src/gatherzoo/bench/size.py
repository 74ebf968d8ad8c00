"""``gatherzoo bench size``: time and peak memory against map size, for the size guard.

The largest real map of ``../shared/maps``, ``DIAG_floor1`` (927 x 2289 cells, 324,749 mission
cells), with the team of ``paper-a`` (N = 20, M = 100, ``d_com`` = 10, 1000 s), at downsampling
factors 4, 3, 2 and 1 (full resolution). Each factor runs in a fresh process, so that its peak
resident memory is its own: the env's build, Alg. 3 with the default processes (its workers'
peak included) and one expert episode, each timed, with the plan's estimated ``T_refresh`` and
``M_d`` beside the executed ones. The OC is the mission cell nearest the middle of the map's
largest free region, the same place at every factor, and the speed and ``d_com`` (in cells)
are divided by the factor, so that every factor runs the same mission in metres. ``--quick``
(smoke tests): ``tiny`` at factors 2 and 1, 100 s. The figures are the basis of the
estimates of :mod:`gatherzoo.scenario.size`; they are read, never asserted.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["main", "measure"]

MAP = "DIAG_floor1.yaml"
FACTORS = (4, 3, 2, 1)


def _shared_map() -> Path:
    return Path(__file__).resolve().parents[4] / "shared" / "maps" / MAP


def _scenario(map_path: str, factor: int, quick: bool) -> Any:
    import numpy as np
    from scipy import ndimage

    from gatherzoo.grid.maps import load_map
    from gatherzoo.scenario.config import load_scenario

    if quick:
        return load_scenario("tiny", t_mission=100.0, downsample=factor)
    grid = load_map(map_path).downsample(factor)
    labels, _ = ndimage.label(grid.free)
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    cells = np.argwhere(labels == largest)
    middle = np.median(cells, axis=0)  # the largest region's middle, at every factor
    oc = cells[np.argmin(np.abs(cells - middle).sum(axis=1))]
    team = load_scenario("paper-a")  # its speed and d_com in full-resolution cells
    return team.replace(
        map=map_path,
        downsample=factor,
        oc=(int(oc[0]), int(oc[1])),
        speed=team.speed / factor,
        d_com=team.d_com / factor,
    )


def measure(map_path: str, factor: int, quick: bool = False) -> dict[str, Any]:
    """One factor's figures, measured in this process."""
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.planner.configurations import search_configurations
    from gatherzoo.policies.expert import ExpertPolicy

    sc = _scenario(map_path, factor, quick)
    t0 = time.perf_counter()
    env = DataGatheringEnv(sc)
    t_env = time.perf_counter() - t0
    t1 = time.perf_counter()
    plan = search_configurations(sc, progress=False, processes=1 if quick else None).plan
    t_plan = time.perf_counter() - t1
    policy = ExpertPolicy(plan)
    t2 = time.perf_counter()
    obs, infos = env.reset(seed=0, options=policy.reset_options(sc))
    policy.reset(env, 0)
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
    t_episode = time.perf_counter() - t2
    s = env.episode_summary()
    peak_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    peak_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return {
        "factor": factor,
        "shape": list(sc.grid.free.shape),
        "mission_cells": int(sc.mission[0].sum()),
        "env_build_s": round(t_env, 2),
        "alg3_s": round(t_plan, 2),
        "episode_s": round(t_episode, 2),
        "total_s": round(t_env + t_plan + t_episode, 2),
        "peak_mib": round(peak_self, 1),
        "peak_worker_mib": round(peak_children, 1),
        "plan": f"{plan.partition} N_c={plan.n_collectors}",
        "estimated_t_refresh": round(float(plan.t_refresh), 2),
        "estimated_deliveries": round(float(plan.deliveries), 1),
        "t_refresh": None if s["t_refresh"] is None else round(float(s["t_refresh"]), 2),
        "deliveries": int(s["deliveries"]),
    }


def main(json_out: bool = False, quick: bool = False) -> dict[str, Any]:
    map_path = str(_shared_map())
    if not quick and not Path(map_path).is_file():
        raise FileNotFoundError(f"bench size: {map_path} not found (the shared maps)")
    rows = []
    for factor in (2, 1) if quick else FACTORS:
        code = (
            "import json, sys; from gatherzoo.bench.size import measure; "
            f"print(json.dumps(measure({map_path!r}, {factor}, {quick!r})))"
        )
        run = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=False
        )
        if run.returncode != 0:
            raise RuntimeError(f"bench size: factor {factor} failed:\n{run.stderr[-2000:]}")
        row = json.loads(run.stdout.strip().splitlines()[-1])
        rows.append(row)
        if not json_out:
            print(
                f"factor {row['factor']}: {row['mission_cells']:,} mission cells, env "
                f"{row['env_build_s']} s, Alg. 3 {row['alg3_s']} s, episode {row['episode_s']} s,"
                f" peak {row['peak_mib']} MiB (workers {row['peak_worker_mib']} MiB), "
                f"{row['plan']}, T_refresh est. {row['estimated_t_refresh']} / run "
                f"{row['t_refresh']}",
                flush=True,
            )
    result = {"map": MAP if not quick else "tiny", "rows": rows, "load": os.getloadavg()[0]}
    if json_out:
        print(json.dumps(result, indent=2))
    return result
