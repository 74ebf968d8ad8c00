"""A real two-node Ray cluster: evaluate, Alg. 3 and RLlib training on it, against local runs.

The fixture starts a head node and a worker node on 127.0.0.1 with ``ray start --block``, as
Ray's own multi-node tests do, one CPU each, with Ray's token authentication on
(``RAY_AUTH_MODE=token`` and a fresh ``RAY_AUTH_TOKEN`` for the nodes and every driver). The
commands run as separate driver processes through ``RAY_ADDRESS``, as a user runs them:

* ``gatherzoo evaluate --backend ray``: the same episodes as a local run (every column but the
  wall seconds), and its tasks ran on both nodes (the line the Ray backend prints);
* ``gatherzoo plan --backend ray``: Alg. 3's configurations as Ray tasks give the plan of a
  local run;
* ``train/rllib_ppo.py --address``: one iteration, the same sampled steps as a local run of the
  same seed, and a policy directory that evaluates.

Afterwards the nodes are stopped (their process groups; ``ray stop`` would stop every Ray of
the machine) and no process of theirs is left. A driver with another token is refused, and an
address that does not answer is one line and exit 2, not minutes of retries.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

pytest.importorskip("ray")

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
RAY = str(BIN / "ray")
STARTUP_S = 180.0  # a bound for a loaded 2-core machine, not a speed test
TINY = ["--scenario", "tiny", "--set", "t_mission=60"]


@dataclass
class Cluster:
    address: str
    env: dict[str, str]
    """The drivers' environment: the address and the cluster's token."""
    nodes: list[subprocess.Popen[bytes]]
    temp: Path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _alive_nodes(address: str, env: dict[str, str]) -> int:
    probe = (
        f"import ray; ray.init(address={address!r}, log_to_driver=False); "
        "print(sum(bool(n['Alive']) for n in ray.nodes()))"
    )
    run = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=120
    )
    return int(run.stdout.split()[-1]) if run.returncode == 0 and run.stdout.split() else 0


def _group_pids(groups: set[int]) -> list[int]:
    """Live processes of the process groups ``groups`` (zombies left out)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[2]) in groups:
            pids.append(int(stat.parent.name))
    return pids


def _stop(nodes: list[subprocess.Popen[bytes]]) -> list[int]:
    """Stop each node's process group (TERM, then KILL); the pids still alive after."""
    groups = {p.pid for p in nodes}
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for g in groups:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(g, sig)
        deadline = time.monotonic() + 30.0
        while _group_pids(groups) and time.monotonic() < deadline:
            time.sleep(0.5)
        for p in nodes:
            if p.poll() is None:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(5.0)
    return _group_pids(groups)


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    if os.name != "posix":
        pytest.skip("process groups")
    temp = Path(tempfile.mkdtemp(prefix="gz-ray-"))  # short: Ray's socket paths are bounded
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(
        RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=secrets.token_hex(32), RAY_USAGE_STATS_ENABLED="0"
    )
    port = _free_port()
    address = f"127.0.0.1:{port}"
    common = ["--block", "--node-ip-address=127.0.0.1", "--num-cpus=1", "--disable-usage-stats"]
    nodes: list[subprocess.Popen[bytes]] = []
    logs = [(temp / f"node{i}.log").open("wb") for i in range(2)]

    def start(args: list[str], log: int) -> None:
        nodes.append(
            subprocess.Popen(
                [RAY, "start", *args, *common],
                env=env,
                stdout=logs[log],
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        )

    try:
        start(["--head", f"--port={port}", "--include-dashboard=false", f"--temp-dir={temp}"], 0)
        deadline = time.monotonic() + STARTUP_S
        while _alive_nodes(address, env) < 1:
            assert time.monotonic() < deadline, (temp / "node0.log").read_text()[-2000:]
            time.sleep(1.0)
        start([f"--address={address}"], 1)
        while _alive_nodes(address, env) < 2:
            assert time.monotonic() < deadline, (temp / "node1.log").read_text()[-2000:]
            time.sleep(1.0)
        yield Cluster(address, {**env, "RAY_ADDRESS": address}, nodes, temp)
    finally:
        left = _stop(nodes)
        for log in logs:
            log.close()
        shutil.rmtree(temp, ignore_errors=True)
    assert not left, f"processes of the cluster still running: {left}"


def _gatherzoo(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    run = subprocess.run(
        [sys.executable, "-m", "gatherzoo.commands.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return run


def _episodes(folder: Path) -> list[dict[str, str]]:
    with (folder / "episodes.csv").open() as f:
        return [{k: v for k, v in row.items() if k != "seconds"} for row in csv.DictReader(f)]


def test_evaluate_on_the_cluster_gives_the_local_episodes_on_both_nodes(
    cluster: Cluster, tmp_path: Path
) -> None:
    args = ["evaluate", *TINY, "--policy", "greedy", "--episodes", "4"]
    on = _gatherzoo([*args, "--backend", "ray", "--out", str(tmp_path / "ray")], cluster.env)
    assert "ray: 4 tasks ran on 2 node(s)" in on.stderr
    local_env = {k: v for k, v in cluster.env.items() if k != "RAY_ADDRESS"}
    _gatherzoo([*args, "--processes", "1", "--out", str(tmp_path / "local")], local_env)
    assert _episodes(tmp_path / "ray") == _episodes(tmp_path / "local")


def test_alg3_as_ray_tasks_gives_the_local_plan(cluster: Cluster, tmp_path: Path) -> None:
    args = ["plan", *TINY, "--no-progress", "--json"]
    on = _gatherzoo([*args, "--backend", "ray", "--out", str(tmp_path / "ray")], cluster.env)
    local_env = {k: v for k, v in cluster.env.items() if k != "RAY_ADDRESS"}
    off = _gatherzoo([*args, "--processes", "1", "--out", str(tmp_path / "local")], local_env)
    ray_plan, local_plan = json.loads(on.stdout), json.loads(off.stdout)
    for plan in (ray_plan, local_plan):
        plan.pop("timings", None)
    assert ray_plan == local_plan


def test_one_rllib_iteration_on_the_cluster_samples_as_a_local_run(
    cluster: Cluster, tmp_path: Path
) -> None:
    small = [*TINY, "--iterations", "1", "--env-runners", "1", "--train-batch", "200"]
    small += ["--minibatch", "100", "--epochs", "1", "--seed", "3"]
    rows = {}
    for where, extra in (("ray", ["--address", cluster.address]), ("local", ["--num-cpus", "2"])):
        env = (
            cluster.env
            if where == "ray"
            else {k: v for k, v in cluster.env.items() if k != "RAY_ADDRESS"}
        )
        out = tmp_path / where
        run = subprocess.run(
            [
                sys.executable,
                str(ROOT / "train" / "rllib_ppo.py"),
                *small,
                *extra,
                "--out",
                str(out),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert run.returncode == 0, run.stderr[-3000:]
        with (out / "progress.csv").open() as f:
            rows[where] = list(csv.DictReader(f))
        assert (out / "policy" / "gatherzoo.json").is_file()
    assert [r["iteration"] for r in rows["ray"]] == ["1"]
    for key in ("env_steps", "agent_steps"):
        assert rows["ray"][0][key] == rows["local"][0][key]


def test_a_driver_with_another_token_is_refused(cluster: Cluster) -> None:
    env = {**cluster.env, "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    assert _alive_nodes(cluster.address, env) == 0


def test_an_address_that_does_not_answer_is_one_line_and_exit_2(tmp_path: Path) -> None:
    env = {**os.environ, "RAY_ADDRESS": f"127.0.0.1:{_free_port()}"}
    args = ["evaluate", *TINY, "--policy", "greedy", "--episodes", "2", "--backend", "ray"]
    run = subprocess.run(
        [sys.executable, "-m", "gatherzoo.commands.cli", *args, "--out", str(tmp_path / "x")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 2
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "does not answer" in lines[0], run.stderr
    assert "Traceback" not in run.stderr and "RAY_AUTH_TOKEN" in lines[0]
