"""``RedrawnEnv``: a ParallelEnv that plays each episode on the map its seed draws from a family.

A PettingZoo ``ParallelEnv`` over a :class:`~gatherzoo.scenario.generated.ScenarioFamily` (the
generalist's training env: a new map per episode). ``reset(seed)`` draws the scenario of ``seed``
(:meth:`ScenarioFamily.draw`), builds a fresh env on it with ``build`` (``DataGatheringEnv``,
its macro mode :class:`~gatherzoo.learning.macro.env.MacroEnv`, optionally shaped: whatever the
caller's factory makes of a :class:`~gatherzoo.scenario.config.Scenario`) and resets that env with
the same seed. So an episode is a function of its seed alone: same seed, same map, same episode,
whether it is the first reset or the hundredth.

``reset()`` without a seed draws the next episode seed, uniformly below
:data:`~gatherzoo.scenario.generated.TRAIN_SEED_LIMIT`, from a generator of this env seeded by the
last explicit seed (or 0): the training copies of :func:`gatherzoo.learning.training.make_vec_env`
start from the seeds ``train/ppo.py`` gives them (``1000 * s + N * c`` for copy ``c`` of N agents,
run seed ``s``) and then follow these sequences, always below the evaluation seeds (100000 ...
during training, 200000 ... when published).

Spaces: those of the current episode's env (seeded by its reset), equal to those of a probe
env built on the family's seed-0 draw at construction: every drawn env must have equal spaces
(they depend on ``n_agents``, ``d_com`` / ``obs_radius`` and ``k_requests``, which the family
shares; the map size does not enter), and a mismatch raises ``ValueError``.

Nothing is cached here across episodes: the previous env is dropped at each reset. What the
episodes share lives in bounded LRUs, so thousands of maps do not grow memory: maps by spec
(:func:`gatherzoo.grid.mapgen.from_spec`, 64), draws of a family (64), a scenario's grid and
mission mask (32 each), layouts (:func:`gatherzoo.mission.layout.get_layout`, 16), and the
planning caches listed in :mod:`gatherzoo.planner.cache` (a test checks the first five stay
within their sizes over 80 maps).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from gatherzoo.mission.errors import OptionError
from gatherzoo.scenario.config import Scenario
from gatherzoo.scenario.generated import TRAIN_SEED_LIMIT, ScenarioFamily
from gatherzoo.utils.checks import integer

__all__ = ["RedrawnEnv"]

EnvFactory = Callable[[Scenario], Any]
"""Builds the env of one episode from its scenario (a PettingZoo ParallelEnv)."""


def _same_space(a: spaces.Space[Any], b: spaces.Space[Any]) -> bool:
    if isinstance(a, spaces.Dict) and isinstance(b, spaces.Dict):
        return a.spaces.keys() == b.spaces.keys() and all(_same_space(a[k], b[k]) for k in a.spaces)
    if isinstance(a, spaces.Box) and isinstance(b, spaces.Box):
        return (
            a.shape == b.shape
            and a.dtype == b.dtype
            and np.array_equal(a.low, b.low)
            and np.array_equal(a.high, b.high)
        )
    return bool(a == b)


class RedrawnEnv(ParallelEnv[str, Any, Any]):
    """Episodes on the maps of a family, one map per seed (see the module docstring)."""

    # An instance attribute in pettingzoo's ParallelEnv, so not a ClassVar here.
    metadata: dict[str, object] = {  # noqa: RUF012
        "name": "gatherzoo/DataGatheringRedrawn-v0",
        "render_modes": ["rgb_array", "ansi"],
        "is_parallelizable": True,
    }

    def __init__(self, family: ScenarioFamily, build: EnvFactory) -> None:
        if not isinstance(family, ScenarioFamily):
            raise TypeError(f"RedrawnEnv family {family!r}: expected a ScenarioFamily")
        self.family = family
        self.build = build
        self.env: Any = build(family.draw(0))
        self.scenario: Scenario = self.env.unwrapped.scenario
        self.possible_agents = list(self.env.possible_agents)
        self._obs_spaces = {a: self.env.observation_space(a) for a in self.possible_agents}
        self._act_spaces = {a: self.env.action_space(a) for a in self.possible_agents}
        self.render_mode = getattr(self.env, "render_mode", None)
        self._stream = np.random.default_rng(0)
        self.episode_seed: int | None = None
        """The seed of the current episode (None before the first reset)."""

    @property
    def agents(self) -> list[str]:  # type: ignore[override]
        return list(self.env.agents)

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        space: spaces.Space[Any] = self.env.observation_space(agent)  # seeded by its reset
        return space

    def action_space(self, agent: str) -> spaces.Space[Any]:
        space: spaces.Space[Any] = self.env.action_space(agent)
        return space

    @property
    def unwrapped(self) -> Any:
        """The current episode's env (``episode_summary()``, ``world``, ``layout``)."""
        return self.env.unwrapped

    def reset(
        self, seed: int | None = None, options: Mapping[str, object] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        seed = integer("reset seed", seed, low=0, optional=True, error=OptionError)
        if seed is None:
            seed = int(self._stream.integers(TRAIN_SEED_LIMIT))
        else:
            self._stream = np.random.default_rng(seed)
        env = self.build(self.family.draw(seed))
        for a in self.possible_agents:
            if not (
                _same_space(env.observation_space(a), self._obs_spaces[a])
                and _same_space(env.action_space(a), self._act_spaces[a])
            ):
                raise ValueError(
                    f"RedrawnEnv: the env of seed {seed} has other spaces for {a!r} than the "
                    "family's first draw (a shared field that sizes them must not vary)"
                )
        self.env.close()
        self.env = env
        self.scenario = env.unwrapped.scenario
        self.episode_seed = seed
        obs, infos = env.reset(seed=seed, options=options)
        return obs, infos

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[dict[str, Any], dict[str, float], dict[str, bool], dict[str, bool], dict[str, Any]]:
        out: tuple[
            dict[str, Any], dict[str, float], dict[str, bool], dict[str, bool], dict[str, Any]
        ] = self.env.step(actions)
        return out

    def state(self) -> np.ndarray:
        state: np.ndarray = self.env.state()
        return state

    def render(self) -> Any:
        return self.env.render()

    def close(self) -> None:
        self.env.close()
