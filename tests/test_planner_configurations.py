"""Alg. 3 and eq. (5), the Plan files, and the ``gatherzoo plan`` / ``bench plan`` commands."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gatherzoo.commands.cli import main as cli_main
from gatherzoo.planner.configurations import (
    PlannerOptions,
    choose,
    collector_counts,
    infeasible_from_counts,
    search_configurations,
)
from gatherzoo.planner.plan import PLAN_FILE, SEGMENTS_FILE, Plan
from gatherzoo.scenario.config import load_scenario
from gatherzoo.scenario.roles import Role
from gatherzoo.scenario.utility import eq5_utilities

# small-rooms with N_c free, computed once and pinned (docs/planner.md, "Golden values", has
# the command that prints them); rows: partition, N_c, T_refresh (s), M_d, U.
GOLDEN = [
    ("BAP", 0, 42.41376844626483, 69.86239430343267, 0.5369208747340407),
    ("BAP", 1, 38.12353158948806, 70.58124046377122, 0.5844451924261637),
    ("BAP", 2, 32.77688886000757, 71.48805237407521, 0.6437438177959098),
    ("BAP", 3, None, None, None),
    ("PAP", 0, 45.632536108601016, 65.87059915310238, 0.4785349925592202),
    ("PAP", 1, 35.74159963062765, 75.94349773262755, 0.6435072399888744),
    ("PAP", 2, 32.25070154188985, 73.08996242123472, 0.6595388219652327),
    ("PAP", 3, None, None, None),
    ("RAP", 0, 50.12948878612878, 61.74070794938598, 0.4064910742375536),
    ("RAP", 1, 43.82684178712242, 63.44423835526828, 0.48057051668735745),
    ("RAP", 2, 30.012534965324726, 74.6944309930747, 0.6924262417432041),
    ("RAP", 3, None, None, None),
]
GOLDEN_CHOSEN = ("RAP", 2)
#: T_refresh and M_d of the same table under the paper's estimate
#: (``PlannerOptions(delivery_model="paper", refresh="paper")``: every cycle gathers the whole
#: share k_i), the planner's default before the steady state.
GOLDEN_PAPER_T_REFRESH = [
    37.809473017572536, 34.21617820953143, 32.81354955921257, None,
    37.80330733377041, 31.47330371715841, 31.675466975521257, None,
    40.36187881453203, 33.20793745809219, 28.34838223450782, None,
]  # fmt: skip
GOLDEN_PAPER_DELIVERIES = [
    104.0, 97.23908700224892, 87.77394484706679, None,
    97.0, 105.0, 92.28441828349543, None,
    87.0, 83.3986683913885, 85.84896012729244, None,
]  # fmt: skip


@pytest.fixture(scope="module")
def small_rooms():
    # Pinned to the scenario as it was when the golden table was computed (M = 12), so that a
    # change of envs/small-rooms.toml does not silently move the golden values.
    sc = load_scenario("small-rooms", n_collectors=None, n_goals=12)
    return search_configurations(sc, processes=1, progress=False)


def test_eq5_normalises_over_the_feasible_table() -> None:
    t = np.array([100.0, 50.0, np.nan, 80.0])
    m = np.array([10.0, 20.0, np.nan, 40.0])
    u = eq5_utilities(t, m, 0.3, 0.7)
    assert math.isnan(u[2])
    expected = 0.3 * (1 - t / 100.0) + 0.7 * m / 40.0
    assert np.allclose(u[[0, 1, 3]], expected[[0, 1, 3]])
    assert choose(u, [0, 1, 2, 3]) == 3
    assert choose(u, [0, 1, 2, 3], pinned=1) == 1
    assert choose(np.array([0.5, 0.7, 0.7]), [0, 1, 2]) == 1  # ties: the first row
    with pytest.raises(ValueError, match="n_collectors = 2"):
        choose(u, [0, 1, 2, 3], pinned=2)


def test_collector_counts_run_to_half_the_team() -> None:
    assert collector_counts(load_scenario("paper-a", n_collectors=None)) == list(range(11))
    assert collector_counts(load_scenario("tiny", n_collectors=3)) == [0, 1, 2, 3]


def test_golden_table_for_small_rooms(small_rooms) -> None:
    rows = small_rooms.plan.configurations
    got = [
        (r["partition"], r["n_collectors"], r["t_refresh"], r["deliveries"], r["utility"])
        for r in rows
    ]
    assert [g[:2] for g in got] == [g[:2] for g in GOLDEN]
    for g, e in zip(got, GOLDEN):
        for a, b in zip(g[2:], e[2:]):
            assert (a is None) == (b is None), (g, e)
            if b is not None:
                assert a == pytest.approx(b, rel=1e-9), (g, e)
    plan = small_rooms.plan
    assert (plan.partition, plan.n_collectors) == GOLDEN_CHOSEN


def test_the_papers_estimate_stays_an_option() -> None:
    sc = load_scenario("small-rooms", n_collectors=None, n_goals=12)
    paper = PlannerOptions(delivery_model="paper", refresh="paper")
    res = search_configurations(sc, processes=1, progress=False, options=paper)
    for key, golden in (
        ("deliveries", GOLDEN_PAPER_DELIVERIES),
        ("t_refresh", GOLDEN_PAPER_T_REFRESH),
    ):
        got = [r[key] for r in res.plan.configurations]
        assert [g is None for g in got] == [e is None for e in golden]
        for g, e in zip(got, golden):
            if e is not None:
                assert g == pytest.approx(e, rel=1e-9)
    # The two models are independent: the paper's M_d beside the steady-state T_refresh.
    mixed = search_configurations(
        sc, processes=1, progress=False, options=PlannerOptions(delivery_model="paper")
    )
    assert [r["t_refresh"] for r in mixed.plan.configurations] == [g[2] for g in GOLDEN]
    for name in ("delivery_model", "refresh"):
        with pytest.raises(ValueError, match=rf"^PlannerOptions\.{name} 'mean': expected one of"):
            PlannerOptions(**{name: "mean"})  # type: ignore[arg-type]


def test_chosen_is_the_argmax_of_eq5_over_the_table(small_rooms) -> None:
    sc = small_rooms.scenario
    rows = small_rooms.plan.configurations
    ok = [r for r in rows if r["utility"] is not None]
    t_max = max(r["t_refresh"] for r in ok)
    m_max = max(r["deliveries"] for r in ok)
    for r in ok:
        u = sc.alpha * (1 - r["t_refresh"] / t_max) + sc.beta * r["deliveries"] / m_max
        assert r["utility"] == pytest.approx(u, rel=1e-12)
    best = max(
        range(len(rows)), key=lambda i: -1 if rows[i]["utility"] is None else rows[i]["utility"]
    )
    assert small_rooms.plan.chosen == best
    assert small_rooms.plan.utility == rows[best]["utility"]
    assert not any(r["feasible"] for r in rows if r["n_collectors"] == 3)  # N_c = N_w
    # Infeasible from the counts alone (N_c > N_w - 1): never segmented, no figures in its row.
    for c, r in zip(small_rooms.configurations, rows):
        unsegmented = infeasible_from_counts(sc.n_agents, c.n_collectors)
        assert (c.segmentation is None) == unsegmented
        assert (r["iterations"] is None) == (r["area_spread"] is None) == unsegmented
        assert c.n_workers == r["n_workers"] == sc.n_agents - c.n_collectors


def test_pinned_collectors_restrict_the_choice() -> None:
    sc = load_scenario("small-rooms")  # the file pins n_collectors = 1
    plan = search_configurations(sc, processes=1, progress=False).plan
    assert plan.n_collectors == 1
    assert len(plan.configurations) == 12


def test_plan_is_deterministic_across_processes(small_rooms) -> None:
    again = search_configurations(small_rooms.scenario, processes=2, progress=False).plan
    assert again == small_rooms.plan


def test_plan_round_trips_through_its_files(small_rooms, tmp_path: Path) -> None:
    plan = small_rooms.plan
    plan.save(tmp_path)
    back = Plan.load(tmp_path)
    assert back == plan
    assert back.to_json_dict() == plan.to_json_dict()
    labels = np.load(tmp_path / SEGMENTS_FILE)
    mission = small_rooms.scenario.mission[0]
    assert labels.dtype == np.int64 and (labels[~mission] == -1).all()
    assert (labels[mission] >= 0).all()
    data = json.loads((tmp_path / PLAN_FILE).read_text())
    assert data["chosen"] == {
        "index": plan.chosen,
        "partition": plan.partition,
        "n_collectors": plan.n_collectors,
    }
    assert {"partition", "n_collectors", "t_refresh", "deliveries", "utility"} <= set(
        data["configurations"][0]
    )
    # A different plan is not equal; a damaged file is refused.
    other = Plan.load(tmp_path)
    object.__setattr__(other, "t_c", other.t_c + 1.0)
    assert other != plan
    (tmp_path / SEGMENTS_FILE).unlink()
    with pytest.raises(FileNotFoundError, match="segments"):
        Plan.load(tmp_path)


def test_plan_agents_map_to_segments_and_collectors(small_rooms) -> None:
    plan = small_rooms.plan
    n_w, n_c = plan.n_workers, plan.n_collectors
    assert plan.n_agents == small_rooms.scenario.n_agents
    assert plan.roles == [Role.WORKER] * n_w + [Role.COLLECTOR] * n_c
    assert [r.label for r in plan.roles] == ["worker"] * n_w + ["collector"] * n_c
    assert plan.agent_names[0] == "agent_0"
    for a in range(n_w):
        assert plan.segment_of(a) == a and plan.segment_of(f"agent_{a}") == a
        mask = plan.segment_mask(a)
        assert mask.sum() > 0 and (plan.labels[mask] == a).all()
        target = plan.target_of(a)
        j = int(plan.delivery[a])
        assert target == (None if j < 0 else n_w + j)
    for j in range(n_c):
        agent = n_w + j
        assert plan.segment_of(agent) is None
        path = plan.path_of(agent)
        assert tuple(path[0]) == plan.oc and tuple(path[-1]) == tuple(plan.x_col[j])
        assert plan.t_c[j] > 0 and plan.workers_of(j)
    with pytest.raises(ValueError, match="agent"):
        plan.segment_of(n_w + n_c)
    with pytest.raises(ValueError, match="collector"):
        plan.segment_mask(n_w) if n_c else plan.path_of(0)


def test_cli_plan_writes_the_plan_and_figures(tmp_path: Path, capsys) -> None:
    out = tmp_path / "plan"
    rc = cli_main(
        ["plan", "--scenario", "tiny", "--out", str(out), "--processes", "1", "--no-progress"]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "chosen:" in text and "BAP" in text and "RAP" in text
    for name in (PLAN_FILE, SEGMENTS_FILE, "segmentations.png", "collectors.png", "utilities.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0
    assert (out / "segmentations.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rc = cli_main(
        [
            "plan",
            "--scenario",
            "tiny",
            "--set",
            "n_collectors=none",
            "--out",
            str(out),
            "--json",
            "--processes",
            "1",
            "--no-progress",
        ]
    )
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((out / PLAN_FILE).read_text())
    assert printed["chosen"]["partition"] in ("BAP", "PAP", "RAP")
    rows = printed["configurations"]
    assert [(r["partition"], r["n_collectors"]) for r in rows] == [
        (p, n) for p in ("BAP", "PAP", "RAP") for n in range(3)
    ]
    assert cli_main(["plan", "--scenario", "tiny", "--out", str(out), "--processes", "0"]) == 2


def test_bench_plan_quick(capsys) -> None:
    from gatherzoo.bench.plan import main

    res = main(json_out=True, quick=True)
    printed = json.loads(capsys.readouterr().out)
    assert printed["alg3"][0]["scenario"] == "tiny"
    assert res["alg3"][0]["configurations"] == 9
    assert any(r["method"] == "bf" and r["goals"] == 12 for r in printed["routing"]["rows"])
