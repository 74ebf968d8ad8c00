"""The size guard: a mission space past ``max_mission_cells`` is refused before anything is
built, with the estimate and a way out that loads; the estimates grow as measured."""

from __future__ import annotations

import re

import pytest

from gatherzoo.scenario.config import ScenarioError, load_scenario
from gatherzoo.scenario.size import DEFAULT_MAX_MISSION_CELLS, coarser_factor, estimate


def test_a_mission_space_past_the_limit_is_refused_with_a_way_out_that_loads() -> None:
    cells = int(load_scenario("tiny").mission[0].sum())
    with pytest.raises(ScenarioError) as err:
        load_scenario("tiny", max_mission_cells=100)
    message = str(err.value)
    assert message.startswith("scenario field 'max_mission_cells' = 100: the map 'tiny'")
    assert f"{cells:,} mission cells" in message and "Alg. 3 about" in message
    assert f"--set max_mission_cells={cells}" in message
    found = re.search(r"--set downsample=(\d+) --set oc=(\d+),(\d+)", message)
    assert found is not None, message
    factor, r, c = (int(x) for x in found.groups())
    assert factor == coarser_factor(cells, 100, 1) == 3
    coarse = load_scenario("tiny", max_mission_cells=100, downsample=factor, oc=(r, c))
    assert 2 <= int(coarse.mission[0].sum()) <= 100
    # Raising the limit admits the map as it is.
    assert int(load_scenario("tiny", max_mission_cells=cells).mission[0].sum()) == cells


def test_the_limit_is_a_checked_field() -> None:
    assert load_scenario("tiny").max_mission_cells == DEFAULT_MAX_MISSION_CELLS
    for bad in (1, 2.5, True, "many"):
        with pytest.raises(ScenarioError, match="scenario field 'max_mission_cells' ="):
            load_scenario("tiny", max_mission_cells=bad)  # type: ignore[arg-type]


def test_estimates_grow_with_the_cells_and_the_team() -> None:
    small, large = estimate(60_000), estimate(600_000)
    assert small.mission_cells == 60_000
    for key in ("env_build_s", "env_mib", "alg3_s", "alg3_mib"):
        assert getattr(large, key) > getattr(small, key) > 0
    assert estimate(60_000, n_agents=40).alg3_s == pytest.approx(2 * small.alg3_s)
    assert "60,000 mission cells" in small.describe()
