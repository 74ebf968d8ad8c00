"""Rendering: frames with a heads-up line and a legend, plan overlays, links, ansi text, and the
pygame window on a dummy display."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest

from env_helpers import OPEN, actions, ascii_scenario
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.overlay import Overlay, overlay_from_plan
from gatherzoo.mission.render import COLORS, frame_scale, hud, hud_items, rgb_frame
from gatherzoo.mission.world import Action
from gatherzoo.policies import make_policy, run_episode

PALETTE = {tuple(c) for c in COLORS.values()}


def pixel(frame: np.ndarray, cell: tuple[int, int], s: int) -> tuple[int, ...]:
    return tuple(int(v) for v in frame[cell[0] * s + s // 2, cell[1] * s + s // 2])


def map_top(frame: np.ndarray, plain: np.ndarray) -> int:
    """Row of ``frame`` where the map alone (``plain``) sits."""
    h, w = plain.shape[:2]
    tops = [y for y in range(frame.shape[0] - h + 1) if np.array_equal(frame[y, :w], plain[0])]
    tops = [y for y in tops if np.array_equal(frame[y : y + h, :w], plain)]
    assert len(tops) == 1, f"the map appears {len(tops)} times in the frame"
    return tops[0]


def colors(img: np.ndarray) -> set[tuple[int, ...]]:
    return {tuple(c) for c in np.unique(img.reshape(-1, 3), axis=0).tolist()}


def hand_env(tmp_path, **fields) -> DataGatheringEnv:
    sc = ascii_scenario(tmp_path, OPEN, (3, 1), n_agents=2, n_goals=2, d_com=2.0, **fields)
    env = DataGatheringEnv(sc, render_mode="rgb_array")
    hand_reset(env)
    return env


def hand_reset(env: DataGatheringEnv) -> None:
    env.reset(
        seed=0,
        options={"roles": ["worker", "collector"], "positions": [(1, 12), (5, 8)],
                 "requests": [(2, 6), (4, 10)]},
    )  # fmt: skip


def test_map_draws_cells_requests_agents_and_oc(tmp_path):
    env = hand_env(tmp_path)
    s = frame_scale(7, 16)
    plain = rgb_frame(env.world, panels=False)
    assert s == 20 and plain.shape == (7 * s, 16 * s, 3) and plain.dtype == np.uint8
    assert pixel(plain, (0, 0), s) == COLORS["obstacle"]
    assert pixel(plain, (1, 5), s) == COLORS["free"]
    assert pixel(plain, (3, 1), s) == COLORS["oc"]
    assert pixel(plain, (2, 6), s) == COLORS["request"]
    assert pixel(plain, (1, 12), s) == COLORS["worker"]
    assert pixel(plain, (5, 8), s) == COLORS["collector"]
    assert pixel(plain, (2, 2), s) == COLORS["oc_link"]  # within d_com of the OC
    frame = env.render()
    top = map_top(frame, plain)  # the same map, below the heads-up line
    assert top > 0 and frame.shape[0] > top + plain.shape[0]  # a legend below it
    assert frame.shape[1] == max(16 * s, 320)
    assert colors(frame) <= PALETTE  # text and shapes without antialiasing


def test_frame_size_of_paper_a_is_readable_and_constant():
    env = DataGatheringEnv("paper-a", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert frame_scale(220, 300) == 3
    plain = rgb_frame(env.world, panels=False)
    assert plain.shape == (660, 900, 3)
    assert first.shape[1] == 900 and 660 + 30 < first.shape[0] < 660 + 100
    rng = np.random.default_rng(0)
    for _ in range(60):
        masks = {a: env.world.action_masks()[i] for i, a in enumerate(env.agents)}
        env.step({a: int(rng.choice(np.flatnonzero(m))) for a, m in masks.items()})
    assert env.render().shape == first.shape
    sampled = colors(first[::3, ::3])
    assert {COLORS["free"], COLORS["obstacle"], COLORS["text"], COLORS["panel"]} <= sampled
    small = DataGatheringEnv("paper-a", render_mode="rgb_array", render_scale=1)
    small.reset(seed=0)
    assert small.render().shape[1] == 320  # the panels keep a minimum width
    assert rgb_frame(small.world, 1, panels=False).shape == (220, 300, 3)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True, "3"])
def test_render_scale_must_be_a_positive_integer(bad):
    with pytest.raises(ValueError, match="render_scale"):
        DataGatheringEnv("tiny", render_mode="rgb_array", render_scale=bad)


def test_hud_numbers_match_the_episode():
    env = DataGatheringEnv("tiny", render_mode="rgb_array")
    seen = []

    def check(e: DataGatheringEnv) -> None:
        items = hud_items(hud(e.world))
        seen.append(items)
        m = e.world.metrics()
        t, t_mission = (float(v) for v in re.fullmatch(r"t (\S+) s / (\S+) s", items[0]).groups())
        assert t == pytest.approx(m["t"], abs=0.051) and t_mission == e.scenario.t_mission
        assert items[1] == f"deliveries {m['deliveries']}"
        period = e.world.t_refresh()
        if period is None:  # no agent has two upload sessions yet
            assert items[2] == "T_refresh -" and m["t_refresh"] == 0.0
        else:
            got = float(re.fullmatch(r"T_refresh (\S+) s", items[2])[1])
            assert got == pytest.approx(period, abs=0.051)
            assert got == pytest.approx(m["t_refresh"], abs=0.051)
        mean = m["mean_tau"]
        if m["deliveries"] == 0:  # the infos' mean is 0.0 until the first delivery
            assert items[3] == "mean tau -"
        else:
            assert float(re.fullmatch(r"mean tau (\S+) s", items[3])[1]) == pytest.approx(
                mean, abs=0.051
            )
        held, sending = (
            int(v) for v in re.fullmatch(r"held (\d+) \((\d+) sending\)", items[4]).groups()
        )
        assert held == m["held_total"] and sending == m["in_flight"]
        assert items[5] == f"open requests {m['open_requests']} / {e.scenario.n_goals}"

    summary = run_episode(env, make_policy("greedy"), seed=1, on_step=check)
    assert summary["deliveries"] > 0 and seen[-1][1] == f"deliveries {summary['deliveries']}"
    assert float(seen[-1][3].split()[2]) == pytest.approx(summary["mean_tau"], abs=0.051)
    assert float(seen[-1][2].split()[1]) == pytest.approx(summary["t_refresh"], abs=0.051)
    assert seen[0][2] == "T_refresh -" and seen[0][3] == "mean tau -"
    frame = env.render()  # the drawn line changed with the numbers
    top = map_top(frame, rgb_frame(env.world, panels=False))
    env.reset(seed=1)
    assert not np.array_equal(env.render()[:top], frame[:top])


def test_overlay_is_off_by_default_and_changes_pixels_when_on(tmp_path):
    env = hand_env(tmp_path)
    plain = env.render()
    seg = np.full((7, 16), -1, dtype=np.int64)
    seg[1:6, 1:8], seg[1:6, 8:15] = 0, 1
    ov = Overlay(segments=seg, paths=(np.array([[3, 1], [3, 2], [4, 3], [5, 4]]),),
                 meetings=np.array([[5, 4]]))  # fmt: skip
    env.set_overlay(ov)
    tinted = env.render()
    assert tinted.shape[1] == plain.shape[1] and tinted.shape[0] >= plain.shape[0]
    s = frame_scale(7, 16)
    top_p = map_top(plain, rgb_frame(env.world, panels=False))
    on_map = rgb_frame(env.world, overlay=ov, panels=False)
    top_t = map_top(tinted, on_map)
    assert pixel(on_map, (1, 5), s) != COLORS["free"]  # segment 0 tinted
    assert pixel(on_map, (1, 5), s) != pixel(on_map, (1, 10), s)  # adjacent: different tints
    assert COLORS["path"] in colors(on_map) and COLORS["path"] not in colors(plain)
    assert not np.array_equal(plain[top_p:], tinted[top_t:])  # the legend names the layers
    assert colors(tinted) <= PALETTE
    hand_reset(env)
    assert np.array_equal(env.render(), tinted)  # kept across resets
    env.set_overlay(None)
    assert np.array_equal(env.render(), plain)


def test_overlay_from_a_plan_and_bad_overlays(tmp_path):
    env = hand_env(tmp_path)
    labels = np.full((7, 16), -1, dtype=np.int64)
    labels[1:6, 1:15] = 0
    plan = SimpleNamespace(
        labels=labels,
        collector_paths=[np.array([[3, 1], [3, 2], [3, 3]])],
        delivery=np.array([0]),
        delivery_cell=np.array([[3, 3]]),
    )
    ov = overlay_from_plan(plan)
    assert ov.layers == ("segments", "paths", "meetings")
    assert overlay_from_plan(plan, layers=["paths"]).layers == ("paths",)
    env.set_overlay(ov)
    with pytest.raises(ValueError, match="overlay layers"):
        overlay_from_plan(plan, layers=["roads"])
    with pytest.raises(ValueError, match="overlay segments: shape"):
        env.set_overlay(Overlay(segments=np.zeros((3, 3), dtype=np.int64)))
    with pytest.raises(ValueError, match=r"overlay paths\[0\]: cell \(9, 1\) is off"):
        env.set_overlay(Overlay(paths=(np.array([[9, 1]]),)))
    with pytest.raises(ValueError, match="overlay meetings"):
        Overlay(meetings=np.array([1.5, 2.0]))
    with pytest.raises(TypeError, match=r"expected a gatherzoo\.mission\.render\.Overlay"):
        env.set_overlay(plan)


def test_links_are_drawn_while_a_transmission_runs(tmp_path):
    sc = ascii_scenario(tmp_path, OPEN, (3, 1), n_agents=2, n_goals=1, d_com=3.0, t_gather=1.0,
                        t_tx=3.0)  # fmt: skip
    env = DataGatheringEnv(sc, render_mode="rgb_array")
    env.reset(
        seed=0,
        options={"roles": ["worker", "collector"], "positions": [(3, 10), (3, 12)],
                 "requests": [(3, 10)]},
    )  # fmt: skip
    s = frame_scale(7, 16)
    assert COLORS["link"] not in colors(rgb_frame(env.world, panels=False))
    env.step(actions(env))  # gathered; sending to the collector two cells east
    assert env.world.tx_slot[0] >= 0 and env.world.tx_to[0] == 1
    img = rgb_frame(env.world, panels=False)
    y = 3 * s + s // 2
    between = img[y, 10 * s + s // 2 + 9 : 12 * s + s // 2 - 9]  # outside both discs
    assert len(between) > 0 and all(tuple(p) == COLORS["link"] for p in between)
    env.step(actions(env, agent_1=Action.E))
    env.step(actions(env, agent_1=Action.E))  # 4 cells apart: the link breaks
    assert env.world.tx_slot[0] == -1
    apart = rgb_frame(env.world, panels=False)
    assert COLORS["link"] not in colors(apart) and COLORS["text"] not in colors(apart)


def test_a_link_within_one_cell_is_a_circle_and_shared_cells_are_counted(tmp_path):
    sc = ascii_scenario(tmp_path, OPEN, (3, 1), n_agents=3, n_goals=1, d_com=3.0, t_gather=1.0,
                        t_tx=3.0)  # fmt: skip
    env = DataGatheringEnv(sc, render_mode="rgb_array")
    env.reset(
        seed=0,
        options={"roles": ["worker", "worker", "collector"],
                 "positions": [(3, 10), (3, 10), (3, 10)], "requests": [(3, 10)]},
    )  # fmt: skip
    s = frame_scale(7, 16)
    before = rgb_frame(env.world, panels=False)
    assert COLORS["link"] not in colors(before)
    x0, y0 = 10 * s + s // 2, 3 * s + s // 2
    badge = before[y0 - 2 * s : y0, x0 : x0 + 2 * s]  # up and right of the disc
    assert COLORS["text"] in colors(badge)  # "3"
    env.step(actions(env))  # gathered on the collector's cell; sending to it
    assert env.world.tx_to[0] == 2 or env.world.tx_to[1] == 2
    assert COLORS["link"] in colors(rgb_frame(env.world, panels=False))


def test_ansi_text():
    env = DataGatheringEnv("tiny", render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    lines = text.splitlines()
    assert lines[0].startswith("t=0.0s step=0 deliveries=0 t_refresh=- mean_tau=-")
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
