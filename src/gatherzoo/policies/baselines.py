"""Baseline policies: masked random, and greedy (nearest open request, gather, back to the OC).

* :class:`RandomPolicy` -- every agent picks uniformly among its allowed actions.
* :class:`GreedyPolicy` -- the N_c = 0 baseline of the paper's comparison (Sect. 5.2, Alg. 3
  evaluates "a direct movement of workers to the OC"): by default every agent is a worker
  (it sets the reset option ``roles``). Each free worker targets the nearest (Euclidean)
  open request that no other agent targets or gathers, walks there by steepest descent on
  the FMM field of that cell (fields cached per cell), stays until the data is taken, and
  once it holds ``batch`` packages (or holds some and no request is left for it) walks down
  the OC's FMM field until it is linked to the OC and stays until everything is sent. With
  ``use_collectors=True`` the scenario's roles are kept and collectors simply wait on the OC
  (greedy has no collector strategy; the paper's planner has).

Both read only observations (masks) and the env's broadcast/telemetry
(:meth:`~gatherzoo.mission.data_gathering.DataGatheringEnv.snapshot`) plus the static layout.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from gatherzoo.grid.fmm import descent_actions, travel_time
from gatherzoo.policies.base import Observations, Policy
from gatherzoo.scenario.roles import Role
from gatherzoo.utils.checks import integer

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.mission.world import Snapshot
    from gatherzoo.scenario.config import Scenario

__all__ = ["GreedyPolicy", "RandomPolicy"]


class RandomPolicy(Policy):
    """Uniform over each agent's allowed actions; seeded by ``seed`` or the episode seed."""

    name = "random"

    def __init__(self, seed: int | None = None) -> None:
        self.seed = seed
        self._rng = np.random.default_rng(seed)

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        self._rng = np.random.default_rng(self.seed if self.seed is not None else seed)

    def act(self, observations: Observations, infos: Mapping[str, Any]) -> dict[str, int]:
        agents = list(observations)
        if not agents:
            return {}
        masks = np.stack([observations[a]["action_mask"] for a in agents])
        keys = self._rng.random(masks.shape) * masks
        return dict(zip(agents, np.argmax(keys, axis=1).tolist()))


class GreedyPolicy(Policy):
    """Nearest open request, gather, then straight to the OC (see the module docstring)."""

    name = "greedy"

    def __init__(self, batch: int = 1, use_collectors: bool = False, cache: int = 512) -> None:
        self.batch = integer("GreedyPolicy batch", batch, low=1)
        self.use_collectors = bool(use_collectors)
        self._cache_size = int(cache)
        self._fields: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()
        self._env: DataGatheringEnv | None = None
        self._target: dict[int, int] = {}

    def reset_options(self, scenario: Scenario) -> dict[str, Any]:
        if self.use_collectors:
            return {}
        return {"roles": [Role.WORKER] * scenario.n_agents}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        if self._env is None or self._env.layout is not env.layout:
            self._fields.clear()
        self._env = env
        self._target = {}

    def _toward(self, cell: tuple[int, int]) -> np.ndarray:
        table = self._fields.get(cell)
        if table is None:
            assert self._env is not None
            table = descent_actions(travel_time(self._env.layout.mission, cell))
            self._fields[cell] = table
            if len(self._fields) > self._cache_size:
                self._fields.popitem(last=False)
        else:
            self._fields.move_to_end(cell)
        return table

    def act(self, observations: Observations, infos: Mapping[str, Any]) -> dict[str, int]:
        env = self._env
        if env is None:
            raise RuntimeError("GreedyPolicy.act() before reset(env, seed)")
        lay = env.layout
        snap = env.snapshot()
        index = {a: i for i, a in enumerate(env.possible_agents)}
        live = [index[a] for a in observations]
        ids = snap.request_ids
        free = ~snap.request_taken
        # Keep targets that are still open and not claimed by someone else.
        slot_of = {int(r): s for s, r in enumerate(ids)}
        for i in list(self._target):
            s = slot_of.get(self._target[i])
            if s is None or not free[s] or snap.request_claimed_by[s] not in (-1, i):
                del self._target[i]
        targeted = {slot_of[r] for r in self._target.values()}
        claimed = snap.request_claimed_by
        actions: dict[str, int] = {}
        for i in live:
            agent = env.possible_agents[i]
            mask = observations[agent]["action_mask"]
            pos = (int(snap.positions[i, 0]), int(snap.positions[i, 1]))
            a = 0
            if snap.enabled[i] and not snap.in_transit[i]:
                if snap.roles[i] == Role.COLLECTOR:
                    a = int(lay.oc_action[pos])
                else:
                    a = self._worker(i, pos, snap, free, claimed, targeted, slot_of)
            actions[agent] = a if mask[a] else 0
        return actions

    def _worker(
        self,
        i: int,
        pos: tuple[int, int],
        snap: Snapshot,
        free: np.ndarray,
        claimed: np.ndarray,
        targeted: set[int],
        slot_of: dict[int, int],
    ) -> int:
        assert self._env is not None
        lay = self._env.layout
        held = int(snap.held[i])
        s = slot_of.get(self._target[i]) if i in self._target else None
        if held < self.batch and s is None:
            cand = free & (claimed < 0)
            if targeted:
                cand[list(targeted)] = False
            if cand.any():
                slots = np.flatnonzero(cand)
                d = ((snap.request_cells[slots] - np.asarray(pos)) ** 2).sum(axis=1)
                s = int(slots[np.argmin(d)])
                self._target[i] = int(snap.request_ids[s])
                targeted.add(s)
        if held >= self.batch or (held > 0 and s is None):
            if s is not None:
                targeted.discard(s)
                self._target.pop(i, None)
            return 0 if lay.oc_link[pos] else int(lay.oc_action[pos])
        if s is None:
            return 0
        cell = (int(snap.request_cells[s, 0]), int(snap.request_cells[s, 1]))
        return 0 if cell == pos else int(self._toward(cell)[pos])
