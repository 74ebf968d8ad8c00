"""The scenario layer (Sect. 3.1, 7): what a mission is, above the grid and below the env and
the planner.

:mod:`.config` (the frozen, validated :class:`~gatherzoo.scenario.config.Scenario` and
``load_scenario``), :mod:`.generated` (the generated family: a new map per episode seed),
:mod:`.roles` (worker and collector) and :mod:`.utility` (eq. 5, the one utility of the
planner, the reward page and the reproduction).
"""
