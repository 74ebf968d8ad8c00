"""``gatherzoo bench fmm``: timings of the FMM toolkit (:mod:`gatherzoo.grid.fmm`, paper Sect. 3.2).

For each map -- the real ROS maps of ``../shared/maps`` (or ``$GATHERZOO_SHARED_MAPS``; a
missing one is skipped with a note) and generated rooms / halls maps of 512x512 and 1024x1024
cells -- on its mission space (the largest 4-connected free region), from a source at the cell
farthest from any obstacle:

* ``tt_ms``: :func:`~gatherzoo.grid.fmm.travel_time` (order 2), and ``raw_ms``: the bare
  ``skfmm.distance`` call on a prepared masked level set, so ``overhead_pct`` is what the
  wrapper adds (input checks, level set, ``inf`` fill). Target: at most 10 %.
* ``part20_ms``: :func:`~gatherzoo.grid.fmm.partition` with 20 seeded random sources, next to
  ``single20_ms``, twenty single-source ``travel_time`` passes; ``part_ratio`` = ``part20_ms``
  / ``tt_ms``. Target: at most 2 (twenty passes cost about 20).
* ``descend_us``: microseconds per :func:`~gatherzoo.grid.fmm.descend` path from seeded random
  starts, and ``path_ratio``, the mean path length over the field value at the start.
* ``los_long_ms`` / ``los_short_ms``: :func:`~gatherzoo.grid.links.line_of_sight_many` per 10,000
  pairs, random pairs over the whole mission space / pairs at most 10 cells apart (``d_com``).

Figures are medians over repeats (5, or 3 on maps over a million cells), after a warm-up that
loads the numba caches. ``quick`` runs small maps only (smoke tests). Timings are figures to
read, never test assertions.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import skfmm

from gatherzoo.grid import fmm, links, mapgen
from gatherzoo.grid.maps import MAPS_DIR, GridMap, load_map, mission_space

__all__ = ["SHARED_MAPS", "main", "measure"]

#: The real maps shared beside the repository (``../shared/maps``); the environment variable
#: ``GATHERZOO_SHARED_MAPS`` points elsewhere (e.g. for a non-editable install).
SHARED_MAPS = Path(
    os.environ.get(
        "GATHERZOO_SHARED_MAPS", Path(__file__).resolve().parents[3].parent / "shared" / "maps"
    )
)

REAL_MAPS = (
    "example",
    "grid",
    "1r5",
    "move_base_arena",
    "cumberland",
    "broughton",
    "DIAG_labs",
    "DIAG_floor1",
    "ctcv",
)
N_SOURCES = 20
N_PAIRS = 10_000


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def _warm_up() -> None:
    free = np.ones((8, 9), dtype=bool)
    t = fmm.travel_time(free, (1, 1))
    fmm.partition(free, [(1, 1), (6, 7)])
    fmm.descend(t, (7, 8), smooth=True)
    links.line_of_sight_many(free, np.array([[0, 0]]), np.array([[7, 8]]))


def measure(
    name: str, grid: GridMap, *, repeats: int, n_paths: int, seed: int = 0
) -> dict[str, Any]:
    """All figures of one map (see the module docstring)."""
    rng = np.random.default_rng(seed)
    mask, _ = mission_space(grid.free)
    cells = np.argwhere(mask)
    d_o = fmm.obstacle_distance(mask)
    src = tuple(int(v) for v in np.unravel_index(np.argmax(d_o), d_o.shape))

    phi = np.ones(mask.shape)
    phi[src] = 0.0
    level = np.ma.MaskedArray(phi, mask=~mask)
    raw, wrapped = [], []
    for _ in range(repeats):  # interleaved, so drift hits both alike
        raw.append(_median_ms(lambda: skfmm.distance(level, order=2), 1))
        wrapped.append(_median_ms(lambda: fmm.travel_time(mask, src), 1))
    raw_ms, tt_ms = statistics.median(raw), statistics.median(wrapped)

    sources = cells[rng.choice(len(cells), size=min(N_SOURCES, len(cells)), replace=False)]
    part_ms = _median_ms(lambda: fmm.partition(mask, sources), repeats)
    single_ms = sum(_median_ms(functools.partial(fmm.travel_time, mask, s), 1) for s in sources)

    field = fmm.travel_time(mask, src)
    starts = cells[rng.choice(len(cells), size=n_paths)]
    t0 = time.perf_counter()
    paths = [fmm.descend(field, (int(r), int(c))) for r, c in starts]
    descend_us = 1e6 * (time.perf_counter() - t0) / n_paths
    ratios = [fmm.path_length(p) / field[p[0, 0], p[0, 1]] for p in paths if len(p) > 1]

    a = cells[rng.integers(len(cells), size=N_PAIRS)]
    b = cells[rng.integers(len(cells), size=N_PAIRS)]
    near = np.clip(a + rng.integers(-10, 11, size=a.shape), 0, np.array(mask.shape) - 1).astype(
        np.int64
    )
    los_long = _median_ms(lambda: links.line_of_sight_many(mask, a, b), repeats)
    los_short = _median_ms(lambda: links.line_of_sight_many(mask, a, near), repeats)
    return {
        "map": name,
        "rows": grid.rows,
        "cols": grid.cols,
        "mission_cells": len(cells),
        "tt_ms": round(tt_ms, 2),
        "raw_ms": round(raw_ms, 2),
        "overhead_pct": round(100.0 * (tt_ms / raw_ms - 1.0), 1),
        "part20_ms": round(part_ms, 2),
        "single20_ms": round(single_ms, 1),
        "part_ratio": round(part_ms / tt_ms, 2),
        "descend_us": round(descend_us, 1),
        "path_ratio": round(float(np.mean(ratios)), 3) if ratios else None,
        "los_long_ms": round(los_long, 3),
        "los_short_ms": round(los_short, 3),
    }


def _cases(quick: bool) -> tuple[list[tuple[str, Callable[[], GridMap]]], list[str]]:
    cases: list[tuple[str, Callable[[], GridMap]]] = []
    notes: list[str] = []
    real = ("move_base_arena",) if quick else REAL_MAPS
    for name in real:
        path = SHARED_MAPS / f"{name}.yaml"
        if path.is_file():
            cases.append((name, functools.partial(load_map, path)))
        else:
            notes.append(f"skipped {name}: {path} not found")
    if quick:
        cases.append(("maps/tiny", lambda: load_map(MAPS_DIR / "tiny.map")))
        cases.append(("rooms-128", lambda: mapgen.rooms(128, 128, 0)))
    else:
        for n in (512, 1024):
            cases.append((f"rooms-{n}", functools.partial(mapgen.rooms, n, n, 0)))
            cases.append((f"halls-{n}", functools.partial(mapgen.halls, n, n, 0)))
    return cases, notes


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _machine() -> dict[str, Any]:
    return {
        "platform": platform.platform(),
        "processor": _cpu_model(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scikit-fmm": getattr(skfmm, "__version__", "?"),
    }


_COLUMNS = (
    ("map", "map", "{}"),
    ("rows", "rows", "{}"),
    ("cols", "cols", "{}"),
    ("mission_cells", "mission", "{}"),
    ("tt_ms", "tt ms", "{:.1f}"),
    ("raw_ms", "raw ms", "{:.1f}"),
    ("overhead_pct", "ovh %", "{:+.1f}"),
    ("part20_ms", "part20 ms", "{:.1f}"),
    ("single20_ms", "20x1 ms", "{:.0f}"),
    ("part_ratio", "part/tt", "{:.2f}"),
    ("descend_us", "descend us", "{:.1f}"),
    ("path_ratio", "path/t", "{}"),
    ("los_long_ms", "LOS10k long ms", "{:.2f}"),
    ("los_short_ms", "LOS10k d<=10 ms", "{:.2f}"),
)


def _table(rows: list[dict[str, Any]]) -> str:
    head = [h for _, h, _ in _COLUMNS]
    body = [[fmt.format(r[k]) for k, _, fmt in _COLUMNS] for r in rows]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths)) for row in body]
    return "\n".join(lines)


def main(json_out: bool = False, quick: bool = False) -> dict[str, Any]:
    """Run the benchmark; print a table (or JSON when ``json_out``) and return the figures."""
    from tqdm import tqdm

    _warm_up()
    cases, notes = _cases(quick)
    rows = []
    for name, load in tqdm(cases, desc="bench fmm", unit="map", leave=False):
        grid = load()
        big = grid.rows * grid.cols > 1_000_000
        repeats = 2 if quick else (3 if big else 5)
        rows.append(measure(name, grid, repeats=repeats, n_paths=200 if quick else 1000))
    result: dict[str, Any] = {
        "machine": _machine(),
        "targets": {"overhead_pct": 10.0, "part_ratio": 2.0},
        "maps": rows,
        "notes": notes,
    }
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        m = result["machine"]
        print(f"bench fmm on {m['processor']}, {m['cpus']} CPUs, {m['platform']}")
        print(f"python {m['python']}, numpy {m['numpy']}, scikit-fmm {m['scikit-fmm']}")
        print(_table(rows))
        print(
            "targets: ovh % <= 10 (travel_time over raw scikit-fmm); "
            "part/tt <= 2 (20-source partition over one single-source pass)"
        )
        for note in notes:
            print(f"note: {note}")
    return result
