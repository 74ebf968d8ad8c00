"""``gatherzoo bench env``: throughput of ``DataGathering-v0`` under masked random actions.

Measures joint steps/s (one ``env.step`` of all agents) and agent-steps/s (joint steps x N),
observations included (every step builds every agent's observation and mask), for N = 20 on
``paper-a`` and N = 4 on ``tiny``. Actions are drawn uniformly among each agent's allowed ones
from the observed masks (vectorised, one generator); episode resets inside the timed loop are
counted. Also reported: the share of the loop spent inside ``env.step``. The goal is at
least 100,000 agent-steps/s at N = 20 on a 2-core machine (POGEMA ran 60,000 with 20
agents on one). A script that prints figures, never a test.
"""

from __future__ import annotations

import os
import platform
import time
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from gatherzoo.mission.records import Observations

CASES = (("paper-a", 20), ("tiny", 4))


def measure(scenario: str, n_agents: int, seconds: float, warmup: int = 50) -> dict[str, Any]:
    from gatherzoo.mission.data_gathering import DataGatheringEnv

    env = DataGatheringEnv(scenario, n_agents=n_agents)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    agents = env.possible_agents

    def sample(o: Observations) -> dict[str, int]:
        masks = np.stack([o[a]["action_mask"] for a in agents])
        return dict(zip(agents, np.argmax(rng.random(masks.shape) * masks, axis=1).tolist()))

    for _ in range(warmup):  # compile / warm caches
        obs, *_ = env.step(sample(obs))
        if not env.agents:
            obs, _ = env.reset()
    steps = 0
    resets = 0
    in_step = 0.0
    t0 = time.perf_counter()
    while True:
        acts = sample(obs)
        t1 = time.perf_counter()
        obs, *_ = env.step(acts)
        in_step += time.perf_counter() - t1
        steps += 1
        if not env.agents:
            obs, _ = env.reset()
            resets += 1
        if steps % 256 == 0 and time.perf_counter() - t0 >= seconds:
            break
    elapsed = time.perf_counter() - t0
    return {
        "scenario": scenario,
        "n_agents": n_agents,
        "obs_size": env.obs_spec.size,
        "steps": steps,
        "resets": resets,
        "seconds": round(elapsed, 3),
        "joint_steps_per_s": round(steps / elapsed, 1),
        "agent_steps_per_s": round(steps * n_agents / elapsed, 1),
        "env_step_share": round(in_step / elapsed, 3),
    }


def main(json_out: bool = False, quick: bool = False) -> dict[str, Any]:
    seconds = 0.3 if quick else 5.0
    rows = [measure(sc, n, seconds, warmup=10 if quick else 200) for sc, n in CASES]
    result = {
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        },
        "quick": quick,
        "results": rows,
    }
    if json_out:
        from gatherzoo.utils.io import print_json

        print_json(result)
    else:
        print(f"DataGathering-v0, masked random actions ({os.cpu_count()} CPUs)")
        print(
            f"{'scenario':<10} {'N':>3} {'obs':>5} {'joint steps/s':>14} "
            f"{'agent-steps/s':>14} {'in env.step':>12}"
        )
        for r in rows:
            print(
                f"{r['scenario']:<10} {r['n_agents']:>3} {r['obs_size']:>5} "
                f"{r['joint_steps_per_s']:>14,.0f} {r['agent_steps_per_s']:>14,.0f} "
                f"{r['env_step_share']:>11.0%}"
            )
    return result
