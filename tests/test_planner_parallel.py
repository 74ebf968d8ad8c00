"""The parallel helper: a local process pool and Ray tasks, same results in input order."""

from __future__ import annotations

import math
import multiprocessing
import os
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


def test_a_started_pool_serves_every_map_that_fits_it_until_it_is_closed(tmp_path: Path) -> None:
    from gatherzoo.utils import parallel

    me = os.getpid()
    try:
        assert parallel.start_pool(2, preload=("gatherzoo.planner.configurations",))
        started = parallel._STARTED
        assert started is not None and started.workers == 1
        assert not parallel.start_pool(2)  # the same size: kept, not restarted
        assert parallel._STARTED is started
        pool_pids = {p.pid for p in started.executor._processes.values()}
        assert len(pool_pids) == 1
        for k in range(3):  # the claim flags of one map must not leak into the next
            folder = tmp_path / str(k)
            folder.mkdir()
            items = [(x, me, str(folder)) for x in range(12)]
            out = parallel_map(_run_once, items, processes=2, progress=False, in_parent=True)
            assert [x for x, _ in out] == list(range(12))
            runs = sorted(int(p.name.split("-")[0]) for p in folder.iterdir())
            assert runs == list(range(12))  # each item once
            assert {pid for _, pid in out} == {me} | pool_pids  # the started worker took some
        # A map of another worker count starts a pool of its own; the started one stays.
        other = set(parallel_map(_pid, range(6), processes=3, progress=False))
        assert not other & (pool_pids | {me}) and parallel._STARTED is started
        # An error stops the started pool: the next map starts afresh.
        bad = [(x, -1, str(tmp_path)) for x in (1, 2, -3, 4)]
        with pytest.raises(ValueError, match="negative item -3"):
            parallel_map(_run_once, bad, processes=2, progress=False, in_parent=True)
        assert parallel._STARTED is None
        assert parallel.start_pool(2)
        assert not parallel.start_pool(1)  # no worker would remain: the old one is closed
        assert parallel._STARTED is None
    finally:
        parallel.close_pool()


def _child_maps_on_its_own(out: str) -> None:
    from gatherzoo.utils import parallel

    pids = set(parallel_map(_pid, range(4), processes=2, progress=False, in_parent=True))
    parallel.close_pool()  # lets the inherited pool go without stopping the parent's worker
    Path(out).write_text(" ".join(str(p) for p in sorted(pids)))


@pytest.mark.skipif(os.name != "posix", reason="fork")
def test_a_forked_child_neither_uses_nor_stops_its_parents_started_pool(tmp_path: Path) -> None:
    from gatherzoo.utils import parallel

    try:
        assert parallel.start_pool(2)
        started = parallel._STARTED
        assert started is not None
        worker = next(iter(started.executor._processes.values()))
        child = multiprocessing.get_context("fork").Process(
            target=_child_maps_on_its_own, args=(str(tmp_path / "pids"),)
        )
        child.start()
        child.join(120.0)  # a bound for a loaded machine, not a speed test
        assert child.exitcode == 0
        assert str(worker.pid) not in (tmp_path / "pids").read_text().split()
        assert worker.is_alive() and parallel._STARTED is started
        me = os.getpid()
        (tmp_path / "runs").mkdir()
        items = [(x, me, str(tmp_path / "runs")) for x in range(4)]
        out = parallel_map(_run_once, items, processes=2, progress=False, in_parent=True)
        assert {pid for _, pid in out} == {me, worker.pid}  # still serving this process
    finally:
        parallel.close_pool()


TWO_CPUS = pytest.mark.skipif(
    (os.cpu_count() or 1) < 2, reason="a command starts a worker only beside a second CPU"
)


@TWO_CPUS
def test_planning_commands_start_their_worker_first() -> None:
    from gatherzoo.commands import cli
    from gatherzoo.utils import parallel

    try:
        for argv, expected in [
            (["plan", "--scenario", "tiny", "--out", "x"], True),
            (["bench", "plan"], True),
            (["reproduce", "--processes=2", "--out", "x"], True),
            (["plan", f"--processes={(os.cpu_count() or 1) + 1}"], False),  # more than the CPUs
            (["evaluate", "--backend", "local", "--policy", "expert"], True),
            (["bench", "env"], False),
            (["map", "info", "tiny"], False),
            (["plan", "--backend", "ray", "--out", "x"], False),
            (["plan", "--processes", "1", "--out", "x"], False),  # no worker would remain
            (["plan", "--processes", "many"], False),  # the parser reports it
            (["plan", "--help"], False),
        ]:
            assert cli.start_planner_pool(argv) is expected, argv
            assert (parallel._STARTED is not None) is expected, argv
            parallel.close_pool()
    finally:
        parallel.close_pool()


@TWO_CPUS
def test_a_planning_command_plans_on_the_worker_it_started_and_closes_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gatherzoo.commands import cli
    from gatherzoo.utils import parallel

    taken: list[bool] = []
    take = parallel._take_started

    def spy(workers: int, start_method: str, items: int) -> parallel._Pool | None:
        pool = take(workers, start_method, items)
        taken.append(pool is not None)
        return pool

    monkeypatch.setattr(parallel, "_take_started", spy)
    argv = [
        "plan",
        "--scenario",
        "tiny",
        "--processes",
        "2",
        "--out",
        str(tmp_path),
        "--no-progress",
    ]
    assert cli.main(argv) == 0
    assert (tmp_path / "plan.json").is_file()
    assert taken == [True]  # Alg. 3's one map ran on the started worker
    assert parallel._STARTED is None  # closed with the command
