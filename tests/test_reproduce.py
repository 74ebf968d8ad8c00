"""``gatherzoo reproduce``: the paper's experiment grid (Sect. 7) with a tiny budget."""

from __future__ import annotations

import csv
import json

import pytest
from PIL import Image

from gatherzoo.commands import cli


def test_reproduce_smoke_on_tiny(tmp_path, capsys):
    out = tmp_path / "rep"
    argv = [
        "reproduce",
        "--scenario",
        "tiny",
        "--trials",
        "1",
        "--processes",
        "1",
        "--out",
        str(out),
    ]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "| partition | N_c |" in text and "Best by eq. (5)" in text
    res = json.loads((out / "results.json").read_text())
    rows = res["configurations"]
    assert [(r["partition"], r["n_collectors"]) for r in rows] == [
        (p, n) for p in ("BAP", "PAP", "RAP") for n in range(3)
    ]
    feasible = [r for r in rows if r["feasible"]]
    assert feasible and all(r["trials"] == 1 for r in feasible)
    for r in feasible:
        assert r["t_refresh_min"] <= r["t_refresh"] <= r["t_refresh_max"]
        assert r["estimated_deliveries"] > 0 and 0 <= r["executed_utility"] <= 1
        assert r["mean_tau_min"] <= r["mean_tau"] <= r["mean_tau_max"]
        assert 0 <= r["tau_utility"] <= 1
    assert res["episodes_run"] == len(feasible)
    assert res["tx_mode"] == "package"
    nc0 = [r["executed_utility"] for r in feasible if r["n_collectors"] == 0]
    assert res["mean_executed_utility_nc0"] == pytest.approx(sum(nc0) / len(nc0))
    # episodes carry the index of their configuration, the key of the grouping
    with (out / "episodes.csv").open() as f:
        episodes = list(csv.DictReader(f))
    assert sorted(int(e["configuration"]) for e in episodes) == [r["index"] for r in feasible]
    for e in episodes:
        r = rows[int(e["configuration"])]
        assert (e["partition"], int(e["n_collectors"])) == (r["partition"], r["n_collectors"])
    assert (out / "table.md").read_text().count("\n| ") >= len(rows)
    for name in ("fig6.png", "fig7.png"):
        with Image.open(out / name) as img:
            assert img.format == "PNG"
