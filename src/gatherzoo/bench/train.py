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
  mode, decisions/s and samples/s, timed over ``learn`` after a short warm-up.

The targets: at least 20,000 agent-steps/s of primitive training and 5,000 decisions/s
of macro training. A script that prints figures, never a test.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import numpy as np

from gatherzoo.learning.macro.controller import PathMode
from gatherzoo.learning.saved import ActionMode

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
        f"({p['samples_per_s']:,.0f} samples/s)"
    )
    return out
