"""gatherzoo: multi-robot on-demand data gathering with periodic upload.

A PettingZoo environment of the mission of Marchukov and Montano (PAAMS 2019), the paper's
planner, and the planner as an expert policy. See the README for the two commands.
"""

from gatherzoo.maps import GridMap, load_map
from gatherzoo.scenario import Scenario, ScenarioError, list_scenarios, load_scenario

__version__ = "0.1.0"

__all__ = ["GridMap", "Scenario", "ScenarioError", "list_scenarios", "load_map", "load_scenario"]
