"""Alg. 3 results cached per scenario (in this process), and the ``direct`` plan.

Policies that plan at reset (:mod:`gatherzoo.policies.expert`) and the evaluation commands
share these, so repeated episodes of one scenario run Alg. 3 once. The cache holds the last 8
scenarios; its key is the scenario's fields. ``plan_for(scenario, direct=True)`` is the plan of
the best row of Alg. 3's table with ``N_c = 0`` (every worker uploads to the OC), by eq. (5)
over the whole table.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np

from gatherzoo.planner.plan import Plan

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.planner.configurations import ConfigurationSearch
    from gatherzoo.scenario import Scenario

__all__ = ["plan_for", "scenario_key", "search_for"]

_ALG3: dict[str, ConfigurationSearch] = {}


def scenario_key(scenario: Scenario) -> str:
    """The cache key of a scenario: its fields as canonical JSON."""
    return json.dumps(scenario.to_dict(), sort_keys=True, default=str)


def search_for(scenario: Scenario, *, processes: int | None = 1) -> ConfigurationSearch:
    """Alg. 3 on ``scenario``, cached per scenario in this process."""
    from gatherzoo.planner.configurations import search_configurations

    k = scenario_key(scenario)
    if k not in _ALG3:
        if len(_ALG3) >= 8:
            _ALG3.pop(next(iter(_ALG3)))
        _ALG3[k] = search_configurations(scenario, processes=processes, progress=False)
    return _ALG3[k]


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
