"""``gatherzoo record`` (GIF and MP4), the demo pipeline, and the ``gatherzoo bench env`` smoke
run."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from gatherzoo.commands.cli import main
from gatherzoo.experiments.demo import default_learned_policy, run_demo
from gatherzoo.experiments.recording import record_episode
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.render import COLORS
from gatherzoo.policies import make_policy
from gatherzoo.policies.cards import read_card, read_evaluations
from gatherzoo.scenario.config import load_scenario


def frame_shape(scenario: str = "tiny", **kw) -> tuple[int, ...]:
    env = DataGatheringEnv(scenario, render_mode="rgb_array", **kw)
    env.reset(seed=0)
    return env.render().shape


def test_record_gif_of_greedy_on_tiny(tmp_path, capsys):
    out = tmp_path / "greedy.gif"
    rc = main(["record", "--scenario", "tiny", "--policy", "greedy", "--seed", "1",
               "--max-steps", "40", "--every", "2", "--out", str(out)])  # fmt: skip
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 21 and summary["policy"] == "greedy" and summary["steps"] == 40
    assert summary["overlay"] is False  # greedy has no plan
    h, w, _ = frame_shape()
    with Image.open(out) as gif:
        assert gif.size == (w, h) and gif.n_frames > 1
        gif.seek(gif.n_frames - 1)
        rgb = gif.convert("RGB")
    colors = {c for _, c in rgb.getcolors(maxcolors=4096)}
    assert COLORS["worker"] in colors and COLORS["oc"] in colors and COLORS["text"] in colors
    assert colors <= set(COLORS.values())  # the palette keeps every colour exactly


def test_record_episode_frames_come_from_env_render_with_the_plan_overlay():
    env = DataGatheringEnv("tiny", render_mode="rgb_array")
    rec = record_episode(env, make_policy("expert"), seed=1, every=10, max_steps=25)
    assert rec.overlay and len(rec.frames) == 4  # after the reset, steps 10, 20 and 25
    assert all(f.shape == rec.frames[0].shape for f in rec.frames)
    assert np.array_equal(rec.frames[-1], env.render())
    assert COLORS["path"] in {tuple(c) for c in rec.frames[0].reshape(-1, 3).tolist()}
    bare = record_episode(
        DataGatheringEnv("tiny", render_mode="rgb_array"),
        make_policy("expert"),
        seed=1,
        every=10,
        max_steps=25,
        overlay=False,
    )
    assert not bare.overlay and rec.summary == bare.summary
    assert not np.array_equal(bare.frames[0], rec.frames[0])
    with pytest.raises(ValueError, match="render_mode None, expected 'rgb_array'"):
        record_episode(DataGatheringEnv("tiny"), make_policy("greedy"))


def test_demo_pipeline_returns_its_result_and_writes_a_readable_gif(tmp_path):
    lines: list[str] = []
    sc = load_scenario("tiny", n_agents=5, t_mission=30)
    res = run_demo(
        sc, tmp_path, seed=0, every=6, processes=1, progress=False, log=lines.append, learned=False
    )
    assert lines[0] == "scenario tiny: map tiny 24x32 cells"
    assert res.learned is None and "  no learned policy run: not asked for" in lines
    assert any(ln.startswith("plan (Alg. 3, ") for ln in lines)
    assert lines[-1].startswith("  wrote ") and str(tmp_path / "episode.gif") in lines[-1]
    assert res.frames == 11 and res.episode["steps"] == 60  # steps 0, 6, ..., 60
    assert res.summary["episode"]["deliveries"] == res.episode["deliveries"]
    assert {p.name for p in res.written} == {
        "map.png", "collectors.png", "utilities.png", "episode.gif", "summary.json"
    }  # fmt: skip
    h, w, _ = frame_shape(n_agents=5, t_mission=30)
    with Image.open(tmp_path / "episode.gif") as gif:
        assert gif.size[0] == w and gif.size[1] > h and gif.n_frames == 11  # overlay: legend
        gif.seek(5)
        colors = {c for _, c in gif.convert("RGB").getcolors(maxcolors=4096)}
    assert {COLORS["path"], COLORS["text"], COLORS["tint0"]} <= colors  # overlay, HUD


def test_demo_runs_the_committed_learned_policy_beside_the_expert(tmp_path):
    lines: list[str] = []
    sc = load_scenario("tiny", t_mission=30)
    res = run_demo(sc, tmp_path, seed=3, every=6, processes=1, progress=False, log=lines.append)
    # the committed policy with the best published return on tiny
    chosen = default_learned_policy(sc)
    assert chosen is not None and chosen.parent == Path(__file__).parents[1] / "policies"
    returns = {}
    for ev in chosen.parent.glob("*.eval.json"):
        name = ev.name[: -len(".eval.json")]
        if (chosen.parent / f"{name}.zip").is_file():
            card = read_card(chosen.parent / f"{name}.md")
            tiny = read_evaluations(ev, card["scenario"]).get("tiny")
            if tiny is not None:
                returns[name] = tiny["this policy"]["return"]
    assert len(returns) >= 5  # old flat files and new per-scenario ones
    assert chosen.stem in returns and returns[chosen.stem] == max(returns.values())
    assert res.learned is not None and res.learned["steps"] == res.episode["steps"] == 60
    header = next(ln for ln in lines if "estimated" in ln)
    assert header.split() == ["estimated", "expert", chosen.stem]
    ret = next(ln for ln in lines if ln.startswith("  return (env reward)"))
    assert ret.split()[-2:] == [f"{res.episode['return']:.3f}", f"{res.learned['return']:.3f}"]
    assert res.summary["learned"]["deliveries"] == res.learned["deliveries"]
    assert res.summary["learned"]["policy"] == str(chosen)
    with Image.open(tmp_path / "learned.gif") as gif:
        assert gif.n_frames == 11
    with pytest.raises(FileNotFoundError, match=r"learned policy 'nonesuch\.zip': no such file"):
        run_demo(sc, tmp_path, processes=1, progress=False, learned=Path("nonesuch.zip"))


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="no ffmpeg")
def test_record_mp4_with_scenario_overrides(tmp_path, capsys):
    out = tmp_path / "random.mp4"
    rc = main(["record", "--policy", "random", "--set", "n_agents=2", "--max-steps", "10",
               "--scale", "5", "--out", str(out)])  # fmt: skip
    assert rc == 0 and out.stat().st_size > 0
    import imageio.v2 as imageio

    with imageio.get_reader(out) as reader:
        frames = [f for f in reader]
    h, w, _ = frame_shape(n_agents=2, render_scale=5)
    assert len(frames) == 11 and frames[0].shape == (h + h % 2, w + w % 2, 3)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "x.avi"], ".gif or .mp4"),
        (["--out", "x.gif", "--every", "0"], "--every"),
        (["--out", "x.gif", "--scale", "0"], "--scale 0: expected an integer >= 1"),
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
