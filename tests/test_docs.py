"""Every module path that README.md, docs/*.md and the folder READMEs name exists in this
checkout, and so does every file their relative links point to.

Checked without importing anything, from the files on disk:

* dotted names ``gatherzoo.x.y``: the longest prefix that is a module or package under
  ``src/gatherzoo/`` (or a data package of ``[tool.setuptools.package-dir]``); what follows it
  must be a name the module defines at its top level (``def``, ``class``, an assignment or an
  import, read with :mod:`ast`), and a name after a class one its class defines;
* file paths with a folder, ``src/gatherzoo/x/y.py``, ``train/ppo.py``, ``planner/collectors.py``:
  a file from the repository root, from ``src/`` or from ``src/gatherzoo/``;
* the first column of the module table of docs/planner.md: modules of ``gatherzoo.planner``;
* relative Markdown links ``[text](path)``: a file or folder from the page's own folder.

A dotted name ending in a file suffix (``gatherzoo.json``, a file inside a policy zip) is a
file name, not a module, and is left alone.
"""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = SRC / "gatherzoo"
DOCS = sorted(
    [
        ROOT / "README.md",
        *(ROOT / "docs").glob("*.md"),
        ROOT / "policies" / "README.md",
        ROOT / "train" / "README.md",
    ]
)

DOTTED = re.compile(r"(?<![\w./-])gatherzoo(?:\.[A-Za-z_]\w*)+")
FILE_PATH = re.compile(r"(?<![\w./-])((?:[A-Za-z_][\w-]*/)+[A-Za-z_]\w*\.py)\b")
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
FILE_SUFFIXES = {"json", "toml", "yaml", "yml", "md", "txt", "csv", "zip", "png", "gif", "npy"}


@cache
def data_packages() -> dict[str, Path]:
    """The data-only packages that pyproject.toml maps onto top-level folders."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    section = text.split("[tool.setuptools.package-dir]", 1)[1].split("\n[", 1)[0]
    pairs = re.findall(r'^"(gatherzoo\.[\w.]+)"\s*=\s*"([^"]+)"', section, re.MULTILINE)
    return {name: ROOT / folder for name, folder in pairs}


def module_file(parts: tuple[str, ...]) -> Path | None:
    """The source file of module ``gatherzoo.<parts>`` (a package's ``__init__.py``), or None."""
    base = PACKAGE.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


@cache
def top_level(path: Path) -> dict[str, ast.AST]:
    """The names a module defines at its top level, with the node that defines each."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: dict[str, ast.AST] = {}

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                names[node.name] = node
            elif isinstance(node, ast.Assign):
                for target in node.targets:
                    for sub in ast.walk(target):
                        if isinstance(sub, ast.Name):
                            names[sub.id] = node
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                names[node.target.id] = node
            elif isinstance(node, ast.Import | ast.ImportFrom):
                for alias in node.names:
                    names[(alias.asname or alias.name).split(".")[0]] = node
            elif isinstance(node, ast.If | ast.Try):  # TYPE_CHECKING blocks, fallbacks
                visit(node.body)
                visit(node.orelse)

    visit(tree.body)
    return names


def class_defines(node: ast.ClassDef, name: str) -> bool:
    """Whether a class body defines ``name`` (a method, a nested class or a field)."""
    for stmt in node.body:
        if isinstance(stmt, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            defined = [stmt.name]
        elif isinstance(stmt, ast.AnnAssign):
            defined = [stmt.target.id] if isinstance(stmt.target, ast.Name) else []
        elif isinstance(stmt, ast.Assign):
            defined = [t.id for t in stmt.targets if isinstance(t, ast.Name)]
        else:
            defined = []
        if name in defined:
            return True
    return False


def dotted_exists(name: str) -> bool:
    """Whether ``gatherzoo.x.y[.attr[.member]]`` names a module, or what a module defines."""
    if name in data_packages():
        return data_packages()[name].is_dir()
    parts = tuple(name.split(".")[1:])
    for cut in range(len(parts), -1, -1):
        path = module_file(parts[:cut])
        if path is None:
            continue
        rest = parts[cut:]
        if not rest:
            return True
        node = top_level(path).get(rest[0])
        if node is None:
            return False
        if len(rest) > 1 and isinstance(node, ast.ClassDef):
            return class_defines(node, rest[1])
        return True
    return False


def path_exists(path: str) -> bool:
    return any((base / path).is_file() for base in (ROOT, SRC, PACKAGE))


def planner_table_names(text: str) -> list[str]:
    """First-column names of the table under docs/planner.md's "## Modules" heading."""
    section = text.split("\n## Modules\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^\| `([\w.]+)` \|", section, re.MULTILINE)


def missing_names(text: str) -> list[str]:
    """The module names and file paths of ``text`` that do not exist in this checkout."""
    missing = []
    for name in sorted(set(DOTTED.findall(text))):
        if name.rsplit(".", 1)[1] in FILE_SUFFIXES:
            continue
        if not dotted_exists(name):
            missing.append(name)
    missing += [p for p in sorted(set(FILE_PATH.findall(text))) if not path_exists(p)]
    return missing


def broken_links(text: str, folder: Path) -> list[str]:
    """The relative link targets of ``text`` that do not exist from ``folder``."""
    targets = [t for t in LINK.findall(text) if "://" not in t and not t.startswith("mailto:")]
    return [t for t in targets if not (folder / t).exists()]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_path_a_page_names_exists(doc):
    assert missing_names(doc.read_text(encoding="utf-8")) == []


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_of_a_page_exists(doc):
    assert broken_links(doc.read_text(encoding="utf-8"), doc.parent) == []


def test_the_planner_page_names_only_planner_modules_that_exist():
    names = planner_table_names((ROOT / "docs" / "planner.md").read_text(encoding="utf-8"))
    assert len(names) >= 10
    full = [n if n.startswith("gatherzoo.") else f"gatherzoo.planner.{n}" for n in names]
    assert [n for n in full if not dotted_exists(n)] == []


def test_a_made_up_path_is_reported():
    text = (
        "`gatherzoo.planner.estimate` and `gatherzoo.planner.estimate.ROUTES` exist, "
        "`gatherzoo.planner.alg3`, `gatherzoo.grid.fmm.no_such_function`, "
        "`src/gatherzoo/made/up.py` and `planner/nowhere.py` do not; "
        "`gatherzoo.json` is a file name and `planner/collectors.py` a real file."
    )
    assert missing_names(text) == [
        "gatherzoo.grid.fmm.no_such_function",
        "gatherzoo.planner.alg3",
        "planner/nowhere.py",
        "src/gatherzoo/made/up.py",
    ]


def test_a_broken_link_is_reported():
    text = "[a](planner.md), [b](nowhere.md), [c](https://example.org/x.md), [d](layout.md#types)"
    assert broken_links(text, ROOT / "docs") == ["nowhere.md"]


def test_class_members_and_data_packages_resolve():
    assert dotted_exists("gatherzoo.scenario.config.Scenario.steps")
    assert not dotted_exists("gatherzoo.scenario.config.Scenario.no_such_member")
    assert dotted_exists("gatherzoo.project_envs")
    assert dotted_exists("gatherzoo.parallel_env")
