"""The built package: a wheel and an sdist carry envs/, maps/ and the published policies, and an
installed wheel works from outside the repository (scenarios, maps and policies found inside the
package)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tarfile
import textwrap
import zipfile
from pathlib import Path

import pytest

from gatherzoo.grid.maps import MAPS_DIR
from gatherzoo.scenario.config import ENVS_DIR
from gatherzoo.utils import project_files

ROOT = Path(__file__).resolve().parents[1]
#: What the build reads: pyproject.toml names README.md and LICENSE; setup.py lists packages.
BUILD_INPUTS = (
    "pyproject.toml",
    "setup.py",
    "README.md",
    "LICENSE",
    "src",
    "envs",
    "maps",
    "policies",
)
SKIP = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")


def _project_files(folder: str) -> set[str]:
    return {p.name for p in (ROOT / folder).iterdir() if p.is_file()}


def _published() -> list[str]:
    """The files of policies/ that pyproject.toml ships (its package-data)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    files: list[str] = meta["tool"]["setuptools"]["package-data"]["gatherzoo.project_policies"]
    return files


def test_the_published_policies_are_the_generalist_and_the_best_on_tiny():
    files = _published()
    assert all((ROOT / "policies" / f).is_file() for f in files)
    names = sorted({f.split(".")[0] for f in files})
    assert names == ["generalist", "ppo-macro-smdp-tiny-workers"]
    for name in names:  # each with its card, its figures and its frame
        assert {f"{name}.{ext}" for ext in ("zip", "md", "eval.json", "png")} <= set(files)


def _modules() -> set[str]:
    src = ROOT / "src"
    return {
        p.relative_to(src).as_posix()
        for p in (src / "gatherzoo").rglob("*")
        if p.suffix == ".py" or p.name == "py.typed"
    }


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``python -m build`` on a copy of the build inputs: an sdist, then a wheel built from it."""
    work = tmp_path_factory.mktemp("build")
    tree = work / "gatherzoo"
    tree.mkdir()
    for name in BUILD_INPUTS:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, tree / name, ignore=SKIP)
        else:
            shutil.copy2(src, tree / name)
    out = work / "dist"
    run = subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(tree)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return out


def test_checkout_reads_its_own_envs_and_maps():
    assert project_files.checkout_root() == ROOT
    assert ENVS_DIR == ROOT / "envs" and MAPS_DIR == ROOT / "maps"
    with pytest.raises(ValueError, match="project folder 'docs': expected one of"):
        project_files.project_folder("docs")  # type: ignore[arg-type]


def test_wheel_and_sdist_carry_every_scenario_map_and_module(dist: Path):
    envs, maps = _project_files("envs"), _project_files("maps")
    assert {"tiny.toml", "paper-a.toml"} <= envs and {"tiny.map", "paper-a.map"} <= maps
    (wheel,) = dist.glob("gatherzoo-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    in_wheel = {n.rsplit("/", 1)[-1] for n in names if n.startswith("gatherzoo/project_envs/")}
    assert in_wheel == envs
    in_wheel = {n.rsplit("/", 1)[-1] for n in names if n.startswith("gatherzoo/project_maps/")}
    assert in_wheel == maps
    prefix = "gatherzoo/project_policies/"
    in_wheel = {n.removeprefix(prefix) for n in names if n.startswith(prefix)}
    assert in_wheel == set(_published())  # only those: the other policies stay in the checkout
    missing = _modules() - names
    assert not missing, f"modules missing from the wheel: {sorted(missing)}"
    entry = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    with zipfile.ZipFile(wheel) as z:
        assert "gatherzoo = gatherzoo.commands.cli:main" in z.read(entry).decode()
    (sdist,) = dist.glob("gatherzoo-*.tar.gz")
    with tarfile.open(sdist) as t:
        members = {m.name.split("/", 1)[1] for m in t.getmembers() if "/" in m.name}
    assert {f"envs/{n}" for n in envs} <= members and {f"maps/{n}" for n in maps} <= members
    assert {f"src/{m}" for m in _modules()} <= members
    assert {f"policies/{n}" for n in _published()} <= members


INSTALLED = textwrap.dedent(
    """
    import json, sys
    from pathlib import Path
    import gatherzoo
    from gatherzoo.utils import project_files
    from gatherzoo.grid.maps import MAPS_DIR
    from gatherzoo.scenario.config import ENVS_DIR
    env = gatherzoo.parallel_env("paper-a")
    obs, infos = env.reset(seed=3)
    sc = gatherzoo.load_scenario("small-rooms")
    print(json.dumps({
        "package": gatherzoo.__file__,
        "checkout": project_files.checkout_root() is not None,
        "envs": str(ENVS_DIR), "maps": str(MAPS_DIR),
        "scenarios": gatherzoo.list_scenarios(),
        "agents": len(obs), "paper_a_map": str(env.unwrapped.scenario.map_path),
        "small_rooms": [str(sc.map_path), list(sc.grid.shape)],
    }))
    """
)


@pytest.mark.slow
def test_installed_wheel_works_from_another_folder(dist: Path, tmp_path: Path):
    import json

    target, cwd = tmp_path / "site", tmp_path / "elsewhere"
    cwd.mkdir()
    (wheel,) = dist.glob("gatherzoo-*.whl")
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index"]
    subprocess.run([*pip, "--target", str(target), str(wheel)], check=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(target)

    def run(argv: list[str]) -> subprocess.CompletedProcess[str]:
        return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, check=False)

    res = run([sys.executable, "-c", INSTALLED])
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout)
    package = target / "gatherzoo"
    assert Path(out["package"]) == package / "__init__.py" and not out["checkout"]
    assert Path(out["envs"]) == package / "project_envs"
    assert Path(out["maps"]) == package / "project_maps"
    assert out["scenarios"] == sorted(p.stem for p in ENVS_DIR.glob("*.toml"))
    assert out["agents"] == 20 and Path(out["paper_a_map"]) == package / "project_maps/paper-a.map"
    assert out["small_rooms"] == [str(package / "project_maps/small-rooms.map"), [40, 40]]

    plan_argv = ["plan", "--scenario", "tiny", "--out", "D", "--processes", "1", "--json"]
    res = run([str(target / "bin" / "gatherzoo"), *plan_argv, "--no-progress"])
    assert res.returncode == 0, res.stderr[-3000:]
    plan = json.loads(res.stdout)
    assert plan["chosen"]["partition"] in ("BAP", "PAP", "RAP")
    assert (cwd / "D" / "plan.json").is_file() and (cwd / "D" / "segments.npy").is_file()

    # The published policies by name, from the package (the train extra is in this venv).
    res = run([str(target / "bin" / "gatherzoo"), "policies", "--json"])
    assert res.returncode == 0, res.stderr[-3000:]
    rows = json.loads(res.stdout)
    assert [r["name"] for r in rows] == ["generalist", "ppo-macro-smdp-tiny-workers"]
    assert rows[0]["policy"] == str(package / "project_policies" / "generalist.zip")
    evaluate = ["evaluate", "--scenario", "tiny", "--set", "t_mission=20", "--policy",
                "generalist", "--episodes", "1", "--processes", "1", "--out", "E",
                "--json"]  # fmt: skip
    res = run([str(target / "bin" / "gatherzoo"), *evaluate])
    assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads(res.stdout)["policy"] == "generalist"
    res = run([str(target / "bin" / "gatherzoo"), "--version"])
    assert res.returncode == 0 and res.stdout.startswith("gatherzoo ")

    res = run([sys.executable, "-m", "gatherzoo.grid.mapgen"])
    assert res.returncode == 2 and "not run from a source checkout" in res.stderr
    assert not list((package / "project_maps").glob("*.tmp"))
