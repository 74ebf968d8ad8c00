"""Every module of the package imports on its own, as a user's first import would.

A module imported first can hide an import circle or a missing import that another order
would trip over. A fresh interpreter imports each module with no module of the package
loaded before it (third-party packages stay loaded, so the check costs seconds, not minutes).
"""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import pytest

import gatherzoo

MODULES = sorted(m.name for m in pkgutil.walk_packages(gatherzoo.__path__, "gatherzoo."))

_EACH_ALONE = """
import importlib, json, sys, traceback
failed = {}
for name in json.loads(sys.argv[1]):
    for loaded in [m for m in sys.modules if m == "gatherzoo" or m.startswith("gatherzoo.")]:
        del sys.modules[loaded]
    try:
        importlib.import_module(name)
    except Exception:
        failed[name] = traceback.format_exc(limit=-3)
print(json.dumps(failed))
"""


def test_the_package_has_its_layers_and_nothing_loose_at_the_top():
    for layer in ("grid", "utils", "scenario", "mission", "planner", "policies", "learning"):
        assert f"gatherzoo.{layer}" in MODULES
    packages = {m.name for m in pkgutil.iter_modules(gatherzoo.__path__) if m.ispkg}
    loose = {m.name for m in pkgutil.iter_modules(gatherzoo.__path__)} - packages
    # __main__ is Python's entry of ``python -m gatherzoo`` (the CLI), not a module of its own
    assert loose == {"data_gathering_v0", "__main__"}, loose


@pytest.mark.slow
def test_every_module_imports_with_none_of_the_package_loaded_before_it():
    run = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", _EACH_ALONE, json.dumps(MODULES)],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    failed = json.loads(run.stdout.strip().splitlines()[-1])
    assert len(MODULES) > 80
    assert not failed, "\n".join(f"{name}:\n{tb}" for name, tb in failed.items())
