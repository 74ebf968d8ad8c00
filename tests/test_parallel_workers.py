"""Local ``parallel_map`` workers end with their parent (SIGTERM and SIGKILL of the parent)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import gatherzoo
from gatherzoo.utils.parallel import parallel_map

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals and re-parenting")

#: Generous bounds (seconds) for a loaded machine; the test never asserts on speed below them.
START_BOUND = 120.0
END_BOUND = 60.0

SCRIPT = """
import os
import sys
import time
from pathlib import Path

from gatherzoo.utils.parallel import parallel_map


def nap(x):
    (Path(sys.argv[1]) / str(os.getpid())).write_text(str(x))
    time.sleep(600)
    return x


if __name__ == "__main__":
    parallel_map(nap, range(2), processes=2, progress=False)
"""


def _alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie left for its reaper counts as ended)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - a foreign process reused the pid
        return True
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:  # it ended just now, or there is no /proc (not Linux)
        return not Path("/proc/self").exists()
    return text.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def _poll(condition, bound: float) -> bool:
    deadline = time.monotonic() + bound
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_workers_end_when_the_parent_is_signalled(tmp_path: Path, sig: signal.Signals) -> None:
    script = tmp_path / "nap.py"
    script.write_text(SCRIPT)
    marks = tmp_path / "workers"
    marks.mkdir()
    src = str(Path(gatherzoo.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    log = (tmp_path / "stderr.txt").open("w")
    parent = subprocess.Popen(
        [sys.executable, str(script), str(marks)], env=env, stdout=log, stderr=log
    )
    workers: list[int] = []
    try:
        started = _poll(
            lambda: len(list(marks.iterdir())) == 2 or parent.poll() is not None, START_BOUND
        )
        workers = [int(p.name) for p in marks.iterdir()]
        assert started and len(workers) == 2 and parent.poll() is None, (
            tmp_path / "stderr.txt"
        ).read_text()
        assert all(_alive(pid) for pid in workers)
        parent.send_signal(sig)
        assert parent.wait(timeout=END_BOUND) == -sig  # the signal still ends the parent
        gone = _poll(lambda: not any(_alive(pid) for pid in workers), END_BOUND)
        assert gone, f"workers still running: {[pid for pid in workers if _alive(pid)]}"
    finally:
        log.close()
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        for pid in workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


def _double(x: int) -> int:
    return 2 * x


def test_the_sigterm_handler_is_restored_after_a_local_map() -> None:
    before = signal.getsignal(signal.SIGTERM)
    assert parallel_map(_double, [1, 2, 3], processes=2, progress=False) == [2, 4, 6]
    assert signal.getsignal(signal.SIGTERM) is before


DYING_WORKER = """
import multiprocessing
import os
import time

from gatherzoo.utils.parallel import parallel_map


def item(x):
    if multiprocessing.parent_process() is not None:
        os._exit(3)  # a worker dies abruptly on the first item it runs
    time.sleep(0.2)
    return x


if __name__ == "__main__":
    try:
        parallel_map(item, range(12), processes=2, progress=False, in_parent=True)
    except Exception as exc:
        print(type(exc).__name__)
"""


def test_a_dead_worker_of_an_in_parent_map_raises_instead_of_hanging(tmp_path: Path) -> None:
    # The calling process runs items beside the worker; when the worker dies, the map must
    # end with the pool's error (no future may stay pending forever).
    script = tmp_path / "dying.py"
    script.write_text(DYING_WORKER)
    src = str(Path(gatherzoo.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run(
        [sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=START_BOUND
    )
    assert done.stdout.strip() == "BrokenProcessPool", done.stdout + done.stderr
