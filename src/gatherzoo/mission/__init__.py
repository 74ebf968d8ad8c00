"""The mission's dynamics (Sect. 3.1, 6.2, 7) and its PettingZoo adapter.

:mod:`.data_gathering` is the ``ParallelEnv`` and its documentation page; :mod:`.world` the
numpy state and package ledger, :mod:`.rules` the numba kernels, :mod:`.layout` the static
per-map data, :mod:`.observation` observations and state, :mod:`.reward` the reward and
:mod:`.render` the frames (imported lazily), :mod:`.options` the reset options, :mod:`.records`
the typed records (observation, info, episode summary). Users import
the published, versioned module :mod:`gatherzoo.data_gathering_v0` (``env()``,
``parallel_env()``, ``raw_env``) or the shortcuts ``gatherzoo.parallel_env`` /
``gatherzoo.env``.
"""

from __future__ import annotations

ENV_ID = "gatherzoo/DataGathering-v0"

__all__ = ["ENV_ID", "register"]


def register() -> None:
    """Register ``gatherzoo/DataGathering-v0`` (parallel and AEC); calling it again is a no-op."""
    import pettingzoo

    if ENV_ID not in pettingzoo.parallel_registry:
        pettingzoo.register(
            "parallel", ENV_ID, entry_point="gatherzoo.data_gathering_v0:parallel_env"
        )
    if ENV_ID not in pettingzoo.aec_registry:
        pettingzoo.register("aec", ENV_ID, entry_point="gatherzoo.data_gathering_v0:env")
