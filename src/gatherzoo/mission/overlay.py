"""Plan layers for the frames (Sect. 4-5: segments ``S_w``, collector paths ``Pi_c``).

An :class:`Overlay` is plain data the renderer (:mod:`gatherzoo.mission.render`) draws under
the agents when a plan is executed: worker segments tinted, collector paths, and the workers'
meeting cells on them. It is off by default; :meth:`DataGatheringEnv.set_overlay
<gatherzoo.mission.data_gathering.DataGatheringEnv.set_overlay>` turns it on. The env does not
import the planner: :func:`overlay_from_plan` reads anything shaped like its ``Plan``
(:class:`PlanLike`). Tints are chosen per segment so that 4-adjacent segments differ
(:func:`tint_index`).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol, get_args

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from gatherzoo.mission.layout import Layout

__all__ = [
    "OVERLAY_LAYERS",
    "Overlay",
    "OverlayLayer",
    "PlanLike",
    "check_overlay",
    "overlay_from_plan",
    "tint_index",
]

OverlayLayer = Literal["segments", "paths", "meetings"]
OVERLAY_LAYERS: tuple[OverlayLayer, ...] = get_args(OverlayLayer)


class PlanLike(Protocol):
    """What :func:`overlay_from_plan` reads (the fields of ``gatherzoo.planner.plan.Plan``)."""

    @property
    def labels(self) -> np.ndarray: ...
    @property
    def collector_paths(self) -> Sequence[np.ndarray]: ...
    @property
    def delivery(self) -> np.ndarray: ...
    @property
    def delivery_cell(self) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class Overlay:
    """Plan layers drawn under the agents: ``segments`` (``(rows, cols)`` ints, ``-1`` none),
    collector ``paths`` (``(k, 2)`` cells each) and ``meetings`` (``(k, 2)`` cells)."""

    segments: np.ndarray | None = None
    paths: tuple[np.ndarray, ...] = ()
    meetings: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.segments is not None:
            seg = np.asarray(self.segments)
            if seg.ndim != 2 or not np.issubdtype(seg.dtype, np.integer):
                raise ValueError(
                    f"overlay segments: expected a 2-D integer array, got {seg.dtype} {seg.shape}"
                )
            object.__setattr__(self, "segments", seg)
        paths = tuple(_cells(f"overlay paths[{k}]", p) for k, p in enumerate(self.paths))
        object.__setattr__(self, "paths", paths)
        if self.meetings is not None:
            object.__setattr__(self, "meetings", _cells("overlay meetings", self.meetings))

    @property
    def layers(self) -> tuple[OverlayLayer, ...]:
        """The layers this overlay draws."""
        have = (self.segments is not None, bool(self.paths), self.meetings is not None)
        return tuple(name for name, on in zip(OVERLAY_LAYERS, have) if on)

    def check(self, rows: int, cols: int) -> None:
        """Raise ``ValueError`` naming the field when the overlay does not fit the map."""
        if self.segments is not None and self.segments.shape != (rows, cols):
            raise ValueError(
                f"overlay segments: shape {self.segments.shape}, expected the map's {(rows, cols)}"
            )
        named = [(f"paths[{k}]", p) for k, p in enumerate(self.paths)]
        if self.meetings is not None:
            named.append(("meetings", self.meetings))
        for name, cells in named:
            bad = (cells[:, 0] < 0) | (cells[:, 0] >= rows) | (cells[:, 1] < 0)
            bad |= cells[:, 1] >= cols
            if bad.any():
                r, c = (int(v) for v in cells[np.flatnonzero(bad)[0]])
                raise ValueError(f"overlay {name}: cell {(r, c)} is off the {rows}x{cols} map")


def _cells(name: str, cells: Any) -> np.ndarray:
    a = np.asarray(cells)
    if a.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if a.ndim != 2 or a.shape[1] != 2 or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"{name}: expected (k, 2) integer cells, got {a.dtype} {a.shape}")
    return a.astype(np.int64)


def overlay_from_plan(plan: PlanLike, layers: Collection[OverlayLayer] = OVERLAY_LAYERS) -> Overlay:
    """The plan's segments, collector paths and meeting cells (the ``layers`` asked for)."""
    unknown = sorted(set(layers) - set(OVERLAY_LAYERS))
    if unknown:
        raise ValueError(f"overlay layers {unknown}: expected some of {list(OVERLAY_LAYERS)}")
    meet = np.asarray(plan.delivery) >= 0
    return Overlay(
        segments=np.asarray(plan.labels) if "segments" in layers else None,
        paths=tuple(plan.collector_paths) if "paths" in layers else (),
        meetings=np.asarray(plan.delivery_cell)[meet] if "meetings" in layers else None,
    )


def check_overlay(overlay: Overlay | None, layout: Layout) -> Overlay | None:
    """``overlay`` if it fits ``layout``'s map (None passes); else a clear error."""
    if overlay is None:
        return None
    if not isinstance(overlay, Overlay):
        raise TypeError(
            f"overlay: expected a gatherzoo.mission.render.Overlay or None, got "
            f"{type(overlay).__name__} (build one with overlay_from_plan(plan))"
        )
    overlay.check(layout.rows, layout.cols)
    return overlay


def tint_index(segments: np.ndarray, n_tints: int) -> dict[int, int]:
    """A tint in ``range(n_tints)`` per segment label, different for 4-adjacent segments when
    ``n_tints`` suffice (greedy colouring in smallest-last order, taking the least used free
    tint; a planar adjacency needs at most 6)."""
    labels = [int(v) for v in np.unique(segments) if v >= 0]
    nbrs: dict[int, set[int]] = {v: set() for v in labels}
    for a, b in ((segments[:, :-1], segments[:, 1:]), (segments[:-1, :], segments[1:, :])):
        pairs = np.unique(np.stack([a.ravel(), b.ravel()], axis=1), axis=0)
        for u, v in pairs.tolist():
            if u >= 0 and v >= 0 and u != v:
                nbrs[u].add(v)
                nbrs[v].add(u)
    order: list[int] = []
    left = {v: set(n) for v, n in nbrs.items()}
    while left:
        v = min(left, key=lambda x: (len(left[x]), x))
        order.append(v)
        for u in left.pop(v):
            left[u].discard(v)
    tint: dict[int, int] = {}
    uses = [0] * n_tints
    for v in reversed(order):
        used = {tint[u] for u in nbrs[v] if u in tint}
        free = [k for k in range(n_tints) if k not in used] or list(range(n_tints))
        tint[v] = min(free, key=lambda k: (uses[k], k))  # the least used: tints spread
        uses[tint[v]] += 1
    return tint
