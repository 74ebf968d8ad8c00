"""Shared pieces of the training scripts in ``train/`` (the ``train`` extra: SB3, sb3-contrib).

* :func:`parse_args` -- a dataclass of arguments as an ``argparse`` command line (``--help``
  shows each field's ``help`` metadata and default); :func:`parse_run_args` adds
  ``--hyperparams FILE`` (:mod:`gatherzoo.learning.hyperparams`);
* :func:`make_vec_env` -- copies of the env in primitive or macro mode (optionally with
  :class:`~gatherzoo.learning.shaping.PotentialShaping`) as one SB3 ``VecEnv`` with parameter
  sharing (:class:`gatherzoo.learning.sb3.ParallelVecEnv`); the role is a feature of the
  observation;
* :func:`evaluate_policy`, :func:`baselines` -- seeded episodes on the primitive env under the
  env's own reward (never the shaped one): the policy being trained, and the expert,
  ``direct``, greedy and random on the same seeds;
* :class:`EvalCallback` -- periodic evaluation, TensorBoard scalars, the best and the last
  checkpoint (policy files of :mod:`gatherzoo.learning.saved`), ``curve.csv`` and ``curve.png``
  (return against agent-steps, baselines as horizontal lines); :class:`ProgressCallback` -- a
  tqdm bar.

Seeds: training copy ``c`` of a run with seed ``s`` starts from reset seed ``1000 * s + c``
and continues its own seed sequence; evaluation uses reset seeds ``eval_seed ..
eval_seed + n - 1`` (default from 100000), so the two never share an episode.

Every function that takes a scenario also takes a
:class:`~gatherzoo.scenario.generated.ScenarioFamily` (``--scenario generated``): each training copy
is then a :class:`~gatherzoo.learning.redrawn.RedrawnEnv`, a new map per episode, drawn by the
episode seed (below 100000 for training), and each evaluation episode plays the map of its seed.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import platform
import sys
import time
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from gatherzoo.experiments.evaluation import mean_ci
from gatherzoo.learning.hyperparams import Hyperparams, add_hyperparams_flag, parse_with_hyperparams
from gatherzoo.learning.macro.controller import MacroConfig
from gatherzoo.learning.saved import LearnedPolicy, PolicySettings, save_model
from gatherzoo.learning.sb3 import ParallelVecEnv
from gatherzoo.policies.base import Policy, RunSummary
from gatherzoo.scenario.config import Scenario
from gatherzoo.scenario.generated import EpisodeSource, ScenarioFamily, load_source, scenario_for
from gatherzoo.utils.io import atomic_path, write_text

__all__ = [
    "BASELINES",
    "COMPARISON_COLUMNS",
    "SCRIPTED",
    "EvalCallback",
    "ProgressCallback",
    "ScaleReward",
    "arg_parser",
    "baselines",
    "evaluate_policy",
    "make_batched_env",
    "make_vec_env",
    "mean_ci",
    "parse_args",
    "parse_run_args",
    "plot_curve",
    "write_run_record",
]

BASELINES = ("expert", "direct", "greedy", "random")
#: The scripted rows of the comparison table (``docs/learning.md``), in its row order.
SCRIPTED = ("random", "greedy", "direct", "expert", "macro-nearest")
#: The comparison table's columns: scenario name -> the source it is loaded from
#: (:func:`gatherzoo.scenario.generated.load_source`), in column order.
COMPARISON_COLUMNS = {
    "tiny": "tiny",
    "small-rooms": "small-rooms",
    "small-halls": "small-halls",
    "paper-a": "paper-a",
    "paper-d": "paper-d",
    "generated": "generated",
    "unseen-1r5": "train/scenarios/unseen-1r5.toml",
    "unseen-move_base_arena": "train/scenarios/unseen-move_base_arena.toml",
}


def arg_parser(cls: type, description: str = "") -> argparse.ArgumentParser:
    """A dataclass of arguments as an ``argparse`` parser (``--field-name VALUE``)."""
    parser = argparse.ArgumentParser(description=description)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        flag = "--" + f.name.replace("_", "-")
        hint = hints[f.name]
        default = f.default
        if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        helptext = f"{f.metadata.get('help', '')} (default: {default!r})"
        args = typing.get_args(hint)
        if hint is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default)
            parser._actions[-1].help = helptext
            continue
        if typing.get_origin(hint) is typing.Literal:
            parser.add_argument(flag, choices=args, default=default, help=helptext)
            continue
        if typing.get_origin(hint) is list:
            parser.add_argument(flag, action="append", default=[], help=helptext)
            continue
        kind = next((a for a in args if a is not type(None)), hint) if args else hint
        parser.add_argument(flag, type=kind, default=default, help=helptext)
    return parser


def parse_args(cls: type, argv: Sequence[str] | None = None, description: str = "") -> Any:
    """Parse ``argv`` into an instance of the dataclass ``cls`` (``--field-name VALUE``)."""
    return cls(**vars(arg_parser(cls, description).parse_args(argv)))


def parse_run_args(
    cls: type,
    argv: Sequence[str] | None,
    description: str,
    hyperparams: str | Path,
    names: Sequence[str],
    mode: str | None = None,
) -> tuple[Any, Hyperparams]:
    """:func:`parse_args` with ``--hyperparams FILE`` (default ``hyperparams``): the file's
    sections for the run's scenario and mode set the defaults of ``names``, flags win
    (:mod:`gatherzoo.learning.hyperparams`). Returns the arguments and what the file gave."""
    parser = arg_parser(cls, description)
    parser.epilog = (
        f"Defaults of {', '.join('--' + n.replace('_', '-') for n in names)} come from "
        f"--hyperparams (sections default, SCENARIO, SCENARIO-MODE); a flag given wins."
    )
    add_hyperparams_flag(parser, hyperparams)
    ns, hp = parse_with_hyperparams(parser, argv, names, mode=mode)
    fields = vars(ns)
    fields.pop("hyperparams")
    return cls(**fields), hp


class ScaleReward(VecEnvWrapper):
    """Multiplies rewards by a constant (training only; the optimal policies do not change).

    A delivery pays about ``1 / M`` (eq. 5 over M requests); scaling by M brings it near 1,
    the range PPO's value loss and advantage estimates are tuned for.
    """

    def __init__(self, venv: ParallelVecEnv, scale: float) -> None:
        super().__init__(venv)
        self.parallel = venv
        self.scale = float(scale)

    def reset(self) -> VecEnvObs:
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        obs, rew, done, infos = self.venv.step_wait()
        return obs, rew * self.scale, done, infos

    def action_masks(self) -> np.ndarray:
        return self.parallel.action_masks()


def make_vec_env(
    scenario: EpisodeSource,
    settings: PolicySettings,
    n_copies: int,
    seed: int,
    shaping: float = 0.0,
    gamma: float = 0.99,
    reward_scale: float = 1.0,
) -> Any:
    """``n_copies`` copies of ``scenario`` in the settings' action mode as one SB3 VecEnv (of a
    family: copies that draw a new map per episode)."""
    from gatherzoo.learning.macro.env import MacroEnv
    from gatherzoo.learning.redrawn import RedrawnEnv
    from gatherzoo.learning.shaping import PotentialShaping
    from gatherzoo.mission.data_gathering import DataGatheringEnv

    source = load_source(scenario, n_collectors=0) if settings.roles == "workers" else scenario

    def build() -> Any:
        if isinstance(source, ScenarioFamily):
            return RedrawnEnv(source, wrap)
        return wrap(source)

    def wrap(sc: Scenario) -> Any:
        env: Any = DataGatheringEnv(sc)
        if settings.action_mode == "macro":
            env = MacroEnv(env, settings.macro_config())
        elif settings.geodesic:
            from gatherzoo.learning.geodesic import GeodesicObservation

            env = GeodesicObservation(env)
        if shaping > 0:
            env = PotentialShaping(env, gamma=gamma, scale=shaping)
        return env

    venv = ParallelVecEnv(build, n_copies=n_copies, base_seed=1000 * seed)
    return venv if reward_scale == 1.0 else ScaleReward(venv, reward_scale)


def make_batched_env(
    scenario: Scenario,
    settings: PolicySettings,
    n_copies: int,
    seed: int,
    reward_scale: float = 1.0,
    processes: int = 2,
) -> Any:
    """``n_copies`` macro-mode copies of ``scenario`` as one batched
    :class:`~gatherzoo.learning.sb3_batched.MacroVecEnv` over ``processes`` processes, for
    :class:`~gatherzoo.learning.sb3_batched.DecisionPPO` (copy ``c`` first reset with seed
    ``1000 * seed + c``, as :func:`make_vec_env`)."""
    from gatherzoo.learning.batched import BatchedMacroEnv, CopySpec
    from gatherzoo.learning.sb3_batched import MacroVecEnv

    if not isinstance(scenario, Scenario):
        raise ValueError(f"batched rollouts: a scenario, not a family ({scenario!r})")
    if settings.action_mode != "macro":
        raise ValueError("batched rollouts: macro mode only")
    source = load_source(scenario, n_collectors=0) if settings.roles == "workers" else scenario
    if not isinstance(source, Scenario):  # pragma: no cover - a scenario stays one
        raise TypeError("batched rollouts: the scenario became a family")
    spec = CopySpec(source, settings.macro_config())
    processes = min(processes, n_copies)
    return MacroVecEnv(BatchedMacroEnv(spec, n_copies, 1000 * seed, processes, reward_scale))


def evaluate_policy(
    policy: Policy, scenario: EpisodeSource, seeds: Sequence[int]
) -> list[RunSummary]:
    """One episode per seed on the primitive env (of a family: on the map of each seed)."""
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.policies import run_episode

    if isinstance(scenario, Scenario):
        env = DataGatheringEnv(scenario)
        return [run_episode(env, policy, seed=int(s)) for s in seeds]
    return [
        run_episode(DataGatheringEnv(scenario_for(scenario, int(s))), policy, seed=int(s))
        for s in seeds
    ]


def baselines(
    scenario: EpisodeSource, seeds: Sequence[int], names: Sequence[str] = BASELINES
) -> dict[str, float]:
    """Mean env return of each scripted policy on ``seeds`` (consecutive, from ``seeds[0]``)."""
    from gatherzoo.experiments.evaluation import evaluate

    out = {}
    for name in names:
        ev = evaluate(
            scenario, name, episodes=len(seeds), seed=int(seeds[0]), processes=1, progress=False
        )
        out[name] = float(ev.summary["return"])
    return out


def plot_curve(
    rows: Sequence[Mapping[str, float]], base: Mapping[str, float], png: str | Path, title: str
) -> None:
    """Return against agent-steps, the scripted policies as horizontal lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    if rows:
        x = [r["agent_steps"] for r in rows]
        ax.plot(x, [r["return"] for r in rows], "o-", color="C0", label="learned")
    styles = {"expert": "C3", "direct": "C2", "greedy": "C1", "random": "0.6"}
    for name, v in base.items():
        ax.axhline(v, ls="--", color=styles.get(name, "k"), label=f"{name} {v:.2f}")
    ax.set_xlabel("agent-steps (decisions in macro mode)")
    ax.set_ylabel("mean env return")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    with atomic_path(png) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


class ProgressCallback(BaseCallback):
    """A tqdm bar over the agent-steps; stops training after ``wall_s`` s (0: no limit)."""

    def __init__(self, total: int, wall_s: float = 0.0) -> None:
        super().__init__()
        self.total = int(total)
        self.wall_s = float(wall_s)
        self._t0 = time.perf_counter()
        self._bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=self.total,
            initial=self.num_timesteps,
            unit="step",
            dynamic_ncols=True,
            mininterval=5.0,
        )

    def _on_step(self) -> bool:
        self._bar.n = self.num_timesteps
        if self.n_calls % 256 == 0:
            self._bar.refresh()
        return not (self.wall_s > 0 and time.perf_counter() - self._t0 > self.wall_s)

    def _on_training_end(self) -> None:
        self._bar.n = self.num_timesteps
        self._bar.close()


class EvalCallback(BaseCallback):
    """Every ``every`` agent-steps: evaluate, log, keep the best and the last checkpoint."""

    def __init__(
        self,
        scenario: EpisodeSource,
        settings: PolicySettings,
        out: str | Path,
        every: int,
        seeds: Sequence[int],
        base: dict[str, float],
        title: str = "",
    ) -> None:
        super().__init__()
        self.scenario = scenario
        self.settings = settings
        self.out = Path(out)
        self.every = int(every)
        self.seeds = list(seeds)
        self.base = dict(base)
        self.title = title
        self.rows: list[dict[str, Any]] = []
        self.best = -math.inf
        self._next = 0
        self._t0 = time.perf_counter()
        self.wall_offset = 0.0
        curve = self.out / "curve.csv"
        if curve.exists():  # resuming: keep the curve and the best so far
            with curve.open() as f:
                self.rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
            if self.rows:
                self.best = max(r["return"] for r in self.rows)
                self.wall_offset = self.rows[-1]["wall_s"]

    def _on_training_start(self) -> None:
        self._next = self.num_timesteps + self.every
        if not self.rows:
            self.evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next = self.num_timesteps + self.every
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if not self.rows or self.rows[-1]["agent_steps"] < self.num_timesteps:
            self.evaluate()

    def evaluate(self) -> float:
        pol = LearnedPolicy(self.model, self.settings)
        summ = evaluate_policy(pol, self.scenario, self.seeds)
        ret = float(np.mean([s["return"] for s in summ]))
        wall = self.wall_offset + time.perf_counter() - self._t0
        row = {
            "agent_steps": float(self.num_timesteps),
            "return": ret,
            "deliveries": float(np.mean([s["deliveries"] for s in summ])),
            "wall_s": round(wall, 1),
        }
        self.rows.append(row)
        self.logger.record("eval/return", ret)
        self.logger.record("eval/deliveries", row["deliveries"])
        self.out.mkdir(parents=True, exist_ok=True)
        save_model(self.model, self.out / "last.zip", self.settings)
        if ret > self.best:
            self.best = ret
            save_model(self.model, self.out / "best.zip", self.settings)
            write_text(
                self.out / "best.txt",
                f"agent_steps {int(self.num_timesteps)}\nreturn {ret:.4f}\nwall_s {wall:.1f}\n",
            )
        with atomic_path(self.out / "curve.csv") as tmp, tmp.open("w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=list(row))
            wr.writeheader()
            wr.writerows(self.rows)
        plot_curve(self.rows, self.base, self.out / "curve.png", self.title)
        print(
            f"[eval] steps {int(self.num_timesteps)} return {ret:.3f} best {self.best:.3f} "
            f"wall {wall:.0f}s",
            flush=True,
        )
        return ret


def macro_settings(k: int, wait_s: float) -> dict[str, Any]:
    """The ``macro`` field of :class:`PolicySettings` from the scripts' arguments."""
    return MacroConfig(k=k, wait_s=wait_s).settings()


def write_run_record(
    out: Path,
    script: str,
    args: Any,
    argv: Sequence[str] | None,
    *,
    env_steps: int,
    wall: float,
    best_return: float,
    eval_seeds: Sequence[int],
    baselines: Mapping[str, float],
    **extra: Any,
) -> dict[str, Any]:
    """Write ``out/run.json``: the arguments (a dataclass), the command line, the budget (samples,
    wall seconds), the best evaluation, its seeds and baselines, the machine, and ``extra``."""
    import torch

    run: dict[str, Any] = {
        "args": dataclasses.asdict(args),
        "command": " ".join(
            ["python", f"train/{script}", *(argv if argv is not None else sys.argv[1:])]
        ),
        "env_steps": int(env_steps),
        "wall_seconds": round(wall, 1),
        "best_return": best_return,
        "eval_seeds": list(eval_seeds),
        "baselines": dict(baselines),
        **extra,
        "machine": f"{platform.machine()} {platform.processor() or ''} "
        f"{torch.get_num_threads()} torch thread(s), python {platform.python_version()}",
    }
    write_text(out / "run.json", json.dumps(run, indent=2) + "\n")
    return run
