"""A Ray Tune sweep of RLlib PPO over seeds, learning rate, entropy and batch size, with ASHA.

Reads top to bottom: arguments, Ray (local, or the cluster of ``--address`` / ``RAY_ADDRESS``),
the PPO config of ``train/rllib_ppo.py`` (:func:`gatherzoo.learning.rllib.train_config`) with a grid
over ``--seeds`` x ``--lr`` x ``--entropy`` x ``--train-batch``, the ASHA scheduler
(asynchronous successive halving: trials below the top ``1/reduction`` at a rung stop early;
``--grace`` iterations before the first cut) on the team's training return, and the outputs.

    python train/tune.py --scenario tiny --iterations 40 --seeds 2 --lr 1e-4 3e-4 --out runs/t

Writes into ``--out``: ``results.csv`` and ``results.md`` (one row per trial: its settings,
iterations run, last return, deliveries, episode length, agent-steps; best first), ``best/``
(the best trial's last checkpoint as a policy directory with its manifest: ``gatherzoo
evaluate --policy rllib:OUT/best``), and Tune's own experiment folder ``tune/``.

The sweep ranks by RLlib's ``env_runners/episode_return_mean``: the training return summed
over agents (the shared reward scaled by ``--reward-scale``), a monotone image of the env's own
return. A trial holds one CPU for its learner and one per env runner (``--env-runners``; 0
samples inside the trial's process), so a 2-CPU machine runs two trials with 0 runners at once.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

from gatherzoo.learning.rllib import ACTION_MODES, init_ray, progress, train_config
from gatherzoo.learning.rllib_policy import RLlibSettings, export_policy
from gatherzoo.scenario.config import load_scenario, parse_override
from gatherzoo.utils.checks import integer, number

METRIC = "env_runners/episode_return_mean"
COLUMNS = (
    "trial",
    "seed",
    "lr",
    "entropy",
    "train_batch",
    "iterations",
    "return",
    "deliveries",
    "length",
    "agent_steps",
)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="tiny", help="a name in envs/ or a TOML path")
    p.add_argument("--set", action="append", default=[], help="FIELD=VALUE overrides")
    p.add_argument("--action-mode", default="macro", choices=ACTION_MODES)
    p.add_argument("--iterations", type=int, default=40, help="ASHA's max_t (iterations)")
    p.add_argument("--grace", type=int, default=5, help="ASHA grace period (iterations)")
    p.add_argument("--reduction", type=float, default=3.0, help="ASHA reduction factor")
    p.add_argument("--seeds", type=int, default=2, help="seeds 1..S")
    p.add_argument("--lr", type=float, nargs="+", default=[1e-4, 3e-4, 1e-3])
    p.add_argument("--entropy", type=float, nargs="+", default=[0.0, 0.01])
    p.add_argument("--train-batch", type=int, nargs="+", default=[500, 1000], help="env steps")
    p.add_argument("--minibatch", type=int, default=256)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--hidden", type=int, default=128)
    p.add_argument("--shared", action="store_true", help="one policy for every agent")
    p.add_argument("--reward-scale", type=float, default=0.0, help="0: by n_goals, M")
    p.add_argument("--k", type=int, default=4, help="macro mode: candidates per choice")
    p.add_argument("--wait-s", type=float, default=2.0, help="macro mode: seconds of 'wait'")
    p.add_argument("--env-runners", type=int, default=0, help="env runners per trial")
    p.add_argument("--concurrent", type=int, default=0, help="trials at once (0: as CPUs allow)")
    p.add_argument("--address", default="", help="Ray cluster (else RAY_ADDRESS or local)")
    p.add_argument("--num-cpus", type=int, default=0, help="local Ray CPUs (0: the machine's)")
    p.add_argument("--out", default="runs/tune", help="output folder")
    args = p.parse_args(argv)
    try:
        for name in ("iterations", "grace", "seeds", "minibatch", "epochs"):
            integer(f"--{name}", getattr(args, name), low=1)
        for batch in args.train_batch:
            integer("--train-batch", batch, low=1)
        for lr in args.lr:
            number("--lr", lr, positive=True)
        for entropy in args.entropy:
            number("--entropy", entropy, low=0)
    except ValueError as exc:
        p.error(str(exc))
    return args


def write_tables(rows: list[dict[str, Any]], out: Path) -> None:
    with (out / "results.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    fmt = {"return": "{:.3f}", "deliveries": "{:.1f}", "length": "{:.1f}", "lr": "{:g}"}
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        cells = [fmt.get(c, "{}").format(r[c]) for c in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    (out / "results.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    scenario = load_scenario(args.scenario, **dict(parse_override(t) for t in args.set))
    scale = args.reward_scale or float(scenario.n_goals)
    macro = {"k": args.k, "wait_s": args.wait_s} if args.action_mode == "macro" else {}
    policies = "shared" if args.shared else "roles"
    settings = RLlibSettings.of(scenario, args.action_mode, policies, macro)
    where = init_ray(args.address, args.num_cpus)
    print(f"ray: {where}", flush=True)

    import ray
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler

    config = train_config(
        scenario,
        action_mode=args.action_mode,
        policies=policies,
        hidden=args.hidden,
        macro=macro,
        reward_scale=scale,
        env_runners=args.env_runners,
        minibatch=args.minibatch,
        epochs=args.epochs,
    )
    config = config.training(
        lr=tune.grid_search(args.lr),
        entropy_coeff=tune.grid_search(args.entropy),
        train_batch_size_per_learner=tune.grid_search(args.train_batch),
    ).debugging(seed=tune.grid_search(list(range(1, args.seeds + 1))))
    scheduler = ASHAScheduler(
        max_t=args.iterations, grace_period=min(args.grace, args.iterations),
        reduction_factor=args.reduction,
    )  # fmt: skip
    tuner = tune.Tuner(
        "PPO",
        param_space=config,
        tune_config=tune.TuneConfig(
            metric=METRIC,
            mode="max",
            scheduler=scheduler,
            max_concurrent_trials=args.concurrent or None,
        ),
        run_config=tune.RunConfig(
            name="sweep",
            storage_path=str(out / "tune"),
            stop={"training_iteration": args.iterations},
            checkpoint_config=tune.CheckpointConfig(num_to_keep=1, checkpoint_at_end=True),
            verbose=0,
        ),
    )
    grid = tuner.fit()
    rows = []
    for k, r in enumerate(grid):
        if r.error is not None:
            raise RuntimeError(f"trial {k} failed: {r.error}") from r.error
        c, fig = r.config, progress(r.metrics, scale)
        rows.append(
            {
                "trial": k,
                "seed": c["seed"],
                "lr": c["lr"],
                "entropy": c["entropy_coeff"],
                "train_batch": c.get("train_batch_size_per_learner")
                or c["_train_batch_size_per_learner"],
                "iterations": fig["iteration"],
                "return": fig["return"],
                "deliveries": fig["deliveries"],
                "length": fig["length"],
                "agent_steps": fig["agent_steps"],
            }
        )
    rows.sort(key=lambda r: -r["return"])
    write_tables(rows, out)
    best = grid.get_best_result(metric=METRIC, mode="max")
    if best.checkpoint is None:
        raise RuntimeError("the best trial left no checkpoint")
    export_policy(best.checkpoint.path, out / "best", settings)
    ray.shutdown()
    print(f"{len(rows)} trials; table {out / 'results.md'}; best policy rllib:{out / 'best'}")
    print((out / "results.md").read_text(), end="")
    return out


if __name__ == "__main__":
    main()
