"""gatherzoo: multi-robot on-demand data gathering with periodic upload.

A PettingZoo environment of the mission of Marchukov and Montano (PAAMS 2019), the paper's
planner, and the planner as an expert policy. See the README for the two commands.

Importing the package registers ``gatherzoo/DataGathering-v0`` with PettingZoo; the env's
published module is :mod:`gatherzoo.data_gathering_v0` (``env``, ``parallel_env``, ``raw_env``)::

    env = gatherzoo.parallel_env("paper-a", n_agents=12)      # any scenario field override
    env = pettingzoo.make("parallel", "gatherzoo/DataGathering-v0", scenario="tiny")
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from gatherzoo.grid.maps import GridMap, load_map
from gatherzoo.mission import ENV_ID, register
from gatherzoo.scenario.config import Scenario, ScenarioError, list_scenarios, load_scenario

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np
    from pettingzoo import AECEnv
    from typing_extensions import Unpack

    from gatherzoo.mission.data_gathering import DataGatheringEnv
    from gatherzoo.mission.records import AgentObservation, EnvArguments, RenderMode

__version__ = "0.1.0"

__all__ = [
    "ENV_ID",
    "GridMap",
    "Scenario",
    "ScenarioError",
    "env",
    "list_scenarios",
    "load_map",
    "load_scenario",
    "parallel_env",
]


def parallel_env(
    scenario: Scenario | str | Path = "tiny",
    render_mode: RenderMode | None = None,
    **overrides: Unpack[EnvArguments],
) -> DataGatheringEnv:
    """The ``DataGathering-v0`` ``ParallelEnv`` of a scenario; ``overrides`` are scenario
    fields (``map=``, ``oc=``, ``n_agents=`` ...) or env arguments (``masked_action=``,
    ``mask_in_infos=``, ``max_cycles=``)."""
    from gatherzoo.data_gathering_v0 import parallel_env as _make

    return _make(scenario=scenario, render_mode=render_mode, **overrides)


def env(
    scenario: Scenario | str | Path = "tiny",
    render_mode: RenderMode | None = None,
    **overrides: Unpack[EnvArguments],
) -> AECEnv[str, AgentObservation, np.int64 | None]:
    """The AEC version of :func:`parallel_env`."""
    from gatherzoo.data_gathering_v0 import env as _make

    return _make(scenario=scenario, render_mode=render_mode, **overrides)


register()
