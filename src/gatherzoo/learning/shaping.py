"""Potential-based reward shaping for training (Ng, Harada and Russell, ICML 1999).

:class:`PotentialShaping` wraps a ``DataGathering-v0`` env, or its macro mode
(:class:`~gatherzoo.learning.macro.env.MacroEnv`), and adds to each agent's reward
``gamma ** elapsed * Phi(s') - Phi(s)``, which leaves the optimal policies unchanged. The
potential is minus the FMM travel time to the agent's next useful target, over the largest
travel time from the OC, times ``scale``:

* a worker holding packages, or a collector: the OC (the layout's field);
* an empty worker: the nearest open unclaimed request (Euclidean distance, a cheap stand-in).

``elapsed`` is 1 in primitive mode and ``infos[agent]["elapsed_steps"]`` in macro mode (the
SMDP's discount over a macro). Training only: evaluation always uses the env's own reward.
"""

from __future__ import annotations

import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from gatherzoo.grid.arrays import FloatArray
from gatherzoo.learning.macro.env import MacroEnv
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.records import AgentObservation
from gatherzoo.mission.world import RequestState, Role
from gatherzoo.utils.checks import number

__all__ = ["PotentialShaping"]


class PotentialShaping(BaseParallelWrapper[str, AgentObservation, np.int64]):
    """Adds ``gamma^elapsed Phi(s') - Phi(s)`` to each agent's reward (module docstring)."""

    def __init__(
        self,
        env: ParallelEnv[str, AgentObservation, np.int64],
        gamma: float = 0.99,
        scale: float = 0.05,
    ) -> None:
        super().__init__(env)
        mission = env.unwrapped
        if not isinstance(mission, DataGatheringEnv | MacroEnv):
            raise TypeError(
                f"PotentialShaping env {env!r}: expected a DataGathering-v0 env or its MacroEnv "
                "(possibly wrapped)"
            )
        self.mission = mission
        """The env whose world and layout the potential reads."""
        self.gamma = number("PotentialShaping gamma", gamma, low=0, high=1, positive=True)
        self.scale = number("PotentialShaping scale", scale, positive=True, finite=False)
        self._phi = np.zeros(len(env.possible_agents))

    def potential(self) -> FloatArray:
        """``(N,)`` potentials of the current state."""
        w, lay = self.mission.world, self.mission.layout
        tmax = max(float(lay.oc_time_max), 1.0)
        d = lay.oc_time[w.pos[:, 0], w.pos[:, 1]].astype(np.float64)
        open_ = (w.slot_state == RequestState.OPEN) & (w.slot_claim < 0)
        empty = (w.role == Role.WORKER) & (w.held == 0)
        if open_.any() and empty.any():
            cells = w.slot_cell[open_]
            idx = np.flatnonzero(empty)
            diff = w.pos[idx, None, :] - cells[None, :, :]
            d[idx] = np.sqrt((diff * diff).sum(axis=2)).min(axis=1)
        phi: FloatArray = -self.scale * np.minimum(d / tmax, 2.0)
        return phi

    def reset(
        self, seed: int | None = None, options: dict[str, object] | None = None
    ) -> tuple[dict[str, AgentObservation], dict[str, dict[str, object]]]:
        out = self.env.reset(seed=seed, options=options)
        self._phi = self.potential()
        return out

    def step(
        self, actions: dict[str, np.int64]
    ) -> tuple[
        dict[str, AgentObservation],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, object]],
    ]:
        obs, rew, terms, truncs, infos = self.env.step(actions)
        phi = self.potential()
        rew = dict(rew)
        for i, a in enumerate(self.env.possible_agents):
            if a not in rew:
                continue
            k = int(infos.get(a, {}).get("elapsed_steps", 1))
            nxt = 0.0 if (terms.get(a) or truncs.get(a)) else self.gamma**k * phi[i]
            rew[a] = float(rew[a]) + nxt - float(self._phi[i])
        self._phi = phi
        return obs, rew, terms, truncs, infos
