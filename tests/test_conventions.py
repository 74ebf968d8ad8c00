"""Command-line conventions: ``gatherzoo --version``, ``--help`` exits 0 for every command,
every subcommand and every module that runs with ``python -m``, and a closed output pipe ends a
command quietly."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import gatherzoo
from gatherzoo.commands import cli

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_version_prints_the_package_version_and_exits_0(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert gatherzoo.__version__ == version
    assert capsys.readouterr().out.strip() == f"gatherzoo {version}"


def _command_paths() -> list[tuple[str, ...]]:
    """Every command and subcommand of the parser (``("map", "info")`` ...)."""
    paths: list[tuple[str, ...]] = [()]

    def walk(parser: argparse.ArgumentParser, prefix: tuple[str, ...]) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    paths.append((*prefix, name))
                    walk(sub, (*prefix, name))

    walk(cli.build_parser(), ())
    return paths


COMMAND_PATHS = _command_paths()


def test_every_command_is_walked():
    assert {("evaluate",), ("policies",), ("map", "info")} <= set(COMMAND_PATHS)


@pytest.mark.parametrize("path", COMMAND_PATHS, ids=lambda p: " ".join(p) or "gatherzoo")
def test_help_exits_0(path, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main([*path, "--help"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.startswith("usage: gatherzoo")


def _module_mains() -> list[str]:
    """The modules of src/ with a ``__main__`` guard, and the package (``__main__.py``)."""
    found = []
    for path in sorted((SRC / "gatherzoo").rglob("*.py")):
        if re.search(r'^if __name__ == "__main__":', path.read_text(), re.MULTILINE):
            module = ".".join(path.relative_to(SRC).with_suffix("").parts)
            found.append(module.removesuffix(".__main__"))
    return found


MODULES = _module_mains()


def test_the_modules_found_include_mapgen_and_the_package():
    assert {"gatherzoo", "gatherzoo.grid.mapgen", "gatherzoo.commands.cli"} <= set(MODULES)


@pytest.mark.parametrize("module", MODULES)
def test_python_m_help_exits_0(module):
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"}
    done = subprocess.run(
        [sys.executable, "-m", module, "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("usage:")


def test_a_reader_that_goes_away_ends_the_command_quietly():
    read, write = os.pipe()
    os.close(read)  # every write of the child now fails with EPIPE
    try:
        run = subprocess.run(
            [sys.executable, "-m", "gatherzoo", "policies"],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=300,
        )
    finally:
        os.close(write)
    assert run.returncode == cli.BROKEN_PIPE_EXIT, run.stderr
    assert "Traceback" not in run.stderr and "BrokenPipeError" not in run.stderr
