"""Stopped runs: outputs are atomic and marked complete last; SIGINT and SIGTERM end cleanly.

A folder that a command writes is complete exactly when it holds ``COMPLETE``
(:class:`gatherzoo.utils.io.OutputFolder`), and each file in it is whole
(:func:`gatherzoo.utils.io.atomic_path`). The subprocess cases stop real runs of ``evaluate``
and ``reproduce`` on ``tiny`` while their episodes run, with enough episodes that they cannot
finish first, and check the exit status (130 for SIGINT, 143 for SIGTERM), the single line on
stderr, and that no traceback and no leaked-semaphore warning appear.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from gatherzoo.commands import cli
from gatherzoo.utils.io import COMPLETE, OutputFolder, atomic_path, partial_name

SRC = str(Path(cli.__file__).resolve().parents[2])


# ------------------------------------------------------------------------- the writers
def test_a_folder_is_marked_complete_last_and_lists_its_files(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out) as folder:
        folder.write_text("a.json", "{}\n")
        with folder.file("sub/b.csv") as tmp:
            assert not (out / COMPLETE).exists() and tmp.suffix == ".csv"
            tmp.write_text("x\n")
        assert not (out / COMPLETE).exists()
    assert (out / COMPLETE).read_text().splitlines() == ["a.json", "sub/b.csv"]
    assert sorted(p.name for p in out.rglob("*")) == [COMPLETE, "a.json", "b.csv", "sub"]


def test_a_stop_while_writing_leaves_no_marker_and_no_partial_file(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out) as folder:  # a complete earlier run
        folder.write_text("a.json", "old\n")
    with pytest.raises(KeyboardInterrupt), OutputFolder(out) as folder:
        assert not (out / COMPLETE).exists()  # removed before anything is replaced
        folder.write_text("a.json", "new\n")
        with folder.file("b.csv") as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert sorted(p.name for p in out.iterdir()) == ["a.json"]
    assert (out / "a.json").read_text() == "new\n"


def test_an_atomic_file_keeps_the_old_content_until_the_new_one_is_whole(tmp_path):
    p = tmp_path / "fig.png"
    p.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(p) as tmp:
        assert tmp == partial_name(p) and tmp.name == ".fig.partial.png"
        tmp.write_bytes(b"ne")
        assert p.read_bytes() == b"old"
        raise RuntimeError("stopped")
    assert p.read_bytes() == b"old" and not partial_name(p).exists()


#: Runs ``reproduce`` on tiny with its figures replaced by a SIGTERM to itself: the signal
#: arrives after ``results.json``, ``episodes.csv`` and ``table.md`` are written.
STOPPED_WHILE_WRITING = """
import os, signal, sys, time
from pathlib import Path
import gatherzoo.figures.experiment as figures
from gatherzoo.commands import cli

def stopped(results, out):
    assert (Path(out) / "results.json").is_file()
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(30)  # the handler ends the process meanwhile
    sys.exit("SIGTERM did not stop the command")

figures.experiment_figures = stopped
argv = ["reproduce", "--scenario", "tiny", "--trials", "1", "--processes", "1", "--out"]
sys.exit(cli.main([*argv, sys.argv[1]]))
"""


def test_sigterm_while_reproduce_writes_leaves_the_folder_incomplete(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-c", STOPPED_WHILE_WRITING, str(out)],
        capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=SRC), timeout=300,
        check=False,
    )  # fmt: skip
    assert proc.returncode == 143, proc.stderr
    assert _last_line(proc.stderr).startswith("gatherzoo reproduce: stopped by SIGTERM")
    assert "Traceback" not in proc.stderr
    assert (out / "results.json").is_file() and (out / "table.md").is_file()
    assert not (out / COMPLETE).exists()
    assert not list(out.glob(".*.partial*"))


def test_a_finished_run_is_marked_complete(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["evaluate", "--scenario", "tiny", "--policy", "greedy", "--episodes", "1"]
    assert cli.main([*argv, "--processes", "1", "--out", str(out)]) == 0
    assert (out / COMPLETE).read_text().splitlines() == ["episodes.csv", "summary.json"]


# ---------------------------------------------------------------------- real signals
COMMANDS = {
    "evaluate": ["evaluate", "--scenario", "tiny", "--policy", "greedy", "--episodes", "5000"],
    "reproduce": ["reproduce", "--scenario", "tiny", "--trials", "500"],
}


def _stop_while_running(tmp_path: Path, command: str, sig: int) -> tuple[int, str, Path]:
    """Start ``command``, send ``sig`` to its process group once its first episode is done
    (its progress bar counts one), and return its exit status, stderr and output folder."""
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=SRC)
    proc = subprocess.Popen(
        [sys.executable, "-m", "gatherzoo.commands.cli", *COMMANDS[command], "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
        start_new_session=True,  # its own process group: the signal reaches workers as Ctrl-C
    )
    assert proc.stderr is not None
    err = bytearray()

    def drain() -> None:
        while chunk := os.read(proc.stderr.fileno(), 4096):  # type: ignore[union-attr]
            err.extend(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    deadline = time.monotonic() + 240
    while not re.search(rb"\| [1-9]\d*/\d+ \[", err) and proc.poll() is None:
        assert time.monotonic() < deadline, bytes(err).decode(errors="replace")
        time.sleep(0.2)
    assert proc.poll() is None, bytes(err).decode(errors="replace")  # still running
    os.killpg(proc.pid, sig)
    code = proc.wait(timeout=60)
    reader.join(timeout=30)
    deadline = time.monotonic() + 10
    while _group_alive(proc.pid):  # the workers (and the resource tracker) end with it
        assert time.monotonic() < deadline, "a process of the stopped command outlived it"
        time.sleep(0.1)
    return code, bytes(err).decode(errors="replace"), out


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _last_line(err: str) -> str:
    return [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()][-1]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_sigterm_during_a_run_leaves_no_complete_folder_and_no_semaphore(tmp_path, command):
    code, err, out = _stop_while_running(tmp_path, command, signal.SIGTERM)
    assert code == 143, err
    assert "Traceback" not in err and "leaked semaphore" not in err, err
    assert _last_line(err).startswith(f"gatherzoo {command}: stopped by SIGTERM"), err
    assert not out.exists() or not (out / COMPLETE).exists()


def test_sigint_exits_130_in_one_line(tmp_path):
    code, err, out = _stop_while_running(tmp_path, "evaluate", signal.SIGINT)
    assert code == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "leaked semaphore" not in err, err
    assert _last_line(err).startswith("gatherzoo evaluate: stopped by SIGINT"), err
    assert not out.exists() or not (out / COMPLETE).exists()
