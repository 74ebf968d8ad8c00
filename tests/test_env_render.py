"""Rendering: headless rgb_array frames, ansi text, and the pygame window on a dummy display."""

from __future__ import annotations

import numpy as np
import pytest

from env_helpers import OPEN, ascii_scenario
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.render import COLORS, frame_scale, rgb_frame


def pixel(frame: np.ndarray, cell: tuple[int, int], s: int) -> tuple[int, ...]:
    return tuple(int(v) for v in frame[cell[0] * s + s // 2, cell[1] * s + s // 2])


def test_rgb_frame_draws_map_requests_agents_and_oc(tmp_path):
    sc = ascii_scenario(tmp_path, OPEN, (3, 1), n_agents=2, n_goals=2, d_com=2.0)
    env = DataGatheringEnv(sc, render_mode="rgb_array")
    env.reset(
        seed=0,
        options={"roles": ["worker", "collector"], "positions": [(1, 12), (5, 8)],
                 "requests": [(2, 6), (4, 10)]},
    )  # fmt: skip
    frame = env.render()
    s = frame_scale(7, 16)
    assert frame.shape == (7 * s, 16 * s, 3) and frame.dtype == np.uint8
    assert pixel(frame, (0, 0), s) == COLORS["obstacle"]
    assert pixel(frame, (1, 5), s) == COLORS["free"]
    assert pixel(frame, (3, 1), s) == COLORS["oc"]
    assert pixel(frame, (2, 6), s) == COLORS["request"]
    assert pixel(frame, (1, 12), s) == COLORS["worker"]
    assert pixel(frame, (5, 8), s) == COLORS["collector"]
    assert pixel(frame, (2, 2), s) == COLORS["oc_link"]  # within d_com of the OC


def test_rgb_frame_of_paper_a_is_non_square_and_headless():
    env = DataGatheringEnv("paper-a", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    s = frame_scale(220, 300)
    assert frame.shape == (220 * s, 300 * s, 3)
    colors = {tuple(c) for c in frame.reshape(-1, 3)[::97].tolist()}
    assert COLORS["free"] in colors and COLORS["obstacle"] in colors
    assert rgb_frame(env.world, scale=1).shape == (220, 300, 3)


def test_ansi_text():
    env = DataGatheringEnv("tiny", render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    lines = text.splitlines()
    assert lines[0].startswith("t=0.0s step=0 deliveries=0")
    assert len(lines) == 1 + 24 and all(len(ln) == 32 for ln in lines[1:])
    assert lines[1 + 2][2] == "4"  # four agents share the OC cell (2, 2)
    assert text.count("*") == env.scenario.n_goals
    assert lines[1][0] == "#"


def test_human_window_on_a_dummy_display(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = DataGatheringEnv("tiny", render_mode="human")
    env.reset(seed=0)
    env.step(dict.fromkeys(env.agents, 0))  # renders itself in human mode
    assert env.render() is None
    env.close()
