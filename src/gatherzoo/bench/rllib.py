"""``gatherzoo bench rllib``: RLlib PPO on ``tiny``: sampling throughput with 1 and 2 env runners.

For each action mode (primitive moves, and the macro-actions the committed RLlib policies use)
and for 1 and 2 remote env runners, the PPO config of the training scripts
(:func:`gatherzoo.learning.rllib.train_config`: two role policies, RLlib's action-masking module)
runs one warm-up iteration and then ``ITERATIONS`` timed ones of ``BATCH`` env steps. Reported per
case, medians over the timed iterations: sampling throughput (agent-steps sampled per second
of RLlib's ``env_runner_sampling_timer``, the runners working in parallel), the learner's update
time per iteration (``learner_update_timer``: 4 epochs of minibatches of 256 over the batch,
both modules), and the 1 -> 2 runner ratio of the sampling throughput.

The local Ray gets ``max(3, CPUs)`` logical CPUs so that two runners and the learner can be
placed even on a 2-core machine; there the runners and the learner share the two cores, so
the ratio shows contention rather than scale-out. On a machine with a free core per runner
the sampling of runners is independent (each steps its own env copies and runs its own
module), so the ratio should approach 2, less the per-iteration weight broadcast and episode
gathering. A script that prints figures, never a test.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
from typing import Any

SCENARIO = "tiny"
BATCH = 1000
ITERATIONS = 3
RUNNERS = (1, 2)
MODES = ("primitive", "macro")


def measure(mode: str, runners: int, batch: int, iterations: int, seed: int = 1) -> dict[str, Any]:
    from gatherzoo.learning.rllib import progress, train_config
    from gatherzoo.scenario.config import load_scenario

    scenario = load_scenario(SCENARIO)
    macro = {"k": 4, "wait_s": 2.0} if mode == "macro" else {}
    config = train_config(
        scenario,
        action_mode=mode,  # type: ignore[arg-type]
        macro=macro,
        reward_scale=float(scenario.n_goals),
        env_runners=runners,
        train_batch=batch,
        minibatch=min(256, batch),
        seed=seed,
        name=f"gatherzoo-bench-{mode}",
    )
    algo = config.build_algo()
    try:
        algo.train()  # warm-up: module build, first episodes, first update
        rows = [progress(algo.train(), float(scenario.n_goals)) for _ in range(iterations)]
    finally:
        algo.stop()
    n = scenario.n_agents
    sample_rate = [batch * n / r["sample_s"] for r in rows]
    return {
        "mode": mode,
        "env_runners": runners,
        "env_steps_per_iteration": batch,
        "agent_steps_per_s_sampling": statistics.median(sample_rate),
        "sample_s": statistics.median(r["sample_s"] for r in rows),
        "learner_update_s": statistics.median(r["learn_s"] for r in rows),
        "iteration_s": statistics.median(r["iteration_s"] for r in rows),
    }


def main(json_out: bool = False, quick: bool = False) -> dict[str, Any]:
    import ray
    import torch

    from gatherzoo.learning.rllib import init_ray

    torch.set_num_threads(1)
    batch, iterations = (200, 1) if quick else (BATCH, ITERATIONS)
    modes = MODES[:1] if quick else MODES
    cpus = max(3, os.cpu_count() or 1)
    where = init_ray(num_cpus=cpus)
    try:
        cases = [measure(m, r, batch, iterations) for m in modes for r in RUNNERS]
    finally:
        ray.shutdown()
    ratios = {}
    for m in modes:
        one, two = (
            next(c for c in cases if c["mode"] == m and c["env_runners"] == k) for k in RUNNERS
        )
        ratios[m] = two["agent_steps_per_s_sampling"] / one["agent_steps_per_s_sampling"]
    out = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}",
        "ray": where,
        "scenario": SCENARIO,
        "cases": cases,
        "ratio_2_over_1_runners": ratios,
    }
    if json_out:
        print(json.dumps(out, indent=1))
        return out
    print(f"RLlib PPO on {SCENARIO}, {out['machine']}, Ray {where}")
    print(f"{'mode':10s} {'runners':>7s} {'agent-steps/s':>14s} {'sample s':>9s} {'update s':>9s}")
    for c in cases:
        print(
            f"{c['mode']:10s} {c['env_runners']:7d} {c['agent_steps_per_s_sampling']:14.0f} "
            f"{c['sample_s']:9.2f} {c['learner_update_s']:9.2f}"
        )
    for m, r in ratios.items():
        print(f"{m}: 2 runners / 1 runner = {r:.2f}x sampling throughput")
    return out
