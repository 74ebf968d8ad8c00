"""Every script of ``train/`` imports and answers ``--help`` (the real runs are smoke-tested in
``test_train.py`` and ``test_rllib.py`` with tiny budgets)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(p.name for p in (ROOT / "train").glob("*.py"))


def test_every_script_is_listed():
    assert {"ppo.py", "bc.py", "publish.py", "table.py", "rllib_ppo.py", "tune.py"} <= set(SCRIPTS)


@pytest.mark.parametrize("name", SCRIPTS)
def test_script_help(name):
    done = subprocess.run(
        [sys.executable, str(ROOT / "train" / name), "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "usage" in done.stdout.lower()
