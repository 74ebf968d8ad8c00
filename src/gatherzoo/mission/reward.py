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
paper's way, :func:`eq5_utilities` (defined in :mod:`gatherzoo.scenario.utility`, the one home of
eq. (5), and re-exported here) recomputes eq. (5) from the episode summaries.
"""

from __future__ import annotations

from gatherzoo.scenario.utility import eq5_utilities

__all__ = ["default_t_ref", "delivery_reward", "eq5_utilities"]


def default_t_ref(oc_time_max_cells: float, speed: float) -> float:
    """Twice the largest travel time (s) from the OC: out and back to the farthest cell."""
    return 2.0 * float(oc_time_max_cells) / float(speed)


def delivery_reward(tau: float, *, m: int, alpha: float, beta: float, t_ref: float) -> float:
    """The team reward of one delivery with refresh time ``tau`` seconds."""
    return (beta + alpha * max(0.0, 1.0 - tau / t_ref)) / m
