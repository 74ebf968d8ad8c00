"""The typed records of ``DataGathering-v0``: arguments, actions, observations, infos, summary.

The keys and meanings are the env's documentation page (:mod:`gatherzoo.mission.data_gathering`,
"Observation", "Metrics" and "Episode summary", after Sect. 7's measures); this module gives
them types, so that a client that reads ``infos[agent]["deliveries"]`` or
``env.episode_summary()["t_refresh"]`` is checked.

Choices: ``TypedDict`` rather than dataclasses, because the records are the plain dicts that
PettingZoo's clients (and ``json.dump``) expect; the summary key ``return`` is a Python
keyword, so :data:`WorldSummary` uses the functional form. The infos with ``action_mask``
(``mask_in_infos=True``) are :class:`InfoWithMask`, a subtype of :class:`Info` (an extra key,
not a non-total one, which mypy cannot build from ``**`` items).
"""

from __future__ import annotations

from typing import Literal, TypedDict

import numpy as np
import numpy.typing as npt

from gatherzoo.grid.arrays import Float32Array, Int8Array, IntArray
from gatherzoo.scenario.config import ScenarioFields

__all__ = [
    "ActionLike",
    "AgentObservation",
    "EnvArguments",
    "EpisodeSummary",
    "Info",
    "InfoWithMask",
    "Infos",
    "MaskedAction",
    "Metrics",
    "Observations",
    "RenderMode",
    "WorldSummary",
]

RenderMode = Literal["human", "rgb_array", "ansi"]
MaskedAction = Literal["stay", "warn", "raise"]
#: An action as :meth:`DataGatheringEnv.step` accepts it: an int, a numpy integer, or an
#: integer array of size 1.
ActionLike = int | np.integer[npt.NBitBase] | IntArray


class EnvArguments(ScenarioFields, total=False):
    """The keyword arguments of ``parallel_env`` and ``env``: scenario field overrides and the
    env's own options."""

    masked_action: MaskedAction
    max_cycles: int | None
    render_scale: int | None
    mask_in_infos: bool


class AgentObservation(TypedDict):
    """One agent's observation: the flat float32 vector and the int8 mask of its 9 actions."""

    observation: Float32Array
    action_mask: Int8Array


Observations = dict[str, AgentObservation]
"""``reset`` and ``step``'s observations, by agent."""


class Metrics(TypedDict):
    """The team metrics at one instant, the same keys at every step (see "Metrics")."""

    t: float
    step: int
    deliveries: int
    t_refresh: float
    mean_tau: float
    open_requests: int
    open_age_mean: float
    outstanding_age_mean: float
    held: IntArray
    held_total: int
    in_flight: int


class Info(Metrics):
    """One agent's info: the team :class:`Metrics` and its ``masked_actions`` count; with
    ``mask_in_infos=True`` it is an :class:`InfoWithMask`."""

    masked_actions: int


class InfoWithMask(Info):
    """An :class:`Info` with the agent's ``action_mask`` (env option ``mask_in_infos=True``)."""

    action_mask: Int8Array


Infos = dict[str, Info]
"""``reset`` and ``step``'s infos, by agent."""

WorldSummary = TypedDict(
    "WorldSummary",
    {
        "t": float,
        "steps": int,
        "deliveries": int,
        "t_refresh": float | None,
        "t_refresh_weighting": str,
        "uploaders": tuple[int, ...],
        "upload_sessions": tuple[int, ...],
        "upload_periods": tuple[float | None, ...],
        "mean_tau": float | None,
        "max_tau": float | None,
        "return": float,
        "delivery_term": float,
        "refresh_term": float,
        "t_ref": float,
        "relayed": int,
        "gathered_by_agent": tuple[int, ...],
        "held_at_end": int,
        "open_at_end": int,
        "n_collectors": int,
        "disabled": tuple[int, ...],
    },
)
"""The world's part of the episode summary: deliveries, refresh times, the return and its
eq. (5) terms, what is left at the end (``None``: no delivery yet)."""


class EpisodeSummary(WorldSummary):
    """:meth:`DataGatheringEnv.episode_summary`: ``ended``, the world's summary, and the masked
    actions per agent and in total (see "Episode summary")."""

    ended: bool
    masked_actions: tuple[int, ...]
    masked_actions_total: int
