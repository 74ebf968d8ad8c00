"""Worker routing: the goal-visit methods of Sect. 6.1 (BF, NN+2O, BF-TW, NN+2O-TW, eq. 6).

Three modules, one idea each:

* :mod:`~gatherzoo.planner.routing.kernels` -- the numba inner loops (Held-Karp over goal
  subsets, nearest neighbour, first-improvement 2-opt);
* :mod:`~gatherzoo.planner.routing.routes` -- the route API to a fixed end (the OC): BF and
  NN+2O, the switch rule, cost-matrix validation;
* :mod:`~gatherzoo.planner.routing.time_windows` -- the variants for a collector in
  movement, under the time window of eq. (6).

Each module's docstring states the choices it makes. The public names are re-exported here,
so ``from gatherzoo.planner.routing import TimeWindow, route, route_tw`` works.
"""

from gatherzoo.planner.routing.routes import (
    BF_MAX_NODES,
    DEFAULT_SWITCH,
    METHODS,
    Method,
    best_route,
    nearest_neighbour,
    path_cost,
    route,
    two_opt,
)
from gatherzoo.planner.routing.time_windows import (
    TimeWindow,
    best_route_tw,
    route_tw,
    window_slack,
)

__all__ = [
    "BF_MAX_NODES",
    "DEFAULT_SWITCH",
    "METHODS",
    "Method",
    "TimeWindow",
    "best_route",
    "best_route_tw",
    "nearest_neighbour",
    "path_cost",
    "route",
    "route_tw",
    "two_opt",
    "window_slack",
]
