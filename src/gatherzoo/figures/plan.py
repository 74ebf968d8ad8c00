"""The planner's figures as PNG files (matplotlib, Agg canvas, no pyplot state).

* :func:`segmentations_figure` -- BAP, PAP and RAP side by side for one ``N_w`` (Fig. 3):
  segments coloured so that segments up to two graph steps apart differ, frontiers dotted,
  centroids as dots, the OC as a red square.
* :func:`collectors_figure` -- the chosen plan (Fig. 4): (a) the worker segments and their
  graph (centroids joined by edges); (b) the associations ``P_cw``: segments tinted by their
  collector (light grey: direct to the OC), collector paths from the OC to ``x_col`` (star),
  and a thin line from each worker's centroid to its delivery cell.
* :func:`utilities_figure` -- eq. (5) per partition method against ``N_c`` (Fig. 7), the
  chosen configuration circled; the one drawing of Fig. 7, also used with the executed
  utilities by :mod:`gatherzoo.figures.experiment`.

Colours and marks come from :mod:`gatherzoo.figures.palette`.

Obstacles and cells outside the mission space are drawn dark grey. Images use ``[row, col]``
with row 0 at the top, as the maps.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from gatherzoo.figures import palette
from gatherzoo.utils.io import atomic_path

if TYPE_CHECKING:
    from gatherzoo.planner.segmentation import Partition

__all__ = [
    "PLANNED",
    "Series",
    "collectors_figure",
    "segment_colours",
    "segmentations_figure",
    "utilities_figure",
]

_PALETTE = palette.SEGMENTS
_COLLECTOR = palette.COLLECTORS
_BLOCKED = palette.BLOCKED


def segment_colours(labels: np.ndarray) -> np.ndarray:
    """Greedy colouring of the segment graph: palette index per segment (see below)."""
    from gatherzoo.planner.regions import adjacency

    n = int(labels.max()) + 1 if (labels >= 0).any() else 0
    adj = adjacency(labels, n)
    # Distance-2 colouring: neighbours and neighbours of neighbours differ (more colours).
    a = adj.astype(np.int64)
    conflict = (adj | ((a @ a) > 0)) & ~np.eye(n, dtype=bool)
    colour = np.full(n, -1, dtype=np.int64)
    for i in np.argsort(-conflict.sum(axis=1), kind="stable"):
        used = set(colour[conflict[i]].tolist())
        colour[i] = next(c for c in range(n + 1) if c not in used)
    return colour % len(_PALETTE)


def _rgb(labels: np.ndarray, tint: np.ndarray | None = None) -> np.ndarray:
    img = np.empty((*labels.shape, 3))
    img[:] = _BLOCKED
    inside = labels >= 0
    if tint is None:
        pal = np.array(_PALETTE)[segment_colours(labels)]
    else:
        pal = np.asarray(tint, dtype=np.float64)
    img[inside] = pal[labels[inside]]
    return img


def _frontier(ax: Any, labels: np.ndarray) -> None:
    """Dark dots on the cells where two segments meet."""
    from gatherzoo.planner.regions import frontier

    fr = np.argwhere(frontier(labels))
    ax.plot(fr[:, 1], fr[:, 0], ",", color="0.15")


def _save(fig: Figure, path: str | Path) -> Path:
    p = Path(path)
    FigureCanvasAgg(fig)
    with atomic_path(p) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    return p


def _oc(ax: Any, oc: Sequence[int]) -> None:
    ax.plot([oc[1]], [oc[0]], zorder=6, **palette.OC_STYLE)


def segmentations_figure(
    segmentations: Mapping[Partition, tuple[np.ndarray, np.ndarray]],
    oc: Sequence[int],
    path: str | Path,
    *,
    title: str = "",
) -> Path:
    """Fig. 3: ``{method: (labels, centroids)}`` side by side; returns the PNG path."""
    if not segmentations:
        raise ValueError("segmentations_figure: segmentations must name at least one method")
    k = len(segmentations)
    first = next(iter(segmentations.values()))[0]
    aspect = first.shape[1] / first.shape[0]
    fig = Figure(figsize=(4.2 * aspect * k + 0.5, 4.6))
    axes = fig.subplots(1, k, squeeze=False)[0]
    for ax, (method, (labels, cents)) in zip(axes, segmentations.items()):
        ax.imshow(_rgb(labels), interpolation="nearest")
        _frontier(ax, labels)
        c = np.asarray(cents).reshape(-1, 2)
        ax.plot(c[:, 1], c[:, 0], "k.", markersize=5)
        _oc(ax, oc)
        n = len(c)
        areas = np.bincount(labels[labels >= 0], minlength=n)
        ax.set_title(
            f"{method}: {n} segments, area max/min {areas.max() / max(areas.min(), 1):.2f}",
            fontsize=9,
        )
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def collectors_figure(plan: Any, path: str | Path) -> Path:
    """Fig. 4 for a :class:`~gatherzoo.planner.plan.Plan`; returns the PNG path."""
    labels = plan.labels
    cents = np.asarray(plan.centroids)
    aspect = labels.shape[1] / labels.shape[0]
    fig = Figure(figsize=(8.4 * aspect + 0.5, 4.8))
    ax_a, ax_b = fig.subplots(1, 2)
    ax_a.imshow(_rgb(labels), interpolation="nearest")
    _frontier(ax_a, labels)
    for i, j in plan.edges:
        ax_a.plot([cents[i, 1], cents[j, 1]], [cents[i, 0], cents[j, 0]], "-", color="0.2", lw=1)
    ax_a.plot(cents[:, 1], cents[:, 0], "o", color="white", markeredgecolor="black", ms=5)
    _oc(ax_a, plan.oc)
    ax_a.set_title(
        f"(a) {plan.partition} worker segments and graph (N_w = {plan.n_workers})", fontsize=9
    )
    n_c = plan.n_collectors
    tint = np.empty((plan.n_workers, 3))
    for s in range(plan.n_workers):
        j = int(plan.delivery[s])
        base = np.array(_COLLECTOR[j % len(_COLLECTOR)]) if j >= 0 else np.array([0.78] * 3)
        tint[s] = 0.55 * base + 0.45 if j >= 0 else base
    ax_b.imshow(_rgb(labels, tint), interpolation="nearest")
    _frontier(ax_b, labels)
    for s in range(plan.n_workers):
        d = plan.delivery_cell[s]
        ax_b.plot([cents[s, 1], d[1]], [cents[s, 0], d[0]], ":", color="black", lw=0.8)
    ax_b.plot(cents[:, 1], cents[:, 0], "o", color="white", markeredgecolor="black", ms=4)
    for j in range(n_c):
        p = np.asarray(plan.collector_paths[j])
        colour = _COLLECTOR[j % len(_COLLECTOR)]
        ax_b.plot(
            p[:, 1],
            p[:, 0],
            "-",
            color=colour,
            lw=2.2,
            label=f"collector {j}: T_c {plan.t_c[j]:.0f} s, {len(plan.workers_of(j))} workers",
        )
        ax_b.plot(p[-1, 1], p[-1, 0], "*", color=colour, ms=13, markeredgecolor="black")
    _oc(ax_b, plan.oc)
    direct = int((np.asarray(plan.delivery) < 0).sum())
    ax_b.set_title(
        f"(b) associations P_cw: {n_c} collectors, {direct} workers direct to the OC (grey)",
        fontsize=9,
    )
    if n_c:
        ax_b.legend(loc="lower right", fontsize=7, framealpha=0.85)
    for ax in (ax_a, ax_b):
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(
        f"T_refresh {plan.t_refresh:.1f} s, M_d {plan.deliveries:.1f}, U {plan.utility:.3f}",
        fontsize=10,
    )
    return _save(fig, path)


class Series(NamedTuple):
    """One line per method of :func:`utilities_figure`: which key of the rows, and its kind."""

    key: str
    kind: palette.Series
    label: str = ""


PLANNED = (Series("utility", "estimated"),)
"""The utilities of Alg. 3's table (a plan's ``configurations``)."""


def utilities_figure(
    configurations: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    series: Sequence[Series] = PLANNED,
    chosen: int | None = None,
    title: str = "",
) -> Path:
    """Fig. 7: utility (eq. 5) against ``N_c`` per partition method; returns the PNG path.

    ``configurations`` are rows with ``partition``, ``n_collectors`` and each series' key
    (rows where it is None are left out); one line per method and series, estimated dashed
    and executed solid. ``chosen`` circles that row's first series.
    """
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    methods = list(dict.fromkeys(str(r["partition"]) for r in configurations))
    for m in methods:
        colour, marker = palette.method_style(m)
        for line in series:
            rows = [
                r for r in configurations if r["partition"] == m and r.get(line.key) is not None
            ]
            rows.sort(key=lambda r: r["n_collectors"])
            ax.plot(
                [r["n_collectors"] for r in rows],
                [r[line.key] for r in rows],
                marker=marker,
                color=colour,
                linestyle=palette.SERIES_STYLE[line.kind],
                label=f"{m} {line.label}".strip(),
            )
    first = series[0].key
    if chosen is not None and configurations[chosen].get(first) is not None:
        r = configurations[chosen]
        ax.plot(
            r["n_collectors"],
            r[first],
            "o",
            ms=16,
            mfc="none",
            mec="red",
            mew=2,
            label=f"chosen: {r['partition']}, N_c = {r['n_collectors']}",
        )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # N_c is a count
    ax.set_xlabel("N_c (collectors)")
    ax.set_ylabel("utility U, eq. (5)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2 if len(series) > 1 else 1)
    if title:
        ax.set_title(title, fontsize=10)
    return _save(fig, path)
