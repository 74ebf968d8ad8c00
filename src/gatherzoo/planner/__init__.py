"""The paper's planner (Sect. 4-6).

Modules, one per idea: :mod:`~gatherzoo.planner.segmentation` (BAP, PAP, RAP; Sect. 4),
:mod:`~gatherzoo.planner.iterative_partition` (Alg. 1 l.2 and Alg. 2),
:mod:`~gatherzoo.planner.regions`
(label-map utilities), :mod:`~gatherzoo.planner.estimate` (Sect. 5.1),
:mod:`~gatherzoo.planner.collectors` (Sect. 5.3), :mod:`~gatherzoo.planner.steady_state` (the
steady-state ``M_d``), :mod:`~gatherzoo.planner.configurations` (Alg. 3,
eq. 5), :mod:`~gatherzoo.planner.plan` (the saved plan), :mod:`~gatherzoo.planner.routing`
(Sect. 6.1) and :mod:`~gatherzoo.figures.plan` (Fig. 3, 4, 7).

The main names are available lazily from the package (``from gatherzoo.planner import
search_configurations, Plan``) without importing every module up front.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "ConfigurationSearch": "configurations",
    "Configuration": "configurations",
    "PlannerOptions": "options",
    "search_configurations": "configurations",
    "Plan": "plan",
    "Segmentation": "segmentation",
    "segment": "segmentation",
    "it_part": "iterative_partition",
    "estimate_work": "estimate",
    "plan_collectors": "collectors",
    "best_route": "routing",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = importlib.import_module(f"{__name__}.{_EXPORTS[name]}")
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
