"""``gatherzoo bench train``: training throughput of MaskablePPO on ``tiny``, primitive and macro.

Prints, on ``tiny`` (N = 4) with 16 env copies and 1 torch thread (and the macro wrapper alone
on ``paper-a`` too):

* the env's raw rate (masked random primitive actions, :mod:`gatherzoo.bench.env`);
* the SB3 bridge's rate (:class:`gatherzoo.learning.sb3.ParallelVecEnv`, random masked actions);
* the macro wrapper's rate with random macros: decisions/s (choices of deciding agents) and
  samples/s (every agent of every wrapper step, "continue" included, as PPO sees them), on
  ``tiny`` and on ``paper-a`` (N = 20, M = 100, 4 copies), for both path modes of
  :class:`~gatherzoo.learning.macro.controller.MacroConfig`: ``macro_random`` and
  ``macro_random_paper_a`` with ``"grid"`` (the default), the same keys with ``_fmm`` after
  them with ``"fmm"`` (the saved policies' mode);
* MaskablePPO training (rollouts and updates) in primitive mode, agent-steps/s, and in macro
  mode, decisions/s and samples/s, timed over ``learn`` after a short warm-up: ``ppo_macro``
  on :class:`gatherzoo.learning.sb3.ParallelVecEnv` (every agent a sample each wrapper step,
  "continue" included);
* macro PPO on the batched env (:class:`gatherzoo.learning.sb3_batched.DecisionPPO` on 2
  processes, decision samples only): ``ppo_macro_batched`` on ``tiny`` (16 copies) and
  ``ppo_macro_batched_paper_a`` (4 copies), decisions/s and samples/s (equal but for the
  open samples a rollout drops), and ``ppo_macro_batched_1p``, tiny in one process;
* one evaluation episode (``eval_episode``) of the committed learned policy that scored best
  on ``paper-a`` (:func:`gatherzoo.experiments.demo.default_learned_policy`) beside the
  expert's on its plan, the same seed, wall seconds of ``run_episode`` in this process (the
  policy's loading, Alg. 3 and a short warm-up episode each excluded), and their ratio;
  ``learned_grid_s`` is the same model with ``paths = "grid"`` (the committed policies
  record FMM paths, which compute a field per new request cell).

The targets: at least 20,000 agent-steps/s of primitive training, 4,000 decisions/s of macro
training on ``tiny`` and 1,000 on ``paper-a``, and a learned episode at most 1.2x the
expert's. ``--quick`` shortens every measure (and plays the episodes on a 100 s ``tiny``). A
script that prints figures, never a test.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import time
from typing import Any

import numpy as np

from gatherzoo.learning.macro.controller import PathMode
from gatherzoo.learning.saved import ActionMode, LearnedPolicy

PAPER_A_COPIES = 4


def _vec(mode: ActionMode, copies: int, scenario: str = "tiny", paths: PathMode = "grid") -> Any:
    from gatherzoo.learning.saved import PolicySettings
    from gatherzoo.learning.training import make_vec_env
    from gatherzoo.scenario.config import load_scenario

    macro = {"paths": paths} if mode == "macro" else {}
    settings = PolicySettings(action_mode=mode, macro=macro)
    return make_vec_env(load_scenario(scenario), settings, copies, seed=0)


def _decisions(venv: Any) -> int:
    return sum(getattr(e, "decisions", 0) for e in venv.envs)


def random_rate(
    mode: ActionMode, copies: int, seconds: float, scenario: str = "tiny", paths: PathMode = "grid"
) -> dict[str, float]:
    """Random masked actions (macros with ``paths``) for ``seconds``: samples/s, decisions/s."""
    venv = _vec(mode, copies, scenario, paths)
    venv.reset()
    rng = np.random.default_rng(0)
    steps = 0
    d0 = _decisions(venv)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        masks = venv.action_masks()
        venv.step(np.argmax(rng.random(masks.shape) * masks, axis=1))
        steps += 1
    dt = time.perf_counter() - t0
    return {
        "samples_per_s": steps * venv.num_envs / dt,
        "decisions_per_s": (_decisions(venv) - d0) / dt,
    }


def ppo_rate(mode: ActionMode, copies: int, steps: int) -> dict[str, float]:
    import torch
    from sb3_contrib import MaskablePPO

    torch.set_num_threads(1)
    venv = _vec(mode, copies)
    model = MaskablePPO(
        "MlpPolicy", venv, n_steps=64, batch_size=512, n_epochs=4, seed=0, device="cpu",
        policy_kwargs={"net_arch": [128, 128]},
    )  # fmt: skip
    model.learn(64 * venv.num_envs)  # warm-up: one rollout and update
    d0 = _decisions(venv)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    dt = time.perf_counter() - t0
    return {"samples_per_s": steps / dt, "decisions_per_s": (_decisions(venv) - d0) / dt}


def batched_rate(
    copies: int, steps: int, scenario: str = "tiny", processes: int = 2
) -> dict[str, float]:
    """DecisionPPO on ``copies`` batched copies of ``scenario`` for ``steps`` decisions after
    one rollout of warm-up: decisions/s made and samples/s trained on."""
    import torch

    from gatherzoo.learning.saved import PolicySettings
    from gatherzoo.learning.sb3_batched import DecisionPPO
    from gatherzoo.learning.training import make_batched_env
    from gatherzoo.scenario.config import load_scenario

    torch.set_num_threads(1)
    settings = PolicySettings(action_mode="macro", macro={"paths": "grid"})
    venv = make_batched_env(load_scenario(scenario), settings, copies, 0, processes=processes)
    try:
        model = DecisionPPO(
            "MlpPolicy", venv, n_steps=64, batch_size=512, n_epochs=4, seed=0, device="cpu",
            policy_kwargs={"net_arch": [128, 128]},
        )  # fmt: skip
        model.learn(64 * venv.num_envs)  # warm-up: one rollout and update
        d0, s0 = venv.decisions, model.num_timesteps
        t0 = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        dt = time.perf_counter() - t0
    finally:
        venv.close()
    return {
        "decisions_per_s": (venv.decisions - d0) / dt,
        "samples_per_s": (model.num_timesteps - s0) / dt,
        "processes": float(processes),
    }


def eval_episodes(quick: bool = False, seed: int = 200_000) -> dict[str, Any]:
    """Wall seconds of one episode of the best committed learned policy on ``paper-a`` and of
    the expert on its plan, same seed (loading, Alg. 3 and a warm-up episode excluded)."""
    from gatherzoo.experiments.demo import default_learned_policy
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.policies import make_policy, run_episode
    from gatherzoo.policies.planned import planned_policy, policy_for_plan
    from gatherzoo.scenario.config import load_scenario

    sc = load_scenario("tiny", t_mission=100.0) if quick else load_scenario("paper-a")
    path = default_learned_policy(load_scenario("paper-a"))
    expert_cls = planned_policy("expert")
    if path is None or expert_cls is None:  # pragma: no cover - a checkout has both
        return {}
    plan = expert_cls.scenario_plan(sc, processes=1 if quick else None)
    out: dict[str, Any] = {"scenario": sc.name, "seed": seed, "learned_policy": path.stem}
    learned = make_policy(str(path))
    if not isinstance(learned, LearnedPolicy):  # pragma: no cover - a .zip loads as one
        return {}
    grid = dataclasses.replace(learned.settings, macro={**learned.settings.macro, "paths": "grid"})
    for key, pol in (
        ("learned_s", learned),
        ("learned_grid_s", LearnedPolicy(learned.model, grid)),
        ("expert_s", policy_for_plan("expert", plan)),
    ):
        warm = DataGatheringEnv(load_scenario(sc.name, t_mission=10.0))
        run_episode(warm, pol, seed=seed)
        env = DataGatheringEnv(sc)
        t0 = time.perf_counter()
        run_episode(env, pol, seed=seed)
        out[key] = time.perf_counter() - t0
    out["ratio"] = out["learned_s"] / out["expert_s"]
    out["ratio_grid"] = out["learned_grid_s"] / out["expert_s"]
    return out


def main(json_out: bool = False, quick: bool = False) -> dict[str, Any]:
    from gatherzoo.bench.env import measure
    from gatherzoo.utils.io import print_json

    seconds = 0.5 if quick else 5.0
    ppo_steps = 4096 if quick else 65536
    copies = 16
    raw = measure("tiny", 4, seconds)
    out: dict[str, Any] = {
        "machine": f"{platform.machine()} {platform.processor()}, {os.cpu_count()} CPUs, "
        f"python {platform.python_version()}",
        "scenario": "tiny",
        "copies": copies,
        "env_agent_steps_per_s": raw["agent_steps_per_s"],
        "bridge_agent_steps_per_s": random_rate("primitive", copies, seconds)["samples_per_s"],
        "macro_random": random_rate("macro", copies, seconds),
        "macro_random_paper_a": random_rate("macro", PAPER_A_COPIES, seconds, "paper-a"),
        "macro_random_fmm": random_rate("macro", copies, seconds, paths="fmm"),
        "macro_random_paper_a_fmm": random_rate(
            "macro", PAPER_A_COPIES, seconds, "paper-a", paths="fmm"
        ),
        "ppo_primitive_agent_steps_per_s": ppo_rate("primitive", copies, ppo_steps)[
            "samples_per_s"
        ],
        "ppo_macro": ppo_rate("macro", copies, ppo_steps),
        "ppo_macro_batched": batched_rate(copies, ppo_steps),
        "ppo_macro_batched_1p": batched_rate(copies, ppo_steps, processes=1),
        "ppo_macro_batched_paper_a": batched_rate(
            PAPER_A_COPIES, ppo_steps // 8 if quick else ppo_steps // 4, "paper-a"
        ),
        "eval_episode": eval_episodes(quick),
    }
    if json_out:
        print_json(out)
        return out
    print(f"tiny (N = 4), {copies} copies, 1 torch thread; {out['machine']}")
    print(f"  env, random actions          {out['env_agent_steps_per_s']:>10,.0f} agent-steps/s")
    print(f"  SB3 bridge, random actions   {out['bridge_agent_steps_per_s']:>10,.0f} agent-steps/s")
    for key, what, more in (
        ("macro_random", "random macros", ""),
        ("macro_random_paper_a", "paper-a      ", f"; N = 20, {PAPER_A_COPIES} copies"),
    ):
        for suffix, paths in (("", "grid"), ("_fmm", "fmm ")):
            m = out[key + suffix]
            print(
                f"  macro wrapper, {what}, {paths} {m['decisions_per_s']:>10,.0f} decisions/s "
                f"({m['samples_per_s']:,.0f} samples/s{more})"
            )
    print(
        f"  MaskablePPO primitive        {out['ppo_primitive_agent_steps_per_s']:>10,.0f} "
        "agent-steps/s"
    )
    p = out["ppo_macro"]
    print(
        f"  MaskablePPO macro            {p['decisions_per_s']:>10,.0f} decisions/s "
        f"({p['samples_per_s']:,.0f} samples/s, 'continue' included)"
    )
    for key, what in (
        ("ppo_macro_batched", "tiny   "),
        ("ppo_macro_batched_1p", "tiny   "),
        ("ppo_macro_batched_paper_a", "paper-a"),
    ):
        b = out[key]
        print(
            f"  DecisionPPO batched, {what} {b['decisions_per_s']:>10,.0f} decisions/s "
            f"({b['samples_per_s']:,.0f} samples/s, {b['processes']:.0f} processes)"
        )
    e = out["eval_episode"]
    if e:
        print(
            f"  {e['scenario']} episode, seed {e['seed']}: {e['learned_policy']} "
            f"{e['learned_s']:.2f} s ({e['ratio']:.2f}x the expert's {e['expert_s']:.2f} s); "
            f"with grid paths {e['learned_grid_s']:.2f} s ({e['ratio_grid']:.2f}x)"
        )
    return out
