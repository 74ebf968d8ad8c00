"""``gatherzoo record`` (GIF and MP4) and the ``gatherzoo bench env`` smoke run."""

from __future__ import annotations

import importlib.util
import json

import pytest
from PIL import Image

from gatherzoo.cli import main


def test_record_gif_of_greedy_on_tiny(tmp_path, capsys):
    out = tmp_path / "greedy.gif"
    rc = main(["record", "--scenario", "tiny", "--policy", "greedy", "--seed", "1",
               "--max-steps", "40", "--every", "2", "--out", str(out)])  # fmt: skip
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 21 and summary["policy"] == "greedy" and summary["steps"] == 40
    with Image.open(out) as gif:
        assert gif.size == (640, 564) and gif.n_frames > 1  # heads-up line, 20 px cells, legend
        gif.seek(gif.n_frames - 1)
        rgb = gif.convert("RGB")
    colors = {c for _, c in rgb.getcolors(maxcolors=4096)}
    assert (30, 90, 220) in colors and (0, 0, 0) in colors  # workers and the OC


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="no ffmpeg")
def test_record_mp4_with_scenario_overrides(tmp_path, capsys):
    out = tmp_path / "random.mp4"
    rc = main(["record", "--policy", "random", "--set", "n_agents=2", "--max-steps", "10",
               "--scale", "5", "--out", str(out)])  # fmt: skip
    assert rc == 0 and out.stat().st_size > 0
    import imageio.v2 as imageio

    with imageio.get_reader(out) as reader:
        frames = [f for f in reader]
    assert len(frames) == 11 and frames[0].shape == (24 * 5, 32 * 5, 3)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "x.avi"], ".gif or .mp4"),
        (["--out", "x.gif", "--every", "0"], "--every"),
        (["--out", "x.gif", "--set", "n_agents=0"], "n_agents"),
        (["--out", "x.gif", "--policy", "nonesuch"], "policy 'nonesuch': expected one of"),
    ],
)
def test_record_bad_arguments(tmp_path, capsys, args, message):
    args = [a if not a.startswith("x.") else str(tmp_path / a) for a in args]
    assert main(["record", *args]) == 2
    assert message in capsys.readouterr().err


def test_bench_env_quick(capsys):
    assert main(["bench", "env", "--quick", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    rows = {(r["scenario"], r["n_agents"]): r for r in result["results"]}
    assert set(rows) == {("paper-a", 20), ("tiny", 4)}
    for r in rows.values():
        assert r["steps"] > 0 and r["agent_steps_per_s"] == pytest.approx(
            r["joint_steps_per_s"] * r["n_agents"], rel=1e-3
        )
