"""The macro controller's per-step work over all agents at once, as numba kernels.

:class:`gatherzoo.learning.macro.controller.MacroController` calls them (its module docstring
states the rules they implement); they take the world's and the controller's arrays, validate
nothing and allocate nothing but their outputs:

* :func:`hear` -- the news: what the OC heard (agents in its link area) and what each agent
  heard over a link, with the step's time;
* :func:`end_macros` -- which macros completed, lost their target or ran too long;
* :func:`observe` -- every agent's macro observation and action mask;
* :func:`nearest_collector` -- the nearest other collector as an agent last heard it;
* :func:`heard_cell` -- where an agent last heard another.

Macro ids are :data:`CONTINUE` .. :data:`TARGET` (``TARGET + k`` the k-th candidate) and
:data:`NONE` (no macro: at a decision point).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gatherzoo.grid.arrays import BoolArray, Float32Array, FloatArray, Int8Array, IntArray
from gatherzoo.mission.world import RequestState, Role

__all__ = [
    "CONTINUE",
    "HANDOVER",
    "NONE",
    "TARGET",
    "UPLOAD",
    "WAIT",
    "end_macros",
    "hear",
    "heard_cell",
    "nearest_collector",
    "observe",
]

CONTINUE, WAIT, UPLOAD, HANDOVER, TARGET = 0, 1, 2, 3, 4
NONE = -1
_WORKER, _COLLECTOR = int(Role.WORKER), int(Role.COLLECTOR)
_OPEN, _HELD = int(RequestState.OPEN), int(RequestState.HELD)
_LOAD_SCALE = 8.0


@njit(cache=True)
def hear(
    t: float,
    pos: IntArray,
    enabled: BoolArray,
    held: IntArray,
    oc_link: BoolArray,
    link: BoolArray,
    oc_t: FloatArray,
    oc_pos: IntArray,
    oc_held: IntArray,
    dir_t: FloatArray,
    dir_pos: IntArray,
    dir_held: IntArray,
) -> None:
    """News of this step: the OC hears the enabled agents in its link area, each enabled agent
    itself and every agent it has a ``link`` with (symmetric, False on the diagonal)."""
    n = pos.shape[0]
    for j in range(n):
        if enabled[j] and oc_link[pos[j, 0], pos[j, 1]]:
            oc_t[j] = t
            oc_pos[j, 0] = pos[j, 0]
            oc_pos[j, 1] = pos[j, 1]
            oc_held[j] = held[j]
    for i in range(n):
        for j in range(n):
            if link[i, j] or (i == j and enabled[i]):
                dir_t[i, j] = t
                dir_pos[i, j, 0] = pos[j, 0]
                dir_pos[i, j, 1] = pos[j, 1]
                dir_held[i, j] = held[j]


@njit(cache=True)
def _newer(dir_t: FloatArray, oc_t: FloatArray, i: int, j: int) -> bool:
    """Whether agent ``i``'s own news of ``j`` is at least as recent as the OC's."""
    return bool(dir_t[i, j] >= oc_t[j])


@njit(cache=True)
def heard_cell(
    i: int, j: int, oc_t: FloatArray, oc_pos: IntArray, dir_t: FloatArray, dir_pos: IntArray
) -> tuple[int, int]:
    """The cell where agent ``i`` last heard agent ``j`` (itself or through the OC)."""
    if _newer(dir_t, oc_t, i, j):
        return dir_pos[i, j, 0], dir_pos[i, j, 1]
    return oc_pos[j, 0], oc_pos[j, 1]


@njit(cache=True)
def end_macros(
    k: int,
    wait_steps: int,
    max_steps: int,
    kind: IntArray,
    start: IntArray,
    slot: IntArray,
    rid: IntArray,
    mate: IntArray,
    pos: IntArray,
    role: Int8Array,
    enabled: BoolArray,
    held: IntArray,
    slot_id: IntArray,
    slot_state: Int8Array,
    slot_claim: IntArray,
    link: BoolArray,
    oc_t: FloatArray,
    oc_pos: IntArray,
    oc_held: IntArray,
    dir_t: FloatArray,
    dir_pos: IntArray,
    dir_held: IntArray,
) -> None:
    """Sets ``kind[i] = NONE`` for each macro that ended this step (controller docstring)."""
    n = kind.shape[0]
    for i in range(n):
        km = kind[i]
        if km == NONE:
            continue
        if not enabled[i]:
            kind[i] = NONE
            continue
        age = k - start[i]
        done = age >= max_steps
        if km == WAIT:
            done = done or age >= wait_steps
        elif km == UPLOAD:
            done = done or held[i] == 0
        elif slot[i] >= 0:
            s = slot[i]
            claim = slot_claim[s]
            gone = slot_id[s] != rid[i] or slot_state[s] != _OPEN or (claim != -1 and claim != i)
            done = done or gone
        elif mate[i] >= 0:
            j = mate[i]
            if _newer(dir_t, oc_t, i, j):
                r, c, load = dir_pos[i, j, 0], dir_pos[i, j, 1], dir_held[i, j]
            else:
                r, c, load = oc_pos[j, 0], oc_pos[j, 1], oc_held[j]
            at = r == pos[i, 0] and c == pos[i, 1]
            lost = not enabled[j] or (at and not link[i, j])
            mine = held[i] if role[i] == _WORKER else load  # whose load ends the macro
            done = done or mine == 0 or lost
        else:
            done = True
        if done:
            kind[i] = NONE


@njit(cache=True)
def nearest_collector(
    i: int,
    pos: IntArray,
    role: Int8Array,
    enabled: BoolArray,
    oc_t: FloatArray,
    oc_pos: IntArray,
    dir_t: FloatArray,
    dir_pos: IntArray,
) -> int:
    """The enabled collector other than ``i`` nearest (squared distance, lowest index on ties)
    to ``i`` at the cell where ``i`` last heard it; -1 when none was ever heard."""
    best = -1
    best_d2 = 0
    for j in range(pos.shape[0]):
        if j == i or role[j] != _COLLECTOR or not enabled[j]:
            continue
        if not np.isfinite(max(dir_t[i, j], oc_t[j])):
            continue
        if _newer(dir_t, oc_t, i, j):
            r, c = dir_pos[i, j, 0], dir_pos[i, j, 1]
        else:
            r, c = oc_pos[j, 0], oc_pos[j, 1]
        d2 = (r - pos[i, 0]) ** 2 + (c - pos[i, 1]) ** 2
        if best < 0 or d2 < best_d2:
            best, best_d2 = j, d2
    return best


@njit(cache=True)
def observe(
    t: float,
    t_mission: float,
    tmax: float,
    m: int,
    dec: BoolArray,
    pos: IntArray,
    role: Int8Array,
    enabled: BoolArray,
    held: IntArray,
    slot_cell: IntArray,
    slot_t: FloatArray,
    slot_state: Int8Array,
    slot_claim: IntArray,
    slot_holder: IntArray,
    oc_link: BoolArray,
    oc_time: FloatArray,
    link: BoolArray,
    oc_t: FloatArray,
    oc_pos: IntArray,
    oc_held: IntArray,
    dir_t: FloatArray,
    dir_pos: IntArray,
    dir_held: IntArray,
    cand: IntArray,
    cand_time: FloatArray,
    obs: Float32Array,
    masks: Int8Array,
) -> None:
    """Every agent's observation and mask (features named in the controller), in place.

    ``cand[i, k]`` is a request slot (a worker) or an agent (a collector), -1 for none;
    ``cand_time[i, k]`` its travel time in cells. ``obs`` and ``masks`` start zeroed."""
    n = pos.shape[0]
    kk = cand.shape[1]
    rows, cols = oc_link.shape
    scale = float(max(rows, cols))
    nb = 10
    nc = 6
    has_coll = False
    for j in range(n):
        if role[j] == _COLLECTOR and enabled[j]:
            has_coll = True
    open_unclaimed = 0
    for s in range(slot_state.shape[0]):
        if slot_state[s] == _OPEN and slot_claim[s] < 0:
            open_unclaimed += 1
    for i in range(n):
        o = obs[i]
        r0, c0 = pos[i, 0], pos[i, 1]
        worker = role[i] == _WORKER
        oldest = np.inf
        for s in range(slot_state.shape[0]):
            if slot_holder[s] == i and slot_state[s] == _HELD and slot_t[s] < oldest:
                oldest = slot_t[s]
        o[0] = float(role[i])
        o[1] = min(float(held[i]), _LOAD_SCALE) / _LOAD_SCALE
        o[2] = (t - oldest) / t_mission if np.isfinite(oldest) else 0.0
        o[3] = 1.0 if oc_link[r0, c0] else 0.0
        mates = False
        for j in range(n):
            if link[i, j] and role[j] != role[i]:
                mates = True
        o[4] = 1.0 if mates else 0.0
        o[5] = 1.0 - min(t / t_mission, 1.0)
        o[6] = r0 / max(rows - 1, 1)
        o[7] = c0 / max(cols - 1, 1)
        o[8] = min(oc_time[r0, c0] / tmax, 1.0) if tmax > 0 else 0.0
        o[9] = open_unclaimed / m
        if not enabled[i]:
            masks[i, CONTINUE] = 1
            continue
        for k in range(kk):
            c = cand[i, k]
            if c < 0:
                continue
            b = nb + k * nc
            if worker:
                r, cc = slot_cell[c, 0], slot_cell[c, 1]
                age = (t - slot_t[c]) / t_mission
                load = 0.0
            else:
                if _newer(dir_t, oc_t, i, c):
                    r, cc, news, hk = (
                        dir_pos[i, c, 0],
                        dir_pos[i, c, 1],
                        dir_t[i, c],
                        dir_held[i, c],
                    )
                else:
                    r, cc, news, hk = oc_pos[c, 0], oc_pos[c, 1], oc_t[c], oc_held[c]
                age = min((t - news) / t_mission, 1.0)
                load = min(float(hk), _LOAD_SCALE) / _LOAD_SCALE
            o[b] = 1.0
            o[b + 1] = (r - r0) / scale
            o[b + 2] = (cc - c0) / scale
            o[b + 3] = min(cand_time[i, k] / (2 * tmax), 1.0) if tmax > 0 else 0.0
            o[b + 4] = min(max(age, 0.0), 1.0)
            o[b + 5] = load
        j = nearest_collector(i, pos, role, enabled, oc_t, oc_pos, dir_t, dir_pos)
        if j >= 0:
            if _newer(dir_t, oc_t, i, j):
                r, cc, news, hk = dir_pos[i, j, 0], dir_pos[i, j, 1], dir_t[i, j], dir_held[i, j]
            else:
                r, cc, news, hk = oc_pos[j, 0], oc_pos[j, 1], oc_t[j], oc_held[j]
            b = nb + kk * nc
            d = np.sqrt(float((r - r0) ** 2 + (cc - c0) ** 2))
            o[b] = 1.0
            o[b + 1] = (r - r0) / scale
            o[b + 2] = (cc - c0) / scale
            o[b + 3] = min(d / (2 * tmax), 1.0) if tmax > 0 else 0.0
            o[b + 4] = min((t - news) / t_mission, 1.0)
            o[b + 5] = min(float(hk), _LOAD_SCALE) / _LOAD_SCALE
        if not dec[i]:
            masks[i, CONTINUE] = 1
            continue
        masks[i, WAIT] = 1
        loaded = held[i] > 0
        masks[i, UPLOAD] = 1 if loaded else 0
        masks[i, HANDOVER] = 1 if worker and loaded and has_coll and j >= 0 else 0
        for k in range(kk):
            masks[i, TARGET + k] = 1 if cand[i, k] >= 0 else 0
