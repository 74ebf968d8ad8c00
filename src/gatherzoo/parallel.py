"""One helper to map a function over independent items in parallel processes.

Used by the planner (the configurations of Alg. 3 are independent, and scikit-fmm holds the
GIL, so threads would not help) and by episode evaluation.

``parallel_map(fn, items, processes=None, backend="local", desc=None)`` returns
``[fn(x) for x in items]`` in input order, with a tqdm progress bar (on stderr) over
completed items:

* ``backend="local"``: a :class:`concurrent.futures.ProcessPoolExecutor` with ``processes``
  workers (default: the CPU count, capped at the number of items). ``fn`` and the items must
  be picklable (a module-level function; the default start method is ``"spawn"``, so nothing
  relies on state inherited from the parent). ``processes=1`` runs in this process without
  a pool (no pickling; easiest to debug).
* ``backend="ray"``: one ``ray.remote`` task per item (``num_cpus=1`` each) on the cluster
  named by ``RAY_ADDRESS`` when set, else on a local Ray started with ``ray.init()``; an
  already initialised Ray (for example ``ray.init(num_cpus=2)`` in a test) is used as is.
  ``processes``, when given, caps the tasks in flight. ``ray`` is an optional dependency
  (``pip install gatherzoo[ray]``), imported only here.

The first exception raised by ``fn`` propagates (remaining local work is cancelled).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Literal, TypeVar

from tqdm import tqdm

__all__ = ["BACKENDS", "Backend", "parallel_map"]

T = TypeVar("T")
R = TypeVar("R")
Backend = Literal["local", "ray"]
BACKENDS: tuple[Backend, ...] = ("local", "ray")


def _check_processes(processes: int | None) -> None:
    if processes is None:
        return
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
        raise ValueError(f"processes must be a positive integer or None, got {processes!r}")


def parallel_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    processes: int | None = None,
    backend: Backend = "local",
    desc: str | None = None,
    progress: bool = True,
    start_method: Literal["spawn", "forkserver", "fork"] = "spawn",
) -> list[R]:
    """``[fn(x) for x in items]`` computed in parallel; results in input order."""
    _check_processes(processes)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    work = list(items)
    bar = tqdm(total=len(work), desc=desc, disable=not progress, leave=False)
    try:
        if backend == "ray":
            return _ray_map(fn, work, processes, bar)
        if processes == 1 or len(work) <= 1:
            out = []
            for x in work:
                out.append(fn(x))
                bar.update(1)
            return out
        return _local_map(fn, work, processes, bar, start_method)
    finally:
        bar.close()


def _local_map(
    fn: Callable[[T], R], work: list[T], processes: int | None, bar: tqdm, start_method: str
) -> list[R]:
    n = min(processes or os.cpu_count() or 1, len(work))
    results: list[Any] = [None] * len(work)
    ctx = multiprocessing.get_context(start_method)
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        futures = {pool.submit(fn, x): i for i, x in enumerate(work)}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    results[futures[f]] = f.result()
                    bar.update(1)
        except BaseException:
            for f in pending:
                f.cancel()
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results


def _apply(fn: Callable[[T], R], x: T) -> R:
    return fn(x)


def _ray_map(fn: Callable[[T], R], work: list[T], processes: int | None, bar: tqdm) -> list[R]:
    try:
        import ray
    except ModuleNotFoundError as exc:  # pragma: no cover - depends on the install
        raise ModuleNotFoundError(
            "backend='ray' needs the optional dependency ray (pip install 'gatherzoo[ray]')"
        ) from exc
    if not ray.is_initialized():
        # ray.init() joins the cluster in RAY_ADDRESS when set, else starts a local one.
        ray.init(
            address=os.environ.get("RAY_ADDRESS"), include_dashboard=False, log_to_driver=False
        )
    remote = ray.remote(num_cpus=1)(_apply)  # a plain function, so builtins work too
    results: list[Any] = [None] * len(work)
    limit = processes or len(work)
    index: dict[Any, int] = {}
    queue = list(enumerate(work))
    inflight: list[Any] = []
    try:
        while queue or inflight:
            while queue and len(inflight) < limit:
                i, x = queue.pop(0)
                ref = remote.remote(fn, x)
                index[ref] = i
                inflight.append(ref)
            done, inflight = ray.wait(inflight, num_returns=1)
            for ref in done:
                results[index.pop(ref)] = ray.get(ref)
                bar.update(1)
    except BaseException:
        for ref in inflight:
            ray.cancel(ref)
        raise
    return results
