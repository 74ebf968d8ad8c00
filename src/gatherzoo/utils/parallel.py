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
* ``backend="ray"``: one ``ray.remote`` task per item (``num_cpus=1`` each) on the cluster
  named by ``RAY_ADDRESS`` when set (:func:`connect_ray`: an address that does not answer is
  a :class:`RayClusterError` at once, not minutes of Ray's retries), else on a local Ray
  started with ``ray.init()``; an already initialised Ray (for example
  ``ray.init(num_cpus=2)`` in a test) is used as is. ``processes``, when given, caps the
  tasks in flight. With the progress bar on, a last line says on how many of the cluster's
  nodes the tasks ran. ``ray`` is an optional dependency (``pip install gatherzoo[ray]``),
  imported only here.

The first exception raised by ``fn`` propagates (remaining local work is cancelled and the
local workers are stopped). On success the call returns as soon as the last result is in:
the workers are told to stop and wind down on their own (their interpreter teardown takes
about 0.2 s with the planner's modules loaded, which the caller need not wait for).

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

import multiprocessing
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from types import FrameType
from typing import Any, Literal, TypeVar

from tqdm import tqdm

from gatherzoo.utils.checks import integer, one_of

__all__ = [
    "BACKENDS",
    "PARENT_POLL_SECONDS",
    "RAY_CONNECT_SECONDS",
    "Backend",
    "RayClusterError",
    "StartMethod",
    "check_ray_address",
    "connect_ray",
    "parallel_map",
    "watch_parent",
]

T = TypeVar("T")
R = TypeVar("R")
Backend = Literal["local", "ray"]
BACKENDS: tuple[Backend, ...] = ("local", "ray")
StartMethod = Literal["spawn", "forkserver", "fork"]
#: How often a local worker checks that its parent is alive (seconds).
PARENT_POLL_SECONDS = 0.5
#: How long a Ray cluster's address may take to accept a connection (seconds).
RAY_CONNECT_SECONDS = 5.0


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
    processes = integer("processes", processes, low=1, optional=True)
    one_of("backend", backend, BACKENDS)
    work = list(items)
    ray = connect_ray() if backend == "ray" else None  # before the bar: a failure is one line
    bar = tqdm(total=len(work), desc=desc, disable=not progress, leave=False)
    try:
        if ray is not None:
            return _ray_map(ray, fn, work, processes, bar)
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


def _local_map(
    fn: Callable[[T], R],
    work: list[T],
    processes: int | None,
    bar: tqdm,
    start_method: StartMethod,
    in_parent: bool,
) -> list[R]:
    n = _workers(processes, in_parent, len(work))
    if n < 1:  # in_parent with one process left: this one
        return _in_process(fn, work, bar)
    ctx = multiprocessing.get_context(start_method)
    claims = ctx.Array("b", len(work)) if in_parent else None
    # A forkserver's workers are the server's children, not ours: they watch whichever
    # parent they start with.
    parent = None if start_method == "forkserver" else os.getpid()
    executor = ProcessPoolExecutor(
        max_workers=n, mp_context=ctx, initializer=_init_worker, initargs=(parent, claims)
    )
    try:
        results = _run(executor, fn, work, bar, claims)
    except BaseException:
        _stop_workers(executor)
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    # The workers wind down on their own; a thread keeps the executor, and so the claim
    # flags in its initializer arguments, alive until they have ended (module docstring).
    executor.shutdown(wait=False, cancel_futures=True)
    threading.Thread(target=executor.shutdown, name="gatherzoo-pool-end", daemon=True).start()
    return results


def _run(
    executor: ProcessPoolExecutor, fn: Callable[[T], R], work: list[T], bar: tqdm, claims: Any
) -> list[R]:
    """The map on ``executor``; with ``claims`` this process takes items too (``in_parent``)."""
    results: list[Any] = [None] * len(work)
    # in_parent: one shared flag per item; whoever sets it first (this process, or a worker
    # when the item reaches it) runs the item, so each runs once and nothing is cancelled.
    with _stop_on_sigterm(executor):
        futures: dict[Future[Any], int]
        with _workers_block_sigint():  # submit starts the workers
            if claims is None:
                futures = {executor.submit(fn, x): i for i, x in enumerate(work)}
            else:
                futures = {executor.submit(_run_claimed, fn, i, x): i for i, x in enumerate(work)}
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
                    if _claim(claims, i):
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


#: In a worker: the shared claim flags of its map's items (None without ``in_parent``).
_CLAIMS: Any = None


def _init_worker(parent: int | None, claims: Any) -> None:
    global _CLAIMS
    _CLAIMS = claims
    watch_parent(parent)


def _claim(claims: Any, i: int) -> bool:
    """Take item ``i`` unless another process has: True for the taker."""
    with claims.get_lock():
        if claims[i]:
            return False
        claims[i] = 1
        return True


def _run_claimed(fn: Callable[[T], R], i: int, x: T) -> tuple[bool, R | None]:
    """A worker's task in an ``in_parent`` map: ``(True, fn(x))``, or ``(False, None)`` when
    the calling process took item ``i``."""
    if not _claim(_CLAIMS, i):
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


def watch_parent(parent: int | None) -> None:
    """Exit this process when its parent (``parent``, default the current one) is gone: the
    worker initializer of the local pool, and of other worker processes of the package."""
    watched = os.getppid() if parent is None else parent
    if os.getppid() != watched:  # the parent died before this worker started
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_SECONDS)
            if os.getppid() != watched:
                os._exit(1)

    threading.Thread(target=watch, name="gatherzoo-parent-watch", daemon=True).start()


class RayClusterError(ConnectionError):
    """The Ray cluster named by an address does not answer (the message says what to check)."""


def check_ray_address(address: str, timeout: float = RAY_CONNECT_SECONDS) -> None:
    """Raise :class:`RayClusterError` unless ``HOST:PORT`` (or ``ray://HOST:PORT``) of
    ``address`` accepts a TCP connection within ``timeout`` seconds.

    ``ray.init`` retries an address that does not answer for minutes; this check fails at
    once. ``"auto"`` and ``"local"`` (Ray's own lookups) are left to Ray.
    """
    if address in ("", "auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    what = (
        f"the Ray cluster at {address!r} (--address or RAY_ADDRESS) does not answer: check "
        f"that its head node runs (`ray status --address {address}` on it), the host and "
        "port, and that RAY_AUTH_MODE and RAY_AUTH_TOKEN match the cluster's"
    )
    if not host or not port.isdigit():
        raise RayClusterError(f"{what}; expected HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise RayClusterError(f"{what} ({exc.strerror or exc})") from exc


def connect_ray(address: str = "", **init: Any) -> Any:
    """``ray``, initialised: the cluster at ``address`` (else ``RAY_ADDRESS``) after
    :func:`check_ray_address`, or a local Ray with the keyword arguments of ``ray.init``.
    An already initialised Ray is used as is."""
    try:
        import ray
    except ModuleNotFoundError as exc:  # pragma: no cover - depends on the install
        raise ModuleNotFoundError(
            "the Ray backend needs the optional dependency ray: pip install 'gatherzoo[ray]'"
        ) from exc
    if ray.is_initialized():
        return ray
    address = address or os.environ.get("RAY_ADDRESS", "")
    if address:
        check_ray_address(address)
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(**{"include_dashboard": False, "log_to_driver": False, **init})
    return ray


def _apply(fn: Callable[[T], R], x: T) -> tuple[str, R]:
    import ray

    return ray.get_runtime_context().get_node_id(), fn(x)


def _ray_map(
    ray: Any, fn: Callable[[T], R], work: list[T], processes: int | None, bar: tqdm
) -> list[R]:
    remote: Any = ray.remote(num_cpus=1)(_apply)  # a plain function, so builtins work too
    nodes: set[str] = set()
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
                node, results[index.pop(ref)] = ray.get(ref)
                nodes.add(node)
                bar.update(1)
    except BaseException:
        for ref in inflight:
            ray.cancel(ref)
        raise
    if not bar.disable:
        bar.write(f"ray: {len(work)} tasks ran on {len(nodes)} node(s)", file=sys.stderr)
    return results
