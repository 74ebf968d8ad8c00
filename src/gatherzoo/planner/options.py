"""The planner's own knobs: the choices the paper leaves open (see ``docs/planner.md``).

:class:`PlannerOptions` holds them, one name each from the caller down to the function that
reads it. ``it_part`` (Alg. 2) runs for three purposes, each with its own step decay
(``segment_decay``, ``goal_decay``, ``collector_decay``); :attr:`PlannerOptions.segment_steps`,
:attr:`~PlannerOptions.goal_steps` and :attr:`~PlannerOptions.collector_steps` are the
:class:`~gatherzoo.planner.iterative_partition.Steps` of each. Only the segmentation's first
move is an option (``segment_eta``); the pseudo-goals and the collector segments start at
:data:`~gatherzoo.planner.iterative_partition.ETA`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from gatherzoo.planner.iterative_partition import (
    COLLECTOR_DECAY,
    ETA,
    GOAL_DECAY,
    MAX_ITER,
    SEGMENT_DECAY,
    STEP_RULES,
    StepRule,
    Steps,
)
from gatherzoo.scenario.utility import WEIGHTINGS, Weighting
from gatherzoo.utils.checks import integer, number, one_of

__all__ = [
    "DEFAULT_OPTIONS",
    "DELIVERY_MODELS",
    "REFRESH_MODELS",
    "DeliveryModel",
    "PlannerOptions",
    "RefreshModel",
]

DeliveryModel = Literal["steady", "paper"]
"""How ``M_d`` is estimated: the steady state (default) or the paper's ``k_i`` every cycle."""
DELIVERY_MODELS: tuple[DeliveryModel, ...] = get_args(DeliveryModel)
RefreshModel = Literal["steady", "paper"]
"""How the uploaders' periods in ``T_refresh`` are estimated: steady state (default: the
direct workers' ``P_i`` and the collectors' ``T_c / (1 - exp(-R T_c))``) or the paper's
``T_i`` with the whole share ``k_i`` every cycle and ``T_c``."""
REFRESH_MODELS: tuple[RefreshModel, ...] = get_args(RefreshModel)


@dataclass(frozen=True)
class PlannerOptions:
    """The planner's own knobs (choices the paper leaves open; see ``docs/planner.md``)."""

    step: StepRule = "geometric"
    """``it_part`` step rule of every use (:mod:`gatherzoo.planner.iterative_partition`)."""
    segment_eta: float = ETA
    """First move of ``it_part`` in the segmentation (PAP, RAP), a fraction of the path."""
    segment_decay: float = SEGMENT_DECAY
    """Step decay of ``it_part`` in the segmentation (PAP, RAP)."""
    goal_decay: float = GOAL_DECAY
    """Step decay of ``it_part`` placing the pseudo-goals (Sect. 5.1)."""
    collector_decay: float = COLLECTOR_DECAY
    """Step decay of ``it_part`` forming the collector segments (Sect. 5.3)."""
    max_iter: int = MAX_ITER
    """Bound on the iterations of every ``it_part`` run."""
    bap_threshold: float = 0.5
    """BAP's new-segment threshold, a fraction of ``A_opt``."""
    weighting: Weighting = "uploaders"
    """How ``T_refresh`` averages the uploaders (:mod:`gatherzoo.planner.periods`)."""
    delivery_model: DeliveryModel = "steady"
    """How ``M_d`` is estimated: ``"steady"`` (:mod:`gatherzoo.planner.steady_state`) or
    ``"paper"`` (every cycle gathers the segment's whole share ``k_i``, Sect. 5.1)."""
    refresh: RefreshModel = "steady"
    """How the uploaders' periods enter ``T_refresh``: ``"steady"`` (the steady state's upload
    periods of direct workers and collectors) or ``"paper"`` (``T_i`` with the whole share
    ``k_i``, Sect. 5.1, and ``T_c``)."""
    start_level: int = 1
    """First graph level of direct-to-OC workers."""

    def __post_init__(self) -> None:
        def field(name: str) -> str:
            return f"PlannerOptions.{name}"

        one_of(field("step"), self.step, STEP_RULES)
        fractions = (
            "segment_eta",
            "segment_decay",
            "goal_decay",
            "collector_decay",
            "bap_threshold",
        )
        for name in fractions:
            number(field(name), getattr(self, name), positive=True, high=1)
        integer(field("max_iter"), self.max_iter, low=1)
        integer(field("start_level"), self.start_level, low=0)
        one_of(field("weighting"), self.weighting, WEIGHTINGS)
        one_of(field("delivery_model"), self.delivery_model, DELIVERY_MODELS)
        one_of(field("refresh"), self.refresh, REFRESH_MODELS)

    @property
    def segment_steps(self) -> Steps:
        """``it_part`` of PAP and RAP (Sect. 4.2-4.3)."""
        return Steps(self.step, self.segment_eta, self.segment_decay, self.max_iter)

    @property
    def goal_steps(self) -> Steps:
        """``it_part`` placing the pseudo-goals of the working-time estimate (Sect. 5.1)."""
        return Steps(self.step, ETA, self.goal_decay, self.max_iter)

    @property
    def collector_steps(self) -> Steps:
        """``it_part`` forming the collector segments (Sect. 5.3)."""
        return Steps(self.step, ETA, self.collector_decay, self.max_iter)


DEFAULT_OPTIONS = PlannerOptions()
"""The defaults, for the functions that take the options (a frozen value, shared)."""
