"""The macro controller's paths: grid searches against a reference, "grid" against "fmm",
determinism, rollout invariants, and saved policies that keep their FMM paths."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from gatherzoo.grid.fmm import MOVES
from gatherzoo.learning.macro import MacroConfig, MacroController, MacroEnv, saved_config
from gatherzoo.learning.macro.landmarks import Landmarks, landmarks_for, lower_bound, rank_walks
from gatherzoo.learning.macro.paths import DIAG, ORTH, PathSearch
from gatherzoo.learning.macro.walks import GridWalks
from gatherzoo.learning.saved import read_settings
from gatherzoo.learning.training import macro_settings
from gatherzoo.mission.layout import _move_mask

ROOT = Path(__file__).resolve().parents[1]
UNSEEN_1R5 = ROOT / "train" / "scenarios" / "unseen-1r5.toml"


def random_macros(obs: dict, rng: np.random.Generator) -> dict[str, int]:
    return {a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()}


def move_graph(move_mask: np.ndarray) -> csr_matrix:
    """The move graph as a sparse matrix with float lengths (1, sqrt 2): the reference."""
    rows, cols, _ = move_mask.shape
    src, dst, w = [], [], []
    for a, (dr, dc) in enumerate(MOVES):
        r, c = np.nonzero(move_mask[:, :, a + 1])
        src.append(r * cols + c)
        dst.append((r + dr) * cols + c + dc)
        w.append(np.full(len(r), math.sqrt(2.0) if a % 2 else 1.0))
    n = rows * cols
    return csr_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), (n, n))


def walls() -> np.ndarray:
    """A 12 x 16 mission with a wall and a door, and a lone block (diagonal corner rules)."""
    m = np.ones((12, 16), dtype=bool)
    m[:, 7] = False
    m[9, 7] = True  # the door
    m[3, 12] = False
    return m


def test_nearest_and_walks_match_a_reference_dijkstra():
    mm = _move_mask(walls())
    cols = mm.shape[1]
    ref = dijkstra(move_graph(mm), directed=True)
    search = PathSearch(mm)
    rng = np.random.default_rng(0)
    free = np.flatnonzero(walls().reshape(-1))
    for _ in range(60):
        src = int(rng.choice(free))
        goals = rng.choice(free, size=6, replace=False)
        need = int(rng.integers(1, 7))
        got = search.nearest(src, goals, need)
        exact = ref[src, goals]
        kth = np.sort(exact)[need - 1]
        for g, length, d in zip(goals, got, exact):
            if d <= kth:  # the need nearest (and any as near) get their exact lengths
                assert length == pytest.approx(d * ORTH, abs=8)
                walk = search.path(int(g))
                assert walk[0] == src and walk[-1] == g
                steps = [
                    (int(b // cols - a // cols), int(b % cols - a % cols))
                    for a, b in itertools.pairwise(walk)
                ]
                acts = [next(k for k, mv in enumerate(MOVES) if tuple(mv) == s) for s in steps]
                assert all(mm[a // cols, a % cols, k + 1] for a, k in zip(walk, acts))
                assert sum(DIAG if k % 2 else ORTH for k in acts) == length
            elif length >= 0:
                assert length == pytest.approx(d * ORTH, abs=8)
        n, walk = search.walk(src, int(goals[0]))
        assert n == pytest.approx(exact[0] * ORTH, abs=8) and walk[-1] == goals[0]


def rooms() -> np.ndarray:
    """A 20 x 24 mission of four rooms joined by one-cell doors, a pillar in one room."""
    m = np.ones((20, 24), dtype=bool)
    m[10, :] = False
    m[:, 12] = False
    m[10, 5] = m[10, 18] = m[4, 12] = m[15, 12] = True  # the doors
    m[3:6, 3:6] = False  # the pillar
    return m


def ranked(search: PathSearch, src: int, goals: np.ndarray, k: int) -> tuple[list, list, list]:
    """(goal indices, lengths, walks) of :func:`rank_walks` from ``src``."""
    w = GridWalks(1, max(k, (len(goals) + 1) // 2))
    while True:
        n, search.epoch, need = rank_walks(
            search.bits, search.cols, search.lm, src, goals, k, search.epoch, search.seen,
            search.done, search.dist, search.f, search.parent, search.where, search.heap,
            search.buf, w._walks, w._walk_cum, w._walk_n, w._lengths, w._order,
        )  # fmt: skip
        if need < 0:
            break
        w._grow(need)
    order = w._order[:n].tolist()
    walks = [w._walks[g, : w._walk_n[g]].tolist() for g in order]
    return order, w._lengths[order].tolist(), walks


def check_walk(mm: np.ndarray, walk: list, src: int, goal: int, length: int) -> None:
    cols = mm.shape[1]
    assert walk[0] == src and walk[-1] == goal
    total = 0
    for a, b in itertools.pairwise(walk):
        step = (b // cols - a // cols, b % cols - a % cols)
        move = next(k for k, mv in enumerate(MOVES) if tuple(mv) == step)
        assert mm[a // cols, a % cols, move + 1]
        total += DIAG if move % 2 else ORTH
    assert total == length


@pytest.mark.parametrize("mission", [walls(), rooms()], ids=["walls", "rooms"])
def test_landmark_bounds_are_consistent_lower_bounds(mission):
    mm = _move_mask(mission)
    ref = dijkstra(move_graph(mm), directed=True)
    search = PathSearch(mm)
    lm = Landmarks(search, 6)
    assert len(set(lm.cells.tolist())) == 6 and mission.reshape(-1)[lm.cells].all()
    for j, cell in enumerate(lm.cells):  # a landmark's column is its exact travel times
        exact = np.where(np.isfinite(ref[cell]), ref[cell] * ORTH, -1)
        assert np.abs(lm.dist[:, j] - exact).max() <= 8
    free = np.flatnonzero(mission.reshape(-1))
    rng = np.random.default_rng(1)
    cols = mm.shape[1]
    tight = 0
    for u, g in rng.choice(free, size=(300, 2)):
        h = lower_bound(lm.dist, cols, int(u), int(g))
        assert 0 <= h <= ref[u, g] * ORTH + 8
        tight += abs(h - ref[u, g] * ORTH) <= 8
        for a, (dr, dc) in enumerate(MOVES):  # consistent: h(u) <= c(u, v) + h(v)
            if mm[u // cols, u % cols, a + 1]:
                v = int(u + dr * cols + dc)
                assert h <= (DIAG if a % 2 else ORTH) + lower_bound(lm.dist, cols, v, int(g))
    assert tight > 100  # the bounds are often exact on these maps


@pytest.mark.parametrize("mission", [walls(), rooms()], ids=["walls", "rooms"])
def test_ranked_goals_match_a_reference_dijkstra(mission):
    """The K nearest of up to 2K goals, ties in the given order, with their exact lengths and
    shortest walks: what a Dijkstra from the source that settles every goal gives."""
    mm = _move_mask(mission)
    ref = dijkstra(move_graph(mm), directed=True)
    search = PathSearch(mm)
    search.lm = landmarks_for(search).dist
    free = np.flatnonzero(mission.reshape(-1))
    rng = np.random.default_rng(2)
    for _ in range(80):
        src = int(rng.choice(free))
        goals = rng.choice(free, size=int(rng.integers(1, 9)), replace=False).astype(np.int64)
        k = int(rng.integers(1, 5))
        order, lengths, walks = ranked(search, src, goals, k)
        exact = ref[src, goals].round(6)
        assert order == np.argsort(exact, kind="stable")[:k].tolist()
        for g, length, walk in zip(order, lengths, walks):
            assert length == pytest.approx(exact[g] * ORTH, abs=8)
            check_walk(mm, walk, src, int(goals[g]), length)


def test_ranked_ties_keep_the_given_order_and_unreachable_goals_are_left_out():
    open_ = np.ones((9, 9), dtype=bool)
    search = PathSearch(_move_mask(open_))
    search.lm = Landmarks(search, 4).dist
    centre = 4 * 9 + 4
    goals = np.array([0, 4 * 9 + 7, 1 * 9 + 4, 8 * 9 + 8, 4 * 9 + 1], dtype=np.int64)
    order, lengths, _ = ranked(search, centre, goals, 2)  # three at 3 cells: the first two
    assert order == [1, 2] and lengths == [3 * ORTH, 3 * ORTH]
    split = np.ones((6, 9), dtype=bool)
    split[:, 4] = False  # two components: landmark 0's side and the other
    search = PathSearch(_move_mask(split))
    search.lm = Landmarks(search, 3).dist
    left, right = 2 * 9 + 1, 2 * 9 + 7
    goals = np.array([right, 3 * 9 + 2, 2 * 9 + 6], dtype=np.int64)
    order, lengths, _ = ranked(search, left, goals, 3)
    assert order == [1] and lengths == [DIAG]
    order, lengths, _ = ranked(search, right, goals, 3)
    assert order == [0, 2] and lengths == [0, ORTH]


def test_landmark_tables_are_shared_by_equal_graphs():
    a = PathSearch(_move_mask(rooms()))
    b = PathSearch(_move_mask(rooms()))
    assert landmarks_for(a) is landmarks_for(b)
    assert landmarks_for(PathSearch(_move_mask(walls()))) is not landmarks_for(a)


def test_a_tie_is_settled_with_the_nearest():
    search = PathSearch(_move_mask(np.ones((9, 9), dtype=bool)))
    centre = 4 * 9 + 4
    goals = np.array([4 * 9 + 7, 1 * 9 + 4, 0, 8 * 9 + 8])  # 3, 3 away; 4 sqrt 2 twice
    assert search.nearest(centre, goals, 1).tolist() == [3 * ORTH, 3 * ORTH, -1, -1]


def test_new_configs_use_grid_paths_and_saved_policies_keep_fmm():
    assert MacroConfig().paths == "grid"
    assert macro_settings(4, 2.0)["paths"] == "grid"
    assert saved_config({"k": 4, "wait_s": 2.0}).paths == "fmm"
    assert saved_config({"k": 4, "paths": "grid"}).paths == "grid"
    zips = sorted((ROOT / "policies").glob("*.zip"))
    macro = [read_settings(p) for p in zips if read_settings(p).action_mode == "macro"]
    # A policy saved before the grid paths records none and runs on FMM paths, as trained;
    # one trained on grid paths records them.
    assert all(s.macro_config().paths == s.macro.get("paths", "fmm") for s in macro)
    assert {s.macro_config().paths for s in macro} == {"fmm", "grid"}
    for card in sorted((ROOT / "policies").glob("*/gatherzoo.json")):
        assert saved_config(json.loads(card.read_text())["macro"]).paths == "fmm"
    with pytest.raises(ValueError, match=r"MacroConfig paths 'astar': expected one of"):
        MacroConfig(paths="astar")  # type: ignore[arg-type]


def digest(env: MacroEnv, steps: int) -> str:
    """A hash of the observations, masks and rewards of a random-macro rollout (seed 3)."""
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    h = hashlib.sha256()
    for n in range(steps):
        if not env.agents:
            obs, _ = env.reset(seed=n)
        for a in env.possible_agents:
            h.update(obs[a]["observation"].tobytes())
            h.update(obs[a]["action_mask"].tobytes())
        m = {a: obs[a]["action_mask"] for a in env.agents}
        acts = {a: int(np.argmax(rng.random(len(v)) * v)) for a, v in m.items()}
        obs, rew, _, _, _ = env.step(acts)
        h.update(repr(sorted(rew.items())).encode())
    return h.hexdigest()[:16]


def test_fmm_paths_give_the_episodes_of_the_fmm_only_controller():
    """The digest of this rollout under the controller that had FMM paths only (numpy and
    Python loops, before the kernels): saved policies' figures depend on it."""
    assert digest(MacroEnv("tiny", MacroConfig(paths="fmm")), 400) == "d0e46908cc0e85a5"


@pytest.mark.parametrize("scenario", ["tiny", "small-rooms"])
def test_grid_same_seed_same_episode(scenario):
    runs = [digest(MacroEnv(scenario, MacroConfig(paths="grid"), t_mission=80.0), 150)]
    runs.append(digest(MacroEnv(scenario, MacroConfig(paths="grid"), t_mission=80.0), 150))
    assert runs[0] == runs[1]
    assert runs[0] != digest(MacroEnv(scenario, MacroConfig(paths="fmm"), t_mission=80.0), 150)


def scenarios() -> list[object]:
    cases: list[object] = ["tiny", "small-rooms", "small-halls"]
    cases.append(
        pytest.param(
            str(UNSEEN_1R5),
            marks=pytest.mark.skipif(
                not (ROOT.parent / "shared" / "maps" / "1r5.yaml").is_file(),
                reason="../shared/maps is absent",
            ),
        )
    )
    return cases


@pytest.mark.parametrize("scenario", scenarios())
def test_grid_rollouts_keep_masks_legal_and_lose_no_package(scenario):
    for seed in (0, 1):
        env = MacroEnv(scenario, MacroConfig(paths="grid"), t_mission=150.0)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        while env.agents:
            obs, _, _, _, _ = env.step(random_macros(obs, rng))  # refuses a masked macro
            env.world.check_invariants()
            ctl = env.controller
            for i in np.flatnonzero(ctl.kind >= 4):  # a target walk leads to its target's cell
                if ctl.slot[i] >= 0 and ctl._walks.target[i] >= 0:
                    r, c = env.world.slot_cell[ctl.slot[i]]
                    assert ctl._walks.target[i] == r * env.layout.cols + c
        summary = env.episode_summary()
        assert summary["masked_actions_total"] == 0  # every primitive action was allowed
        assert summary["deliveries"] > 0
        assert env.controller.fields_computed == 0  # no FMM field on grid paths


COPIED = ("kind", "slot", "rid", "mate", "start", "oc_t", "oc_pos", "oc_held", "dir_t")
COPIED += ("dir_pos", "dir_held", "links")


def test_grid_ranks_like_fmm_but_where_their_travel_times_order_candidates_apart():
    """Decision by decision on one seeded ``fmm`` rollout of small-rooms (random legal macros
    from a fixed RNG), a ``grid`` controller is given the same macro state and news and decides
    on the same world. Masks and every feature but the candidates' times are equal. The
    candidate lists differ only where the two travel times order the 2K Euclidean-nearest
    apart: FMM's times approximate straight lines through free space, the grid's are walks
    of orthogonal and diagonal moves (up to 8% longer in directions between the two), while
    FMM's first-order field overestimates through one-cell doors and goes around corners a
    diagonal move may cut (a walk up to 25% shorter; this rollout: 0.80 to 1.07 times the
    FMM time, 168 of 197 decisions alike). Each list is checked against its own measure
    (FMM fields; a reference Dijkstra for the walks), so a difference is either ``order``
    (the measures disagree on a pair) or ``tie`` (equal times, broken by Euclidean order)."""
    env = MacroEnv("small-rooms", MacroConfig(paths="fmm"), t_mission=200.0)
    obs, _ = env.reset(seed=4)
    grid = MacroController(MacroConfig(paths="grid"))
    grid.reset(env.inner)
    ref = move_graph(env.layout.move_mask)
    cols, k = env.layout.cols, env.config.k
    rng = np.random.default_rng(0)
    kinds: Counter[str] = Counter()
    ratios = []
    while env.agents:
        fmm = env.controller
        for name in COPIED:
            getattr(grid, name)[...] = getattr(fmm, name)
        dec = fmm.deciding()
        g_obs, g_masks = grid.observe()
        f_obs = np.stack([obs[a]["observation"] for a in env.possible_agents])
        f_masks = np.stack([obs[a]["action_mask"] for a in env.possible_agents])
        assert (g_masks == f_masks).all()
        assert (g_obs[:, :10] == f_obs[:, :10]).all()
        assert (g_obs[:, 10 + 6 * k :] == f_obs[:, 10 + 6 * k :]).all()
        for i in np.flatnonzero(dec):
            fc, gc = fmm.cand[i], grid.cand[i]
            items, cells = fmm._items(int(i))
            pos = env.world.pos[i]
            pre = np.argsort(((cells - pos) ** 2).sum(axis=1), kind="stable")[: 2 * k]
            p = (int(pos[0]), int(pos[1]))
            t_fmm = np.array([fmm.field((int(r), int(c)))[0][p] for r, c in cells[pre]])
            walk = dijkstra(ref, indices=p[0] * cols + p[1])[cells[pre, 0] * cols + cells[pre, 1]]
            walk = walk.round(6)  # a sum of 1s and sqrt 2s: equal walks tie exactly
            n = min(k, len(pre))
            assert fc[:n].tolist() == items[pre[np.argsort(t_fmm, kind="stable")[:n]]].tolist()
            assert gc[:n].tolist() == items[pre[np.argsort(walk, kind="stable")[:n]]].tolist()
            times = g_obs[i, 10 + 3 : 10 + 6 * n : 6]
            assert times == pytest.approx(
                np.minimum(np.sort(walk)[:n] / (2 * env.layout.oc_time_max), 1.0), abs=1e-5
            )
            ratios += [w / f for w, f in zip(walk, t_fmm) if f > 0]
            if fc.tolist() == gc.tolist():
                kinds["same"] += 1
            elif len(set(walk)) < len(walk) or len(set(t_fmm)) < len(t_fmm):
                kinds["tie"] += 1
            else:
                kinds["order"] += 1
        obs, _, _, _, _ = env.step(random_macros(obs, rng))
    print(kinds, min(ratios), max(ratios))
    assert set(kinds) <= {"same", "order", "tie"}
    assert kinds["same"] >= 0.8 * sum(kinds.values())
    assert kinds["order"] > 0  # the measures do disagree somewhere on a map with rooms
    assert min(ratios) > 0.75 and max(ratios) < 1.1  # walk / FMM time (docstring)


@pytest.mark.parametrize("scenario", ["small-rooms", "small-halls"])
def test_grid_ranks_as_a_bounded_dijkstra_decision_by_decision(scenario):
    """On a seeded random-macro rollout, every deciding agent's candidates and their times are
    those of one bounded Dijkstra from its cell over the same 2K Euclidean-nearest goals (the
    ranking without landmarks), and each candidate's walk is a shortest one: no difference."""
    env = MacroEnv(scenario, MacroConfig(paths="grid"), t_mission=200.0)
    obs, _ = env.reset(seed=5)
    ctl = env.controller
    plain = PathSearch(env.layout.move_mask)  # no landmarks
    cols, k = env.layout.cols, env.config.k
    rng = np.random.default_rng(5)
    decisions = 0
    while env.agents:
        for i in np.flatnonzero(ctl.deciding()):
            items, cells = ctl._items(int(i))
            pos = env.world.pos[i]
            pre = np.argsort(((cells - pos) ** 2).sum(axis=1), kind="stable")[: 2 * k]
            goals = cells[pre, 0] * cols + cells[pre, 1]
            src = int(pos[0]) * cols + int(pos[1])
            lengths = plain.nearest(src, goals, min(k, len(goals)))
            best = np.argsort(np.where(lengths < 0, np.inf, lengths), kind="stable")[:k]
            best = best[lengths[best] >= 0]
            n = len(best)
            assert ctl.cand[i, :n].tolist() == items[pre[best]].tolist()
            assert (ctl.cand[i, n:] == -1).all()
            assert (ctl._walks.time[i, :n] * ORTH).round().tolist() == lengths[best].tolist()
            for kk in range(n):
                walk = ctl._walks.cand_cells[i, kk, : ctl._walks.cand_length[i, kk]].tolist()
                check_walk(env.layout.move_mask, walk, src, int(goals[best[kk]]),
                           int(lengths[best[kk]]))  # fmt: skip
            decisions += 1
        obs, _, _, _, _ = env.step(random_macros(obs, rng))
    assert decisions > 100
