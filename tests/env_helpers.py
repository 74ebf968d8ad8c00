"""Shared helpers of the environment tests: hand-placed maps, rollouts, a reference observer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gatherzoo.grid.links import line_of_sight
from gatherzoo.grid.maps import from_ascii, save_map
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.observation import (
    BASE_FEATURES,
    CHANNELS,
    COLLECTOR_FEATURES,
    REQUEST_FEATURES,
)
from gatherzoo.mission.world import OC, Role
from gatherzoo.policies.base import Policy
from gatherzoo.scenario.config import Scenario

SHARED_MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"

#: A 9 x 14 hand map: two rooms joined by a door in column 6 at row 4, one pillar.
TWO_ROOMS = """
##############
#.....#......#
#.....#......#
#.....#......#
#............#
#.....#...#..#
#.....#......#
#.....#......#
##############
"""

#: An open 7 x 16 corridor map (no inner walls).
OPEN = """
################
#..............#
#..............#
#..............#
#..............#
#..............#
################
"""


def ascii_scenario(tmp_path: Path, text: str, oc: tuple[int, int], **fields: Any) -> Scenario:
    """A scenario on an ASCII map written to ``tmp_path``; simple defaults for hand tests:
    speed 1 cell/s (dt = 1 s), t_gather 2 s, t_tx 1 s, d_com 5, 2 agents, 1 request."""
    path = tmp_path / f"hand_{abs(hash(text)) % 10**8}.txt"
    save_map(from_ascii(text), path)
    base: dict[str, Any] = {
        "n_agents": 2,
        "n_goals": 1,
        "d_com": 5.0,
        "speed": 1.0,
        "t_gather": 2.0,
        "t_tx": 1.0,
        "t_mission": 100.0,
        "k_requests": 2,
    }
    base.update(fields)
    return Scenario(map=str(path), oc=oc, name="hand", **base)


def actions(env: DataGatheringEnv, **moves: int) -> dict[str, int]:
    """Stay for every live agent except those named (``agent_0=3``)."""
    out = dict.fromkeys(env.agents, 0)
    for a, v in moves.items():
        out[a] = v
    return out


def masked_random(obs: dict, rng: np.random.Generator, p_stay: float = 0.0) -> dict[str, int]:
    """Uniform among allowed actions; with probability ``p_stay`` an agent stays instead."""
    out = {}
    for a, o in obs.items():
        allowed = np.flatnonzero(o["action_mask"])
        out[a] = 0 if rng.random() < p_stay else int(rng.choice(allowed))
    return out


def reference_observation(env: DataGatheringEnv, i: int) -> np.ndarray:
    """Agent ``i``'s observation rebuilt from the world state with plain Python loops."""
    w = env.world
    lay = env.layout
    spec = env.obs_spec
    r = spec.radius
    width = spec.width
    rows, cols = lay.rows, lay.cols
    win = np.zeros((len(CHANNELS), width, width), dtype=np.float32)
    pr, pc = (int(x) for x in w.pos[i])
    for y in range(width):
        for x in range(width):
            rr, cc = pr + y - r, pc + x - r
            inside = 0 <= rr < rows and 0 <= cc < cols
            win[0, y, x] = 0.0 if (inside and lay.mission[rr, cc]) else 1.0
            win[4, y, x] = 1.0 if (rr, cc) == tuple(lay.oc) else 0.0
    opened = [s for s in range(w.m) if w.slot_state[s] == 0]
    for s in opened:
        dy, dx = int(w.slot_cell[s, 0]) - pr, int(w.slot_cell[s, 1]) - pc
        if abs(dy) <= r and abs(dx) <= r:
            win[1, dy + r, dx + r] = 1.0
    for j in range(w.n):
        if j == i or not w.enabled[j]:
            continue
        dy, dx = int(w.pos[j, 0]) - pr, int(w.pos[j, 1]) - pc
        if abs(dy) <= r and abs(dx) <= r:
            win[2 + int(w.role[j]), dy + r, dx + r] = 1.0
    scale = max(rows, cols)
    sc = env.scenario
    feats: dict[str, float] = dict.fromkeys(BASE_FEATURES, 0.0)
    feats["role"] = float(w.role[i])
    feats["disabled"] = 0.0 if w.enabled[i] else 1.0
    feats["in_transit"] = float(w.move_left[i] > 0)
    feats["held"] = w.held[i] / w.m
    if w.gather_slot[i] >= 0 and w.gather_steps:
        feats["gather_progress"] = w.gather_count[i] / w.gather_steps
    if w.tx_slot[i] >= 0:
        feats["tx_progress"] = w.tx_count[i] / w.tx_steps if w.tx_steps else 0.0
        feats["tx_to_oc"] = float(w.tx_to[i] == OC)
        feats["tx_to_collector"] = float(w.tx_to[i] >= 0)
    feats["oc_link"] = float(w.enabled[i] and lay.oc_link[pr, pc])
    if w.role[i] == Role.WORKER and w.enabled[i]:
        feats["collector_link"] = float(
            any(
                w.role[j] == Role.COLLECTOR
                and w.enabled[j]
                and (w.pos[j, 0] - pr) ** 2 + (w.pos[j, 1] - pc) ** 2 <= sc.d_com**2
                and line_of_sight(lay.grid.free, (pr, pc), tuple(w.pos[j]))
                for j in range(w.n)
            )
        )
    feats["time_left"] = max(0.0, 1.0 - w.t / sc.t_mission)
    feats["row"] = pr / max(rows - 1, 1)
    feats["col"] = pc / max(cols - 1, 1)
    feats["oc_dir_row"], feats["oc_dir_col"] = (float(v) for v in lay.oc_dir[pr, pc])
    feats["oc_time"] = lay.oc_time[pr, pc] / lay.oc_time_max
    vec = [feats[k] for k in BASE_FEATURES]
    dist = sorted(
        opened, key=lambda s: ((w.slot_cell[s, 0] - pr) ** 2 + (w.slot_cell[s, 1] - pc) ** 2, s)
    )
    for k in range(spec.k_requests):
        if k < len(dist):
            s = dist[k]
            vec += [
                1.0,
                (w.slot_cell[s, 0] - pr) / scale,
                (w.slot_cell[s, 1] - pc) / scale,
                min(1.0, (w.t - w.slot_t[s]) / sc.t_mission),
                float(w.slot_claim[s] >= 0),
            ]
        else:
            vec += [0.0] * len(REQUEST_FEATURES)
    cols_ = [j for j in range(w.n) if j != i and w.enabled[j] and w.role[j] == Role.COLLECTOR]
    if cols_:
        j = min(cols_, key=lambda j: ((w.pos[j, 0] - pr) ** 2 + (w.pos[j, 1] - pc) ** 2, j))
        vec += [1.0, (w.pos[j, 0] - pr) / scale, (w.pos[j, 1] - pc) / scale]
    else:
        vec += [0.0] * len(COLLECTOR_FEATURES)
    return np.concatenate([win.ravel(), np.asarray(vec, dtype=np.float32)])


def sample_map_cells(env: DataGatheringEnv, k: int, rng: np.random.Generator) -> list:
    cells = env.layout.free_cells
    idx = rng.choice(len(cells), size=k, replace=False)
    return [tuple(int(v) for v in cells[j]) for j in idx]


class ChaosPolicy(Policy):
    """Epsilon-greedy workers (batches of ``batch``) and collectors that chase loaded workers
    and return to the OC, with random deviations: exercises gathering, relays, broken links
    and multi-package holds in invariant tests."""

    name = "chaos"

    def __init__(self, eps: float = 0.25, batch: int = 2) -> None:
        from gatherzoo.policies import GreedyPolicy

        self.eps = eps
        self.greedy = GreedyPolicy(batch=batch, use_collectors=True)
        self.rng = np.random.default_rng(0)
        self.env: DataGatheringEnv | None = None

    def reset_options(self, scenario: Scenario) -> dict[str, Any]:
        return {}

    def reset(self, env: DataGatheringEnv, seed: int | None) -> None:
        self.env = env
        self.greedy.reset(env, seed)
        self.rng = np.random.default_rng(seed)

    def act(self, observations: dict, infos: dict) -> dict[str, int]:
        from gatherzoo.grid.fmm import MOVES

        assert self.env is not None
        env, rng = self.env, self.rng
        base = self.greedy.act(observations, infos)
        snap = env.snapshot()
        loaded = np.flatnonzero((snap.held > 0) & (snap.roles == Role.WORKER) & snap.enabled)
        out = {}
        for a, o in observations.items():
            i = env.possible_agents.index(a)
            allowed = np.flatnonzero(o["action_mask"])
            act = base[a]
            if snap.roles[i] == Role.COLLECTOR:
                pos = snap.positions[i]
                if snap.held[i] > 0 and rng.random() < 0.7:
                    act = int(env.layout.oc_action[tuple(pos)])
                elif len(loaded):
                    goal = snap.positions[
                        loaded[np.argmin(((snap.positions[loaded] - pos) ** 2).sum(1))]
                    ]
                    moves = [m for m in allowed if m > 0]
                    if moves:
                        d = [((pos + MOVES[m - 1] - goal) ** 2).sum() for m in moves]
                        act = int(moves[int(np.argmin(d))])
            if rng.random() < self.eps:
                act = int(rng.choice(allowed))
            out[a] = act if o["action_mask"][act] else 0
        return out
