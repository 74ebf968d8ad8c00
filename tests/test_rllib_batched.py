"""The batched macro env for RLlib's env runners: deciding agents only, next-step auto-reset."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

from gatherzoo.learning.batched import BatchedMacroEnv, CopySpec
from gatherzoo.learning.rllib_batched import MacroEnvRunner, MacroVectorEnv, batched_config
from gatherzoo.scenario.config import load_scenario


def legal(obs: dict, rng: np.random.Generator) -> dict[str, int]:
    return {a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()}


def test_only_deciding_agents_observe_and_a_copy_resets_on_the_next_step():
    env = MacroVectorEnv(BatchedMacroEnv(CopySpec(load_scenario("tiny", t_mission=10.0)), 2))
    try:
        obs, _ = env.reset(seed=3)
        assert [sorted(o) for o in obs] == [env.agent_ids] * 2  # everyone decides at reset
        rng = np.random.default_rng(0)
        partial = ended = 0
        for _ in range(200):
            acts = [legal(o, rng) for o in obs]
            obs, rew, _, trunc, infos = env.step(acts)
            for c in range(2):
                assert set(rew[c]) == set(env.agent_ids)  # the team reward reaches everyone
                if trunc[c]["__all__"]:
                    ended += 1
                    assert sorted(obs[c]) == env.agent_ids  # every agent's last observation
                    assert infos[c]["agent_0"]["deliveries"] >= 0
                elif 0 < len(obs[c]) < len(env.agent_ids):
                    partial += 1
                for o in obs[c].values():
                    assert o["action_mask"].dtype == np.float32 and o["action_mask"][0] == 0
            if ended >= 4:
                break
        assert ended >= 4 and partial > 0
    finally:
        env.close()


def test_env_runner_samples_decisions_from_the_batched_copies():
    from gatherzoo.learning.rllib import train_config

    sc = load_scenario("tiny", t_mission=20.0)
    cfg = train_config(sc, action_mode="macro", policies="shared", envs_per_runner=2)
    cfg = batched_config(cfg, processes=2, scenario="tiny", t_mission=20.0, action_mode="macro")
    runner = MacroEnvRunner(config=cfg)
    try:
        episodes = runner.sample(num_timesteps=120, random_actions=False)
        done = [e for e in episodes if e.is_done]
        assert done, "20 s missions end within 120 env steps"
        for e in done:
            # decision samples only: fewer than one per agent per wrapper step
            assert e.agent_steps() < 4 * e.env_steps()
    finally:
        runner.stop()


@pytest.mark.slow
def test_rllib_ppo_script_trains_one_iteration_on_batched_runners(tmp_path):
    from test_rllib import SHORT, SMALL
    from test_train import script

    out = tmp_path / "run"
    script("rllib_ppo").main(
        [*SHORT, *SMALL, "--iterations", "1", "--env-runners", "1", "--envs-per-runner", "2",
         "--batched", "2", "--out", str(out)]
    )  # fmt: skip
    rows = (out / "progress.csv").read_text().splitlines()
    assert len(rows) == 2 and (out / "policy" / "gatherzoo.json").is_file()
