"""The ``gatherzoo/DataGathering-v0`` environment (documentation: :mod:`.data_gathering`).

``parallel_env(**kw)`` makes the ``ParallelEnv``, ``env(**kw)`` its AEC version, and
:func:`register` puts both in PettingZoo's registry (``gatherzoo`` calls it on import). The
heavy modules (numba kernels) load on first use, so that ``import gatherzoo`` stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

ENV_ID = "gatherzoo/DataGathering-v0"

__all__ = ["ENV_ID", "DataGatheringEnv", "env", "parallel_env", "register"]

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.env.data_gathering import DataGatheringEnv


def parallel_env(**kw: Any) -> DataGatheringEnv:
    """``DataGatheringEnv(**kw)``: ``scenario``, ``render_mode``, env arguments, overrides."""
    from gatherzoo.env.data_gathering import parallel_env as _make

    return _make(**kw)


def env(**kw: Any) -> Any:
    """The AEC version of :func:`parallel_env` (PettingZoo's ``parallel_to_aec``)."""
    from gatherzoo.env.data_gathering import env as _make

    return _make(**kw)


def register() -> None:
    """Register ``gatherzoo/DataGathering-v0`` (parallel and AEC); calling it again is a no-op."""
    import pettingzoo

    if ENV_ID not in pettingzoo.parallel_registry:
        pettingzoo.register("parallel", ENV_ID, entry_point="gatherzoo.env:parallel_env")
    if ENV_ID not in pettingzoo.aec_registry:
        pettingzoo.register("aec", ENV_ID, entry_point="gatherzoo.env:env")


def __getattr__(name: str) -> Any:
    if name == "DataGatheringEnv":
        from gatherzoo.env.data_gathering import DataGatheringEnv

        return DataGatheringEnv
    raise AttributeError(f"module 'gatherzoo.env' has no attribute {name!r}")
