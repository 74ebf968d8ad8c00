"""The expert policy: golden values, comparisons, invariants, faults, synchronisation."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from gatherzoo.grid.maps import from_ascii, save_map
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.planner.plan import Plan
from gatherzoo.policies import make_policy, run_episode
from gatherzoo.policies.expert import DirectPolicy, ExpertPolicy, plan_for
from gatherzoo.policies.planned import planned_policy, policy_for_plan
from gatherzoo.policies.sync import CollectorTrack, SyncMode, choose_mode
from gatherzoo.policies.worker_cycle import Phase
from gatherzoo.scenario.config import list_scenarios, load_scenario
from gatherzoo.scenario.roles import Role


@pytest.fixture(scope="module")
def tiny_plan() -> Plan:
    return plan_for(load_scenario("tiny"))


# ----------------------------------------------------------------------- golden values
def test_golden_values_on_tiny():
    # Pinned to tiny with M = 6 (the values were computed on it), independent of envs/tiny.toml.
    sc = load_scenario("tiny", n_goals=6)
    tiny_plan = plan_for(sc)
    env = DataGatheringEnv(sc)
    pol = ExpertPolicy(tiny_plan)
    s = run_episode(env, pol, seed=0)
    assert (tiny_plan.partition, tiny_plan.n_collectors) == ("PAP", 1)
    assert s["deliveries"] == 20
    assert s["mean_tau"] == pytest.approx(39.675, abs=1e-3)
    assert s["relayed"] == 12
    # the uploaders: the direct worker of the OC's segment (agent 0, which P_cw keeps off
    # the passing collector) and the collector (agent 3)
    assert tiny_plan.delivery.tolist() == [-1, 0, 0]
    assert s["uploaders"] == (0, 3) and s["t_refresh"] == pytest.approx(26.1875)
    # Without the pairing (reset option direct off) agent 0 hands most of its packages to
    # the collector as it passes: 21 deliveries, 19 relayed.
    loose = run_episode(env, ExpertPolicy(tiny_plan), seed=0, options={"direct": [False] * 4})
    assert (loose["deliveries"], loose["relayed"]) == (21, 19)
    again = run_episode(env, ExpertPolicy(tiny_plan), seed=0)
    assert again["deliveries"] == s["deliveries"] and again["return"] == s["return"]


def test_golden_values_on_tiny_under_batch_transmission_with_never_stopping_collectors():
    sc = load_scenario("tiny", n_goals=6, tx_mode="batch")
    plan = plan_for(sc)
    env = DataGatheringEnv(sc)
    pol = ExpertPolicy(plan)
    stays = []

    def watch(e: DataGatheringEnv) -> None:
        w = e.world
        j = plan.n_workers  # the collector
        stays.append(bool(w.move_left[j] == 0 and not w.arrived[j]))

    s = run_episode(env, pol, seed=0, on_step=watch)
    assert (plan.partition, plan.n_collectors) == ("PAP", 1)
    assert s["deliveries"] == 22 and s["relayed"] == 14
    assert s["mean_tau"] == pytest.approx(35.75, abs=1e-3)
    assert s["uploaders"] == (0, 3) and s["t_refresh"] == pytest.approx(20.125)
    assert not any(stays[1:]), "a collector stopped under batch transmission"


def test_the_estimate_is_made_before_and_unchanged_by_executing():
    sc = load_scenario("tiny", n_goals=6)
    plan = plan_for(sc)
    before = (plan.t_refresh, plan.deliveries, plan.t_c.copy(), plan.delivered.copy())
    run_episode(DataGatheringEnv(sc), ExpertPolicy(plan), seed=3)
    after = (plan.t_refresh, plan.deliveries, plan.t_c, plan.delivered)
    assert before[:2] == after[:2]
    assert np.array_equal(before[2], after[2]) and np.array_equal(before[3], after[3])
    from gatherzoo.planner.configurations import search_configurations

    fresh = search_configurations(sc, processes=1, progress=False).plan  # no episode at all
    assert (fresh.t_refresh, fresh.deliveries) == before[:2]


def test_plan_is_cached_per_scenario(tiny_plan):
    sc = load_scenario("tiny")
    assert plan_for(sc) is tiny_plan
    pol = ExpertPolicy()
    assert pol.plan_for(sc) is tiny_plan
    assert pol.reset_options(sc) == {
        "roles": [Role.WORKER] * 3 + [Role.COLLECTOR],
        "direct": [d < 0 for d in tiny_plan.delivery] + [False],  # P_cw's direct workers
    }
    direct = DirectPolicy()
    assert direct.plan_for(sc).n_collectors == 0
    assert direct.reset_options(sc) == {"roles": [Role.WORKER] * 4, "direct": [True] * 4}


def test_direct_is_the_expert_with_direct_and_its_options(tiny_plan):
    assert DirectPolicy.__init__ is ExpertPolicy.__init__  # one signature, one set of defaults
    direct = DirectPolicy(direct=False, dwell=False, strikes=3)
    assert direct.direct and not direct.dwell and direct.strikes == 3
    assert tiny_plan.n_collectors > 0
    with pytest.raises(ValueError, match=r"DirectPolicy\(direct=True\): the plan has N_c = "):
        DirectPolicy(tiny_plan)


def test_plan_based_policies_say_which_plan_they_execute(tiny_plan):
    sc = load_scenario("tiny")
    assert planned_policy("expert") is ExpertPolicy
    assert planned_policy("direct") is DirectPolicy
    assert planned_policy("greedy") is None and planned_policy("random") is None
    with pytest.raises(ValueError, match=r"policy 'nonesuch': expected one of \["):
        planned_policy("nonesuch")
    assert ExpertPolicy.scenario_plan(sc) is tiny_plan
    direct_plan = DirectPolicy.scenario_plan(sc)
    assert direct_plan.n_collectors == 0 and direct_plan.n_workers == sc.n_agents


def test_one_policy_per_plan_in_a_process(tiny_plan):
    same = pickle.loads(pickle.dumps(tiny_plan))  # as a task brings it to a process
    expert = policy_for_plan("expert", tiny_plan)
    assert isinstance(expert, ExpertPolicy) and expert.plan is tiny_plan
    assert policy_for_plan("expert", same) is expert
    direct = policy_for_plan("direct", DirectPolicy.scenario_plan(load_scenario("tiny")))
    assert isinstance(direct, DirectPolicy) and direct is not expert
    with pytest.raises(ValueError, match="'greedy' executes no plan"):
        policy_for_plan("greedy", tiny_plan)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="switch"):
        ExpertPolicy(switch=-1)
    with pytest.raises(TypeError, match="plan"):
        ExpertPolicy(plan="tiny")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_agents"):
        ExpertPolicy(plan_for(load_scenario("tiny"))).reset_options(
            load_scenario("tiny", n_agents=5)
        )
    with pytest.raises(RuntimeError, match="before reset"):
        ExpertPolicy().act({}, {})


# ---------------------------------------------------------------------- comparisons
def _mean_return(sc, name, seeds, plan=None, max_steps=None):
    env = DataGatheringEnv(sc)
    pol = make_policy(name, plan=plan) if plan is not None else make_policy(name)
    runs = [run_episode(env, pol, seed=k, max_steps=max_steps)["return"] for k in seeds]
    return float(np.mean(runs))


def _scenarios_marked_by_size() -> list[object]:
    """Every scenario; those of the paper's size (N > 10: whole 1000 s missions) are slow."""
    return [
        pytest.param(n, marks=pytest.mark.slow) if load_scenario(n).n_agents > 10 else n
        for n in list_scenarios()
    ]


@pytest.mark.parametrize("name", _scenarios_marked_by_size())
def test_expert_beats_greedy_and_random_on_every_scenario(name):
    # Whole missions, the same seeds for every policy; the small scenarios keep the paper's
    # ratio M = 5 N, under which the plan's segments pay (see docs/reproduction.md).
    sc = load_scenario(name)
    seeds = [0] if sc.n_agents > 10 else [0, 1]
    plan = plan_for(sc, processes=2)
    expert = _mean_return(sc, "expert", seeds, plan)
    greedy = _mean_return(sc, "greedy", seeds)
    rnd = _mean_return(sc, "random", seeds)
    assert expert > greedy, (name, expert, greedy)
    assert expert > rnd + 0.1, (name, expert, rnd)


@pytest.mark.parametrize("name", ["tiny", "small-rooms"])
def test_invariants_hold_during_expert_rollouts(name):
    sc = load_scenario(name, t_mission=120.0)
    env = DataGatheringEnv(sc)
    for pol in (ExpertPolicy(plan_for(sc)), DirectPolicy(plan_for(sc, direct=True))):
        s = run_episode(env, pol, seed=3, check_invariants=True)
        assert s["deliveries"] > 0
        assert pol.stats["masked"] == 0


# ----------------------------------------------------------------------------- faults
def test_a_failed_collector_is_searched_along_its_path_and_nothing_is_lost(tiny_plan):
    sc = load_scenario("tiny", t_mission=200.0)
    collector = tiny_plan.n_workers  # agent_3
    mine = set(tiny_plan.workers_of(0))
    assert mine, "the tiny plan pairs some worker with its collector"
    t_fault = 20.0
    env = DataGatheringEnv(sc)
    pol = ExpertPolicy(tiny_plan)
    held_by_collector: list[int] = []

    def watch(e):
        if e.world.t > t_fault:
            held_by_collector.append(int(e.world.held[collector]))

    s = run_episode(
        env,
        pol,
        seed=1,
        options={"faults": {f"agent_{collector}": t_fault}},
        on_step=watch,
        check_invariants=True,
    )
    assert s["disabled"] == (collector,)
    # the disabled collector never receives again: its count only stays
    assert len(set(held_by_collector)) == 1
    led = env.world.ledger
    after = [
        (snd, hops)
        for snd, hops, td in zip(led["sender"], led["hops"], led["t_delivered"])
        if td > t_fault + 1.0 and snd in mine
    ]
    assert after and all(h == 0 for _, h in after)  # its workers upload to the OC directly
    searched = [e for e in pol.events if e.searched and e.worker in mine]
    assert searched and any(e.via_oc for e in searched)
    assert pol.stats["lost"] >= 1
    # no package lost: what the workers gathered is delivered or still carried by a worker
    world = env.world
    gathered = sum(s["gathered_by_agent"][i] for i in mine)
    delivered = sum(1 for g in led["gatherer"] if g in mine)
    carried_by_collector = held_by_collector[0] if held_by_collector else 0
    in_workers = int(sum(world.held[i] for i in mine))
    assert gathered <= delivered + in_workers + carried_by_collector
    assert in_workers <= 2 * len(mine) + 4


@pytest.mark.slow
def test_every_worker_of_a_large_segment_gets_its_packages_to_the_oc():
    # paper-d with one collector (PAP): agent 6 works a 15-goal segment far from the
    # collector's path. A worker waiting for its window re-plans when new requests come;
    # re-planning for a later window (which always fits more goals) kept it gathering for
    # the whole mission: it ended holding 44 packages and delivered none. A re-plan may now
    # postpone the delivery by one collector period at most.
    sc = load_scenario("paper-d", n_collectors=1)
    plan = plan_for(sc)
    assert (plan.partition, plan.n_collectors, int(plan.goals[6])) == ("PAP", 1, 15)
    env = DataGatheringEnv(sc)
    run_episode(env, ExpertPolicy(plan), seed=0)
    gatherers = set(env.world.ledger["gatherer"])
    assert all(i in gatherers for i in range(plan.n_workers) if plan.goals[i] > 0)
    assert int(env.world.held[: plan.n_workers].max()) <= 2 * int(plan.goals.max())


# -------------------------------------------------------------------- synchronisation
CORRIDOR = "\n".join(["#" * 42] + ["#" + "." * 40 + "#"] * 7 + ["#" * 42])


def _corridor(tmp_path, t_tx: float):
    path = save_map(from_ascii(CORRIDOR, name="corridor"), tmp_path / "corridor.map")
    sc = load_scenario(
        "tiny",
        map=str(path),
        oc=(4, 1),
        n_agents=2,
        n_goals=2,
        n_collectors=1,
        d_com=3.0,
        speed=2.0,
        t_gather=1.0,
        t_tx=t_tx,
        t_mission=60.0,
    )
    mission = sc.mission[0]
    cpath = np.array([(4, c) for c in range(1, 39)], dtype=np.int64)
    meet = (4, 25)
    plan = Plan(
        scenario=sc.to_dict(),
        oc=(4, 1),
        partition="BAP",
        n_collectors=1,
        labels=np.where(mission, 0, -1).astype(np.int64),
        centroids=np.array([[2, 25]]),
        edges=[],
        delivery=np.array([0]),
        delivery_cell=np.array([meet]),
        goals=np.array([2]),
        goal_share=np.array([2.0]),
        t_work=np.array([4.0]),
        t_cycle=np.array([37.0]),
        t_reach=np.array([0.0]),
        delivered=np.array([2.0]),
        collector_paths=[cpath],
        x_col=np.array([cpath[-1]]),
        t_c=np.array([37.0]),
        direct_level=0,
        t_refresh=37.0,
        deliveries=3.0,
        utility=1.0,
        configurations=[],
        chosen=0,
    )
    return sc, plan


@pytest.mark.parametrize(
    ("t_tx", "mode"),
    [(0.5, SyncMode.INTERCEPT), (1.0, SyncMode.WAIT), (3.0, SyncMode.FOLLOW)],
)
def test_sync_modes_with_a_hand_placed_worker_and_collector(tmp_path, t_tx, mode):
    sc, plan = _corridor(tmp_path, t_tx)
    env = DataGatheringEnv(sc)
    pol = ExpertPolicy(plan)
    s = run_episode(
        env,
        pol,
        seed=0,
        check_invariants=True,
        options={"positions": [(3, 24), (4, 1)], "requests": [(2, 24), (2, 26)]},
    )
    first = pol.events[0]
    assert first.packages == 2 and first.mode is mode
    assert first.t_linked is not None and first.t_done is not None
    assert not first.searched
    # both packages went worker -> collector -> OC
    led = env.world.ledger
    assert sorted(led["id"][:2]) == [0, 1] and led["hops"][:2] == [1, 1]
    assert s["deliveries"] >= 2
    if mode is SyncMode.FOLLOW:  # the transmission outlasts the window at the meeting cell
        _enter, exit_ = first.window
        assert first.t_done > exit_


def test_a_collector_re_timed_at_the_oc_moves_the_worker_window_by_as_much(tmp_path):
    # The OC re-times a collector when it leaves (CollectorTrack.anchor). A worker on its way
    # to a window keeps the same pass of the collector, shifted, never an earlier pass.
    sc, plan = _corridor(tmp_path, 0.5)
    env = DataGatheringEnv(sc)
    pol = ExpertPolicy(plan)
    options = {
        **pol.reset_options(sc),
        "positions": [(3, 24), (4, 1)],
        "requests": [(2, 24), (2, 26)],
    }
    obs, infos = env.reset(seed=0, options=options)
    pol.reset(env, 0)
    worker, track = pol._workers[0], pol._rides[1].track
    while worker.phase is not Phase.DELIVER:
        obs, _, _, _, infos = env.step(pol.act(obs, infos))
    planned = worker.window
    assert env.world.t < planned[0]  # on its way: the outbound pass, about 10.5-13.5 s
    track.anchor(track.t0 + 20.0)  # the collector leaves the OC 20 s later than planned
    for _ in range(4):  # the worker reads the broadcast at its next decision (not mid-move)
        obs, _, _, _, infos = env.step(pol.act(obs, infos))
    # the same pass 20 s later (the previous period's return pass, about 6.5-9.5 s, is the
    # first window that is still open, and the one the worker could not reach)
    assert worker.window == (pytest.approx(planned[0] + 20), pytest.approx(planned[1] + 20))


def test_collector_track_and_mode_rule():
    path = np.array([(0, c) for c in range(6)])
    tr = CollectorTrack(path, speed=2.0)
    assert tr.period == pytest.approx(5.0)
    assert tr.position(0.0) == (0, 0) and tr.position(2.5) == (0, 5) and tr.position(3.0) == (0, 4)
    free = np.ones((3, 8), dtype=bool)
    wins = tr.windows(tr.in_range(free, (0, 5), 1.0))
    assert wins == [(pytest.approx(2.0), pytest.approx(3.5))]
    assert tr.upcoming(wins, 4.0, 5.0)[0] == (pytest.approx(7.0), pytest.approx(8.5))
    assert choose_mode(1.0, 4.0) is SyncMode.INTERCEPT
    assert choose_mode(3.0, 4.0) is SyncMode.WAIT
    assert choose_mode(5.0, 4.0) is SyncMode.FOLLOW
    with pytest.raises(ValueError, match="8-neighbours"):
        CollectorTrack(np.array([(0, 0), (0, 2)]), 2.0)
