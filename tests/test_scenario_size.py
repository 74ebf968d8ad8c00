"""The size guard: a mission space past ``max_mission_cells`` is refused before anything is
built, with the estimate and a way out that loads; the estimates grow as measured."""

from __future__ import annotations

import json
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
    found = re.search(
        r"--set downsample=(\d+) --set oc=(\d+),(\d+) --set speed=(\S+) --set d_com=(\S+):",
        message,
    )
    assert found is not None, message
    factor, r, c = (int(x) for x in found.groups()[:3])
    speed, d_com = (float(x) for x in found.groups()[3:])
    assert factor == coarser_factor(cells, 100, 1) == 3
    tiny = load_scenario("tiny")
    assert (speed, d_com) == pytest.approx((tiny.speed / 3, tiny.d_com / 3), rel=1e-5)
    coarse = load_scenario(
        "tiny", max_mission_cells=100, downsample=factor, oc=(r, c), speed=speed, d_com=d_com
    )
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


def test_bench_size_quick_runs_each_factor_in_a_process_of_its_own(capsys) -> None:
    from gatherzoo.commands import cli

    assert cli.main(["bench", "size", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["factor"] for r in out["rows"]] == [2, 1]
    coarse, full = out["rows"]
    assert 0 < coarse["mission_cells"] < full["mission_cells"]
    for row in out["rows"]:
        assert row["alg3_s"] > 0 and row["episode_s"] > 0 and row["peak_mib"] > 0
        assert row["estimated_t_refresh"] > 0
