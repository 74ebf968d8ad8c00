"""MaskablePPO or PPO on ``DataGathering-v0``: one policy shared by every agent, role a feature.

Reads top to bottom: arguments (hyperparameters per scenario and mode from
``train/hyperparams/ppo.yml``, flags win), seeding, the env (primitive moves or macro-actions,
optional potential-based shaping, training rewards scaled by M so that a delivery pays about
1), the model (new, ``--init`` from a saved policy's weights, or ``--resume`` from a checkpoint with
its optimiser and step count), the baselines on the evaluation seeds, training with periodic
evaluation under the env's own reward, and the final policy file.

    python train/ppo.py --scenario tiny --action-mode macro --total-steps 300000 --out runs/x

``--scenario generated`` trains the generalist: every episode of every copy is played on a new
map of ``gatherzoo.scenario.generated`` drawn by its seed (training seeds below 100000), and each
evaluation episode on the held-out map of its seed (100000 ...).

Writes into ``--out``: ``best.zip`` / ``last.zip`` (policy files of ``gatherzoo.learning.saved``),
``curve.csv``, ``curve.png``, ``baselines.json``, ``run.json`` (with the hyperparameters used);
TensorBoard logs only with ``--tensorboard DIR`` (off by default).

``--algo``: ``MaskablePPO`` (sb3-contrib; the default) samples from the masked distribution;
``PPO`` (stable-baselines3) ignores the masks and a masked move it picks is the env's counted
no-op (``masked_action="stay"``), primitive mode only (the macro env refuses a masked choice).
The policy file and its card name the algorithm.
In macro mode ``--rollouts decisions`` keeps only the samples of deciding agents
(:class:`gatherzoo.learning.sb3_batched.DecisionPPO` on the copies batched over ``--processes``
processes, discounted by ``gamma ** elapsed seconds``; ``--gamma`` is then per second of mission
time, ``--total-steps`` counts decisions). ``--rollouts all`` (the default, the mode of the
committed policies' recorded commands) is MaskablePPO on every agent's sample of every wrapper
step, "continue" included; it discounts per sample (SB3's fixed ``gamma``), or with ``--smdp``
by ``gamma ** elapsed seconds`` (:mod:`gatherzoo.learning.smdp`). Shaping (``--shaping``) and
``--scenario generated`` take ``--rollouts all``. In macro mode ``run.json`` records the
decisions made (``decisions``) beside the samples trained on (``env_steps``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CallbackList

from gatherzoo.learning.saved import PolicySettings, load_model
from gatherzoo.learning.sb3_batched import DecisionPPO
from gatherzoo.learning.smdp import ElapsedTime, SMDPRolloutBuffer
from gatherzoo.learning.training import (
    EvalCallback,
    ProgressCallback,
    baselines,
    macro_settings,
    make_batched_env,
    make_vec_env,
    parse_run_args,
    write_run_record,
)
from gatherzoo.scenario.config import parse_override
from gatherzoo.scenario.generated import ScenarioFamily, load_source, scenario_for

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "ppo.yml"
#: The arguments train/hyperparams/ppo.yml may set.
HYPERPARAMETERS = (
    "algo",
    "n_copies",
    "n_steps",
    "batch_size",
    "n_epochs",
    "learning_rate",
    "gamma",
    "smdp",
    "gae_lambda",
    "clip_range",
    "ent_coef",
    "net",
    "shaping",
    "reward_scale",
    "geodesic",
    "k",
    "wait_s",
)


@dataclass
class Args:
    scenario: str = field(
        default="tiny",
        metadata={"help": "a name in envs/, a TOML path, or 'generated' (a new map per episode)"},
    )
    algo: Literal["MaskablePPO", "PPO"] = field(
        default="MaskablePPO",
        metadata={"help": "MaskablePPO (masks), or PPO (masked moves are no-ops; primitive)"},
    )
    set: list[str] = field(default_factory=list, metadata={"help": "FIELD=VALUE overrides"})
    action_mode: Literal["macro", "primitive"] = field(
        default="macro", metadata={"help": "macro-actions or primitive moves"}
    )
    roles: Literal["scenario", "workers"] = field(
        default="scenario", metadata={"help": "the scenario's n_collectors, or all workers"}
    )
    total_steps: int = field(
        default=300_000, metadata={"help": "samples to train (agent-steps, or decisions)"}
    )
    n_copies: int = field(default=16, metadata={"help": "env copies (x N agents sub-envs)"})
    n_steps: int = field(default=64, metadata={"help": "rollout steps per sub-env"})
    batch_size: int = field(default=512, metadata={"help": "minibatch size"})
    n_epochs: int = field(default=4, metadata={"help": "PPO epochs per rollout"})
    learning_rate: float = field(default=3e-4, metadata={"help": "Adam step size"})
    gamma: float = field(
        default=0.99, metadata={"help": "discount per step or decision (per second: --smdp)"}
    )
    smdp: bool = field(
        default=False, metadata={"help": "macro mode: discount by gamma ** elapsed seconds"}
    )
    rollouts: Literal["all", "decisions"] = field(
        default="all",
        metadata={
            "help": "macro mode: samples of deciding agents only (batched, SMDP) or of every "
            "agent each wrapper step, 'continue' included"
        },
    )
    processes: int = field(
        default=2, metadata={"help": "--rollouts decisions: processes stepping the copies"}
    )
    gae_lambda: float = field(default=0.95, metadata={"help": "GAE lambda"})
    clip_range: float = field(default=0.2, metadata={"help": "PPO clip range"})
    ent_coef: float = field(default=0.01, metadata={"help": "entropy bonus"})
    net: int = field(default=128, metadata={"help": "width of the two hidden layers"})
    shaping: float = field(default=0.0, metadata={"help": "potential-based shaping scale (0 off)"})
    reward_scale: float = field(
        default=0.0, metadata={"help": "multiply training rewards (0: by n_goals, M)"}
    )
    geodesic: bool = field(
        default=False, metadata={"help": "primitive mode: FMM direction and time to requests"}
    )
    k: int = field(default=4, metadata={"help": "macro mode: candidates per choice"})
    wait_s: float = field(default=2.0, metadata={"help": "macro mode: seconds of 'wait'"})
    eval_every: int = field(default=50_000, metadata={"help": "agent-steps between evaluations"})
    eval_episodes: int = field(default=10, metadata={"help": "evaluation episodes"})
    eval_seed: int = field(default=100_000, metadata={"help": "first evaluation seed"})
    baselines: bool = field(default=True, metadata={"help": "evaluate expert/direct/greedy"})
    init: str = field(default="", metadata={"help": "start from this policy file's weights"})
    resume: str = field(default="", metadata={"help": "continue this checkpoint (last.zip)"})
    trust: bool = field(default=False, metadata={"help": "load --init/--resume without a card"})
    wall_budget_s: float = field(default=0.0, metadata={"help": "stop after this many s (0 off)"})
    seed: int = field(default=1, metadata={"help": "training seed"})
    threads: int = field(default=1, metadata={"help": "torch threads"})
    tensorboard: str = field(
        default="", metadata={"help": "write TensorBoard logs into this folder (off if empty)"}
    )
    out: str = field(default="runs/ppo", metadata={"help": "output folder"})


def main(argv: list[str] | None = None) -> Path:
    args, hyper = parse_run_args(Args, argv, __doc__.splitlines()[0], HYPERPARAMS, HYPERPARAMETERS)
    if args.algo == "PPO" and (args.action_mode != "primitive" or args.smdp):
        raise ValueError("--algo PPO: only with --action-mode primitive (and without --smdp)")
    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # Seeding: torch, numpy, and every env copy from the training seed.
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    scenario = load_source(args.scenario, **dict(parse_override(t) for t in args.set))
    settings = PolicySettings(
        algorithm=args.algo,
        action_mode=args.action_mode,
        scenario=scenario.name,
        macro=macro_settings(args.k, args.wait_s) if args.action_mode == "macro" else {},
        roles=args.roles,
        geodesic=args.geodesic and args.action_mode == "primitive",
    )
    scale = args.reward_scale or float(scenario_for(scenario, args.eval_seed).n_goals)
    decisions = args.action_mode == "macro" and args.rollouts == "decisions"
    if decisions:
        if args.shaping > 0 or isinstance(scenario, ScenarioFamily):
            raise ValueError(
                "--rollouts decisions: one scenario without --shaping (else --rollouts all)"
            )
        venv = make_batched_env(scenario, settings, args.n_copies, args.seed, scale, args.processes)
    else:
        venv = make_vec_env(
            scenario, settings, args.n_copies, args.seed, args.shaping, args.gamma, scale
        )
        venv.seed(1000 * args.seed)

    if args.smdp and args.action_mode != "macro":
        raise ValueError("--smdp: only for --action-mode macro (primitive steps all last dt)")
    smdp: dict[str, Any] = {"rollout_buffer_class": SMDPRolloutBuffer} if args.smdp else {}
    if decisions:
        smdp = {}  # DecisionPPO discounts by elapsed seconds anyway
    if args.resume:
        model, _ = load_model(args.resume, trust=args.trust)
        if decisions != isinstance(model, DecisionPPO) or (
            not decisions and args.smdp != isinstance(model.rollout_buffer, SMDPRolloutBuffer)
        ):
            raise ValueError(f"--resume {args.resume!r}: pass --smdp and --rollouts as the run did")
        if not decisions and type(model).__name__ != args.algo:
            raise ValueError(f"--resume {args.resume!r}: a {type(model).__name__} run, not --algo")
        model.set_env(venv)
        model.tensorboard_log = args.tensorboard or None
    else:
        algo = DecisionPPO if decisions else {"MaskablePPO": MaskablePPO, "PPO": PPO}[args.algo]
        model = algo(
            "MlpPolicy",
            venv,
            n_steps=args.n_steps,
            batch_size=args.batch_size,
            n_epochs=args.n_epochs,
            learning_rate=args.learning_rate,
            gamma=args.gamma,
            gae_lambda=args.gae_lambda,
            clip_range=args.clip_range,
            ent_coef=args.ent_coef,
            policy_kwargs={"net_arch": [args.net, args.net]},
            tensorboard_log=args.tensorboard or None,
            seed=args.seed,
            device="cpu",
            verbose=0,
            **smdp,
        )
        if args.init:
            init, init_settings = load_model(args.init, trust=args.trust)
            if init_settings.action_mode != settings.action_mode:
                raise ValueError(
                    f"--init {args.init!r}: action mode {init_settings.action_mode!r} != "
                    f"--action-mode {settings.action_mode!r}"
                )
            model.policy.load_state_dict(init.policy.state_dict())

    seeds = list(range(args.eval_seed, args.eval_seed + args.eval_episodes))
    base_file = out / "baselines.json"
    if base_file.exists():
        base = json.loads(base_file.read_text())
    else:
        base = baselines(scenario, seeds, ("expert", "direct", "greedy")) if args.baselines else {}
        base_file.write_text(json.dumps(base, indent=2) + "\n")
    print(f"baselines on seeds {seeds[0]}..{seeds[-1]}: {base}", flush=True)

    title = f"{args.algo} ({args.action_mode}) on {scenario.name}"
    evaluator = EvalCallback(scenario, settings, out, args.eval_every, seeds, base, title)
    remaining = max(args.total_steps - model.num_timesteps, 0)
    model.learn(
        total_timesteps=remaining,
        callback=CallbackList(
            [evaluator, ProgressCallback(args.total_steps, args.wall_budget_s)]
            + ([ElapsedTime()] if args.smdp and not decisions else [])
        ),
        reset_num_timesteps=not args.resume,
        tb_log_name=args.algo.lower(),
    )
    wall = evaluator.wall_offset + time.perf_counter() - t_start
    made = _decisions(venv)
    venv.close()
    run = write_run_record(
        out,
        "ppo.py",
        args,
        argv,
        env_steps=model.num_timesteps,
        wall=wall,
        best_return=evaluator.best,
        eval_seeds=seeds,
        baselines=base,
        algorithm=args.algo,
        hyperparameters=hyper.record(args, HYPERPARAMETERS, root=HYPERPARAMS.parents[2]),
        **({"decisions": made} if args.action_mode == "macro" else {}),
    )
    print(f"done: {run['env_steps']} agent-steps in {wall:.0f} s; best {evaluator.best:.3f}")
    return out / "best.zip"


def _decisions(venv: Any) -> int:
    """Choices made by deciding agents in the training copies (this run's share)."""
    inner = getattr(venv, "parallel", venv)  # ScaleReward wraps a ParallelVecEnv
    if hasattr(inner, "decisions"):
        return int(inner.decisions)
    return sum(int(getattr(getattr(e, "unwrapped", e), "decisions", 0)) for e in inner.envs)


if __name__ == "__main__":
    main()
