"""The macro-action mode: API conformance, determinism, decision points, masks, rewards."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from gatherzoo.learning.macro import Macro, MacroConfig, MacroEnv, MacroPolicy, NearestMacro
from gatherzoo.learning.macro.policy import nearest_choice
from gatherzoo.mission.data_gathering import DataGatheringEnv
from gatherzoo.mission.errors import ActionError
from gatherzoo.mission.world import RequestState, Role
from gatherzoo.policies import run_episode


def random_macros(obs: dict, rng: np.random.Generator) -> dict[str, int]:
    return {a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()}


def rollout(env: MacroEnv, seed: int, policy_seed: int = 0) -> list:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(policy_seed)
    trace = []
    while env.agents:
        acts = random_macros(obs, rng)
        obs, rew, _, _, infos = env.step(acts)
        trace.append(
            (
                acts,
                rew["agent_0"],
                infos["agent_0"]["elapsed_steps"],
                np.stack([o["observation"] for o in obs.values()]).tobytes(),
            )
        )
    return trace


def test_parallel_api():
    parallel_api_test(MacroEnv("tiny", t_mission=40.0), num_cycles=200)


@pytest.mark.parametrize("scenario", ["tiny", "small-halls"])
def test_same_seed_same_episode(scenario):
    a = rollout(MacroEnv(scenario, t_mission=60.0), seed=5)
    b = rollout(MacroEnv(scenario, t_mission=60.0), seed=5)
    c = rollout(MacroEnv(scenario, t_mission=60.0), seed=6)
    assert a == b
    assert a != c


def test_summed_rewards_equal_the_inner_env_return_and_time():
    env = MacroEnv("tiny")
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(1)
    total, steps, decisions = 0.0, 0, 0
    while env.agents:
        obs_before = obs
        obs, rew, _, _truncs, infos = env.step(random_macros(obs, rng))
        assert len(set(rew.values())) == 1  # the team reward, summed over the inner steps
        total += rew["agent_0"]
        steps += infos["agent_0"]["elapsed_steps"]
        assert infos["agent_0"]["elapsed_s"] == pytest.approx(
            infos["agent_0"]["elapsed_steps"] * env.world.dt
        )
        decisions += sum(int(o["action_mask"][0] == 0) for o in obs_before.values())
    summary = env.unwrapped.episode_summary()
    assert summary["deliveries"] > 0
    assert total == pytest.approx(summary["return"], abs=1e-9)
    assert steps == summary["steps"] == env.world.n_steps
    assert env.decisions == decisions


def test_every_step_ends_at_a_decision_and_masks_follow_it():
    env = MacroEnv("tiny")
    obs, infos = env.reset(seed=3)
    assert all(i["deciding"] for i in infos.values())  # everyone chooses at reset
    rng = np.random.default_rng(0)
    n_act = env.config.n_actions
    while env.agents:
        obs, _, _, _truncs, infos = env.step(random_macros(obs, rng))
        if not env.agents:
            break
        deciding = [a for a in obs if infos[a]["deciding"]]
        assert deciding, "a step ended where nobody decides"
        ctl = env.controller
        for i, a in enumerate(env.possible_agents):
            m = obs[a]["action_mask"]
            assert m.shape == (n_act,) and m.dtype == np.int8
            if a not in deciding:
                assert m.tolist() == [1] + [0] * (n_act - 1)  # only "continue"
                continue
            assert m[Macro.CONTINUE] == 0 and m[Macro.WAIT] == 1
            held = env.world.held[i] > 0
            assert m[Macro.UPLOAD] == held
            if env.world.role[i] == Role.COLLECTOR:
                assert m[Macro.HANDOVER] == 0
            else:
                assert m[Macro.HANDOVER] <= held
                # Candidates: open, unclaimed by others, not another worker's target.
                others = [
                    int(ctl.slot[j])
                    for j in range(env.world.n)
                    if j != i and ctl.kind[j] >= Macro.TARGET and ctl.slot[j] >= 0
                ]
                for k, s in enumerate(ctl.cand[i]):
                    assert m[Macro.TARGET + k] == (s >= 0)
                    if s >= 0:
                        assert env.world.slot_state[s] == RequestState.OPEN
                        assert env.world.slot_claim[s] in (-1, i)
                        assert s not in others


def test_masked_macro_is_refused():
    env = MacroEnv("tiny")
    _obs, _ = env.reset(seed=1)
    acts = {a: int(Macro.WAIT) for a in env.agents}
    acts["agent_0"] = int(Macro.UPLOAD)  # nothing held yet
    with pytest.raises(ActionError, match=r"agent_0.*masked"):
        env.step(acts)
    acts["agent_0"] = int(Macro.CONTINUE)  # not allowed at a decision point
    with pytest.raises(ActionError, match="agent_0"):
        env.step(acts)


def test_target_macro_gathers_then_upload_delivers():
    req = (2, 8)  # 6 cells east of the OC (2, 2)
    env = MacroEnv("tiny", n_agents=1, n_collectors=0)
    cells = [req] + [(r, 28) for r in range(13, 23)] + [(r, 25) for r in range(13, 22)]
    env.reset(seed=0, options={"requests": cells})
    ctl = env.controller
    k = int(np.flatnonzero(ctl.cand[0] == env.world.req_at[req])[0])
    assert k == 0  # the nearest candidate first
    _, rew, _, _, infos = env.step({"agent_0": int(Macro.TARGET + k)})
    # The macro ended when the package was gathered: walk 6 cells, then t_gather = 2 s.
    assert env.world.held[0] == 1 and tuple(env.world.pos[0]) == req
    assert infos["agent_0"]["elapsed_steps"] == 6 + env.world.gather_steps
    assert rew["agent_0"] == 0.0
    _obs, rew, _, _, infos = env.step({"agent_0": int(Macro.UPLOAD)})
    assert env.world.held[0] == 0 and rew["agent_0"] > 0
    assert env.layout.oc_link[tuple(env.world.pos[0])]
    assert env.unwrapped.episode_summary()["deliveries"] == 1


def test_max_duration_ends_a_macro():
    cfg = MacroConfig(max_macro_s=3.0)
    env = MacroEnv("tiny", cfg, n_agents=1, n_collectors=0)
    env.reset(seed=0)
    env.controller.assign(0, int(Macro.TARGET))
    # Point the macro at the request farthest from the OC: it cannot complete in 3 s.
    far = int(np.argmax(env.layout.oc_time[tuple(env.world.slot_cell.T)]))
    env.controller.slot[0] = far
    env.controller.rid[0] = int(env.world.slot_id[far])
    steps = 0
    while not env.controller.deciding()[0]:
        env.inner.step({"agent_0": int(env.controller.primitive()[0])})
        env.controller.after_step()
        steps += 1
    assert steps == env.controller.max_steps == 6


def test_macro_policy_on_the_primitive_env_matches_the_wrapper():
    """The same chooser gives the same episode through run_episode and through MacroEnv."""
    env = MacroEnv("tiny")
    chooser = nearest_choice(env.controller, batch=2)
    obs, _ = env.reset(seed=4)
    total = 0.0
    while env.agents:
        idx = np.flatnonzero([o["action_mask"][0] == 0 for o in obs.values()])
        o = np.stack([obs[a]["observation"] for a in env.possible_agents])
        m = np.stack([obs[a]["action_mask"] for a in env.possible_agents])
        acts = dict.fromkeys(env.possible_agents, 0)
        for i, a in zip(idx, chooser(o[idx], m[idx], idx)):
            acts[env.possible_agents[i]] = int(a)
        obs, rew, _, _, _ = env.step(acts)
        total += rew["agent_0"]
    summary = run_episode(DataGatheringEnv("tiny"), NearestMacro(batch=2), seed=4)
    assert summary["deliveries"] == env.unwrapped.episode_summary()["deliveries"] > 0
    assert summary["return"] == pytest.approx(total)


def test_nearest_macro_relays_through_the_collector_and_beats_random():
    env = DataGatheringEnv("tiny")
    s = run_episode(env, NearestMacro(batch=2), seed=1, check_invariants=True)
    assert s["relayed"] > 0 and s["n_collectors"] == 1
    rnd = run_episode(env, MacroPolicy(lambda o, m, i: np.ones(len(i), dtype=np.int64)), seed=1)
    assert rnd["deliveries"] == 0  # waiting forever delivers nothing
    assert s["return"] > rnd["return"]
