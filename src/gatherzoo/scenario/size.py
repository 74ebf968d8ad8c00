"""How big a scenario is: its mission cells, what it will cost, and the guard against too much.

Building the env and running Alg. 3 grow with the mission cells (the free region 4-connected
to the OC). :func:`estimate` gives the wall time and peak memory of each from the mission
cells alone, on the 2-core machine of ``docs/benchmarks.md`` ("Size"), where
``gatherzoo bench size`` measured them:

* the env's build (the layout: move masks, link areas, the OC's descent) is linear in the
  cells: :data:`ENV_BASE_MIB` plus :data:`ENV_BYTES_PER_CELL`, :data:`ENV_US_PER_CELL`
  (generated maps of 222,588 to 3,574,408 mission cells);
* Alg. 3 with the team of ``paper-a`` (N = 20, M = 100, two processes) on ``DIAG_floor1``
  at downsampling factors 4, 3, 2 and 1 (20,080 to 324,749 mission cells): its wall time
  grows as a power of the cells (:data:`ALG3_SECONDS`, exponent 1.05 over that range),
  scaled by the team size as ``N / 20``, and the peak of its calling process linearly
  (:data:`ALG3_BASE_MIB`, :data:`ALG3_BYTES_PER_CELL`).

These are estimates for choosing a factor, not promises: another machine, team or map shape
moves them. :func:`refusal` is the message of a scenario past its ``max_mission_cells``
(:data:`DEFAULT_MAX_MISSION_CELLS` by default): the estimate and the two ways out,
downsampling the map (``downsample``, :meth:`gatherzoo.grid.maps.GridMap.downsample`) or
raising the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.scenario.config import Scenario

__all__ = [
    "ALG3_BASE_MIB",
    "ALG3_BYTES_PER_CELL",
    "ALG3_SECONDS",
    "DEFAULT_MAX_MISSION_CELLS",
    "ENV_BASE_MIB",
    "ENV_BYTES_PER_CELL",
    "ENV_US_PER_CELL",
    "SizeEstimate",
    "coarser_factor",
    "estimate",
    "refusal",
]

DEFAULT_MAX_MISSION_CELLS = 1_000_000
"""The default ``max_mission_cells``: at it Alg. 3 is estimated at about 9 minutes and 4.5 GiB
on two cores (the largest real map of ``../shared/maps``, ``DIAG_floor1``, has 324,749
mission cells at full resolution; a 4000 x 4000 generated map about ten times the limit)."""
ENV_BASE_MIB = 250.0
"""The env's process before its layout (interpreter, numpy, scipy, numba, the package)."""
ENV_BYTES_PER_CELL = 185.0
"""The layout's memory per mission cell."""
ENV_US_PER_CELL = 4.3
"""The layout's build time per mission cell (microseconds)."""
ALG3_SECONDS = (324_749, 172.0, 1.05)
"""``(cells, seconds, exponent)``: Alg. 3 takes ``seconds (c / cells) ** exponent``."""
ALG3_BASE_MIB = 245.0
"""The peak of Alg. 3's calling process on an empty map (the env's modules and the planner's)."""
ALG3_BYTES_PER_CELL = 4580.0
"""Its growth per mission cell (the distance fields and segmentations of 33 configurations)."""


@dataclass(frozen=True)
class SizeEstimate:
    """What a scenario of ``mission_cells`` is estimated to cost (wall seconds, MiB)."""

    mission_cells: int
    env_build_s: float
    env_mib: float
    alg3_s: float
    alg3_mib: float

    def describe(self) -> str:
        return (
            f"{self.mission_cells:,} mission cells: building the env about "
            f"{_duration(self.env_build_s)} and {_mib(self.env_mib)}, Alg. 3 about "
            f"{_duration(self.alg3_s)} and {_mib(self.alg3_mib)}"
        )


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _mib(mib: float) -> str:
    return f"{mib:.0f} MiB" if mib < 1024 else f"{mib / 1024:.1f} GiB"


def _power(law: tuple[int, float, float], cells: int) -> float:
    base, value, exponent = law
    return float(value * (cells / base) ** exponent)


def estimate(mission_cells: int, n_agents: int = 20) -> SizeEstimate:
    """The estimate for ``mission_cells`` and a team of ``n_agents`` (module docstring)."""
    team = n_agents / 20.0
    return SizeEstimate(
        mission_cells=mission_cells,
        env_build_s=ENV_US_PER_CELL * mission_cells / 1e6,
        env_mib=ENV_BASE_MIB + ENV_BYTES_PER_CELL * mission_cells / 2**20,
        alg3_s=_power(ALG3_SECONDS, mission_cells) * team,
        alg3_mib=ALG3_BASE_MIB + ALG3_BYTES_PER_CELL * mission_cells / 2**20,
    )


def coarser_factor(mission_cells: int, limit: int, downsample: int) -> int:
    """The smallest multiple of ``downsample`` whose map is estimated to fit ``limit``."""
    return downsample * math.ceil(math.sqrt(mission_cells / limit))


def refusal(scenario: Scenario, mission_cells: int, factor: int, oc: tuple[int, int] | None) -> str:
    """The message of a scenario whose ``mission_cells`` exceed its ``max_mission_cells``:
    the estimate, the way out by ``factor`` (:func:`coarser_factor`) with ``oc``, the free
    cell nearest the OC on that coarser map (None: the caller found none), and ``speed``
    and ``d_com`` divided by the same factor (they count cells: the same mission in metres),
    and the limit that would admit the map as it is."""
    limit, ds = scenario.max_mission_cells, scenario.downsample
    coarse = mission_cells * (ds / factor) ** 2
    cost = estimate(mission_cells, scenario.n_agents).describe()
    at = f" --set oc={oc[0]},{oc[1]}" if oc is not None else ""
    scale = ds / factor  # the same mission in metres: speed and d_com in coarser cells
    same = f" --set speed={scenario.speed * scale:g} --set d_com={scenario.d_com * scale:g}"
    return (
        f"scenario field 'max_mission_cells' = {limit}: the map {scenario.map!r} at downsample "
        f"{ds} has {cost}. Downsample it (--set downsample={factor}{at}{same}: about "
        f"{coarse:,.0f} cells) or raise the limit (--set max_mission_cells={mission_cells})"
    )
