"""Every ```python block of README.md and of the docs pages with runnable snippets (``PAGES``)
runs as written, from the repository root.

Each block runs in a fresh interpreter (this one's executable, this checkout's ``src`` first
on the path) within a budget of ``BUDGET_S`` seconds; a block that starts a local Ray is
marked slow. Blocks whose client is not installed are skipped, naming the missing module.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The pages whose ```python blocks run as written (other pages' blocks show API calls on
#: placeholders or minutes-long runs).
PAGES = ("README.md", "docs/usage.md", "docs/clients.md")
BUDGET_S = 300
FENCE = re.compile(r"^```python\n(.*?)^```", re.DOTALL | re.MULTILINE)
CLIENTS = ("ray", "torchrl", "tianshou", "sb3_contrib")  # optional extras the blocks import


def blocks(page: str) -> list[tuple[int, str]]:
    """(line number, code) of each ```python block of a page."""
    text = (ROOT / page).read_text(encoding="utf-8")
    return [(text[: m.start()].count("\n") + 1, m.group(1)) for m in FENCE.finditer(text)]


def params() -> list:
    out = []
    for page in PAGES:
        for line, code in blocks(page):
            ray = re.search(r"^import ray\b", code, re.MULTILINE)
            marks = [pytest.mark.slow] if ray else []
            out.append(pytest.param(code, id=f"{page}:{line}", marks=marks))
    return out


def test_the_readme_has_a_short_example():
    (_, code), *_ = blocks("README.md")
    assert len(code.splitlines()) <= 12


def test_the_clients_page_has_a_snippet_for_every_client():
    code = "\n".join(c for _, c in blocks("docs/clients.md"))
    assert len(blocks("docs/clients.md")) >= 4
    for module in ("gatherzoo.learning.sb3", "ray", "torchrl", "tianshou"):
        assert re.search(rf"^(from|import) {re.escape(module)}\b", code, re.MULTILINE), module


@pytest.mark.parametrize("code", params())
def test_readme_block_runs(code):
    for module in CLIENTS:
        imported = re.search(rf"^(from|import) {module}\b", code, re.MULTILINE)
        if imported and importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} is not installed")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    env.setdefault("MPLBACKEND", "Agg")
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=BUDGET_S,
    )
    assert proc.returncode == 0, f"block failed:\n{code}\n--- stderr ---\n{proc.stderr}"
    assert proc.stdout.strip() or "print(" not in code, "the block printed nothing"
