"""``gatherzoo bench expert``: one 1000 s episode of ``paper-a`` (N = 20, M = 100) with the expert.

Planning (Alg. 3) is excluded: it runs first, untimed. The episode is timed on one core (one
process) and split into the time spent inside ``env.step`` (the environment) and inside
``ExpertPolicy.act`` (the expert: routing, synchronisation, distance fields), plus the
expert's reset (its per-plan distance fields, built once per plan). The target is at most
10 s of wall time for the episode. ``--quick`` runs 100 s of the ``tiny`` scenario. A
script that prints figures, never a test.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any


def main(json_out: bool = False, quick: bool = False) -> dict[str, Any]:
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.planner.configurations import search_configurations
    from gatherzoo.policies.expert import ExpertPolicy
    from gatherzoo.scenario.config import load_scenario

    sc = load_scenario("tiny", t_mission=100.0) if quick else load_scenario("paper-a")
    t0 = time.perf_counter()
    plan = search_configurations(sc, processes=None if not quick else 1, progress=False).plan
    t_plan = time.perf_counter() - t0
    env = DataGatheringEnv(sc)
    policy = ExpertPolicy(plan)
    t1 = time.perf_counter()
    obs, infos = env.reset(seed=0, options=policy.reset_options(sc))
    policy.reset(env, 0)
    t_reset = time.perf_counter() - t1
    t_env = t_act = 0.0
    steps = 0
    t2 = time.perf_counter()
    while env.agents:
        a0 = time.perf_counter()
        actions = policy.act(obs, infos)
        a1 = time.perf_counter()
        obs, _, _, _, infos = env.step(actions)
        t_env += time.perf_counter() - a1
        t_act += a1 - a0
        steps += 1
    wall = time.perf_counter() - t2
    s = env.episode_summary()
    result = {
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        },
        "scenario": sc.name,
        "quick": quick,
        "plan": f"{plan.partition} N_c={plan.n_collectors}",
        "plan_seconds_excluded": round(t_plan, 2),
        "expert_reset_seconds": round(t_reset, 3),
        "steps": steps,
        "episode_seconds": round(wall, 3),
        "env_seconds": round(t_env, 3),
        "expert_seconds": round(t_act, 3),
        "env_share": round(t_env / wall, 3) if wall else None,
        "expert_share": round(t_act / wall, 3) if wall else None,
        "deliveries": s["deliveries"],
        "t_refresh": s["t_refresh"],
        "mean_tau": s["mean_tau"],
        "route_plans": int(policy.stats["plans"]),
    }
    if json_out:
        from gatherzoo.utils.io import print_json

        print_json(result)
    else:
        print(
            f"expert on {sc.name}: {sc.t_mission:g} s mission, {steps} steps, plan "
            f"{result['plan']} ({t_plan:.1f} s, excluded)"
        )
        print(
            f"  episode {wall:.2f} s wall: env.step {t_env:.2f} s ({result['env_share']:.0%}), "
            f"expert act {t_act:.2f} s ({result['expert_share']:.0%}); expert reset "
            f"{t_reset:.2f} s"
        )
        print(
            f"  {s['deliveries']} deliveries, T_refresh {s['t_refresh']}, mean tau "
            f"{s['mean_tau']}, "
            f"{result['route_plans']} cycle plans ({os.cpu_count()} CPUs on the machine)"
        )
    return result
