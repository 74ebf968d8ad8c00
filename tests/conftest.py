"""Shared test helpers: the real ROS maps of ``../shared/maps`` and their MANIFEST.

The real maps live in the shared folder beside the repository (CI has
``../shared`` beside the clone too). Tests over them skip cleanly when the folder is absent.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pytest

SHARED_MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"


@dataclass(frozen=True)
class ManifestRow:
    """One row of ``MANIFEST.md``: a real map's stated size and free-cell counts."""

    name: str
    width: int
    height: int
    resolution: float
    free: int
    largest: int


def _int(text: str) -> int:
    return int(re.match(r"\s*([\d,]+)", text).group(1).replace(",", ""))  # type: ignore[union-attr]


def read_manifest(folder: Path = SHARED_MAPS) -> dict[str, ManifestRow]:
    """Parse the table of ``MANIFEST.md`` (the first number of each count cell)."""
    rows: dict[str, ManifestRow] = {}
    for line in (folder / "MANIFEST.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        size = re.fullmatch(r"(\d+)\s*x\s*(\d+)", cells[1]) if len(cells) >= 6 else None
        if size is None:
            continue
        rows[cells[0]] = ManifestRow(
            name=cells[0],
            width=int(size.group(1)),
            height=int(size.group(2)),
            resolution=float(cells[2]),
            free=_int(cells[3]),
            largest=_int(cells[4]),
        )
    return rows


def have_shared_maps() -> bool:
    return (SHARED_MAPS / "MANIFEST.md").is_file()


@pytest.fixture(scope="session")
def shared_maps() -> Path:
    """The folder of real maps; skips the test when ``../shared/maps`` is absent."""
    if not have_shared_maps():
        pytest.skip(f"real maps not found at {SHARED_MAPS}")
    return SHARED_MAPS


@pytest.fixture(scope="session")
def manifest(shared_maps: Path) -> dict[str, ManifestRow]:
    rows = read_manifest(shared_maps)
    assert rows, f"no map rows parsed from {shared_maps / 'MANIFEST.md'}"
    return rows
