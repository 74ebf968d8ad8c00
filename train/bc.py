"""Behaviour cloning from the expert (the paper's planner) onto MaskablePPO's policy network.

Reads top to bottom: arguments and seeding; demonstrations (observation, action mask, the
expert's action) from expert rollouts on many seeds, in **primitive** mode; a MaskablePPO
model built exactly as ``train/ppo.py --action-mode primitive`` builds it, so that
``ppo.py --init`` fine-tunes the result; masked cross-entropy on that policy object
(``policy.evaluate_actions(obs, actions, action_masks=...)``) with held-out agreement;
periodic evaluation under the env's own reward, the best checkpoint kept.

Why primitive mode: the expert acts in primitive moves and reads its plan (segments, collector
paths, meeting points), which the macro set cannot express without loss (an intercept of a
moving collector is neither "upload" nor "hand over to the nearest collector"), so its exact
actions are the labels. Samples where the mask allows only "stay" (in transit, disabled) carry
no choice and are dropped.

    python train/bc.py --scenario tiny --episodes 40 --epochs 30 --out runs/bc-tiny

Hyperparameters per scenario come from ``train/hyperparams/bc.yml`` (flags win). Writes into
``--out``: ``best.zip`` / ``last.zip``, ``curve.csv``/``curve.png`` (return against
demonstration samples seen), ``bc.csv`` (loss and held-out agreement per epoch), ``run.json``
(with the hyperparameters used); TensorBoard logs only with ``--tensorboard DIR`` (off by
default). ``--resume last.zip`` continues from its weights and epoch.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3.common.logger import Logger, configure
from tqdm import tqdm

from gatherzoo.learning.saved import PolicySettings, load_model
from gatherzoo.learning.training import (
    EvalCallback,
    baselines,
    make_vec_env,
    parse_run_args,
    write_run_record,
)
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.policies import make_policy
from gatherzoo.scenario.config import Scenario, load_scenario, parse_override

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "bc.yml"
#: The arguments train/hyperparams/bc.yml may set.
HYPERPARAMETERS = ("episodes", "heldout", "epochs", "batch_size", "learning_rate", "net")


@dataclass
class Args:
    scenario: str = field(default="tiny", metadata={"help": "a name in envs/ or a TOML path"})
    set: list[str] = field(default_factory=list, metadata={"help": "FIELD=VALUE overrides"})
    episodes: int = field(default=40, metadata={"help": "expert demonstration episodes"})
    demo_seed: int = field(default=500_000, metadata={"help": "first demonstration seed"})
    heldout: float = field(default=0.1, metadata={"help": "share of episodes held out"})
    epochs: int = field(default=30, metadata={"help": "passes over the demonstrations"})
    batch_size: int = field(default=1024, metadata={"help": "minibatch size"})
    learning_rate: float = field(default=1e-3, metadata={"help": "Adam step size"})
    net: int = field(default=128, metadata={"help": "width of the two hidden layers"})
    eval_every: int = field(default=5, metadata={"help": "epochs between env evaluations"})
    eval_episodes: int = field(default=10, metadata={"help": "evaluation episodes"})
    eval_seed: int = field(default=100_000, metadata={"help": "first evaluation seed"})
    baselines: bool = field(default=True, metadata={"help": "evaluate expert/direct/greedy"})
    resume: str = field(default="", metadata={"help": "continue from this checkpoint"})
    trust: bool = field(default=False, metadata={"help": "load --resume without a card"})
    seed: int = field(default=1, metadata={"help": "seed of the split and the minibatches"})
    threads: int = field(default=1, metadata={"help": "torch threads"})
    tensorboard: str = field(
        default="", metadata={"help": "write TensorBoard logs into this folder (off if empty)"}
    )
    out: str = field(default="runs/bc", metadata={"help": "output folder"})


def demonstrations(scenario: Scenario, seeds: list[int]) -> list[tuple[np.ndarray, ...]]:
    """Per episode: (obs, masks, expert actions) of the samples with a real choice."""
    env = DataGatheringEnv(scenario)
    expert = make_policy("expert")
    out = []
    for seed in tqdm(seeds, desc="expert demonstrations", mininterval=5.0):
        obs, infos = env.reset(seed=seed, options=expert.reset_options(env.scenario))
        expert.reset(env, seed)
        o_ep, m_ep, a_ep = [], [], []
        while env.agents:
            acts = expert.act(obs, infos)
            for a in env.agents:
                mask = obs[a]["action_mask"]
                if mask[1:].any():
                    o_ep.append(obs[a]["observation"])
                    m_ep.append(mask.astype(bool))
                    a_ep.append(acts[a])
            obs, _, _, _, infos = env.step(acts)
        out.append((np.stack(o_ep), np.stack(m_ep), np.asarray(a_ep, dtype=np.int64)))
    return out


def agreement(policy, obs: torch.Tensor, masks: np.ndarray, acts: torch.Tensor) -> float:
    with torch.no_grad():
        dist = policy.get_distribution(obs, action_masks=masks)
        pred = dist.distribution.probs.argmax(dim=1)
    return float((pred == acts).float().mean())


def main(argv: list[str] | None = None) -> Path:
    args, hyper = parse_run_args(
        Args, argv, __doc__.splitlines()[0], HYPERPARAMS, HYPERPARAMETERS, mode="primitive"
    )
    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)

    scenario = load_scenario(args.scenario, **dict(parse_override(t) for t in args.set))
    settings = PolicySettings(action_mode="primitive", scenario=scenario.name)

    # Demonstrations: whole episodes go to training or to the held-out set.
    seeds = list(range(args.demo_seed, args.demo_seed + args.episodes))
    demos = demonstrations(scenario, seeds)
    n_held = max(1, round(args.heldout * len(demos))) if len(demos) > 1 else 0
    order = rng.permutation(len(demos))
    held = [demos[i] for i in order[:n_held]] or demos
    train = [demos[i] for i in order[n_held:]] or demos
    cat = [np.concatenate(x) for x in zip(*train)]
    obs_t, masks, acts_t = torch.as_tensor(cat[0]), cat[1], torch.as_tensor(cat[2])
    hcat = [np.concatenate(x) for x in zip(*held)]
    h_obs, h_masks, h_acts = torch.as_tensor(hcat[0]), hcat[1], torch.as_tensor(hcat[2])
    print(f"{len(acts_t)} training samples, {len(h_acts)} held out", flush=True)

    # The policy object of MaskablePPO, as train/ppo.py builds it in primitive mode.
    venv = make_vec_env(scenario, settings, n_copies=1, seed=args.seed)
    model = MaskablePPO(
        "MlpPolicy",
        venv,
        policy_kwargs={"net_arch": [args.net, args.net]},
        seed=args.seed,
        device="cpu",
    )
    start_epoch = 0
    if args.resume:
        prev, _ = load_model(args.resume, trust=args.trust)
        model.policy.load_state_dict(prev.policy.state_dict())
        state = out / "bc_state.json"
        start_epoch = json.loads(state.read_text())["epoch"] if state.exists() else 0
    policy = model.policy
    opt = torch.optim.Adam(policy.parameters(), lr=args.learning_rate)
    # SB3's logger: TensorBoard scalars with --tensorboard, else no output at all.
    model.set_logger(
        configure(args.tensorboard, ["tensorboard"]) if args.tensorboard else Logger(None, [])
    )

    eval_seeds = list(range(args.eval_seed, args.eval_seed + args.eval_episodes))
    base_file = out / "baselines.json"
    if base_file.exists():
        base = json.loads(base_file.read_text())
    else:
        names = ("expert", "direct", "greedy")
        base = baselines(scenario, eval_seeds, names) if args.baselines else {}
        base_file.write_text(json.dumps(base, indent=2) + "\n")
    evaluator = EvalCallback(
        scenario, settings, out, 1, eval_seeds, base, f"BC from the expert on {scenario.name}"
    )
    evaluator.init_callback(model)

    log_rows = []
    n = len(acts_t)
    for epoch in tqdm(range(start_epoch, args.epochs), desc="BC epochs", mininterval=5.0):
        perm = torch.as_tensor(rng.permutation(n))
        total = 0.0
        for b in range(0, n, args.batch_size):
            idx = perm[b : b + args.batch_size]
            _, logp, _ = policy.evaluate_actions(
                obs_t[idx], acts_t[idx], action_masks=masks[idx.numpy()]
            )
            loss = -logp.mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        row = {
            "epoch": epoch + 1,
            "loss": total / n,
            "heldout_agreement": agreement(policy, h_obs, h_masks, h_acts),
            "train_agreement": agreement(policy, obs_t[:20000], masks[:20000], acts_t[:20000]),
        }
        log_rows.append(row)
        model.logger.record("bc/loss", row["loss"])
        model.logger.record("bc/heldout_agreement", row["heldout_agreement"])
        if (epoch + 1) % args.eval_every == 0 or epoch + 1 == args.epochs:
            evaluator.num_timesteps = (epoch + 1) * n
            evaluator.evaluate()
        model.logger.dump((epoch + 1) * n)
        (out / "bc_state.json").write_text(json.dumps({"epoch": epoch + 1}) + "\n")
        print(
            f"epoch {epoch + 1}: loss {row['loss']:.4f} held-out agreement "
            f"{row['heldout_agreement']:.3f}",
            flush=True,
        )
    with (out / "bc.csv").open("a" if args.resume else "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=["epoch", "loss", "heldout_agreement", "train_agreement"])
        if not args.resume:
            wr.writeheader()
        wr.writerows(log_rows)
    wall = time.perf_counter() - t_start
    write_run_record(
        out,
        "bc.py",
        args,
        argv,
        env_steps=sum(len(d[2]) for d in demos),
        wall=wall,
        best_return=evaluator.best,
        eval_seeds=eval_seeds,
        baselines=base,
        bc=log_rows,
        algorithm="BC",
        hyperparameters=hyper.record(args, HYPERPARAMETERS, root=HYPERPARAMS.parents[2]),
    )
    print(f"done in {wall:.0f} s; best return {evaluator.best:.3f}")
    return out / "best.zip"


if __name__ == "__main__":
    main()
