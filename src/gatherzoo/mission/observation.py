"""Observations, the global state and their spaces (the env's "Observations" section).

Each agent's ``"observation"`` is one flat, bounded float32 vector, the same for workers and
collectors (the role is a feature) so that one shared policy can serve both:

* an egocentric window of radius ``r`` (:attr:`Scenario.window_radius`, default
  ``ceil(d_com)``), ``len(CHANNELS)`` planes of ``(2r+1) x (2r+1)`` cells, channel-major,
  row-major inside a plane; the agent sits at the centre; and
* the vector features of :data:`BASE_FEATURES`, then ``K`` (``k_requests``) nearest open
  requests of :data:`REQUEST_FEATURES` each, then :data:`COLLECTOR_FEATURES` of the nearest
  other enabled collector.

"Nearest" is the Euclidean distance between cell centres (a geodesic one would need an FMM
field per agent and step); ties go to the lowest request slot / agent index. Relative
positions are divided by ``max(rows, cols)``, ages by ``t_mission`` (an age never exceeds the
elapsed time), counts of packages by ``M`` (no agent holds more than the M undelivered
packages), so every entry lies in ``[-1, 1]`` without clipping. Absent entries (fewer than K
open requests, no collector) are all zero with ``present = 0``. Only enabled agents appear in
the worker and collector planes (a disabled robot reports no position).
:class:`ObservationSpec` names every slice, for CNN encoders and for tests.

The global ``state()`` (for centralised critics) is a flat vector in ``[0, 1]``:
:data:`STATE_AGENT_FEATURES` for every agent, :data:`STATE_REQUEST_FEATURES` for every request
slot, then the elapsed fraction of the mission.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from gymnasium import spaces

from gatherzoo.grid.arrays import BoolArray, Float32Array, FloatArray, Int8Array, IntArray
from gatherzoo.mission.layout import Layout
from gatherzoo.mission.world import OC, RequestState, World

__all__ = [
    "BASE_FEATURES",
    "CHANNELS",
    "COLLECTOR_FEATURES",
    "REQUEST_FEATURES",
    "STATE_AGENT_FEATURES",
    "STATE_REQUEST_FEATURES",
    "ObservationSpec",
    "build_observations",
    "build_state",
]

CHANNELS = ("blocked", "requests", "workers", "collectors", "oc")
"""Window planes: obstacle, off-map or off-mission cell; open request; another enabled worker;
another enabled collector; the OC."""

BASE_FEATURES = (
    "role",  # 0 worker, 1 collector
    "disabled",
    "in_transit",  # a move in progress: only "stay" is allowed
    "held",  # packages held / M
    "gather_progress",  # resting steps on the claimed request / steps needed
    "tx_progress",  # contact steps of the package in flight / steps needed
    "tx_to_oc",
    "tx_to_collector",
    "oc_link",  # the OC is within d_com with line of sight
    "collector_link",  # (workers) some enabled collector is linked
    "time_left",  # 1 - t / t_mission
    "row",  # row / (rows - 1)
    "col",  # col / (cols - 1)
    "oc_dir_row",  # unit step of steepest descent on the FMM field of the OC
    "oc_dir_col",
    "oc_time",  # FMM distance to the OC / its maximum over the mission space
)
REQUEST_FEATURES = ("present", "d_row", "d_col", "age", "claimed")
COLLECTOR_FEATURES = ("present", "d_row", "d_col")
_SIGNED = {"oc_dir_row", "oc_dir_col", "d_row", "d_col"}

STATE_AGENT_FEATURES = (
    "row",
    "col",
    "role",
    "enabled",
    "in_transit",
    "held",
    "gather_progress",
    "tx_progress",
    "tx_target",  # 0 none, 0.5 a collector, 1 the OC
)
STATE_REQUEST_FEATURES = ("row", "col", "taken", "age", "claimed")


@dataclass(frozen=True)
class ObservationSpec:
    """Sizes and names of the flat observation vector."""

    radius: int
    k_requests: int

    @property
    def width(self) -> int:
        return 2 * self.radius + 1

    @property
    def window_size(self) -> int:
        return len(CHANNELS) * self.width * self.width

    @property
    def feature_names(self) -> tuple[str, ...]:
        names = list(BASE_FEATURES)
        for k in range(self.k_requests):
            names += [f"request{k}_{f}" for f in REQUEST_FEATURES]
        names += [f"collector_{f}" for f in COLLECTOR_FEATURES]
        return tuple(names)

    @property
    def size(self) -> int:
        return self.window_size + len(self.feature_names)

    def index(self, feature: str) -> int:
        """Position of a named vector feature in the flat observation."""
        return self.window_size + self.feature_names.index(feature)

    def window(self, obs: np.ndarray) -> np.ndarray:
        """The ``(channels, 2r+1, 2r+1)`` window of one observation (a view)."""
        return obs[..., : self.window_size].reshape(
            (*obs.shape[:-1], len(CHANNELS), self.width, self.width)
        )

    def features(self, obs: np.ndarray) -> np.ndarray:
        return obs[..., self.window_size :]

    def box(self) -> spaces.Box:
        low = np.zeros(self.size, dtype=np.float32)
        for j, name in enumerate(self.feature_names):
            if name.split("_", 1)[-1] in _SIGNED or name in _SIGNED:
                low[self.window_size + j] = -1.0
        return spaces.Box(low=low, high=np.ones(self.size, dtype=np.float32), dtype=np.float32)


def observation_space(spec: ObservationSpec) -> spaces.Dict:
    """PettingZoo's masked-observation convention: ``observation`` plus ``action_mask``."""
    return spaces.Dict(
        {
            "observation": spec.box(),
            "action_mask": spaces.Box(0, 1, shape=(9,), dtype=np.int8),
        }
    )


def state_space(n_agents: int, n_goals: int) -> spaces.Box:
    size = n_agents * len(STATE_AGENT_FEATURES) + n_goals * len(STATE_REQUEST_FEATURES) + 1
    return spaces.Box(0.0, 1.0, shape=(size,), dtype=np.float32)


@numba.njit(cache=True)
def _observe(
    out: Float32Array,
    masks: Int8Array,
    radius: int,
    k_req: int,
    pos: IntArray,
    role: Int8Array,
    enabled: BoolArray,
    move_left: FloatArray,
    held: IntArray,
    gather_slot: IntArray,
    gather_count: IntArray,
    tx_slot: IntArray,
    tx_to: IntArray,
    tx_count: IntArray,
    link: BoolArray,
    slot_cell: IntArray,
    slot_state: Int8Array,
    slot_claim: IntArray,
    slot_t: FloatArray,
    planes: Float32Array,
    oc_link: BoolArray,
    oc_dir: Float32Array,
    oc_time: FloatArray,
    move_mask: BoolArray,
    inv_m: float,
    g_need: int,
    tx_need: int,
    t: float,
    t_mission: float,
    oc_tmax: float,
) -> None:
    n = pos.shape[0]
    m = slot_state.shape[0]
    rows = planes.shape[1] - 2 * radius
    cols = planes.shape[2] - 2 * radius
    w = 2 * radius + 1
    ww = w * w
    scale = max(rows, cols)
    f0 = 5 * ww
    best_d = np.empty(max(k_req, 1), dtype=np.int64)
    best_s = np.empty(max(k_req, 1), dtype=np.int64)
    for i in range(n):
        o = out[i]
        r0 = pos[i, 0]
        c0 = pos[i, 1]
        resting = enabled[i] and move_left[i] <= 0.0
        masks[i, 0] = 1
        for a in range(1, 9):
            masks[i, a] = 1 if (resting and move_mask[r0, c0, a]) else 0
        for y in range(w):  # static planes: contiguous row copies
            for x in range(w):
                o[y * w + x] = planes[0, r0 + y, c0 + x]
            for x in range(w):
                o[4 * ww + y * w + x] = planes[1, r0 + y, c0 + x]
        o[ww : 4 * ww] = 0.0
        near_c = -1
        near_cd = 1 << 62
        linked_c = 0.0
        for j in range(n):
            if j == i or not enabled[j]:
                continue
            dy = pos[j, 0] - r0
            dx = pos[j, 1] - c0
            if -radius <= dy <= radius and -radius <= dx <= radius:
                o[(2 + role[j]) * ww + (dy + radius) * w + dx + radius] = 1.0
            if role[j] == 1:
                d = dy * dy + dx * dx
                if d < near_cd:
                    near_cd = d
                    near_c = j
                if link[i, j] and enabled[i]:
                    linked_c = 1.0
        nb = 0
        for s in range(m):
            if slot_state[s] != 0:
                continue
            dy = slot_cell[s, 0] - r0
            dx = slot_cell[s, 1] - c0
            if -radius <= dy <= radius and -radius <= dx <= radius:
                o[ww + (dy + radius) * w + dx + radius] = 1.0
            if k_req == 0:
                continue
            d = dy * dy + dx * dx
            if nb < k_req or d < best_d[nb - 1]:
                p = nb if nb < k_req else k_req - 1
                while p > 0 and best_d[p - 1] > d:
                    best_d[p] = best_d[p - 1]
                    best_s[p] = best_s[p - 1]
                    p -= 1
                best_d[p] = d
                best_s[p] = s
                if nb < k_req:
                    nb += 1
        f = o[f0:]
        f[0] = role[i]
        f[1] = 0.0 if enabled[i] else 1.0
        f[2] = 1.0 if move_left[i] > 0.0 else 0.0
        f[3] = held[i] * inv_m
        f[4] = gather_count[i] / g_need if (gather_slot[i] >= 0 and g_need > 0) else 0.0
        f[5] = tx_count[i] / tx_need if (tx_slot[i] >= 0 and tx_need > 0) else 0.0
        f[6] = 1.0 if (tx_slot[i] >= 0 and tx_to[i] == OC) else 0.0
        f[7] = 1.0 if (tx_slot[i] >= 0 and tx_to[i] >= 0) else 0.0
        f[8] = 1.0 if (enabled[i] and oc_link[r0, c0]) else 0.0
        f[9] = linked_c if role[i] == 0 else 0.0
        f[10] = max(0.0, 1.0 - t / t_mission)
        f[11] = r0 / max(rows - 1.0, 1.0)
        f[12] = c0 / max(cols - 1.0, 1.0)
        f[13] = oc_dir[r0, c0, 0]
        f[14] = oc_dir[r0, c0, 1]
        f[15] = oc_time[r0, c0] / oc_tmax if oc_tmax > 0 else 0.0
        b = 16
        for k in range(k_req):
            if k < nb:
                s = best_s[k]
                f[b] = 1.0
                f[b + 1] = (slot_cell[s, 0] - r0) / scale
                f[b + 2] = (slot_cell[s, 1] - c0) / scale
                f[b + 3] = min(1.0, (t - slot_t[s]) / t_mission)
                f[b + 4] = 1.0 if slot_claim[s] >= 0 else 0.0
            else:
                f[b : b + 5] = 0.0
            b += 5
        if near_c >= 0:
            f[b] = 1.0
            f[b + 1] = (pos[near_c, 0] - r0) / scale
            f[b + 2] = (pos[near_c, 1] - c0) / scale
        else:
            f[b : b + 3] = 0.0


def build_observations(world: World, spec: ObservationSpec) -> tuple[Float32Array, Int8Array]:
    """``(obs, masks)``: ``(N, spec.size)`` float32 observations and ``(N, 9)`` int8 action
    masks of every agent (fresh arrays)."""
    lay: Layout = world.layout
    out = np.empty((world.n, spec.size), dtype=np.float32)
    masks = np.empty((world.n, 9), dtype=np.int8)
    _observe(
        out,
        masks,
        spec.radius,
        spec.k_requests,
        world.pos,
        world.role,
        world.enabled,
        world.move_left,
        world.held,
        world.gather_slot,
        world.gather_count,
        world.tx_slot,
        world.tx_to,
        world.tx_count,
        world.link,
        world.slot_cell,
        world.slot_state,
        world.slot_claim,
        world.slot_t,
        lay.planes,
        lay.oc_link,
        lay.oc_dir,
        lay.oc_time,
        lay.move_mask,
        1.0 / world.m,
        world.gather_steps,
        world.tx_steps,
        world.t,
        float(world.scenario.t_mission),
        lay.oc_time_max,
    )
    return out, masks


def build_state(world: World) -> Float32Array:
    """The global state vector (see the module docstring)."""
    lay = world.layout
    sc = world.scenario
    rows1, cols1 = max(lay.rows - 1, 1), max(lay.cols - 1, 1)
    sending = world.tx_slot >= 0
    tx_target = np.where(sending & (world.tx_to == OC), 1.0, np.where(sending, 0.5, 0.0))
    g = world.gather_count / max(world.gather_steps, 1)
    tx = world.tx_count / max(world.tx_steps, 1)
    agents = np.stack(
        [
            world.pos[:, 0] / rows1,
            world.pos[:, 1] / cols1,
            world.role.astype(np.float64),
            world.enabled.astype(np.float64),
            (world.move_left > 0).astype(np.float64),
            world.held / world.m,
            np.where(world.gather_slot >= 0, g, 0.0),
            np.where(sending, tx, 0.0),
            tx_target,
        ],
        axis=1,
    )
    taken = world.slot_state == RequestState.HELD
    reqs = np.stack(
        [
            np.where(taken, 0.0, world.slot_cell[:, 0] / rows1),
            np.where(taken, 0.0, world.slot_cell[:, 1] / cols1),
            taken.astype(np.float64),
            np.minimum(1.0, (world.t - world.slot_t) / sc.t_mission),
            (world.slot_claim >= 0).astype(np.float64),
        ],
        axis=1,
    )
    frac = min(1.0, world.t / sc.t_mission)
    return np.concatenate([agents.ravel(), reqs.ravel(), [frac]]).astype(np.float32)
