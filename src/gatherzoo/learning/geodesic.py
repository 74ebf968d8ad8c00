"""Geodesic request features for primitive mode: FMM direction and travel time (Sect. 3.2, eq. 4).

The env's observation gives straight-line offsets to the K nearest open requests
(:mod:`gatherzoo.mission.observation`), which mislead in rooms joined by doors: the request
behind a wall looks near and its offset points at the wall. :class:`GeodesicObservation` (a
ParallelEnv wrapper) appends, for each of those K entries, the unit direction of steepest
descent on the FMM field of the request's cell at the agent's cell and the FMM travel time
(over twice the largest travel time from the OC, clipped to 1), zeros for absent entries:
``3K`` more features at the end of ``observation``.

Choices: the wrapper reads which requests the env listed from the env's own offsets (exact
integers once multiplied back by ``max(rows, cols)``), so the K stay the env's Euclidean
nearest; one FMM field per request cell over the mission space, cached in an LRU (a request
costs one pass when issued, about 10 ms on paper-a, 0.1 ms on tiny), shared by every agent.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper

from gatherzoo.grid.arrays import Cell, Float32Array, Int8Array
from gatherzoo.grid.fmm import MOVES, descent_actions, travel_time
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.observation import REQUEST_FEATURES
from gatherzoo.mission.records import AgentObservation, Observations

__all__ = ["GeodesicFeatures", "GeodesicObservation"]

_UNIT = np.vstack([np.zeros((1, 2)), MOVES / np.hypot(MOVES[:, 0], MOVES[:, 1])[:, None]])


class GeodesicFeatures:
    """The ``(N, 3K)`` geodesic features of an env's current observations (module docstring)."""

    def __init__(self, env: DataGatheringEnv, cache: int = 256) -> None:
        self.env = env
        self.cache = int(cache)
        self._fields: OrderedDict[Cell, tuple[Float32Array, Int8Array]] = OrderedDict()
        spec = env.obs_spec
        self.k = int(spec.k_requests)
        self._base = spec.index("request0_present") if self.k else 0
        self._stride = len(REQUEST_FEATURES)

    def field(self, cell: Cell) -> tuple[Float32Array, Int8Array]:
        f = self._fields.get(cell)
        if f is None:
            times = travel_time(self.env.layout.mission, cell)
            f = (times.astype(np.float32), descent_actions(times))
            self._fields[cell] = f
            if len(self._fields) > self.cache:
                self._fields.popitem(last=False)
        else:
            self._fields.move_to_end(cell)
        return f

    def __call__(self, obs: Float32Array) -> Float32Array:
        env = self.env
        lay, w = env.layout, env.world
        scale = float(max(lay.rows, lay.cols))
        tnorm = 2.0 * max(float(lay.oc_time_max), 1.0)
        out = np.zeros((obs.shape[0], 3 * self.k), dtype=np.float32)
        for i in range(obs.shape[0]):
            p = (int(w.pos[i, 0]), int(w.pos[i, 1]))
            for k in range(self.k):
                b = self._base + k * self._stride
                if obs[i, b] <= 0.0:
                    continue
                cell = (p[0] + round(float(obs[i, b + 1]) * scale),
                        p[1] + round(float(obs[i, b + 2]) * scale))  # fmt: skip
                times, acts = self.field(cell)
                out[i, 3 * k : 3 * k + 2] = _UNIT[int(acts[p])]
                out[i, 3 * k + 2] = min(float(times[p]) / tnorm, 1.0)
        return out


class GeodesicObservation(BaseParallelWrapper[str, AgentObservation, np.int64]):
    """``DataGathering-v0`` with :class:`GeodesicFeatures` appended to each observation."""

    def __init__(self, env: DataGatheringEnv) -> None:
        super().__init__(env)
        self.features = GeodesicFeatures(env)
        k = self.features.k
        self._spaces: dict[str, spaces.Dict] = {}
        for a in env.possible_agents:
            base = env.observation_space(a)
            box = base["observation"]
            if not isinstance(box, spaces.Box):
                raise TypeError(f"GeodesicObservation: {a!r}'s 'observation' space is not a Box")
            low = np.concatenate([box.low, np.tile(np.array([-1, -1, 0], np.float32), k)])
            high = np.concatenate([box.high, np.ones(3 * k, np.float32)])
            self._spaces[a] = spaces.Dict(
                {
                    "observation": spaces.Box(low, high, dtype=np.float32),
                    "action_mask": base["action_mask"],
                }
            )

    # gymnasium's Dict space is typed as sampling dict[str, Any], not our AgentObservation.
    def observation_space(self, agent: str) -> spaces.Dict:  # type: ignore[override]
        return self._spaces[agent]

    def augment(self, obs: Observations) -> Observations:
        agents = self.env.possible_agents
        if not obs:
            return obs
        flat = np.stack([obs[a]["observation"] for a in agents])
        extra = self.features(flat)
        return {
            a: {
                "observation": np.concatenate([flat[i], extra[i]]),
                "action_mask": obs[a]["action_mask"],
            }
            for i, a in enumerate(agents)
            if a in obs
        }

    def reset(
        self, seed: int | None = None, options: dict[str, object] | None = None
    ) -> tuple[Observations, dict[str, dict[str, object]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        return self.augment(obs), infos

    def step(
        self, actions: dict[str, np.int64]
    ) -> tuple[
        Observations,
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, object]],
    ]:
        obs, rew, terms, truncs, infos = self.env.step(actions)
        return self.augment(obs), rew, terms, truncs, infos
