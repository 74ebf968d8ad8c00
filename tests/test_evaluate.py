"""``gatherzoo evaluate`` and :mod:`gatherzoo.experiments.evaluation` : files, JSON, backends."""

from __future__ import annotations

import csv
import json

import pytest

from gatherzoo.commands import cli
from gatherzoo.experiments.evaluation import evaluate
from gatherzoo.scenario.config import load_scenario


def _run_json(capsys, argv):
    assert cli.main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("policy", ["greedy", "random"])
def test_evaluate_writes_csv_and_summary(tmp_path, capsys, policy):
    out = tmp_path / policy
    argv = [
        "evaluate",
        "--scenario",
        "tiny",
        "--policy",
        policy,
        "--episodes",
        "3",
        "--seed",
        "5",
        "--set",
        "t_mission=60",
        "--processes",
        "1",
        "--out",
        str(out),
        "--json",
    ]
    s = _run_json(capsys, argv)
    assert s["episodes"] == 3 and s["seeds"] == [5, 6, 7] and s["policy"] == policy
    for key in ("deliveries", "t_refresh", "return"):
        assert key in s
    assert "estimated_t_refresh" not in s
    assert json.loads((out / "summary.json").read_text()) == s
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert [int(r["seed"]) for r in rows] == [5, 6, 7]
    assert {r["configuration"] for r in rows} == {""}  # no plan, no configuration
    assert s["deliveries"] == pytest.approx(sum(int(r["deliveries"]) for r in rows) / 3)


def test_evaluate_expert_and_direct_report_the_plan_estimates(tmp_path, capsys):
    ex = _run_json(
        capsys,
        [
            "evaluate",
            "--scenario",
            "tiny",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--processes",
            "2",
            "--out",
            str(tmp_path / "e"),
            "--json",
        ],
    )
    assert ex["n_collectors"] == 1 and ex["estimated_deliveries"] > 0
    assert ex["estimated_t_refresh"] > 0 and ex["deliveries"] > 0
    rows = list(csv.DictReader((tmp_path / "e" / "episodes.csv").open()))
    assert len({r["configuration"] for r in rows}) == 1 and rows[0]["configuration"].isdigit()
    di = _run_json(
        capsys,
        [
            "evaluate",
            "--scenario",
            "tiny",
            "--policy",
            "direct",
            "--episodes",
            "2",
            "--processes",
            "1",
            "--out",
            str(tmp_path / "d"),
            "--json",
        ],
    )
    assert di["n_collectors"] == 0 and di["estimated_deliveries"] > 0


def test_evaluate_prints_a_table_without_json(tmp_path, capsys):
    argv = [
        "evaluate",
        "--scenario",
        "tiny",
        "--policy",
        "greedy",
        "--episodes",
        "1",
        "--set",
        "t_mission=30",
        "--out",
        str(tmp_path),
    ]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "deliveries" in text and "episodes.csv" in text


def test_evaluate_rejects_bad_arguments(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(["evaluate", "--policy", "nope", "--out", str(tmp_path)])
    with pytest.raises(ValueError, match="episodes"):
        evaluate(load_scenario("tiny"), "greedy", episodes=0)


def test_ray_backend_gives_the_local_results():
    ray = pytest.importorskip("ray")
    sc = load_scenario("tiny", t_mission=40.0)
    local = evaluate(sc, "greedy", episodes=2, seed=1, processes=1, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = evaluate(sc, "greedy", episodes=2, seed=1, backend="ray", progress=False)
    finally:
        ray.shutdown()
    strip = [{k: v for k, v in r.items() if k != "seconds"} for r in local.rows]
    assert [{k: v for k, v in r.items() if k != "seconds"} for r in remote.rows] == strip
    assert remote.summary["backend"] == "ray"


def test_collectors_override_the_roles_of_a_policy_without_a_plan(tmp_path):
    pytest.importorskip("sb3_contrib")
    sc = load_scenario("tiny", t_mission=20)
    zip_ = "policies/ppo-macro-tiny-workers.zip"  # a workers-only policy
    own = evaluate(sc, zip_, episodes=1, seed=7, processes=1, progress=False)
    assert own.rows[0]["n_collectors"] == 0
    one = evaluate(sc, zip_, episodes=1, seed=7, processes=1, progress=False, collectors=1)
    assert one.rows[0]["n_collectors"] == 1
    rc = cli.main(["evaluate", "--scenario", "tiny", "--set", "t_mission=20", "--policy",
                   "greedy", "--collectors", "2", "--episodes", "1", "--processes", "1",
                   "--out", str(tmp_path)])  # fmt: skip
    assert rc == 0
    with (tmp_path / "episodes.csv").open() as f:
        assert [r["n_collectors"] for r in csv.DictReader(f)] == ["2"]
    with pytest.raises(ValueError, match="takes its roles from its plan"):
        evaluate(sc, "expert", episodes=1, processes=1, progress=False, collectors=1)
    with pytest.raises(
        ValueError, match=r"collectors \(of 4 agents\) 4: expected an integer in \[0, 3"
    ):
        evaluate(sc, "greedy", episodes=1, processes=1, progress=False, collectors=4)
