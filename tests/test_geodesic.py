"""The geodesic observation option of primitive mode: FMM direction and travel time per request."""

from __future__ import annotations

import numpy as np
from pettingzoo.test import parallel_api_test

from gatherzoo.grid.fmm import MOVES
from gatherzoo.learning.geodesic import GeodesicObservation
from gatherzoo.mission.data_gathering import DataGatheringEnv


def test_api_and_space():
    env = GeodesicObservation(DataGatheringEnv("tiny", t_mission=20.0))
    inner = env.env
    k = inner.obs_spec.k_requests
    assert env.observation_space("agent_0")["observation"].shape == (inner.obs_spec.size + 3 * k,)
    parallel_api_test(env, num_cycles=40)


def test_direction_descends_and_time_matches_the_field():
    env = GeodesicObservation(DataGatheringEnv("small-rooms"))
    obs, _ = env.reset(seed=3)
    inner, feats = env.env, env.features
    spec = inner.obs_spec
    size = spec.size
    lay = inner.layout
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(30):
        for i, a in enumerate(inner.possible_agents):
            o = obs[a]["observation"]
            base = o[:size]  # the env's own observation, unchanged
            p = tuple(int(x) for x in inner.world.pos[i])
            for k in range(spec.k_requests):
                present = base[spec.index(f"request{k}_present")]
                extra = o[size + 3 * k : size + 3 * k + 3]
                if not present:
                    assert not extra.any()
                    continue
                scale = max(lay.rows, lay.cols)
                cell = (
                    p[0] + round(float(base[spec.index(f"request{k}_d_row")]) * scale),
                    p[1] + round(float(base[spec.index(f"request{k}_d_col")]) * scale),
                )
                assert inner.world.req_at[cell] >= 0  # the env's listed request
                times, _ = feats.field(cell)
                assert np.isclose(extra[2], min(times[p] / (2 * lay.oc_time_max), 1.0))
                if cell != p:
                    step = np.rint(extra[:2] / np.abs(extra[:2]).max()).astype(int)
                    nxt = (p[0] + step[0], p[1] + step[1])
                    assert any((step == m).all() for m in MOVES)
                    assert times[nxt] < times[p]  # the direction descends the field
                    checked += 1
        acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in inner.agents}
        obs, *_ = env.step(acts)
    assert checked > 50
