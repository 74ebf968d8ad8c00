"""Hand-placed scenarios, one per rule of the env (docstring of gatherzoo.mission.data_gathering).

Maps are tiny ASCII grids; with speed 1 cell/s the step is dt = 1 s, so times are step counts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from env_helpers import OPEN, TWO_ROOMS, actions, ascii_scenario, masked_random
from gatherzoo.grid.fmm import MOVE_LENGTHS
from gatherzoo.grid.links import line_of_sight
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.errors import OptionError
from gatherzoo.mission.reward import delivery_reward
from gatherzoo.mission.world import NOBODY, OC, Action, RequestState


def make(tmp_path, text=OPEN, oc=(3, 1), **fields) -> DataGatheringEnv:
    return DataGatheringEnv(ascii_scenario(tmp_path, text, oc, **fields))


def feature(env: DataGatheringEnv, obs: dict, agent: str, name: str) -> float:
    return float(obs[agent]["observation"][env.obs_spec.index(name)])


# ----------------------------------------------------------------------------- gathering
def test_gathering_takes_t_gather_of_rest(tmp_path):
    env = make(tmp_path, n_agents=1, t_gather=3.0, d_com=2.0)
    obs, _ = env.reset(seed=0, options={"positions": [(3, 10)], "requests": [(3, 10)]})
    for k in (1, 2):
        obs, *_ = env.step(actions(env))
        assert env.world.held[0] == 0, f"held after {k} s < t_gather"
        assert feature(env, obs, "agent_0", "gather_progress") == pytest.approx(k / 3)
    obs, _, _, _, infos = env.step(actions(env))
    assert env.world.held[0] == 1 and env.world.t == 3.0
    assert infos["agent_0"]["open_requests"] == 0 and infos["agent_0"]["held"].tolist() == [1]
    assert env.world.slot_t_gathered[0] == 3.0


def test_leaving_early_resets_gathering(tmp_path):
    env = make(tmp_path, n_agents=1, t_gather=3.0, d_com=2.0)
    env.reset(seed=0, options={"positions": [(3, 10)], "requests": [(3, 10)]})
    env.step(actions(env))
    env.step(actions(env))
    env.step(actions(env, agent_0=Action.E))  # leaves at t = 3 with 2 s gathered
    assert env.world.slot_claim[0] == -1 and env.world.held[0] == 0
    env.step(actions(env, agent_0=Action.W))  # back at t = 4: counting restarts
    for _ in range(2):
        env.step(actions(env))
        assert env.world.held[0] == 0
    env.step(actions(env))
    assert env.world.held[0] == 1 and env.world.t == 7.0


def test_one_gatherer_per_request_lowest_index_first(tmp_path):
    env = make(tmp_path, n_agents=2, t_gather=2.0, d_com=2.0)
    env.reset(seed=0, options={"positions": [(3, 10), (3, 10)], "requests": [(3, 10)]})
    env.step(actions(env))
    assert env.world.slot_claim[0] == 0
    env.step(actions(env, agent_0=Action.E))  # the claimant leaves at t = 2 ...
    assert env.world.slot_claim[0] == 1 and env.world.gather_count[1] == 0  # ... agent_1 claims
    env.step(actions(env))
    assert env.world.held.sum() == 0
    env.step(actions(env))  # 2 s counted from the release
    assert env.world.held.tolist() == [0, 1] and env.world.t == 4.0


def test_zero_gather_and_tx_times_act_on_arrival(tmp_path):
    env = make(tmp_path, n_agents=1, t_gather=0.0, t_tx=0.0, d_com=5.0)
    env.reset(seed=0, options={"positions": [(3, 3)], "requests": [(3, 4)]})
    _, rew, *_ = env.step(actions(env, agent_0=Action.E))
    assert env.world.ledger["t_delivered"] == [1.0] and env.world.ledger["tau"] == [1.0]
    assert rew["agent_0"] == pytest.approx(
        delivery_reward(1.0, m=1, alpha=0.5, beta=0.5, t_ref=env.t_ref)
    )


def test_collectors_do_not_gather(tmp_path):
    env = make(tmp_path, n_agents=2, d_com=2.0)
    env.reset(
        seed=0,
        options={"roles": ["worker", "collector"], "positions": [(1, 8), (3, 10)],
                 "requests": [(3, 10)]},
    )  # fmt: skip
    for _ in range(10):
        env.step(actions(env))
    assert env.world.slot_state[0] == RequestState.OPEN and env.world.held.sum() == 0


# -------------------------------------------------------------------------- transmission
def test_transmission_to_oc_takes_t_tx_and_pays_eq5_reward(tmp_path):
    env = make(tmp_path, n_agents=1, t_gather=2.0, t_tx=2.0, d_com=5.0)
    env.reset(seed=0, options={"positions": [(3, 4)], "requests": [(3, 4)]})
    rewards = []
    for _ in range(4):
        obs, rew, *_ = env.step(actions(env))
        rewards.append(rew["agent_0"])
        if env.world.t == 3.0:  # gathered at t = 2, sending since
            assert feature(env, obs, "agent_0", "tx_to_oc") == 1.0
            assert feature(env, obs, "agent_0", "tx_progress") == pytest.approx(0.5)
    expected = delivery_reward(4.0, m=1, alpha=0.5, beta=0.5, t_ref=env.t_ref)
    assert rewards == [0.0, 0.0, 0.0, pytest.approx(expected)]
    led = env.world.ledger
    assert led["tau"] == [4.0] and led["t_gathered"] == [2.0] and led["sender"] == [0]
    # the OC issued a replacement at the delivery instant
    assert env.world.slot_t[0] == 4.0 and env.world.slot_id[0] == 1


def test_broken_link_resets_the_package_in_flight(tmp_path):
    env = make(tmp_path, n_agents=2, t_gather=1.0, t_tx=3.0, d_com=3.0)
    env.reset(
        seed=0,
        options={"roles": ["worker", "collector"], "positions": [(3, 10), (3, 12)],
                 "requests": [(3, 10)]},
    )  # fmt: skip
    w = env.world
    env.step(actions(env))  # t = 1: gathered, starts towards the collector
    assert w.held.tolist() == [1, 0] and w.tx_to[0] == 1
    env.step(actions(env))  # t = 2: one step of contact
    obs, *_ = env.step(actions(env, agent_1=Action.E))  # t = 3: still at d_com (3 cells)
    assert w.tx_count[0] == 2 and feature(env, obs, "agent_0", "tx_to_collector") == 1.0
    env.step(actions(env, agent_1=Action.E))  # t = 4: 4 cells away: the link breaks
    assert w.tx_slot[0] == -1 and w.held.tolist() == [1, 0]
    env.step(actions(env, agent_1=Action.W))  # t = 5: linked again, starts from zero
    assert w.tx_to[0] == 1 and w.tx_count[0] == 0
    for t in (6.0, 7.0):
        env.step(actions(env))
        assert w.held.tolist() == [1, 0], f"crossed early at t = {t}"
    env.step(actions(env))
    assert w.held.tolist() == [0, 1] and w.t == 8.0 and w.slot_hops[0] == 1


def test_receiver_choice_prefers_oc_then_nearest_collector(tmp_path):
    env = make(tmp_path, n_agents=4, n_goals=2, t_gather=1.0, t_tx=5.0, d_com=4.0)
    roles = ["worker", "worker", "collector", "collector"]
    env.reset(
        seed=0,
        options={"roles": roles, "positions": [(3, 4), (3, 10), (3, 7), (3, 12)],
                 "requests": [(3, 4), (3, 10)]},
    )  # fmt: skip
    env.step(actions(env))
    w = env.world
    assert w.tx_to[0] == OC  # linked to the OC and to collector 2: the OC wins
    assert w.tx_to[1] == 3  # both collectors linked: 2 cells (3) beats 3 cells (2)


def test_direct_workers_send_to_the_oc_only(tmp_path):
    env = make(tmp_path, n_agents=3, n_goals=2, t_gather=1.0, t_tx=1.0, d_com=4.0)
    opts = {"roles": ["worker", "worker", "collector"],
            "positions": [(3, 10), (3, 10), (3, 12)], "requests": [(3, 10), (3, 11)]}  # fmt: skip
    env.reset(seed=0, options={**opts, "direct": {"agent_0": True}})
    env.step(actions(env))  # agent_0 gathers slot 0; agent_1 waits (one gatherer per request)
    env.step(actions(env, agent_1=Action.E))
    env.step(actions(env))  # agent_1 gathers slot 1
    env.step(actions(env))
    w = env.world
    assert w.held[0] == 1 and w.tx_to[0] == NOBODY  # linked with the collector, sends nothing
    assert w.held[1] == 0 and w.held[2] == 1  # the plain worker handed its package over
    while w.held[0]:  # walking to the OC, agent_0 delivers there itself
        env.step(actions(env, agent_0=Action.W))
    assert w.ledger["sender"] == [0] and w.ledger["hops"] == [0]


@pytest.mark.parametrize(
    "direct, message",
    [({"agent_0": 1}, "expected True or False"), ({"agent_2": True}, "workers only"),
     ([True], "expected 3 values")],
)  # fmt: skip
def test_direct_option_errors(tmp_path, direct, message):
    env = make(tmp_path, n_agents=3)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options={"n_collectors": 1, "direct": direct})


def test_oldest_package_is_sent_first(tmp_path):
    env = make(tmp_path, n_agents=1, n_goals=2, t_gather=1.0, t_tx=1.0, d_com=2.0)
    env.reset(seed=0, options={"positions": [(3, 8)], "requests": [(3, 8), (3, 9)]})
    env.step(actions(env))  # gathers slot 0 (requested at t = 0)
    env.step(actions(env, agent_0=Action.E))
    env.step(actions(env))  # gathers slot 1 (also t = 0): lower slot first on ties
    w = env.world
    assert w.held[0] == 2
    w.slot_t[1] = -1.0  # make slot 1 older (a white-box edit of the request time)
    while not w.ledger["id"]:
        env.step(actions(env, agent_0=Action.W if w.pos[0, 1] > 2 else Action.STAY))
    assert w.ledger["id"] == [1] and w.tx_slot[0] == 0  # slot 1 first, then slot 0


# -------------------------------------------------------------------------------- links
def test_d_com_boundary(tmp_path):
    env = make(tmp_path, n_agents=2, d_com=math.sqrt(13.0))
    lay = env.layout
    assert lay.oc_link[5, 4] and lay.oc_link[1, 4]  # exactly sqrt(13) from (3, 1)
    assert not lay.oc_link[5, 5] and lay.oc_link[3, 4] and not lay.oc_link[3, 5]
    env2 = make(tmp_path, n_agents=2, d_com=4.0)
    for col, linked in ((12, True), (13, False)):
        obs, _ = env2.reset(
            seed=0,
            options={"roles": ["worker", "collector"], "positions": [(3, 8), (3, col)]},
        )
        assert bool(env2.world.link[0, 1]) is linked
        assert feature(env2, obs, "agent_0", "collector_link") == float(linked)


def test_walls_block_line_of_sight(tmp_path):
    env = make(tmp_path, TWO_ROOMS, oc=(2, 2), n_agents=2, d_com=6.0)
    lay = env.layout
    assert not lay.oc_link[2, 7]  # 5 cells away, the wall at (2, 6) between
    assert lay.oc_link[4, 5]
    for r, c in np.argwhere(lay.mission):
        near = (r - 2) ** 2 + (c - 2) ** 2 <= 36
        assert lay.oc_link[r, c] == (near and line_of_sight(lay.grid.free, (2, 2), (r, c)))
    for pos, linked in (([(2, 5), (2, 7)], False), ([(4, 5), (4, 7)], True)):
        env.reset(seed=0, options={"roles": ["worker", "collector"], "positions": pos})
        assert bool(env.world.link[0, 1]) is linked


def test_disabled_agents_have_no_links(tmp_path):
    env = make(tmp_path, n_agents=2, t_gather=1.0, d_com=4.0)
    env.reset(
        seed=0,
        options={"roles": ["worker", "collector"], "positions": [(3, 10), (3, 12)],
                 "requests": [(3, 10)], "faults": {"agent_1": 0.0}},
    )  # fmt: skip
    for _ in range(5):
        env.step(actions(env))
    assert env.world.held.tolist() == [1, 0] and not env.world.link.any()


# ------------------------------------------------------------------------------- motion
def test_masks_block_walls_edges_and_cut_corners(tmp_path):
    text = """
    ######
    #..#.#
    #.#..#
    #....#
    ######
    """
    env = make(tmp_path, text, oc=(3, 1), n_agents=1)
    obs, _ = env.reset(seed=0, options={"positions": [(1, 2)]})
    mask = obs["agent_0"]["action_mask"]
    allowed = {Action(a).name for a in np.flatnonzero(mask)}
    assert allowed == {"STAY", "W", "SW"}  # E, S walls; SE cuts the (1,3)-(2,2) corner
    obs, _ = env.reset(seed=0, options={"positions": [(3, 4)]})
    allowed = {Action(a).name for a in np.flatnonzero(obs["agent_0"]["action_mask"])}
    assert allowed == {"STAY", "N", "NW", "W"}


def test_cells_off_the_mission_space_are_masked(tmp_path):
    text = """
    #######
    #...#.#
    #...#.#
    #######
    """
    env = make(tmp_path, text, oc=(1, 1), n_agents=1)
    assert not env.layout.mission[1, 5]
    obs, _ = env.reset(seed=0, options={"positions": [(1, 3)]})
    assert obs["agent_0"]["action_mask"][Action.E] == 0
    with pytest.raises(ValueError, match="not a free cell of the mission space"):
        env.reset(seed=0, options={"positions": [(1, 5)]})


def test_orthogonal_moves_take_one_step_and_diagonals_sqrt2(tmp_path):
    env = make(tmp_path, n_agents=1)
    env.reset(seed=0, options={"positions": [(1, 1)]})
    for _ in range(4):
        env.step(actions(env, agent_0=Action.E))
    assert tuple(env.world.pos[0]) == (1, 5) and env.world.t == 4.0
    obs, _ = env.reset(seed=0, options={"positions": [(1, 1)]})
    arrivals = []
    while tuple(env.world.pos[0]) != (5, 5):
        m = obs["agent_0"]["action_mask"]
        in_transit = feature(env, obs, "agent_0", "in_transit") == 1.0
        assert in_transit == (m[1:].sum() == 0)
        before = tuple(env.world.pos[0])
        obs, *_ = env.step(actions(env, agent_0=Action.SE if m[Action.SE] else Action.STAY))
        if tuple(env.world.pos[0]) != before:
            arrivals.append(env.world.t)
    length = 4 * math.sqrt(2)
    assert arrivals == [2.0, 3.0, 5.0, 6.0]
    assert length <= arrivals[-1] < length + env.world.dt


@pytest.mark.parametrize(("speed", "dt"), [(1.0, None), (2.0, 0.25), (2.0, 0.4)])
def test_following_the_fmm_field_arrives_within_one_step(tmp_path, speed, dt):
    env = make(tmp_path, TWO_ROOMS, oc=(2, 2), n_agents=1, speed=speed, dt=dt)
    lay = env.layout
    obs, _ = env.reset(seed=0, options={"positions": [(7, 12)]})
    length = 0.0
    while tuple(env.world.pos[0]) != (2, 2):
        a = int(lay.oc_action[tuple(env.world.pos[0])])
        if obs["agent_0"]["action_mask"][a]:
            length += MOVE_LENGTHS[a - 1]
            obs, *_ = env.step(actions(env, agent_0=a))
        else:
            obs, *_ = env.step(actions(env))
    t = env.world.t
    assert length / speed - 1e-9 <= t < length / speed + env.world.dt
    assert abs(length - lay.oc_time[7, 12]) < 0.1 * length  # a path close to the FMM value


def test_agents_do_not_collide(tmp_path):
    env = make(tmp_path, n_agents=2)
    env.reset(seed=0, options={"positions": [(3, 4), (3, 6)]})
    env.step(actions(env, agent_0=Action.E, agent_1=Action.W))
    assert env.world.pos.tolist() == [[3, 5], [3, 5]]


# ----------------------------------------------------------------------------- roles
def test_role_rules_one_relay_workers_never_to_workers(tmp_path):
    env = make(tmp_path, n_agents=4, t_gather=1.0, t_tx=1.0, d_com=3.0)
    roles = ["worker", "worker", "collector", "collector"]
    env.reset(
        seed=0,
        options={"roles": roles, "positions": [(2, 10), (3, 10), (5, 12), (5, 13)],
                 "requests": [(2, 10)]},
    )  # fmt: skip
    w = env.world
    for _ in range(4):  # worker 0 holds a package next to worker 1, no collector in range
        env.step(actions(env))
    assert w.held.tolist() == [1, 0, 0, 0] and w.tx_slot[0] == -1
    env.step(actions(env, agent_2=Action.N))  # collector 2 to (4, 12): in range of w0
    assert w.tx_to[0] == 2
    env.step(actions(env))
    assert w.held.tolist() == [0, 0, 1, 0]  # worker -> collector
    for _ in range(5):  # collector 2 next to collector 3: collectors never relay
        env.step(actions(env))
    assert w.held.tolist() == [0, 0, 1, 0]
    while w.ledger["id"] == []:  # collector 2 walks to the OC and delivers
        a = int(env.layout.oc_action[tuple(w.pos[2])])
        env.step(actions(env, agent_2=a if w.move_left[2] == 0 else Action.STAY))
    assert w.ledger["gatherer"] == [0] and w.ledger["sender"] == [2] and w.ledger["hops"] == [1]
    assert env.episode_summary()["relayed"] == 1


# -------------------------------------------------------------------------- requests
def test_requests_are_replaced_at_delivery(tmp_path):
    env = make(tmp_path, n_agents=1, n_goals=2, t_gather=1.0, t_tx=1.0, d_com=5.0)
    env.reset(seed=0, options={"positions": [(3, 4)], "requests": [(3, 4), (3, 9), (2, 5), (5, 5)]})
    w = env.world
    env.step(actions(env))
    env.step(actions(env))  # delivered at t = 2
    assert w.ledger["id"] == [0]
    assert sorted(map(tuple, w.slot_cell.tolist())) == [(2, 5), (3, 9)]
    assert w.slot_t.tolist() == [2.0, 0.0] and w.slot_id.tolist() == [2, 1]
    # queue used up: later requests are drawn at random among free cells
    env.step(actions(env, agent_0=Action.NE))  # a diagonal to (2, 5): arrives at t = 4
    env.step(actions(env))
    env.step(actions(env))  # gathered at t = 5
    env.step(actions(env))  # delivered at t = 6: the last queued cell is used
    assert tuple(w.slot_cell[0]) == (5, 5) and w.slot_t[0] == 6.0
    w.check_invariants()


def test_exactly_m_requests_outstanding(tmp_path):
    env = make(tmp_path, n_agents=3, n_goals=30, t_gather=1.0, t_tx=1.0, d_com=20.0)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    while env.agents:
        obs, *_ = env.step(masked_random(obs, rng, p_stay=0.5))
        w = env.world
        assert (w.slot_state == RequestState.OPEN).sum() + w.held.sum() == 30
        open_cells = w.slot_cell[w.slot_state == RequestState.OPEN]
        assert len({tuple(c) for c in open_cells.tolist()}) == len(open_cells)
    assert len(env.world.ledger["id"]) > 10


# ------------------------------------------------------------------------------ faults
def test_disabled_agent_stops_keeps_packages_and_episode_goes_on(tmp_path):
    env = make(tmp_path, n_agents=2, t_gather=1.0, t_mission=12.0, d_com=2.0)
    obs, _ = env.reset(
        seed=0,
        options={"positions": [(3, 10), (1, 1)], "requests": [(3, 10)],
                 "faults": {"agent_0": 3.0}},
    )  # fmt: skip
    w = env.world
    env.step(actions(env))  # gathered at t = 1
    env.step(actions(env, agent_0=Action.W))
    obs, *_ = env.step(actions(env, agent_0=Action.W))  # t = 3: disabled now
    assert not w.enabled[0] and tuple(w.pos[0]) == (3, 8)
    assert obs["agent_0"]["action_mask"].tolist() == [1] + [0] * 8
    assert feature(env, obs, "agent_0", "disabled") == 1.0
    assert "agent_0" in env.agents
    while env.agents:
        obs, _, _, _, infos = env.step(actions(env))
        assert tuple(w.pos[0]) == (3, 8) and infos["agent_0"]["held"][0] == 1
    summary = env.episode_summary()
    assert (
        summary["ended"]
        and summary["disabled"] == (0,)
        and summary["held_at_end"] == 1
        and env.world.t == 12.0
    )


def test_fault_at_inf_never_disables_the_agent(tmp_path):
    env = make(tmp_path, n_agents=2, t_mission=12.0)
    env.reset(seed=0, options={"faults": {"agent_0": float("inf"), "agent_1": 2.0}})
    w = env.world
    assert w.fault_time.tolist() == [float("inf"), 2.0]
    while env.agents:
        env.step(actions(env))
    assert w.enabled.tolist() == [True, False]
    assert env.episode_summary()["disabled"] == (1,)


def test_two_faults_for_one_agent_are_refused_naming_it(tmp_path):
    env = make(tmp_path, n_agents=2)
    with pytest.raises(OptionError, match=r"'agent_0': two fault times for one agent"):
        env.reset(seed=0, options={"faults": [("agent_0", 5.0), ("agent_0", 1.0)]})


def test_fault_mid_gathering_frees_the_request(tmp_path):
    env = make(tmp_path, n_agents=2, t_gather=3.0, d_com=2.0)
    env.reset(
        seed=0,
        options={"positions": [(3, 10), (3, 10)], "requests": [(3, 10)],
                 "faults": [("agent_0", 2.0)]},
    )  # fmt: skip
    w = env.world
    env.step(actions(env))
    env.step(actions(env))  # t = 2: agent_0 disabled with 2 s of progress
    assert w.slot_claim[0] == -1 and w.gather_slot[0] == -1
    for _ in range(3):
        env.step(actions(env))
    assert w.held.tolist() == [0, 1] and w.t == 5.0


def test_fault_mid_diagonal_abandons_the_move(tmp_path):
    env = make(tmp_path, n_agents=1)
    env.reset(seed=0, options={"positions": [(1, 1)], "faults": {"agent_0": 1.0}})
    env.step(actions(env, agent_0=Action.SE))
    assert tuple(env.world.pos[0]) == (1, 1) and env.world.move_left[0] == 0.0
    env.step(actions(env))
    assert tuple(env.world.pos[0]) == (1, 1)
