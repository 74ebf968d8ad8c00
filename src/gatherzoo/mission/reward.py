"""The team reward, a per-delivery version of the paper's utility, eq. (5) of Sect. 5.2.

Eq. (5) scores a *plan* against the other plans compared with it::

    U = alpha * (1 - T_c / max(T_c)) + beta * M_d / max(M_d),   alpha + beta = 1

where ``T_c`` is the plan's refreshing time and ``M_d`` the packages it delivers; both are
normalised by the maxima over the compared plans, so a single episode cannot be scored alone.
The env replaces the two maxima with fixed normalisers: ``M`` (the open requests, an upper
bound of deliveries per request cycle) and ``T_ref`` (scenario field ``t_ref``; default twice
the largest FMM travel time from the OC over the mission space, in seconds). Each delivery of
a package with refresh time ``tau = t_delivery - t_request`` then pays the whole team::

    r = (1 / M) * (beta + alpha * max(0, 1 - tau / T_ref))

so an episode returns ``beta * M_d / M + alpha * (M_d / M) * (1 - mean(tau) / T_ref)`` when
every ``tau <= T_ref`` (the clip only raises the return above that expression otherwise).
Dense (paid when the data arrives), additive, comparable across policies and episodes, and
monotone in both of eq. (5)'s goals: more deliveries and fresher data. To compare plans the
paper's way, :func:`eq5_utilities` recomputes eq. (5) from the episode summaries.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["default_t_ref", "delivery_reward", "eq5_utilities"]


def default_t_ref(oc_time_max_cells: float, speed: float) -> float:
    """Twice the largest travel time (s) from the OC: out and back to the farthest cell."""
    return 2.0 * float(oc_time_max_cells) / float(speed)


def delivery_reward(tau: float, *, m: int, alpha: float, beta: float, t_ref: float) -> float:
    """The team reward of one delivery with refresh time ``tau`` seconds."""
    return (beta + alpha * max(0.0, 1.0 - tau / t_ref)) / m


def eq5_utilities(
    mean_refresh: Sequence[float], deliveries: Sequence[float], alpha: float, beta: float
) -> np.ndarray:
    """Eq. (5) for a set of compared plans/policies: one utility per entry (best = argmax).

    ``mean_refresh[i]`` is ``T_c`` of entry i (seconds), ``deliveries[i]`` its ``M_d``.
    """
    t = np.asarray(mean_refresh, dtype=np.float64)
    md = np.asarray(deliveries, dtype=np.float64)
    if t.shape != md.shape or t.ndim != 1 or len(t) == 0:
        raise ValueError(
            "eq5_utilities: mean_refresh and deliveries must be equal-length, non-empty lists"
        )
    if not (np.all(np.isfinite(t)) and np.all(t >= 0) and np.all(md >= 0)):
        raise ValueError("eq5_utilities: expected finite refresh times >= 0 and deliveries >= 0")
    tmax = t.max() if t.max() > 0 else 1.0
    mmax = md.max() if md.max() > 0 else 1.0
    return alpha * (1.0 - t / tmax) + beta * md / mmax
