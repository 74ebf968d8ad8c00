"""The parallel helper: a local process pool and Ray tasks, same results in input order."""

from __future__ import annotations

import math
import multiprocessing
import os
import socket
import time
from pathlib import Path

import pytest

from gatherzoo.utils.parallel import parallel_map


def test_local_pool_keeps_input_order() -> None:
    items = [12, 3, 9, 0, 7, 5, 1]
    assert parallel_map(math.factorial, items, processes=2, progress=False) == [
        math.factorial(x) for x in items
    ]


def _run_once(item: tuple[int, int, str]) -> tuple[int, int]:
    """Record who runs item ``x``; the parent holds item 0 until a worker has run one."""
    x, parent, folder = item
    me = os.getpid()
    (Path(folder) / f"{x}-{me}").write_text("")
    if me == parent and x == 0:
        deadline = time.monotonic() + 120.0  # a bound for a loaded machine, not a speed test
        while time.monotonic() < deadline:
            if any(not p.name.endswith(f"-{parent}") for p in Path(folder).iterdir()):
                break
            time.sleep(0.05)
    if x < 0:
        raise ValueError(f"negative item {x}")
    return x, me


def test_in_parent_shares_the_items_with_the_workers(tmp_path: Path) -> None:
    me = os.getpid()
    items = [(x, me, str(tmp_path)) for x in range(8)]
    out = parallel_map(_run_once, items, processes=2, progress=False, in_parent=True)
    assert [x for x, _ in out] == list(range(8))  # input order
    ran = sorted(p.name for p in tmp_path.iterdir())
    assert sorted(int(name.split("-")[0]) for name in ran) == list(range(8))  # each item once
    pids = {pid for _, pid in out}
    assert me in pids and len(pids) == 2  # this process and the one worker both ran items
    # processes=1: everything here, without a pool; errors propagate from either side.
    assert {
        pid
        for _, pid in parallel_map(_run_once, [(5, -1, str(tmp_path))], processes=1, progress=False)
    } == {me}
    bad = [(x, -1, str(tmp_path)) for x in (1, 2, -3, 4, 5, 6)]
    with pytest.raises(ValueError, match="negative item -3"):
        parallel_map(_run_once, bad, processes=2, progress=False, in_parent=True)


def _pid(x: int) -> int:
    return os.getpid()


def test_the_workers_of_a_local_map_end_on_their_own_after_it_returns() -> None:
    workers = set(parallel_map(_pid, range(6), processes=2, progress=False)) - {os.getpid()}
    assert workers  # the pool ran items (the caller does not, without in_parent)

    def alive() -> set[int]:
        return workers & {p.pid for p in multiprocessing.active_children()}

    deadline = time.monotonic() + 60.0  # a bound for a loaded machine, not a speed test
    while alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive()


def test_one_process_runs_in_process_with_any_callable() -> None:
    seen: list[int] = []

    def record(x: int) -> int:  # a closure: not picklable, fine without a pool
        seen.append(x)
        return -x

    assert parallel_map(record, [1, 2, 3], processes=1, desc="test", progress=False) == [-1, -2, -3]
    assert seen == [1, 2, 3]
    assert parallel_map(abs, [], processes=2, progress=False) == []


def test_errors_propagate_and_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="factorial"):
        parallel_map(math.factorial, [3, -1, 4], processes=2, progress=False)
    with pytest.raises(ValueError, match="processes"):
        parallel_map(abs, [1], processes=0)
    with pytest.raises(ValueError, match="backend"):
        parallel_map(abs, [1], backend="dask")  # type: ignore[arg-type]


@pytest.mark.slow
def test_ray_backend_on_a_local_two_cpu_ray() -> None:
    ray = pytest.importorskip("ray")
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        items = [5, 0, 8, 2]
        assert parallel_map(math.factorial, items, backend="ray", processes=2, progress=False) == [
            math.factorial(x) for x in items
        ]
        with pytest.raises(ValueError, match="factorial"):
            parallel_map(math.factorial, [1, -2], backend="ray", progress=False)
        # The planner runs its configurations as Ray tasks with the same result.
        from gatherzoo.planner.configurations import search_configurations
        from gatherzoo.scenario.config import load_scenario

        sc = load_scenario("tiny")
        by_ray = search_configurations(sc, backend="ray", progress=False).plan
        local = search_configurations(sc, processes=1, progress=False).plan
        assert by_ray == local
    finally:
        if started:
            ray.shutdown()


def test_a_ray_address_is_checked_before_ray_retries_it() -> None:
    from gatherzoo.utils.parallel import RayClusterError, check_ray_address

    for address in ("", "auto", "local"):
        check_ray_address(address)  # Ray's own lookups
    with pytest.raises(RayClusterError, match="expected HOST:PORT or ray://HOST:PORT"):
        check_ray_address("head-without-port")
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(RayClusterError, match=f"'ray://127.0.0.1:{port}'.*does not answer"):
        check_ray_address(f"ray://127.0.0.1:{port}", timeout=2.0)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        check_ray_address(f"127.0.0.1:{s.getsockname()[1]}")  # answers
