"""PPO on RLlib's new API stack: a ``worker`` and a ``collector`` policy, local Ray or a cluster.

Reads top to bottom: arguments, Ray (a local instance sized to the machine, or the cluster of
``--address`` / ``RAY_ADDRESS``: nothing else changes), the PPO config of
:func:`gatherzoo.learning.rllib.ppo_config` (RLlib's action-masking RLModule; one policy per role,
mapped by the scenario's ``n_collectors``, or ``--shared`` for one policy), training with one
progress line per iteration, checkpoints, and the policy directory that
``gatherzoo evaluate --policy rllib:OUT`` runs.

    python train/rllib_ppo.py --scenario tiny --action-mode macro --iterations 40 --out runs/r

Hyperparameters per scenario and mode come from ``train/hyperparams/rllib_ppo.yml`` (flags
win); ``--tensorboard DIR`` writes each iteration's progress figures as TensorBoard scalars
(off by default). Writes into ``--out``: ``checkpoint/`` (the full algorithm, RLlib's format,
for ``--resume``: running the same command again continues from it), ``policy/`` (the
RLModules, their settings and ``MANIFEST.sha256``: :mod:`gatherzoo.learning.rllib_policy`),
``progress.csv`` (one row per iteration) and ``run.json`` (arguments, hyperparameters,
machine, budget).

Progress figures: ``return`` is the env's own return of the team (the shared reward summed
over an episode, training rewards divided by ``--reward-scale`` again), ``length`` the
episode's steps (macro steps in macro mode: decision points of the team), ``deliveries`` the
episode's deliveries, ``agent-steps/s`` the agent-steps sampled per second of the whole
iteration (sampling and update). In macro mode PPO discounts per decision step (SMDP time is in
the infos, ``elapsed_s``, but not used), as ``train/ppo.py`` does.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gatherzoo.learning.hyperparams import add_hyperparams_flag, parse_with_hyperparams
from gatherzoo.learning.macro.controller import MacroConfig
from gatherzoo.learning.rllib import ACTION_MODES, init_ray, progress, train_config
from gatherzoo.learning.rllib_policy import RLlibSettings, export_policy
from gatherzoo.scenario.config import load_scenario, parse_override
from gatherzoo.utils.checks import integer

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "rllib_ppo.yml"
#: The arguments train/hyperparams/rllib_ppo.yml may set.
HYPERPARAMETERS = (
    "train_batch",
    "minibatch",
    "epochs",
    "lr",
    "entropy",
    "gamma",
    "hidden",
    "reward_scale",
    "k",
    "wait_s",
)
PROGRESS_FIELDS = (
    "iteration",
    "env_steps",
    "agent_steps",
    "return",
    "length",
    "deliveries",
    "agent_steps_per_s",
    "sample_s",
    "learn_s",
    "iteration_s",
    "wall_s",
)


@dataclass
class Args:
    scenario: str = field(default="tiny", metadata={"help": "a name in envs/ or a TOML path"})
    set: list[str] = field(default_factory=list, metadata={"help": "FIELD=VALUE overrides"})
    action_mode: str = field(
        default="macro",
        metadata={"help": "macro-actions or primitive moves", "choices": ACTION_MODES},
    )
    iterations: int = field(default=20, metadata={"help": "training iterations (in all)"})
    out: str = field(default="runs/rllib", metadata={"help": "output folder (resumed if present)"})
    env_runners: int = field(default=1, metadata={"help": "remote env runners (0: in-process)"})
    envs_per_runner: int = field(default=1, metadata={"help": "env copies per runner"})
    batched: int = field(
        default=0,
        metadata={
            "help": "macro mode: each runner steps its copies in this many processes, only "
            "deciding agents observing (0: RLlib's own vector env)"
        },
    )
    address: str = field(default="", metadata={"help": "Ray cluster (else RAY_ADDRESS/local)"})
    seed: int = field(default=1, metadata={"help": "training seed"})
    shared: bool = field(default=False, metadata={"help": "one policy for every agent"})
    train_batch: int = field(
        default=1000, metadata={"help": "env steps per iteration (each: one step of every agent)"}
    )
    minibatch: int = field(default=256, metadata={"help": "minibatch size"})
    epochs: int = field(default=4, metadata={"help": "PPO epochs per iteration"})
    lr: float = field(default=3e-4, metadata={"help": "Adam step size"})
    entropy: float = field(default=0.01, metadata={"help": "entropy coefficient"})
    gamma: float = field(default=0.99, metadata={"help": "discount per step or decision"})
    hidden: int = field(default=128, metadata={"help": "width of the two hidden layers"})
    reward_scale: float = field(
        default=0.0, metadata={"help": "multiply training rewards (0: by n_goals, M)"}
    )
    k: int = field(default=4, metadata={"help": "macro mode: candidates per choice"})
    wait_s: float = field(default=2.0, metadata={"help": "macro mode: seconds of 'wait'"})
    checkpoint_every: int = field(default=5, metadata={"help": "iterations between checkpoints"})
    wall_budget_s: float = field(default=0.0, metadata={"help": "stop after this many s (0 off)"})
    num_cpus: int = field(default=0, metadata={"help": "local Ray CPUs (0: all of the machine)"})
    threads: int = field(default=1, metadata={"help": "torch threads of the learner"})
    tensorboard: str = field(
        default="", metadata={"help": "write TensorBoard scalars into this folder (off if empty)"}
    )


def parse_args(argv: list[str] | None) -> tuple[Args, dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        meta = dict(f.metadata)
        if f.type in (bool, "bool"):
            parser.add_argument(flag, action="store_true", help=meta["help"])
        elif f.name == "set":
            parser.add_argument(flag, action="append", default=[], help=meta["help"])
        else:
            kind = {"int": int, "float": float, "str": str}[str(f.type)]
            parser.add_argument(flag, type=kind, default=f.default, **meta)
    add_hyperparams_flag(parser, HYPERPARAMS)
    ns, hyper = parse_with_hyperparams(parser, argv, HYPERPARAMETERS)
    fields = vars(ns)
    fields.pop("hyperparams")
    args = Args(**fields)
    try:
        for name in ("iterations", "train_batch", "minibatch", "epochs", "checkpoint_every"):
            integer("--" + name.replace("_", "-"), getattr(args, name), low=1)
        integer("--env-runners", args.env_runners, low=0)
        integer("--envs-per-runner", args.envs_per_runner, low=1)
        integer("--batched", args.batched, low=0)
        if args.batched and args.action_mode != "macro":
            raise ValueError("--batched: macro mode only")
    except ValueError as exc:
        parser.error(str(exc))
    return args, hyper.record(args, HYPERPARAMETERS, root=HYPERPARAMS.parents[2])


def main(argv: list[str] | None = None) -> Path:
    args, hyper = parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run_json = out / "run.json"
    if run_json.is_file():  # resuming: the run's settings must be the same
        before = json.loads(run_json.read_text())["args"]
        for key in ("scenario", "set", "action_mode", "shared", "hidden", "k", "wait_s"):
            if before[key] != getattr(args, key):
                raise SystemExit(
                    f"--out {args.out!r} holds a run with {key} = {before[key]!r}, not "
                    f"{getattr(args, key)!r}: choose another --out"
                )

    scenario = load_scenario(args.scenario, **dict(parse_override(t) for t in args.set))
    scale = args.reward_scale or float(scenario.n_goals)
    macro = (
        MacroConfig(k=args.k, wait_s=args.wait_s).settings() if args.action_mode == "macro" else {}
    )
    policies = "shared" if args.shared else "roles"
    settings = RLlibSettings.of(scenario, args.action_mode, policies, macro)  # type: ignore[arg-type]
    mapping = settings.policies
    import torch

    torch.set_num_threads(args.threads)  # more threads than cores slow a small MLP down 10x
    where = init_ray(args.address, args.num_cpus)
    print(f"ray: {where}; policies {sorted(set(mapping.values()))}; {mapping}", flush=True)

    import ray

    config = train_config(
        scenario,
        action_mode=args.action_mode,  # type: ignore[arg-type]
        policies=policies,
        hidden=args.hidden,
        macro=macro,
        reward_scale=scale,
        env_runners=args.env_runners,
        envs_per_runner=args.envs_per_runner,
        train_batch=args.train_batch,
        minibatch=args.minibatch,
        epochs=args.epochs,
        lr=args.lr,
        entropy=args.entropy,
        gamma=args.gamma,
        seed=args.seed,
    )
    if args.batched:
        from gatherzoo.learning.rllib_batched import batched_config

        config = batched_config(
            config, args.batched, scenario=scenario, action_mode="macro", macro=macro,
            reward_scale=scale,
        )  # fmt: skip
    algo = config.build_algo()
    checkpoint = out / "checkpoint"
    progress_csv = out / "progress.csv"
    done = 0
    if (checkpoint / "rllib_checkpoint.json").is_file():
        algo.restore_from_path(checkpoint.resolve())
        done = int(algo.iteration)
        print(f"resumed from {checkpoint} at iteration {done}", flush=True)
    elif progress_csv.exists():
        progress_csv.unlink()

    def save() -> None:
        algo.save_to_path(checkpoint.resolve())
        export_policy(checkpoint, out / "policy", settings)

    before_run = json.loads(run_json.read_text()) if run_json.is_file() else {}
    writer = None
    if args.tensorboard:
        from torch.utils.tensorboard import SummaryWriter

        writer = SummaryWriter(args.tensorboard)
    row: dict[str, Any] = {}
    while algo.iteration < args.iterations:
        result = algo.train()
        row = {**progress(result, scale), "wall_s": time.perf_counter() - t0}
        new = not progress_csv.exists()
        with progress_csv.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=PROGRESS_FIELDS)
            if new:
                w.writeheader()
            w.writerow(row)
        if writer is not None:
            for key in PROGRESS_FIELDS[1:]:
                if row.get(key) is not None:
                    writer.add_scalar(f"train/{key}", float(row[key]), int(row["iteration"]))
        print(
            f"[{row['iteration']:4d}] return {row['return']:.3f} length {row['length']:.1f} "
            f"deliveries {row['deliveries']:.1f} agent-steps/s {row['agent_steps_per_s']:.0f} "
            f"({row['agent_steps']} agent-steps, {row['wall_s']:.0f} s)",
            flush=True,
        )
        if algo.iteration % args.checkpoint_every == 0:
            save()
        if args.wall_budget_s and time.perf_counter() - t0 > args.wall_budget_s:
            print(f"wall budget of {args.wall_budget_s:.0f} s reached", flush=True)
            break
    save()
    if writer is not None:
        writer.close()
    run = {
        "args": dataclasses.asdict(args),
        "hyperparameters": hyper,
        "scenario": scenario.name,
        "reward_scale": scale,
        "iterations": int(algo.iteration),
        "env_steps": row.get("env_steps", before_run.get("env_steps", 0)),
        "agent_steps": row.get("agent_steps", before_run.get("agent_steps", 0)),
        "wall_seconds": round(before_run.get("wall_seconds", 0.0) + time.perf_counter() - t0, 1),
        "ray": where,
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Python {sys.version.split()[0]}",
        "command": "python train/rllib_ppo.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
    }
    run_json.write_text(json.dumps(run, indent=1) + "\n")
    algo.stop()
    ray.shutdown()
    print(f"policy: {out / 'policy'}  (gatherzoo evaluate --policy rllib:{out})", flush=True)
    return out


if __name__ == "__main__":
    main()
