"""Hand-placed episodes for the paper's measures and the ``batch`` transmission rule.

``t_refresh`` is the mean interval between an agent's OC upload sessions, averaged over the
uploaders; ``mean_tau`` the mean ``t_delivery - t_request`` (the env's page, "Refresh
time"). With speed 1 cell/s the step is dt = 1 s, so times are step counts.
"""

from __future__ import annotations

import pytest

from env_helpers import OPEN, actions, ascii_scenario
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.world import Action
from gatherzoo.scenario.utility import refresh_time


def make(tmp_path, **fields) -> DataGatheringEnv:
    return DataGatheringEnv(ascii_scenario(tmp_path, OPEN, (3, 1), **fields))


def shuttle(env: DataGatheringEnv, steps: int) -> None:
    """Agent 0 (a worker) gathers the request under it, then walks W until it is in the OC's
    link area and holds nothing, then walks E to the next request, and so on."""
    w = env.world
    for _ in range(steps):
        r, c = (int(x) for x in w.pos[0])
        target = int(w.slot_cell[0, 1])
        if w.held[0] > 0:
            a = Action.STAY if env.layout.oc_link[r, c] else Action.W
        elif w.slot_state[0] == 0 and c != target:
            a = Action.E if target > c else Action.W
        else:
            a = Action.STAY
        env.step(actions(env, agent_0=a))
        w.check_invariants()


@pytest.mark.parametrize("tx_mode", ["package", "batch"])
def test_known_upload_schedule_gives_exact_t_refresh_and_mean_tau(tmp_path, tx_mode):
    # One worker, d_com = 2: the OC's link area ends at column 3. Requests at columns 5, 6, 5.
    env = make(tmp_path, n_agents=1, d_com=2.0, t_gather=2.0, t_tx=1.0, tx_mode=tx_mode)
    env.reset(seed=0, options={"positions": [(3, 5)], "requests": [(3, 5), (3, 6), (3, 5)]})
    shuttle(env, 21)
    # gathered t = 2, at column 3 at t = 4, delivered t = 5 (tau 5); the next request
    # (issued at 5) is reached at t = 8, gathered at 10, delivered at 14 (tau 9); the third
    # (issued at 14) reached at 16, gathered at 18, delivered at 21 (tau 7).
    led = env.world.ledger
    assert led["t_delivered"] == [5.0, 14.0, 21.0] and led["tau"] == [5.0, 9.0, 7.0]
    s = env.episode_summary()
    assert s["upload_sessions"] == (3,) and s["uploaders"] == (0,)
    assert s["upload_periods"] == (8.0,)  # intervals 9 and 7
    assert s["t_refresh"] == 8.0 and s["mean_tau"] == 7.0 and s["max_tau"] == 9.0
    m = env.world.metrics()
    assert m["t_refresh"] == 8.0 and m["mean_tau"] == 7.0


def test_one_session_per_stay_in_the_link_area_and_uploaders_need_two(tmp_path):
    # Two packages delivered on consecutive steps without leaving the OC's link area are one
    # session, timed at the last of them; an agent with one session is no uploader.
    env = make(tmp_path, n_agents=1, n_goals=2, d_com=2.0, t_gather=1.0, t_tx=1.0)
    env.reset(seed=0, options={"positions": [(3, 5)], "requests": [(3, 5), (3, 6)]})
    w = env.world
    env.step(actions(env))  # t = 1: gathered (3, 5)
    env.step(actions(env, agent_0=Action.E))  # t = 2: at (3, 6)
    env.step(actions(env))  # t = 3: gathered (3, 6); holds 2
    assert w.held[0] == 2
    for _ in range(3):  # t = 6: at column 3, linked
        env.step(actions(env, agent_0=Action.W))
    for _ in range(3):  # two packages at t = 7 and t = 8, one session
        env.step(actions(env))
    assert w.ledger["t_delivered"] == [7.0, 8.0]
    s = env.episode_summary()
    assert s["upload_sessions"] == (1,) and s["uploaders"] == () and s["t_refresh"] is None
    assert w.session_last[0] == 8.0 and w.metrics()["t_refresh"] == 0.0


def test_packages_weighting_weighs_each_uploader_by_packages_per_session(tmp_path):
    env = make(tmp_path, n_agents=1, d_com=2.0, t_gather=2.0, t_tx=1.0)
    env.reset(seed=0, options={"positions": [(3, 5)], "requests": [(3, 5), (3, 6), (3, 5)]})
    shuttle(env, 21)
    w = env.world
    up, periods, per_session = w.upload_periods()
    assert up.tolist() == [0]
    assert per_session.tolist() == [1.0]
    s = env.episode_summary(weighting="packages")
    assert s["t_refresh_weighting"] == "packages"
    assert s["t_refresh"] == refresh_time(periods, per_session, "packages") == 8.0
    with pytest.raises(ValueError, match="weighting"):
        env.episode_summary(weighting="goals")  # type: ignore[arg-type]


def test_refresh_time_weightings_by_hand():
    periods, packages = [100.0, 200.0, 300.0], [1.0, 1.0, 2.0]
    assert refresh_time(periods, packages, "uploaders") == 200.0
    assert refresh_time(periods, packages, "packages") == pytest.approx(900.0 / 4.0)
    assert refresh_time([], [], "uploaders") == float("inf")
    with pytest.raises(ValueError, match="periods"):
        refresh_time([1.0], [1.0, 2.0], "uploaders")


# ----------------------------------------------------------------------- batch transmission
def _loaded_worker(tmp_path, t_tx: float) -> DataGatheringEnv:
    """Worker 0 gathers 3 packages at columns 10-12 by t = 5; collector 1 waits at (3, 5)."""
    env = make(tmp_path, n_agents=2, n_goals=3, d_com=2.0, t_gather=1.0, t_tx=t_tx, tx_mode="batch")
    env.reset(
        seed=0,
        options={"roles": ["worker", "collector"], "positions": [(3, 10), (3, 5)],
                 "requests": [(3, 10), (3, 11), (3, 12)]},
    )  # fmt: skip
    for move in (0, Action.E, 0, Action.E, 0):
        env.step(actions(env, agent_0=move))
        env.world.check_invariants()
    assert env.world.held.tolist() == [3, 0] and env.world.t == 5.0
    return env


def test_batch_passes_everything_held_after_exactly_t_tx(tmp_path):
    env = _loaded_worker(tmp_path, t_tx=3.0)
    w = env.world
    for _ in range(5):  # the collector walks to (3, 10): linked with (3, 12) at t = 10
        env.step(actions(env, agent_1=Action.E))
    assert w.t == 10.0 and w.tx_to[0] == 1 and w.tx_count[0] == 0
    assert w.slot_tx.tolist() == [True, True, True]
    for t in (11.0, 12.0):
        env.step(actions(env))
        assert w.held.tolist() == [3, 0], f"crossed early at t = {t}"
        w.check_invariants()
    env.step(actions(env))
    assert w.t == 13.0 and w.held.tolist() == [0, 3] and w.slot_hops.tolist() == [1, 1, 1]
    assert not w.slot_tx.any() and w.tx_slot[0] == -1
    w.check_invariants()


def test_batch_broken_link_loses_nothing_and_restarts(tmp_path):
    env = _loaded_worker(tmp_path, t_tx=3.0)
    w = env.world
    for _ in range(5):
        env.step(actions(env, agent_1=Action.E))
    env.step(actions(env))  # t = 11: one linked step
    env.step(actions(env, agent_1=Action.W))  # t = 12: 3 cells apart, the link breaks
    assert w.held.tolist() == [3, 0] and w.tx_slot[0] == -1 and not w.slot_tx.any()
    w.check_invariants()
    env.step(actions(env, agent_1=Action.E))  # t = 13: linked again, a new batch from zero
    assert w.tx_to[0] == 1 and w.tx_count[0] == 0 and w.slot_tx.all()
    for _ in range(2):
        env.step(actions(env))
        assert w.held.tolist() == [3, 0]
    env.step(actions(env))
    assert w.t == 16.0 and w.held.tolist() == [0, 3]
    w.check_invariants()
