"""The static part of a mission, computed once per map, OC and range (paper Sect. 3.1-3.2).

Everything the environment reads at every step but that never changes during a mission lives
in one frozen :class:`Layout`, cached across environments that share it:

* ``mission`` -- the free region 4-connected to the OC (:func:`gatherzoo.grid.maps.mission_space`);
  other free cells count as blocked for motion and requests.
* ``move_mask[r, c, a]`` -- which of the 9 actions (stay, then the 8 moves of
  :data:`gatherzoo.grid.fmm.MOVES`) are allowed on a resting agent at ``(r, c)``: a move must end
  on a mission cell, and a diagonal is refused when both cells beside the corner it cuts are
  blocked (the rule of :func:`gatherzoo.grid.fmm.descend`).
* ``oc_time`` -- the FMM distance (cells) from the OC over the mission space (eq. 4, F = 1),
  its maximum, and the steepest-descent action ``oc_action`` and unit direction ``oc_dir``
  towards the OC at every cell (:func:`gatherzoo.grid.fmm.descent_actions`).
* ``oc_link[r, c]`` -- whether an agent at ``(r, c)`` can talk to the OC: the link rule
  :func:`gatherzoo.grid.links.linked` (cell centres within ``d_com`` and a clear line of sight).
  Line of sight is tested on the map's physical obstacles (``grid.free``), not on the mission
  mask: free space outside the mission does not block radio.
* ``planes`` -- the static observation channels (blocked, OC), padded by the window radius so
  that an egocentric window is a plain slice.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from gatherzoo.grid.fmm import MOVES, descent_actions, travel_time
from gatherzoo.grid.links import linked_many
from gatherzoo.grid.maps import GridMap, mission_space

__all__ = ["Layout", "get_layout"]


@dataclass(frozen=True, eq=False)
class Layout:
    """Static, read-only arrays of one (map, OC, ``d_com``, window radius)."""

    grid: GridMap
    oc: tuple[int, int]
    d_com: float
    radius: int
    mission: np.ndarray
    free_cells: np.ndarray
    move_mask: np.ndarray
    oc_time: np.ndarray
    oc_time_max: float
    oc_action: np.ndarray
    oc_dir: np.ndarray
    oc_link: np.ndarray
    planes: np.ndarray

    @property
    def rows(self) -> int:
        return self.grid.rows

    @property
    def cols(self) -> int:
        return self.grid.cols

    def in_mission(self, cell: tuple[int, int]) -> bool:
        r, c = cell
        return 0 <= r < self.rows and 0 <= c < self.cols and bool(self.mission[r, c])


def _move_mask(mission: np.ndarray) -> np.ndarray:
    rows, cols = mission.shape
    pad = np.pad(mission, 1, constant_values=False)
    mask = np.zeros((rows, cols, 9), dtype=bool)
    mask[:, :, 0] = mission
    for k, (dr, dc) in enumerate(MOVES):
        dest = pad[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        ok = mission & dest
        if k % 2 == 1:
            ok &= (
                pad[1 + dr : 1 + dr + rows, 1 : 1 + cols]
                | pad[1 : 1 + rows, 1 + dc : 1 + dc + cols]
            )
        mask[:, :, k + 1] = ok
    return mask


def _oc_link(
    free: np.ndarray, mission: np.ndarray, oc: tuple[int, int], d_com: float
) -> np.ndarray:
    cells = np.argwhere(mission)
    link = np.zeros(mission.shape, dtype=bool)
    ok = linked_many(free, np.asarray([oc]), cells, d_com)
    link[cells[ok, 0], cells[ok, 1]] = True
    return link


@functools.lru_cache(maxsize=16)
def get_layout(grid: GridMap, oc: tuple[int, int], d_com: float, radius: int) -> Layout:
    """The cached :class:`Layout` of a map, OC cell, communication range and window radius."""
    oc = (int(oc[0]), int(oc[1]))
    mission, _ = mission_space(grid.free, oc)
    oc_time = travel_time(mission, oc)
    finite = np.isfinite(oc_time)
    oc_action = descent_actions(oc_time)
    oc_dir = np.zeros((grid.rows, grid.cols, 2), dtype=np.float32)
    moving = oc_action > 0
    step = MOVES[oc_action[moving].astype(np.int64) - 1]
    oc_dir[moving] = step / np.hypot(step[:, 0], step[:, 1])[:, None]
    planes = np.zeros((2, grid.rows + 2 * radius, grid.cols + 2 * radius), dtype=np.float32)
    planes[0] = 1.0
    planes[0, radius : radius + grid.rows, radius : radius + grid.cols] = ~mission
    planes[1, radius + oc[0], radius + oc[1]] = 1.0
    arrays = {
        "mission": mission,
        "free_cells": np.argwhere(mission).astype(np.int64),
        "move_mask": _move_mask(mission),
        "oc_time": oc_time,
        "oc_action": oc_action,
        "oc_dir": oc_dir,
        "oc_link": _oc_link(grid.free, mission, oc, float(d_com)),
        "planes": planes,
    }
    for a in arrays.values():
        a.setflags(write=False)
    return Layout(
        grid=grid,
        oc=oc,
        d_com=float(d_com),
        radius=int(radius),
        oc_time_max=float(oc_time[finite].max()),
        **arrays,
    )
