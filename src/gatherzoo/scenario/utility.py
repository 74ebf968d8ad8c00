"""The paper's measures: eq. (5) (Sect. 5.2) and the mean ``T_refresh`` (Sect. 3.1), one owner.

Eq. (5) scores each of a set of compared plans (or executed policies) against the others::

    U_i = alpha * (1 - T_i / max_j T_j) + beta * M_i / max_j M_j

with ``T_i`` the refreshing time of entry ``i`` (seconds) and ``M_i`` the packages it
delivers. The planner's Alg. 3 (:mod:`gatherzoo.planner.configurations`) ranks its
configurations with it, the env's reward page (:mod:`gatherzoo.mission.reward`) points to it,
and the reproduction (:mod:`gatherzoo.experiments.reproduction`) scores executed means with it.
It lives here, below both ``mission`` and ``planner``, so that neither imports the other.

Edge cases, decided once:

* **Empty input** gives an empty array: no entries, no utilities.
* **Infeasible rows**: an entry whose ``T`` or ``M`` is None, NaN or infinite is infeasible.
  Its utility is NaN and it takes no part in the maxima.
* **A zero maximum**: a term whose maximum over the feasible rows is 0 is 0 for every row.
  All rows are then equal on it, as when every ``T`` is the same positive value, so it ranks
  nothing and adds nothing (no credit for fresh data when nothing waited, none for deliveries
  nobody made).
* **A single feasible row** is its own maximum: ``U = beta`` when it delivers, else 0.
* Negative finite values, unequal lengths or non-finite weights raise ``ValueError`` naming
  the argument.

``T_refresh`` (Sect. 3.1: "the mean time of the collectors T_c and of the workers that
transmit directly to the OC") is a mean over *uploaders* of their upload periods;
:func:`refresh_time` is that mean for the planner's estimated periods and for the periods the
env measures (:mod:`gatherzoo.mission.world`), with one weighting option:
``"uploaders"`` (default, the paper's plain mean) weighs every uploader once, ``"packages"``
by its packages per period (per upload session in execution). No uploader gives ``inf``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from gatherzoo.utils.checks import number, one_of

__all__ = ["WEIGHTINGS", "Weighting", "eq5_utilities", "refresh_time"]

Weighting = Literal["uploaders", "packages"]
"""How ``T_refresh`` averages the uploaders' periods (see the module docstring)."""
WEIGHTINGS: tuple[Weighting, ...] = ("uploaders", "packages")


def refresh_time(
    periods: Sequence[float] | np.ndarray,
    packages: Sequence[float] | np.ndarray,
    weighting: Weighting,
) -> float:
    """``T_refresh``: the mean of the uploaders' periods (s), weighted as ``weighting`` says.

    ``packages[u]`` is uploader ``u``'s packages per period; with ``"packages"`` and no
    package at all the plain mean is returned. No uploader: ``inf``.
    """
    one_of("refresh_time: weighting", weighting, WEIGHTINGS)
    p = np.asarray(periods, dtype=np.float64)
    k = np.asarray(packages, dtype=np.float64)
    if p.shape != k.shape:
        raise ValueError(f"refresh_time: {p.size} periods but {k.size} package counts")
    if p.size == 0:
        return float("inf")
    if weighting == "packages" and k.sum() > 0:
        return float((p * k).sum() / k.sum())
    return float(p.mean())


def _column(values: Sequence[float | None] | np.ndarray, name: str) -> np.ndarray:
    """``values`` as float64 with None as NaN; a clear error for anything but a 1-D list."""
    if isinstance(values, np.ndarray):
        arr = values.astype(np.float64)
    else:
        arr = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"eq5_utilities: {name} must be one-dimensional, got shape {arr.shape}")
    bad = np.flatnonzero(np.isfinite(arr) & (arr < 0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"eq5_utilities: {name}[{i}] = {float(arr[i])!r}: expected a value >= 0")
    return arr


def eq5_utilities(
    t_refresh: Sequence[float | None] | np.ndarray,
    deliveries: Sequence[float | None] | np.ndarray,
    alpha: float,
    beta: float,
) -> np.ndarray:
    """Eq. (5) for each compared entry (best = the largest; NaN where infeasible).

    ``t_refresh[i]`` is ``T`` of entry ``i`` (seconds), ``deliveries[i]`` its ``M``; the edge
    cases are listed in the module docstring.
    """
    for name, w in (("alpha", alpha), ("beta", beta)):
        number(f"eq5_utilities: {name} =", w)
    t = _column(t_refresh, "t_refresh")
    m = _column(deliveries, "deliveries")
    if t.shape != m.shape:
        raise ValueError(
            f"eq5_utilities: t_refresh ({len(t)} entries) and deliveries ({len(m)}) differ"
        )
    ok = np.isfinite(t) & np.isfinite(m)
    out = np.full(t.shape, np.nan)
    if not ok.any():
        return out
    t_max = float(t[ok].max())
    m_max = float(m[ok].max())
    term_t = 1.0 - t[ok] / t_max if t_max > 0 else np.zeros(int(ok.sum()))
    term_m = m[ok] / m_max if m_max > 0 else np.zeros(int(ok.sum()))
    out[ok] = alpha * term_t + beta * term_m
    return out
