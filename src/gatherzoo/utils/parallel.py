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
  a pool (no pickling; easiest to debug). With ``in_parent=True`` this process works too:
  the pool has ``processes - 1`` workers, and this process takes the next item no worker
  has taken (in input order) whenever it is free; a shared flag per item decides who runs
  it, and a worker handed an item this process took skips it. This process starts at once,
  with its modules and caches warm, while the workers start up, and its results need no
  pickling;
  ``fn`` then runs in this process as well, so it must leave no state behind that matters
  (the Ray backend ignores ``in_parent``).
* A pool started ahead with :func:`start_pool` is used instead of a new one by every later
  local map that asks for its number of workers and start method (and finds it idle): a
  command that will plan starts its worker first, so that the worker imports its modules
  (``preload``) while this process still starts up, and the first map waits less for it
  (in ``gatherzoo bench plan`` the worker takes its first configuration 0.31 s after Alg. 3
  starts instead of 0.55-0.63 s; a later map finds it warm, its compiled code and caches
  loaded). It stays up until :func:`close_pool` or the interpreter's exit, and serves only
  the process that started it (not a forked child). Any other map starts a new pool of its
  own, as before.
* ``backend="ray"``: one ``ray.remote`` task per item (``num_cpus=1`` each) on the cluster
  named by ``RAY_ADDRESS`` when set, else on a local Ray started with ``ray.init()``; an
  already initialised Ray (for example ``ray.init(num_cpus=2)`` in a test) is used as is.
  ``processes``, when given, caps the tasks in flight. ``ray`` is an optional dependency
  (``pip install gatherzoo[ray]``), imported only here.

The first exception raised by ``fn`` propagates (remaining local work is cancelled and the
local workers are stopped). On success the call returns as soon as the last result is in:
the workers of a pool of its own are told to stop and wind down on their own (their
interpreter teardown takes about 0.2 s with the planner's modules loaded, which the caller
need not wait for); a started pool's workers stay, idle. After an error a started pool is
closed, so the next map starts afresh.

Local workers end with the parent, and never see SIGINT: they start with it blocked
(:func:`_workers_block_sigint`), because Ctrl-C reaches the whole process group and the
parent's ``KeyboardInterrupt`` stops them as any exception does (a worker's own traceback
would only be noise):

* while a local pool runs in the main thread, a SIGTERM handler stops the workers, then lets
  the signal do what it did before (by default: end the process with SIGTERM);
* every worker watches its parent (:func:`os.getppid` changes when the parent dies and the
  worker is re-parented) and exits within :data:`PARENT_POLL_SECONDS` (plus the rest of a
  call into C code that holds the GIL), so even a parent killed by SIGKILL leaves no worker
  behind (POSIX).
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from types import FrameType
from typing import Any, Literal, TypeVar

from tqdm import tqdm

__all__ = [
    "BACKENDS",
    "PARENT_POLL_SECONDS",
    "Backend",
    "StartMethod",
    "close_pool",
    "parallel_map",
    "start_pool",
]

T = TypeVar("T")
R = TypeVar("R")
Backend = Literal["local", "ray"]
BACKENDS: tuple[Backend, ...] = ("local", "ray")
StartMethod = Literal["spawn", "forkserver", "fork"]
#: How often a local worker checks that its parent is alive (seconds).
PARENT_POLL_SECONDS = 0.5
#: Items an ``in_parent`` map can share with the workers of a started pool (its claim flags
#: are made once, with the pool); a longer map starts a pool of its own.
POOL_CLAIM_SLOTS = 4096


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
    start_method: StartMethod = "spawn",
    in_parent: bool = False,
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
            return _in_process(fn, work, bar)
        return _local_map(fn, work, processes, bar, start_method, in_parent)
    finally:
        bar.close()


def _in_process(fn: Callable[[T], R], work: list[T], bar: tqdm) -> list[R]:
    out = []
    for x in work:
        out.append(fn(x))
        bar.update(1)
    return out


def _workers(processes: int | None, in_parent: bool, items: int | None = None) -> int:
    """Worker processes of a local map: ``processes`` (default: the CPUs), at most one per
    item, less this process when it takes items too (``in_parent``)."""
    n = processes or os.cpu_count() or 1
    if items is not None:
        n = min(n, items)
    return n - (1 if in_parent else 0)


@dataclass(eq=False)
class _Pool:
    """A local process pool and, for ``in_parent`` maps, its items' shared claim flags."""

    executor: ProcessPoolExecutor
    workers: int
    start_method: str
    claims: Any
    """``ctx.Array("q", slots)`` or None: per item, the stamp of the last map that took it."""
    owner: int = field(default_factory=os.getpid)
    """The process that made the pool: only its maps use it."""
    busy: threading.Lock = field(default_factory=threading.Lock)
    maps: int = 0
    """Maps run on this pool; the k-th stamps the items it takes with k (flags start at 0)."""


#: The pool of :func:`start_pool` (None: none started, or closed).
_STARTED: _Pool | None = None
_STARTED_LOCK = threading.Lock()


def _new_pool(workers: int, start_method: str, slots: int, preload: tuple[str, ...] = ()) -> _Pool:
    ctx = multiprocessing.get_context(start_method)
    claims = ctx.Array("q", slots) if slots else None
    # A forkserver's workers are the server's children, not ours: they watch whichever
    # parent they start with.
    parent = None if start_method == "forkserver" else os.getpid()
    executor = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=ctx,
        initializer=_init_worker,
        initargs=(parent, claims, preload),
    )
    return _Pool(executor, workers, start_method, claims)


def start_pool(
    processes: int | None = None,
    *,
    in_parent: bool = True,
    start_method: StartMethod = "spawn",
    preload: Iterable[str] = (),
) -> bool:
    """Start now the local workers that later maps with these arguments will use.

    ``processes`` and ``in_parent`` count as in :func:`parallel_map` (with ``in_parent`` this
    process is one of the ``processes``); each worker imports the modules named in
    ``preload`` as soon as it is up (an import that fails there is left for the task that
    needs the module to report). A pool already started with the same workers is kept; one
    of another size is closed first. Nothing starts when no worker would remain. Returns
    whether this call started a pool (then the caller owns it and should close it).
    """
    global _STARTED
    _check_processes(processes)
    workers = _workers(processes, in_parent)
    with _STARTED_LOCK:
        current = _STARTED
    if current is not None and (current.owner, current.workers, current.start_method) == (
        os.getpid(),
        workers,
        start_method,
    ):
        return False
    close_pool()
    if workers < 1:
        return False
    pool = _new_pool(workers, start_method, POOL_CLAIM_SLOTS, tuple(preload))
    with _workers_block_sigint():
        for _ in range(workers):  # the executor spawns a worker per submitted task, on demand
            pool.executor.submit(int)
    with _STARTED_LOCK:
        _STARTED = pool
    return True


def close_pool() -> None:
    """Stop the workers of :func:`start_pool` (a no-op if none); not while a map runs on them.

    The workers are idle then, so they are terminated (one still starting up would make this
    process wait for it at exit).
    """
    global _STARTED
    with _STARTED_LOCK:
        pool, _STARTED = _STARTED, None
    if pool is not None and pool.owner == os.getpid():  # a forked child only lets it go
        _stop_workers(pool.executor)
        _retire(pool)


def _retire(pool: _Pool) -> None:
    """Shut ``pool`` down without waiting for it.

    A thread waits instead: it keeps the executor, and so the claim flags in its initializer
    arguments, alive until the workers have ended; a worker still starting up would
    otherwise find their semaphore gone.
    """
    pool.executor.shutdown(wait=False, cancel_futures=True)
    threading.Thread(target=pool.executor.shutdown, name="gatherzoo-pool-end", daemon=True).start()


def _forget(pool: _Pool) -> None:
    """After a failed map on the started pool (now stopped): the next map starts afresh."""
    global _STARTED
    with _STARTED_LOCK:
        if _STARTED is pool:
            _STARTED = None


def _take_started(workers: int, start_method: str, items: int) -> _Pool | None:
    """The started pool, held for one map, if it fits (and is idle); else None."""
    with _STARTED_LOCK:
        pool = _STARTED
    if (
        pool is None
        or pool.owner != os.getpid()  # inherited by a forked child: not its own
        or (pool.workers, pool.start_method) != (workers, start_method)
        or items > len(pool.claims)
        or getattr(pool.executor, "_broken", False)  # a worker died while it was idle
        or not pool.busy.acquire(blocking=False)
    ):
        return None
    return pool


def _local_map(
    fn: Callable[[T], R],
    work: list[T],
    processes: int | None,
    bar: tqdm,
    start_method: str,
    in_parent: bool = False,
) -> list[R]:
    n = _workers(processes, in_parent, len(work))
    if n < 1:  # in_parent with one process left: this one
        return _in_process(fn, work, bar)
    slots = len(work) if in_parent else 0
    pool = _take_started(n, start_method, slots)
    own = pool is None
    if pool is None:
        pool = _new_pool(n, start_method, slots)
    try:
        pool.maps += 1
        results = _run(pool, fn, work, bar, pool.maps if in_parent else 0)
    except BaseException:
        _stop_workers(pool.executor)
        pool.executor.shutdown(wait=True, cancel_futures=True)
        if not own:
            _forget(pool)
        raise
    finally:
        if not own:
            pool.busy.release()
    if own:
        _retire(pool)  # the workers wind down on their own (module docstring)
    return results


def _run(pool: _Pool, fn: Callable[[T], R], work: list[T], bar: tqdm, stamp: int) -> list[R]:
    """The map on ``pool``; ``stamp`` > 0: this process takes items too (``in_parent``)."""
    results: list[Any] = [None] * len(work)
    claims = pool.claims if stamp else None
    # in_parent: one shared flag per item; whoever stamps it first (this process, or a worker
    # when the item reaches it) runs the item, so each runs once and nothing is cancelled.
    with _stop_on_sigterm(pool.executor):
        futures: dict[Future[Any], int]
        with _workers_block_sigint():  # submit starts the workers
            if claims is None:
                futures = {pool.executor.submit(fn, x): i for i, x in enumerate(work)}
            else:
                futures = {
                    pool.executor.submit(_run_claimed, fn, stamp, i, x): i
                    for i, x in enumerate(work)
                }
        pending = set(futures)

        def collect(f: Future[Any]) -> None:
            value = f.result()  # a worker's exception (or a broken pool) is raised here
            if claims is not None:
                ran, value = value
                if not ran:  # this process took the item
                    return
            results[futures[f]] = value
            bar.update(1)

        try:
            if claims is not None:
                for i, x in enumerate(work):
                    if _claim(claims, i, stamp):
                        results[i] = fn(x)
                        bar.update(1)
                    for f in [f for f in pending if f.done()]:
                        pending.discard(f)
                        collect(f)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    collect(f)
        except BaseException:
            for f in pending:
                f.cancel()
            raise
    return results


#: In a worker: the shared claim flags of its pool's items (None without ``in_parent``).
_CLAIMS: Any = None


def _init_worker(parent: int | None, claims: Any, preload: tuple[str, ...] = ()) -> None:
    global _CLAIMS
    _CLAIMS = claims
    _watch_parent(parent)
    for name in preload:
        try:
            importlib.import_module(name)
        except Exception:  # the task that needs the module reports the error
            continue


def _claim(claims: Any, i: int, stamp: int) -> bool:
    """Take item ``i`` for map ``stamp`` unless another process has: True for the taker."""
    with claims.get_lock():
        if claims[i] == stamp:
            return False
        claims[i] = stamp
        return True


def _run_claimed(fn: Callable[[T], R], stamp: int, i: int, x: T) -> tuple[bool, R | None]:
    """A worker's task in an ``in_parent`` map: ``(True, fn(x))``, or ``(False, None)`` when
    the calling process took item ``i``."""
    if not _claim(_CLAIMS, i, stamp):
        return False, None
    return True, fn(x)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's worker processes (running tasks included)."""
    # The executor exposes its processes only as ``_processes`` before Python 3.14.
    processes = dict(getattr(pool, "_processes", None) or {})
    for proc in processes.values():
        if proc.is_alive():
            proc.terminate()


@contextmanager
def _workers_block_sigint() -> Iterator[None]:
    """Processes started inside (the executor's workers, started by ``submit``) inherit this
    thread's signal mask with SIGINT blocked; this thread gets it back, and any SIGINT that
    arrived meanwhile, on exit."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not POSIX
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextmanager
def _stop_on_sigterm(pool: ProcessPoolExecutor) -> Iterator[None]:
    """While active (main thread only): SIGTERM stops ``pool``'s workers, then acts as before."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous is signal.SIG_IGN or previous is None:  # ignored, or set outside Python
        yield
        return
    owner = os.getpid()

    def on_sigterm(signum: int, frame: FrameType | None) -> None:
        if os.getpid() == owner:  # not in a forked child that inherited the handler
            _stop_workers(pool)
        signal.signal(signal.SIGTERM, previous)
        signal.raise_signal(signal.SIGTERM)

    signal.signal(signal.SIGTERM, on_sigterm)
    try:
        yield
    finally:
        if signal.getsignal(signal.SIGTERM) is on_sigterm:
            signal.signal(signal.SIGTERM, previous)


def _watch_parent(parent: int | None) -> None:
    """Worker initializer: exit when the parent process is gone (see the module docstring)."""
    watched = os.getppid() if parent is None else parent
    if os.getppid() != watched:  # the parent died before this worker started
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_SECONDS)
            if os.getppid() != watched:
                os._exit(1)

    threading.Thread(target=watch, name="gatherzoo-parent-watch", daemon=True).start()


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
    remote: Any = ray.remote(num_cpus=1)(_apply)  # a plain function, so builtins work too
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
