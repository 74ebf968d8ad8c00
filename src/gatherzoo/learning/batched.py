"""Batched macro envs: B copies of :class:`~gatherzoo.learning.macro.env.MacroEnv` per call.

Training stacks step many copies of an env in one call and hand the learner stacked arrays
(Gymnasium's vector envs, SB3's ``VecEnv``, EnvPool): the Python cost of a call is paid once
per batch, not once per agent. This module is that layer for the macro mode, free of any
learning library; :mod:`gatherzoo.learning.sb3_batched` (SB3) and
:mod:`gatherzoo.learning.rllib_batched` (RLlib) sit on it.

* :class:`CopySpec` -- what builds one copy (a scenario and its
  :class:`~gatherzoo.learning.macro.controller.MacroConfig`), picklable for a worker process.
* :class:`MacroBatch` -- ``copies`` MacroEnvs in this process. :meth:`MacroBatch.step` takes
  ``(B, N)`` macros and returns a :class:`BatchStep` of stacked arrays (observations, masks,
  who decides, each copy's reward and elapsed seconds, which copies ended). It steps each copy
  with :meth:`MacroEnv.step_arrays <gatherzoo.learning.macro.env.MacroEnv.step_arrays>`, so a
  copy plays exactly the episode the plain env plays from the same seed.
* :class:`BatchedMacroEnv` -- the same interface over ``processes`` processes: this process
  steps the first share of the copies while each worker process steps its own share, all at
  once (the ``in_parent`` pattern of :func:`gatherzoo.utils.parallel.parallel_map`). On a 2-core
  machine ``processes=2`` is this process plus one worker: one pipe round trip per batched
  step, and no process that only waits. The shares are contiguous and fixed, so the copies
  and their seeds do not depend on ``processes``.
* :class:`CopyView` -- one copy as a single gymnasium ``Env`` over the team's stacked arrays
  (``MultiDiscrete`` macros), the view that SB3's ``check_env`` checks.

Choices:

* **Seeds.** Copy ``c`` is reset with ``base_seed + c`` at its first reset and continues its
  own seed sequence afterwards (the inner env's ``reset(seed=None)``), as
  :class:`gatherzoo.learning.sb3.ParallelVecEnv` does.
* **Auto-reset.** A copy that ends (every agent truncates at ``t_mission``) is reset in the
  same call; the :class:`BatchStep` carries its last observation (``terminal_obs``) and its
  episode summary, and its rows of ``obs``/``masks``/``deciding`` are the new episode's.
* **Rewards** are per copy (the team's shared reward summed over the wrapper step), times
  ``reward_scale`` (the training scale; evaluation always uses the env's own reward).
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from gymnasium import Env, spaces

from gatherzoo.grid.arrays import BoolArray, Float32Array, FloatArray, Int8Array, IntArray
from gatherzoo.learning.macro.controller import Macro, MacroConfig
from gatherzoo.learning.macro.env import MacroEnv, MacroStep
from gatherzoo.mission.records import EpisodeSummary
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.checks import integer, number
from gatherzoo.utils.parallel import watch_parent

__all__ = ["BatchStep", "BatchedMacroEnv", "CopySpec", "CopyView", "MacroBatch"]


@dataclass(frozen=True)
class CopySpec:
    """What builds one copy: the scenario and the macro settings (picklable)."""

    scenario: Scenario
    macro: MacroConfig = field(default_factory=MacroConfig)

    def build(self) -> MacroEnv:
        return MacroEnv(self.scenario, self.macro)


class BatchStep(NamedTuple):
    """Stacked arrays of one batched step (or reset) over B copies of N agents."""

    obs: Float32Array
    """``(B, N, obs_size)``: after an auto-reset, the new episode's first observation."""
    masks: Int8Array
    """``(B, N, n_actions)``."""
    deciding: BoolArray
    """``(B, N)``: agents at a decision point (the only ones whose macro is read)."""
    reward: FloatArray
    """``(B,)``: each copy's shared reward over the step, times ``reward_scale``."""
    elapsed_s: FloatArray
    """``(B,)``: mission seconds the step took in each copy (0 at a reset)."""
    done: BoolArray
    """``(B,)``: copies whose episode ended in this step (and were reset)."""
    terminal_obs: Float32Array
    """``(B, N, obs_size)``: for ended copies the observation at the mission's end; for the
    others the same as ``obs``."""
    episodes: list[tuple[int, EpisodeSummary]]
    """``(copy, episode summary)`` of each ended copy."""


def _stack(parts: Sequence[BatchStep]) -> BatchStep:
    if len(parts) == 1:
        return parts[0]
    episodes: list[tuple[int, EpisodeSummary]] = []
    base = 0
    for p in parts:
        episodes += [(base + c, s) for c, s in p.episodes]
        base += len(p.done)

    def cat(f: str) -> Any:
        return np.concatenate([getattr(p, f) for p in parts])

    return BatchStep(
        cat("obs"), cat("masks"), cat("deciding"), cat("reward"), cat("elapsed_s"), cat("done"),
        cat("terminal_obs"), episodes,
    )  # fmt: skip


class MacroBatch:
    """``copies`` MacroEnvs stepped in this process (see the module docstring)."""

    def __init__(
        self, spec: CopySpec, copies: int, base_seed: int = 0, reward_scale: float = 1.0
    ) -> None:
        self.copies = integer("copies", copies, low=1)
        self.spec = spec
        self.envs = [spec.build() for _ in range(self.copies)]
        self.base_seed = int(base_seed)
        self.reward_scale = number("reward_scale", reward_scale, positive=True)
        env = self.envs[0]
        self.n_agents = len(env.possible_agents)
        self.obs_size = env.config.obs_size
        self.n_actions = env.config.n_actions
        self._started = False
        self._current: list[MacroStep] = [
            MacroStep(
                np.zeros(0, np.float32), np.zeros(0, np.int8), 0.0, False, 0, np.zeros(0, bool)
            )
        ] * self.copies

    @property
    def decisions(self) -> int:
        """Choices made by deciding agents in all copies so far."""
        return sum(e.decisions for e in self.envs)

    def _empty(self) -> tuple[Float32Array, Int8Array, BoolArray]:
        b, n = self.copies, self.n_agents
        return (
            np.zeros((b, n, self.obs_size), np.float32),
            np.zeros((b, n, self.n_actions), np.int8),
            np.zeros((b, n), bool),
        )

    def reset(self, seed: int | None = None) -> BatchStep:
        """Reset every copy: copy ``c`` with seed ``seed + c`` (default ``base_seed + c`` at
        the first reset, then each copy's own seed sequence)."""
        obs, masks, dec = self._empty()
        if seed is None and not self._started:
            seed = self.base_seed
        for c, env in enumerate(self.envs):
            r = env.reset_arrays(seed=None if seed is None else int(seed) + c)
            obs[c], masks[c], dec[c] = r.obs, r.masks, r.deciding
            self._current[c] = r
        self._started = True
        z = np.zeros(self.copies)
        return BatchStep(obs, masks, dec, z, z.copy(), np.zeros(self.copies, bool), obs, [])

    def step(self, actions: IntArray, hold: BoolArray | None = None) -> BatchStep:
        """Step every copy with its row of ``(B, N)`` macros (those of deciding agents are
        read; the others must be ``continue``, as the masks say). A copy whose ``hold`` is
        True is not stepped: its rows repeat its current observation, with no reward and no
        time elapsed (an env runner's "reset on the next step")."""
        if not self._started:
            raise RuntimeError("MacroBatch.step() before reset()")
        acts = np.asarray(actions, dtype=np.int64).reshape(self.copies, self.n_agents)
        obs, masks, dec = self._empty()
        reward = np.zeros(self.copies)
        elapsed = np.zeros(self.copies)
        done = np.zeros(self.copies, bool)
        ended: dict[int, Float32Array] = {}
        episodes: list[tuple[int, EpisodeSummary]] = []
        for c, env in enumerate(self.envs):
            if hold is not None and hold[c]:
                r = self._current[c]
                obs[c], masks[c], dec[c] = r.obs, r.masks, r.deciding
                continue
            r = env.step_arrays(acts[c])
            reward[c] = r.reward * self.reward_scale
            elapsed[c] = r.steps * env.inner.world.dt
            if r.truncated:
                ended[c] = r.obs
                done[c] = True
                episodes.append((c, env.episode_summary()))
                r = env.reset_arrays()
            obs[c], masks[c], dec[c] = r.obs, r.masks, r.deciding
            self._current[c] = r
        terminal = obs
        if ended:
            terminal = obs.copy()
            for c, o in ended.items():
                terminal[c] = o
        return BatchStep(obs, masks, dec, reward, elapsed, done, terminal, episodes)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _serve(conn: Any, spec: CopySpec, copies: int, base_seed: int, scale: float) -> None:
    """A worker process: a :class:`MacroBatch` driven over ``conn`` until ``close``."""
    watch_parent(None)
    batch: MacroBatch | None = None
    try:
        batch = MacroBatch(spec, copies, base_seed, scale)
        conn.send(("ok", None))
        while True:
            cmd, arg = conn.recv()
            if cmd == "close":
                break
            out: Any = batch.reset(arg) if cmd == "reset" else batch.step(*arg)
            conn.send(("ok", (out, batch.decisions)))
    except (EOFError, KeyboardInterrupt):  # the parent went away
        pass
    except Exception:  # handed to the parent, which raises it
        with contextlib.suppress(OSError):  # unless the parent closed the pipe first
            conn.send(("error", traceback.format_exc()))
    finally:
        if batch is not None:
            batch.close()
        conn.close()


class BatchedMacroEnv:
    """:class:`MacroBatch`'s interface over ``processes`` processes (module docstring)."""

    def __init__(
        self,
        spec: CopySpec,
        copies: int,
        base_seed: int = 0,
        processes: int = 2,
        reward_scale: float = 1.0,
    ) -> None:
        copies = integer("copies", copies, low=1)
        processes = integer("processes", processes, low=1, high=copies)
        bounds = np.linspace(0, copies, processes + 1).round().astype(int).tolist()
        self.copies, self.spec = copies, spec
        self.local = MacroBatch(spec, bounds[1], base_seed, reward_scale)
        self.n_agents, self.obs_size = self.local.n_agents, self.local.obs_size
        self.n_actions = self.local.n_actions
        self._bounds = bounds
        self._conns: list[Any] = []
        self._procs: list[Any] = []
        self._remote_decisions = [0] * (processes - 1)
        ctx = multiprocessing.get_context("spawn")
        for lo, hi in itertools.pairwise(bounds[1:]):
            parent, child = ctx.Pipe()
            p = ctx.Process(
                target=_serve,
                args=(child, spec, hi - lo, int(base_seed) + lo, reward_scale),
                daemon=True,
                name="gatherzoo-batch",
            )
            p.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(p)
        for conn in self._conns:
            self._receive(conn)

    @property
    def decisions(self) -> int:
        return self.local.decisions + sum(self._remote_decisions)

    def _receive(self, conn: Any) -> Any:
        try:
            status, value = conn.recv()
        except EOFError:
            self.close()
            raise RuntimeError("BatchedMacroEnv: a worker process died") from None
        if status == "error":
            self.close()
            raise RuntimeError(f"BatchedMacroEnv: a worker process failed:\n{value}")
        return value

    def _call(self, cmd: str, arg: Any) -> BatchStep:
        b = self._bounds
        args: list[Any]
        if cmd == "step":
            acts = np.asarray(arg[0], dtype=np.int64).reshape(self.copies, self.n_agents)
            hold = arg[1]
            args = [
                (acts[lo:hi], None if hold is None else hold[lo:hi])
                for lo, hi in itertools.pairwise(b)
            ]
        else:  # reset: each share's first copy is seeded with seed + its first index
            args = [None if arg is None else int(arg) + lo for lo in b[:-1]]
        for w, conn in enumerate(self._conns):
            conn.send((cmd, args[w + 1]))
        try:
            parts = [self.local.step(*args[0]) if cmd == "step" else self.local.reset(args[0])]
        except Exception:
            for conn in self._conns:  # the workers answer the same call: drain them first
                conn.recv()
            raise
        for w, conn in enumerate(self._conns):
            part, self._remote_decisions[w] = self._receive(conn)
            parts.append(part)
        return _stack(parts)

    def reset(self, seed: int | None = None) -> BatchStep:
        """Reset every copy (see :meth:`MacroBatch.reset`)."""
        return self._call("reset", seed)

    def step(self, actions: IntArray, hold: BoolArray | None = None) -> BatchStep:
        """Step every copy (see :meth:`MacroBatch.step`)."""
        return self._call("step", (actions, hold))

    def close(self) -> None:
        for conn in self._conns:
            with contextlib.suppress(OSError):
                conn.send(("close", None))
            conn.close()
        for p in self._procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
        self._conns, self._procs = [], []
        self.local.close()

    def __enter__(self) -> BatchedMacroEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class CopyView(Env[dict[str, np.ndarray], np.ndarray]):
    """One copy as a gymnasium ``Env``: the team's stacked observation and masks, one macro
    per agent (``MultiDiscrete``). A masked macro is replaced by ``wait`` for a deciding agent
    and by ``continue`` for the others (the rule of
    :class:`~gatherzoo.learning.macro.policy.MacroPolicy`), so any action is accepted."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(self, spec: CopySpec) -> None:
        self.env = spec.build()
        n, cfg = len(self.env.possible_agents), self.env.config
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-1.0, 1.0, (n, cfg.obs_size), np.float32),
                "action_mask": spaces.Box(0, 1, (n, cfg.n_actions), np.int8),
            }
        )
        self.action_space = spaces.MultiDiscrete(np.full(n, cfg.n_actions))
        self._last: MacroStep | None = None

    def _out(self, r: MacroStep) -> dict[str, np.ndarray]:
        self._last = r
        return {"observation": r.obs, "action_mask": r.masks}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        r = self.env.reset_arrays(seed=seed, options=options)
        return self._out(r), {"deciding": r.deciding.copy()}

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._last is None:
            raise RuntimeError("CopyView.step() before reset()")
        acts = np.asarray(action, dtype=np.int64).reshape(-1)
        rows = np.arange(len(acts))
        legal = (acts >= 0) & (acts < self._last.masks.shape[1])
        legal[legal] = self._last.masks[rows[legal], acts[legal]] != 0
        fallback = np.where(self._last.deciding, int(Macro.WAIT), int(Macro.CONTINUE))
        r = self.env.step_arrays(np.where(legal, acts, fallback))
        info = {"deciding": r.deciding.copy(), "elapsed_s": r.steps * self.env.inner.world.dt}
        return self._out(r), float(r.reward), False, r.truncated, info
