"""``MacroEnv``: the data-gathering mission as a ParallelEnv over macro-actions (an SMDP).

A PettingZoo ``ParallelEnv`` wrapper of :class:`~gatherzoo.mission.data_gathering.
DataGatheringEnv` in which agents choose the macros of :mod:`gatherzoo.learning.macro.controller`
instead of primitive moves (MacDec-POMDP options, Amato et al., JAIR 2019). One ``step``:

1. the agents at a decision point start the macros they chose; every other live agent must
   send ``0`` (continue), the only action its mask allows;
2. the wrapper steps the inner env with the macros' primitive actions until some agent must
   decide or the episode ends, so the learner never sees a step where nobody decides (by
   :meth:`~gatherzoo.mission.data_gathering.DataGatheringEnv.advance`: the actions are legal
   by construction, and the inner observations are never read);
3. each agent's reward is the env's shared reward summed over those inner steps (no
   discounting inside a macro: with ``gamma = 1`` it is exactly the env's return);
   ``infos[agent]`` holds the inner env's metrics of the last inner step plus
   ``elapsed_steps`` and ``elapsed_s`` (for SMDP discounting, ``gamma ** elapsed``) and
   ``deciding`` (whether the agent chooses next).

Observation: ``Dict(observation=Box(-1, 1, (10 + 6K + 6,)), action_mask=Box(0, 1, (4 + K,)))``,
features named in :mod:`gatherzoo.learning.macro.controller`: the agent's own telemetry, the OC's
broadcast of open and unclaimed requests (its K candidates with FMM travel time and age),
teammates as last heard through the OC or a link with the age of that news (a collector's
candidates are workers with their loads; a worker sees its nearest collector). It reads
nothing else. Same seed, same episode: the controller is deterministic given the inner env.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import ParallelEnv

from gatherzoo.grid.arrays import BoolArray, Float32Array, Int8Array, IntArray
from gatherzoo.learning.macro.controller import Macro, MacroConfig, MacroController
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.errors import ActionError, EpisodeEndedError
from gatherzoo.mission.layout import Layout
from gatherzoo.mission.records import (
    ActionLike,
    AgentObservation,
    EnvArguments,
    EpisodeSummary,
    Info,
    Infos,
    Observations,
    RenderMode,
)
from gatherzoo.mission.world import Snapshot, World
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.checks import integer

if TYPE_CHECKING:  # typing.Unpack is 3.11+; the checker reads typing_extensions for 3.10
    from typing_extensions import Unpack

__all__ = ["MacroEnv", "MacroInfo", "MacroStep", "macro_env"]


class MacroInfo(Info):
    """One agent's info in macro mode: the inner env's :class:`Info` of the last inner step,
    the inner steps and seconds the wrapper step took, and whether the agent chooses next."""

    elapsed_steps: int
    elapsed_s: float
    deciding: bool


class MacroStep(NamedTuple):
    """One step of :meth:`MacroEnv.step_arrays` (or :meth:`MacroEnv.reset_arrays`)."""

    obs: Float32Array
    """``(N, obs_size)`` every agent's observation."""
    masks: Int8Array
    """``(N, n_actions)`` every agent's mask (only ``continue`` for an agent not deciding)."""
    reward: float
    """The env's shared reward summed over the inner steps."""
    truncated: bool
    """The mission's end (every agent ends together)."""
    steps: int
    """Inner steps the wrapper step took (``steps * dt`` seconds)."""
    deciding: BoolArray
    """``(N,)`` agents at a decision point."""


class MacroEnv(ParallelEnv[str, AgentObservation, np.int64]):
    """Macro-action mode of ``DataGathering-v0`` (see the module docstring)."""

    # An instance attribute in pettingzoo's ParallelEnv, so not a ClassVar here.
    metadata: dict[str, object] = {  # noqa: RUF012
        "name": "gatherzoo/DataGatheringMacro-v0",
        "render_modes": DataGatheringEnv.metadata["render_modes"],
        "render_fps": DataGatheringEnv.metadata["render_fps"],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: Scenario | str | Path | DataGatheringEnv = "tiny",
        config: MacroConfig | None = None,
        render_mode: RenderMode | None = None,
        **overrides: Unpack[EnvArguments],
    ) -> None:
        if isinstance(scenario, DataGatheringEnv):
            if overrides or render_mode is not None:
                raise ValueError("MacroEnv: give overrides to the inner env, not with an env")
            self.inner = scenario
        else:
            self.inner = DataGatheringEnv(scenario, render_mode, **overrides)
        self.config = config or MacroConfig()
        self.controller = MacroController(self.config)
        self.scenario = self.inner.scenario
        self.render_mode = self.inner.render_mode
        self.possible_agents = list(self.inner.possible_agents)
        self.agents: list[str] = []
        self._obs_spaces = {a: self.config.observation_space() for a in self.possible_agents}
        n_act = self.config.n_actions
        self._act_spaces: dict[str, spaces.Discrete[np.int64]] = {
            a: spaces.Discrete(n_act) for a in self.possible_agents
        }
        self._masks = np.zeros((len(self.possible_agents), self.config.n_actions), np.int8)
        self.decisions = 0
        """Choices made by deciding agents so far (for throughput figures)."""

    # gymnasium's Dict space is typed as sampling dict[str, Any], not our AgentObservation.
    def observation_space(self, agent: str) -> spaces.Dict:  # type: ignore[override]
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete[np.int64]:
        return self._act_spaces[agent]

    @property
    def unwrapped(self) -> MacroEnv:  # typed: env.unwrapped.episode_summary() checks
        return self

    @property
    def layout(self) -> Layout:
        return self.inner.layout

    @property
    def world(self) -> World:
        return self.inner.world

    def _observe(self) -> Observations:
        obs, masks = self.controller.observe()
        self._masks = masks
        return self._as_dicts(obs, masks)

    def _as_dicts(self, obs: Float32Array, masks: Int8Array) -> Observations:
        return {
            a: {"observation": o, "action_mask": m}
            for a, o, m in zip(self.possible_agents, list(obs), list(masks))
        }

    # PettingZoo declares infos as dict[str, dict[str, Any]]; ours are the MacroInfo TypedDict
    # (a Mapping, not a dict subtype), hence the ignores of reset and step.
    def reset(  # type: ignore[override]
        self, seed: int | None = None, options: Mapping[str, object] | None = None
    ) -> tuple[Observations, dict[str, MacroInfo]]:
        infos = self._reset(seed, options)
        dec = self.controller.deciding()
        out: dict[str, MacroInfo] = {}
        for i, a in enumerate(self.possible_agents):
            out[a] = {**infos[a], "elapsed_steps": 0, "elapsed_s": 0.0, "deciding": bool(dec[i])}
        return self._observe(), out

    def _reset(self, seed: int | None, options: Mapping[str, object] | None) -> Infos:
        _, infos = self.inner.reset(seed=seed, options=options)
        if seed is not None:
            for i, a in enumerate(self.possible_agents):
                self._act_spaces[a].seed(int(seed) * 7919 + 2 * i)
                self._obs_spaces[a].seed(int(seed) * 7919 + 2 * i + 1)
        self.controller.reset(self.inner)
        self.agents = list(self.inner.agents)
        return infos

    def reset_arrays(
        self, seed: int | None = None, options: Mapping[str, object] | None = None
    ) -> MacroStep:
        """:meth:`reset` as arrays (no dicts): the same episode as ``reset`` for the same seed."""
        self._reset(seed, options)
        obs, self._masks = self.controller.observe()
        return MacroStep(obs, self._masks, 0.0, False, 0, self.controller.deciding())

    def step(  # type: ignore[override]
        self, actions: Mapping[str, ActionLike]
    ) -> tuple[
        Observations, dict[str, float], dict[str, bool], dict[str, bool], dict[str, MacroInfo]
    ]:
        if not self.agents:
            raise EpisodeEndedError("MacroEnv.step() after the episode ended; call reset()")
        n_act = self.config.n_actions
        acts = np.zeros(len(self.possible_agents), dtype=np.int64)
        for i, a in enumerate(self.possible_agents):
            if a not in actions:
                raise ActionError(f"actions: no macro for live agent {a!r}")
            v = actions[a]
            if isinstance(v, np.ndarray) and v.shape == ():
                v = v.item()
            acts[i] = integer(f"actions[{a!r}] =", v, low=0, high=n_act - 1, error=ActionError)
        agents = self.agents
        res = self.step_arrays(acts)
        infos = self.inner.infos(agents)
        dec = res.deciding
        steps, dt = res.steps, self.inner.world.dt
        out_infos: dict[str, MacroInfo] = {
            a: {**infos[a], "elapsed_steps": steps, "elapsed_s": steps * dt,
                "deciding": bool(dec[i])}
            for i, a in enumerate(agents)
        }  # fmt: skip
        obs = self._as_dicts(res.obs, res.masks)
        rewards = dict.fromkeys(agents, res.reward)
        trunc = res.truncated
        return (
            obs, rewards, dict.fromkeys(agents, False), dict.fromkeys(agents, trunc), out_infos
        )  # fmt: skip

    def step_arrays(self, actions: IntArray) -> MacroStep:
        """:meth:`step` on an ``(N,)`` int64 array of macros, in and out: no dicts and no
        infos (:meth:`DataGatheringEnv.infos` gives them). The same rules, checks and episode
        as ``step``; used by the batched envs of :mod:`gatherzoo.learning.batched`."""
        if not self.agents:
            raise EpisodeEndedError("MacroEnv.step() after the episode ended; call reset()")
        acts = np.asarray(actions, dtype=np.int64).reshape(len(self.possible_agents))
        n_act = self.config.n_actions
        ok = (acts >= 0) & (acts < n_act)
        ok[ok] = self._masks[np.flatnonzero(ok), acts[ok]] != 0
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            a, v = self.possible_agents[i], int(acts[i])
            v = integer(f"actions[{a!r}] =", v, low=0, high=n_act - 1, error=ActionError)
            raise ActionError(
                f"actions[{a!r}] = {v} ({self._name(v)}) is masked: allowed "
                f"{np.flatnonzero(self._masks[i]).tolist()}"
                + ("" if self._masks[i, 0] == 0 else " (not at a decision point)")
            )
        ctl = self.controller
        dec = ctl.deciding()
        for i in np.flatnonzero(dec).tolist():
            ctl.assign(i, int(acts[i]))
            self.decisions += 1
        inner = self.inner
        total = 0.0
        steps = 0
        while True:
            reward, trunc = inner.advance(ctl.primitive())
            total += reward
            steps += 1
            ctl.after_step()
            dec = ctl.deciding()
            if trunc or dec.any():
                break
        obs, self._masks = ctl.observe()
        self.agents = list(inner.agents)
        return MacroStep(obs, self._masks, total, bool(trunc), steps, dec)

    def _name(self, v: int) -> str:
        return Macro(v).name.lower() if v < Macro.TARGET else f"target {v - Macro.TARGET}"

    def state(self) -> Float32Array:
        return self.inner.state()

    def snapshot(self) -> Snapshot:
        return self.inner.snapshot()

    def episode_summary(self) -> EpisodeSummary:
        """The inner env's episode summary so far."""
        return self.inner.episode_summary()

    def render(self) -> npt.NDArray[np.uint8] | str | None:
        return self.inner.render()

    def close(self) -> None:
        self.inner.close()


def macro_env(
    scenario: Scenario | str | Path = "tiny",
    config: MacroConfig | None = None,
    render_mode: RenderMode | None = None,
    **kw: Unpack[EnvArguments],
) -> MacroEnv:
    """A :class:`MacroEnv`; ``kw`` takes inner env arguments and scenario field overrides."""
    return MacroEnv(scenario, config, render_mode, **kw)
