"""Figures of the reproduction of Sect. 7 (Fig. 6 and 7), from the ``results.json`` dictionary.

* :func:`estimates_figure` -- Fig. 6: per partition method against ``N_c``, the planner's
  estimates (dashed) and the executed means (solid) of ``T_refresh`` and ``M_d``, with a band
  from the trials' minimum to their maximum; the executed per-request ``mean_tau`` (dotted)
  beside ``T_refresh`` for comparison.
* :func:`executed_utilities_figure` -- Fig. 7 with the estimated and the executed utilities,
  drawn by the one Fig. 7 of :func:`gatherzoo.figures.plan.utilities_figure`.

Rows come from :func:`gatherzoo.experiments.reproduction.reproduce`; only feasible rows with
executed values are drawn. matplotlib ``Figure`` objects on the Agg canvas, no pyplot state;
colours and line styles from :mod:`gatherzoo.figures.palette`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gatherzoo.figures import palette
from gatherzoo.utils.io import atomic_path

__all__ = ["estimates_figure", "executed_utilities_figure", "experiment_figures"]


def _drawn(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    return [r for r in results["configurations"] if r["feasible"] and r.get("t_refresh")]


def estimates_figure(results: Mapping[str, Any], path: str | Path) -> Path:
    """Fig. 6: estimated against executed ``T_refresh`` and ``M_d``; returns the PNG path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = _drawn(results)
    fig = Figure(figsize=(11, 4.2))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    for part in palette.METHODS:
        colour, marker = palette.method_style(part)
        rs = [r for r in rows if r["partition"] == part]
        if not rs:
            continue
        nc = [r["n_collectors"] for r in rs]
        for ax, key in zip(axes, ("t_refresh", "deliveries")):
            est = [r[f"estimated_{key}"] for r in rs]
            exe = [r[key] for r in rs]
            lo = [r[f"{key}_min"] for r in rs]
            hi = [r[f"{key}_max"] for r in rs]
            lines: tuple[tuple[list[float], palette.Series, str], ...] = (
                (est, "estimated", "E"),
                (exe, "executed", "R"),
            )
            for values, kind, tag in lines:
                ax.plot(
                    nc,
                    values,
                    marker=marker,
                    color=colour,
                    linestyle=palette.SERIES_STYLE[kind],
                    label=f"{part[0]}_{tag} ({kind})",
                )
            ax.fill_between(nc, lo, hi, color=colour, alpha=0.15)
        taus = [r.get("mean_tau") for r in rs]
        if all(x is not None for x in taus):
            axes[0].plot(
                nc,
                taus,
                marker=marker,
                color=colour,
                linestyle=palette.SERIES_STYLE["tau"],
                label=f"{part[0]}_tau (executed mean tau)",
            )
    axes[0].set_ylabel("T_refresh (s); dotted: mean tau")
    axes[1].set_ylabel("M_d (packages delivered)")
    for ax in axes:
        ax.set_xlabel("N_c (collectors)")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle(
        f"{results['scenario']}: estimated vs executed ({results['trials']} trials, bands: min-max)"
    )
    fig.tight_layout()
    p = Path(path)
    with atomic_path(p) as tmp:
        fig.savefig(tmp, dpi=110)
    return p


def executed_utilities_figure(results: Mapping[str, Any], path: str | Path) -> Path:
    """Fig. 7: eq. (5) of the estimates and of the executed means; returns the PNG path."""
    from gatherzoo.figures.plan import Series, utilities_figure

    return utilities_figure(
        _drawn(results),
        path,
        series=(
            Series("estimated_utility", "estimated", "est."),
            Series("executed_utility", "executed", "exec."),
        ),
        title=f"{results['scenario']}: utilities (eq. 5)",
    )


def experiment_figures(results: Mapping[str, Any], out: str | Path) -> list[Path]:
    """``fig6.png`` and ``fig7.png`` in ``out``."""
    d = Path(out)
    return [
        estimates_figure(results, d / "fig6.png"),
        executed_utilities_figure(results, d / "fig7.png"),
    ]
