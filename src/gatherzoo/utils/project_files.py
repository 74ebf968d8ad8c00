"""Where the project's scenario files and maps are found (the scenarios of paper Sect. 7).

The repository keeps them in top-level folders: ``envs/`` (``NAME.toml``, read by
:mod:`gatherzoo.scenario.config`), ``maps/`` (``NAME.map``, read by :mod:`gatherzoo.grid.maps`,
written by ``python -m gatherzoo.grid.mapgen``) and ``policies/`` (saved learned policies with
their model cards, named by :mod:`gatherzoo.policies.registry`). Which copy is used, in this
order:

1. **A source checkout** -- this package lies in ``src/gatherzoo`` beside a ``pyproject.toml``
   whose project is ``gatherzoo`` (an editable install, or ``PYTHONPATH=src``): the checkout's
   own folders (every committed policy among them). A worktree thus always reads (and
   ``mapgen`` writes) its own files, whatever else is installed in the interpreter.
2. **An installed wheel or sdist** -- the copies the build put inside the package. In
   ``pyproject.toml``, setuptools' ``package-dir`` maps the top-level folders onto the
   data-only subpackages ``gatherzoo.project_envs``, ``gatherzoo.project_maps`` and
   ``gatherzoo.project_policies``, and ``package-data`` carries their files (of ``policies/``,
   only the published ones that ``pyproject.toml`` names: the wheel stays small); they are
   located with :mod:`importlib.resources` (as folders on disk: the package does not run from
   a zip archive).

The choice of a mapping over a copying build step keeps one copy of each file in the
repository and needs no code at build time.
"""

from __future__ import annotations

import functools
import importlib.resources
import sys
from pathlib import Path
from typing import Literal

from gatherzoo.utils.checks import one_of

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["PACKAGED", "ProjectFolder", "checkout_root", "project_folder"]

ProjectFolder = Literal["envs", "maps", "policies"]

#: The subpackage of ``gatherzoo`` that carries each top-level folder in a built package.
PACKAGED: dict[ProjectFolder, str] = {
    "envs": "project_envs",
    "maps": "project_maps",
    "policies": "project_policies",
}


@functools.cache
def checkout_root() -> Path | None:
    """The repository root when this package runs from its source checkout, else ``None``."""
    package = Path(__file__).resolve().parent.parent  # utils/ -> gatherzoo/
    if package.parent.name != "src":
        return None
    root = package.parent.parent
    try:
        meta = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    return root if meta.get("project", {}).get("name") == "gatherzoo" else None


def project_folder(kind: ProjectFolder) -> Path:
    """The folder holding the project's ``envs/``, ``maps/`` or ``policies/`` files (see the
    module doc)."""
    one_of("project folder", kind, sorted(PACKAGED))
    root = checkout_root()
    if root is not None:
        return root / kind
    found = importlib.resources.files("gatherzoo").joinpath(PACKAGED[kind])
    if not isinstance(found, Path):  # pragma: no cover - a zip import
        raise RuntimeError(
            f"gatherzoo's {kind}/ files are inside {found!r}: install the package into a "
            "folder (pip install), not a zip archive"
        )
    return found
