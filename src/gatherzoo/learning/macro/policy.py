"""Macro-action policies on the primitive env: a chooser of macros as a :class:`Policy`.

:class:`MacroPolicy` runs a :class:`~gatherzoo.learning.macro.controller.MacroController` inside
:func:`gatherzoo.policies.run_episode`, so that a policy over macros (a learned model, or the
scripted :class:`NearestMacro`) is evaluated on ``DataGathering-v0`` itself, under the env's
reward, like every other policy. Its sequence of controller calls is the one of
:class:`~gatherzoo.learning.macro.env.MacroEnv`, so a model trained in the wrapper acts the same
here.

:class:`NearestMacro` is the scripted baseline inside the macro structure
("nearest-request batches"): a worker takes its nearest candidate until it holds ``batch``
packages (or no candidate is left), then hands over when a collector is nearer than the OC's
link area and uploads otherwise; a collector meets the nearest loaded worker and uploads once
it holds anything and no loaded worker is known.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from gatherzoo.learning.macro.controller import Macro, MacroConfig, MacroController
from gatherzoo.mission.world import Role
from gatherzoo.policies.base import Observations, Policy
from gatherzoo.utils.checks import integer

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv

__all__ = ["Chooser", "MacroPolicy", "NearestMacro", "nearest_choice"]

Chooser = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``(obs (n, d), masks (n, A), agent indices (n,)) -> macros (n,)`` for deciding agents."""


class MacroPolicy(Policy):
    """Primitive actions from a chooser of macros (see the module docstring)."""

    name = "macro"
    observes = False  # it reads its controller, not the env's observations

    def __init__(self, chooser: Chooser, config: MacroConfig | None = None) -> None:
        self.chooser = chooser
        self.config = config or MacroConfig()
        self.controller = MacroController(self.config)
        self._first = True
        self.decisions = 0

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        self.controller.reset(env)
        self._first = True

    def act(self, observations: Observations, infos: Mapping[str, Any]) -> dict[str, int]:
        ctl = self.controller
        if ctl.env is None:
            raise RuntimeError("MacroPolicy.act() before reset(env, seed)")
        if not self._first:
            ctl.after_step()
        self._first = False
        dec = ctl.deciding()
        if dec.any():
            obs, masks = ctl.observe()
            idx = np.flatnonzero(dec)
            choice = np.asarray(self.chooser(obs[idx], masks[idx], idx), dtype=np.int64)
            for i, a in zip(idx.tolist(), choice.reshape(len(idx)).tolist()):
                if not masks[i, a]:  # a model's masked choice: wait instead
                    a = int(Macro.WAIT)
                ctl.assign(i, a)
                self.decisions += 1
        acts = ctl.primitive()
        names = ctl.env.possible_agents
        return {names[i]: int(acts[i]) for i in range(len(names)) if names[i] in observations}


def nearest_choice(ctl: MacroController, batch: int = 2) -> Chooser:
    """The :class:`NearestMacro` rule as a chooser over ``ctl``'s observations."""
    from gatherzoo.learning.macro.controller import BASE_FEATURES, CANDIDATE_FEATURES

    nb, nc = len(BASE_FEATURES), len(CANDIDATE_FEATURES)
    time_of = CANDIDATE_FEATURES.index("time")

    def choose(obs: np.ndarray, masks: np.ndarray, idx: np.ndarray) -> np.ndarray:
        w = ctl.bound.world
        out = np.full(len(idx), int(Macro.WAIT), dtype=np.int64)
        for r, i in enumerate(idx.tolist()):
            m = masks[r]
            held = int(w.held[i])
            has_target = bool(m[Macro.TARGET])
            if w.role[i] == Role.COLLECTOR:
                if has_target:
                    out[r] = Macro.TARGET
                elif m[Macro.UPLOAD]:
                    out[r] = Macro.UPLOAD
                continue
            if has_target and held < batch:
                out[r] = Macro.TARGET
            elif held > 0:
                mate_t = obs[r, nb + ctl.config.k * nc + time_of]
                up = m[Macro.HANDOVER] and mate_t < obs[r, BASE_FEATURES.index("oc_time")] / 2
                out[r] = Macro.HANDOVER if up else Macro.UPLOAD
            elif has_target:
                out[r] = Macro.TARGET
        return out

    return choose


class NearestMacro(MacroPolicy):
    """The scripted macro baseline: nearest-request batches (see the module docstring)."""

    name = "macro-nearest"

    def __init__(self, batch: int = 2, config: MacroConfig | None = None) -> None:
        batch = integer("NearestMacro batch", batch, low=1)
        super().__init__(lambda o, m, i: np.zeros(len(i), dtype=np.int64), config)
        self.chooser = nearest_choice(self.controller, batch)
