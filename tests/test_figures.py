"""The figure modules share one palette, and Fig. 7 is one drawing for plans and experiments."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from gatherzoo.figures import palette
from gatherzoo.figures.experiment import experiment_figures
from gatherzoo.figures.plan import Series, utilities_figure


def _has_colour(path, hex_colour: str, tol: int = 12) -> bool:
    with Image.open(path) as img:
        rgb = np.asarray(img.convert("RGB")).astype(int)
    want = np.array([round(255 * v) for v in palette.to_rgb(hex_colour)])
    return bool((np.abs(rgb - want).max(axis=2) <= tol).any())


BLUE, ORANGE = "#1f77b4", "#ff7f0e"  # tab:blue (BAP), tab:orange (PAP)


def test_to_rgb_reads_hex_and_rejects_other_spellings() -> None:
    assert palette.to_rgb("#ff8000") == pytest.approx((1.0, 128 / 255, 0.0))
    with pytest.raises(ValueError, match="expected '#rrggbb'"):
        palette.to_rgb("red")


def test_fig7_draws_each_method_in_its_palette_colour(tmp_path) -> None:
    rows = [{"partition": "BAP", "n_collectors": n, "utility": 0.1 * n} for n in range(3)]
    p = utilities_figure(rows, tmp_path / "bap.png", chosen=2)
    assert _has_colour(p, BLUE) and not _has_colour(p, ORANGE)
    rows = [dict(r, partition="PAP") for r in rows]
    p = utilities_figure(rows, tmp_path / "pap.png")
    assert _has_colour(p, ORANGE) and not _has_colour(p, BLUE)


def test_the_experiment_draws_fig6_and_fig7_with_the_same_palette(tmp_path) -> None:
    def row(n: int, part: str) -> dict:
        return {
            "partition": part,
            "n_collectors": n,
            "feasible": True,
            "estimated_t_refresh": 30.0 + n,
            "t_refresh": 32.0 + n,
            "t_refresh_min": 31.0 + n,
            "t_refresh_max": 34.0 + n,
            "estimated_deliveries": 100.0 - n,
            "deliveries": 95.0 - n,
            "deliveries_min": 90.0 - n,
            "deliveries_max": 99.0 - n,
            "estimated_utility": 0.5 + 0.01 * n,
            "executed_utility": 0.45 + 0.01 * n,
        }

    results = {
        "scenario": "hand-made",
        "trials": 3,
        "configurations": [row(n, "BAP") for n in (0, 1)],
    }
    results["configurations"].append({"partition": "PAP", "n_collectors": 0, "feasible": False})
    fig6, fig7 = experiment_figures(results, tmp_path)
    assert (fig6.name, fig7.name) == ("fig6.png", "fig7.png")
    for p in (fig6, fig7):
        assert _has_colour(p, BLUE) and not _has_colour(p, ORANGE)  # the infeasible PAP row


def test_series_without_values_are_left_out(tmp_path) -> None:
    rows = [{"partition": "BAP", "n_collectors": 0, "a": None, "b": 0.3}]
    series = (Series("a", "estimated"), Series("b", "executed"))
    p = utilities_figure(rows, tmp_path / "u.png", series=series)
    assert _has_colour(p, BLUE)
