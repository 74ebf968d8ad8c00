"""One episode of a policy as frames (the pictures of Sect. 7's missions): ``gatherzoo record``
and the demo's GIF.

Frames come from ``env.render()`` (``render_mode="rgb_array"``): the heads-up line, the map
and the legend of :mod:`gatherzoo.mission.render`. A policy that executes a planner's ``Plan``
(it has a ``plan`` attribute holding one after its reset: ``expert``, ``direct``) gets the
plan overlay (segments, collector paths, meeting cells) unless ``overlay=False``; the env
keeps the overlay after the episode. A frame is kept after the reset, after every ``every``-th
step and after the last step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gatherzoo.mission.overlay import overlay_from_plan
from gatherzoo.planner.plan import Plan
from gatherzoo.policies.base import Policy, RunSummary, run_episode

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.data_gathering import DataGatheringEnv

__all__ = ["Recording", "plan_of", "record_episode"]


@dataclass
class Recording:
    """The frames of one episode and its summary (:func:`gatherzoo.policies.run_episode`)."""

    frames: list[np.ndarray]
    summary: RunSummary
    overlay: bool
    """Whether the frames carry a plan overlay."""


def plan_of(policy: Policy) -> Plan | None:
    """The plan a policy executes (``policy.plan``), or None for a policy without one."""
    plan = getattr(policy, "plan", None)
    return plan if isinstance(plan, Plan) else None


def record_episode(
    env: DataGatheringEnv,
    policy: Policy,
    *,
    seed: int | None = None,
    every: int = 1,
    max_steps: int | None = None,
    overlay: bool = True,
) -> Recording:
    """Run one episode of ``policy`` in ``env`` and keep its ``env.render()`` frames."""
    if env.render_mode != "rgb_array":
        raise ValueError(
            f"record_episode: env render_mode {env.render_mode!r}, expected 'rgb_array'"
        )
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"every {every!r}: expected an integer >= 1")
    frames: list[np.ndarray] = []
    calls = 0
    shown = False

    def grab(e: DataGatheringEnv) -> None:
        nonlocal calls, shown
        if calls == 0 and overlay:
            plan = plan_of(policy)  # known once the policy has been reset
            if plan is not None:
                e.set_overlay(overlay_from_plan(plan))
                shown = True
        if calls % every == 0 or not e.agents or calls == max_steps:
            frame = e.render()
            assert isinstance(frame, np.ndarray)
            frames.append(frame)
        calls += 1

    summary = run_episode(env, policy, seed=seed, max_steps=max_steps, on_step=grab)
    return Recording(frames=frames, summary=summary, overlay=shown)
