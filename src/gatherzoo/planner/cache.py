"""Process-wide caches of planning results, each owned by one bounded
:class:`~gatherzoo.utils.caching.LRUCache`.

Alg. 3 (Sect. 5.2) draws no random numbers, so its result for a scenario can be kept and
shared: policies that plan at reset (:mod:`gatherzoo.policies.expert`), the evaluation of
plan-based policies and the commands read plans through :func:`plan_for`, and repeated
episodes of one scenario run Alg. 3 once per process. ``plan_for(scenario, direct=True)`` is
the plan of the best row of Alg. 3's table with ``N_c = 0`` (every worker uploads to the OC),
by eq. (5) over the whole table.

The caches of the package, their owners and sizes (entries; least recently used evicted):

* :data:`SEARCHES` (here) -- Alg. 3 searches per scenario, keyed by the scenario's fields
  (:func:`scenario_key`), :data:`SEARCH_CACHE_SIZE` = 8. A search holds every configuration
  of its table (33 on the paper's setting: segment labels, estimates, collector paths); its
  pickle is 33 MB for ``paper-a`` and 43 MB for ``paper-d``, so a full cache of the paper's
  maps holds up to about 350 MB (the small scenarios take far less).
* ``gatherzoo.planner.configurations`` -- the FMM distance ``D_OC`` from the OC per map and
  OC, :data:`~gatherzoo.planner.configurations.OC_FIELD_CACHE_SIZE` = 4 (one float64 array
  of the map: 0.5 MB for ``paper-a``). Alg. 3's worker processes each fill their own.
* ``gatherzoo.planner.estimate`` -- the pseudo-goals and route of a segment per segment crop,
  centroid, ``k_i`` and step options, :data:`~gatherzoo.planner.estimate.ROUTE_CACHE_SIZE` =
  2048 (a few hundred bytes each): segmentations for different ``N_w`` share segments, and a
  repeated one is not placed and routed again. Alg. 3's worker processes each fill their own.
* ``gatherzoo.policies.planned`` -- plan-based policies per plan for the evaluation tasks of
  a process, :data:`~gatherzoo.policies.planned.POLICY_CACHE_SIZE` = 4. A policy keeps the
  distance fields of its workers: 55 MB after one ``paper-a`` episode of the expert (19
  workers, 344 per-goal fields; each worker keeps at most 256 of those).

* ``gatherzoo.learning.macro.landmarks`` -- the landmark tables of the macro controller's
  grid paths per move graph, :data:`~gatherzoo.learning.macro.landmarks.LANDMARK_TABLES` = 8
  (32 landmarks' travel times at every cell: 8.4 MB for ``paper-a`` as int32). The env copies
  of a process share their map's table.

Nothing is cleared by a count of its own: each cache evicts its least recently used entry
when a new one would exceed its size. ``clear()`` empties one (tests use it).
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np

from gatherzoo.planner.plan import Plan
from gatherzoo.utils.caching import LRUCache

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.planner.configurations import ConfigurationSearch
    from gatherzoo.scenario.config import Scenario

__all__ = [
    "SEARCHES",
    "SEARCH_CACHE_SIZE",
    "plan_for",
    "scenario_key",
    "search_for",
]

#: Alg. 3 searches kept per process (see the module docstring for the memory they take).
SEARCH_CACHE_SIZE = 8
SEARCHES: LRUCache[str, ConfigurationSearch] = LRUCache(SEARCH_CACHE_SIZE, "Alg. 3 searches")


def scenario_key(scenario: Scenario) -> str:
    """The cache key of a scenario: its fields as canonical JSON."""
    return json.dumps(scenario.to_dict(), sort_keys=True, default=str)


def search_for(scenario: Scenario, *, processes: int | None = 1) -> ConfigurationSearch:
    """Alg. 3 on ``scenario``, cached per scenario in this process (:data:`SEARCHES`)."""
    from gatherzoo.planner.configurations import search_configurations

    return SEARCHES.get_or_compute(
        scenario_key(scenario),
        lambda: search_configurations(scenario, processes=processes, progress=False),
    )


def plan_for(scenario: Scenario, *, direct: bool = False, processes: int | None = 1) -> Plan:
    """The chosen plan of Alg. 3, or with ``direct`` the best row with ``N_c = 0``."""
    res = search_for(scenario, processes=processes)
    if not direct:
        return res.plan
    from gatherzoo.planner.configurations import build_plan

    u = np.asarray(res.utilities, dtype=np.float64)
    rows = [
        i for i, c in enumerate(res.configurations) if c.n_collectors == 0 and np.isfinite(u[i])
    ]
    if not rows:
        raise ValueError(f"scenario {scenario.name!r}: Alg. 3 has no feasible row with N_c = 0")
    best = max(rows, key=lambda i: (u[i], -i))
    return build_plan(scenario, res.configurations, res.utilities, best)
