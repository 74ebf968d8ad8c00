"""Errors of the environment: each message names the argument or key and what was expected."""

from __future__ import annotations

__all__ = ["ActionError", "EpisodeEndedError", "OptionError"]


class ActionError(ValueError):
    """A bad ``step(actions)``: not a dict, an unknown or missing agent, an out-of-range or
    masked action. The env state is left as it was."""


class OptionError(ValueError):
    """A bad ``reset(seed, options)`` argument (roles, positions, requests, faults, seed).
    The env state is left as it was."""


class EpisodeEndedError(RuntimeError):
    """``step()`` before the first ``reset()`` or after the episode ended."""
