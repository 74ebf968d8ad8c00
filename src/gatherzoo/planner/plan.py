"""The planner's output (Sect. 3.1: ``S_w``, ``P_cw``, ``Pi_c``; Alg. 3 l.13), saved losslessly.

A :class:`Plan` is what the expert policy executes and what the figures draw: the chosen
configuration of Alg. 3 (partition method and ``N_c``), its worker segments, the
worker -> collector-or-OC pairing ``P_cw``, the collector paths and periods, the estimates
behind them, and the table of every configuration Alg. 3 evaluated.

**Agents.** Agent ``i`` is named ``agent_i`` (``i = 0 .. N-1``). Agents ``0 .. N_w-1`` are the
workers, agent ``i`` working segment ``i`` (``labels == i``); agents ``N_w .. N-1`` are the
collectors, agent ``N_w + j`` driving collector path ``j``. ``roles[i]`` is a
:class:`~gatherzoo.scenario.roles.Role` (written ``"worker"`` or ``"collector"`` in the file). A
worker delivers to ``delivery[i]``: ``-1`` for the OC, else collector
``j`` (agent ``N_w + j``), at ``delivery_cell[i]`` (the OC, or the cell of the collector's
path it aims for). Collector ``j`` travels ``collector_paths[j]`` (cells OC -> ``x_col``) out
and back without stopping, one round trip every ``t_c[j]`` seconds.

**Files.** :meth:`Plan.save` writes ``DIR/plan.json`` (everything but the labels; cells as
``[row, col]`` lists; floats written by ``repr``, so they read back bit-identical; NaN and
inf as ``null``/strings) and ``DIR/segments.npy`` (the ``int64`` labels, ``-1`` off the
mission space). :meth:`Plan.load` reads both back into an equal ``Plan``. ``plan.json``
holds ``"configurations"`` (one row per configuration: ``partition``, ``n_collectors``,
``n_workers``, ``feasible``, ``t_refresh``, ``deliveries``, ``utility``, ...) and
``"chosen"`` (``partition``, ``n_collectors``, ``index``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from gatherzoo.grid.arrays import BoolArray, FloatArray, IntArray
from gatherzoo.scenario.config import ScenarioValue
from gatherzoo.scenario.roles import Role
from gatherzoo.utils.io import atomic_path, write_text

__all__ = ["PLAN_FILE", "SEGMENTS_FILE", "ConfigurationRow", "Plan", "Uploads"]

PLAN_FILE = "plan.json"
SEGMENTS_FILE = "segments.npy"
FORMAT = 1

_INT_ARRAYS = ("centroids", "delivery", "delivery_cell", "goals", "x_col")
_FLOAT_ARRAYS = ("goal_share", "t_work", "t_cycle", "t_reach", "delivered", "t_c")

#: One configuration of Alg. 3 as the plan reports it (``partition``, ``n_collectors``,
#: ``feasible``, ``t_refresh``, ... ``t_c``, ``reason``); None where infeasible or unknown.
ConfigurationRow = dict[str, str | float | bool | list[float] | None]


def _enc(x: float) -> float | str | None:
    x = float(x)
    if math.isnan(x):
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def _dec(x: float | str | None) -> float:
    if x is None:
        return float("nan")
    return float(x)


@dataclass(frozen=True, eq=False)
class Uploads:
    """How the workers' data reaches the OC (Sect. 5.3): ``P_cw``, ``Pi_c``, ``T_c``, ``M_d``.

    The fields that the planner's collector step computes
    (:class:`~gatherzoo.planner.collectors.CollectorPlan`) and that a :class:`Plan` keeps.
    """

    n_collectors: int
    delivery: IntArray
    """``(N_w,)`` ``P_cw``: ``-1`` = OC, ``j`` = collector ``j``."""
    delivery_cell: IntArray
    """``(N_w, 2)`` where each worker delivers: the OC, or the cell of the collector path."""
    t_reach: FloatArray
    """``(N_w,)`` s from the centroid to within ``d_com`` of the delivery cell."""
    t_cycle: FloatArray
    """``(N_w,)`` s: a direct worker's period ``T_i``; a collector worker's need ``T_i``."""
    delivered: FloatArray
    """``(N_w,)`` estimated packages delivered per cycle ``m_i``."""
    collector_paths: list[IntArray]
    """Per collector ``(L, 2)`` cells from the OC to ``x_col`` (``pi_c``)."""
    x_col: IntArray
    """``(N_c, 2)`` turning points (the contracted path ends)."""
    t_c: FloatArray
    """``(N_c,)`` collector periods ``T_c`` = 2 path length / speed, s."""
    direct_level: int
    """Graph level up to which workers upload directly to the OC (-1 when infeasible)."""
    t_refresh: float
    """Estimated ``T_refresh`` (s)."""
    deliveries: float
    """Estimated ``M_d``: packages the OC receives within the mission."""


@dataclass(frozen=True, eq=False)
class Plan(Uploads):
    """A chosen configuration of Alg. 3 with everything needed to execute it.

    The fields of :class:`Uploads` first, then the configuration, segments and estimates.
    """

    scenario: dict[str, ScenarioValue]
    """The scenario's fields (``Scenario.to_dict()``)."""
    oc: tuple[int, int]
    partition: str
    """``"BAP"``, ``"PAP"`` or ``"RAP"``."""
    labels: IntArray = field(repr=False)
    """``[row, col]`` int64 worker segment per mission cell, ``-1`` elsewhere."""
    centroids: IntArray
    """``(N_w, 2)`` segment centroids."""
    edges: list[tuple[int, int]]
    """The segment graph's edges ``(i, j)``, ``i < j``."""
    goals: IntArray
    """``(N_w,)`` pseudo-goals per segment (apportioned ``M_si``)."""
    goal_share: FloatArray
    """``(N_w,)`` ``M_si = M A_si / A``."""
    t_work: FloatArray
    """``(N_w,)`` estimated working time (Sect. 5.1), s."""
    utility: float
    configurations: list[ConfigurationRow]
    """Every configuration of Alg. 3: ``partition``, ``n_collectors``, ``t_refresh``, ..."""
    chosen: int
    """Index of the chosen row of ``configurations``."""

    # ------------------------------------------------------------------ agents
    @property
    def n_workers(self) -> int:
        return len(self.centroids)

    @property
    def n_agents(self) -> int:
        return self.n_workers + self.n_collectors

    @property
    def roles(self) -> list[Role]:
        """Per agent index: workers first (agent i <-> segment i), then collectors."""
        return [Role.WORKER] * self.n_workers + [Role.COLLECTOR] * self.n_collectors

    @property
    def direct_workers(self) -> list[bool]:
        """Per agent: True for a worker that ``P_cw`` pairs with the OC (``delivery == -1``)."""
        return [bool(d < 0) for d in self.delivery] + [False] * self.n_collectors

    @property
    def agent_names(self) -> list[str]:
        return [f"agent_{i}" for i in range(self.n_agents)]

    def _agent(self, agent: int | str) -> int:
        if isinstance(agent, str):
            if not agent.startswith("agent_") or not agent[6:].isdigit():
                raise ValueError(f"agent {agent!r}: expected a name agent_<index>")
            agent = int(agent[6:])
        if not 0 <= int(agent) < self.n_agents:
            raise ValueError(f"agent {agent!r}: expected an index in [0, {self.n_agents})")
        return int(agent)

    def segment_of(self, agent: int | str) -> int | None:
        """The worker's segment index (None for a collector)."""
        a = self._agent(agent)
        return a if a < self.n_workers else None

    def segment_mask(self, agent: int | str) -> BoolArray:
        s = self.segment_of(agent)
        if s is None:
            raise ValueError(f"agent {agent!r} is a collector: it has no segment")
        mask: BoolArray = self.labels == s
        return mask

    def target_of(self, agent: int | str) -> int | None:
        """The agent index a worker delivers to (None: the OC directly)."""
        s = self.segment_of(agent)
        if s is None:
            raise ValueError(f"agent {agent!r} is a collector: it delivers to the OC")
        j = int(self.delivery[s])
        return None if j < 0 else self.n_workers + j

    def collector_index(self, agent: int | str) -> int:
        a = self._agent(agent)
        if a < self.n_workers:
            raise ValueError(f"agent {agent!r} is a worker, not a collector")
        return a - self.n_workers

    def path_of(self, agent: int | str) -> IntArray:
        """The collector's path (cells OC -> x_col)."""
        return self.collector_paths[self.collector_index(agent)]

    def workers_of(self, collector: int) -> list[int]:
        """Worker agents (= segments) associated with collector ``collector``."""
        return [int(i) for i in np.flatnonzero(self.delivery == collector)]

    # ------------------------------------------------------------------ files
    def to_json_dict(self) -> dict[str, object]:
        d: dict[str, object] = {"format": FORMAT}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "labels":
                continue
            if f.name in _INT_ARRAYS:
                d[f.name] = np.asarray(v, dtype=np.int64).tolist()
            elif f.name in _FLOAT_ARRAYS:
                d[f.name] = [_enc(x) for x in np.asarray(v, dtype=np.float64).ravel()]
            elif f.name == "collector_paths":
                d[f.name] = [np.asarray(p, dtype=np.int64).tolist() for p in v]
            elif f.name == "edges":
                d[f.name] = [list(e) for e in v]
            elif f.name == "oc":
                d[f.name] = list(v)
            elif f.name in ("t_refresh", "deliveries", "utility"):
                d[f.name] = _enc(v)
            elif f.name == "configurations":
                d[f.name] = [
                    {k: (_enc(x) if isinstance(x, float) else x) for k, x in row.items()}
                    for row in v
                ]
            else:
                d[f.name] = v
        d["chosen"] = {
            "index": self.chosen,
            "partition": self.partition,
            "n_collectors": self.n_collectors,
        }
        d["roles"] = [r.label for r in self.roles]
        d["agents"] = self.agent_names
        d["shape"] = list(self.labels.shape)
        return d

    def save(self, directory: str | Path) -> Path:
        """Write ``plan.json`` and ``segments.npy`` into ``directory`` (created)."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.to_json_dict(), indent=1, allow_nan=False)
        write_text(out / PLAN_FILE, text + "\n")
        with atomic_path(out / SEGMENTS_FILE) as tmp:
            np.save(tmp, np.asarray(self.labels, dtype=np.int64))
        return out

    @classmethod
    def load(cls, directory: str | Path) -> Plan:
        """Read a plan written by :meth:`save`."""
        d = Path(directory)
        pj, sn = d / PLAN_FILE, d / SEGMENTS_FILE
        for p in (pj, sn):
            if not p.is_file():
                raise FileNotFoundError(f"plan file {p} not found")
        data = json.loads(pj.read_text())
        if data.get("format") != FORMAT:
            raise ValueError(f"{pj}: format {data.get('format')!r}, expected {FORMAT}")
        labels = np.load(sn, allow_pickle=False).astype(np.int64, copy=False)
        if list(labels.shape) != data["shape"]:
            raise ValueError(f"{sn}: shape {labels.shape} does not match plan.json {data['shape']}")
        kw: dict[str, object] = {}
        for f in fields(cls):
            if f.name == "labels":
                kw[f.name] = labels
                continue
            v = data[f.name]
            if f.name in _INT_ARRAYS:
                arr = np.asarray(v, dtype=np.int64)
                if f.name in ("centroids", "delivery_cell", "x_col"):
                    arr = arr.reshape(-1, 2)
                kw[f.name] = arr
            elif f.name in _FLOAT_ARRAYS:
                kw[f.name] = np.array([_dec(x) for x in v], dtype=np.float64)
            elif f.name == "collector_paths":
                kw[f.name] = [np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in v]
            elif f.name == "edges":
                kw[f.name] = [(int(a), int(b)) for a, b in v]
            elif f.name == "oc":
                kw[f.name] = (int(v[0]), int(v[1]))
            elif f.name in ("t_refresh", "deliveries", "utility"):
                kw[f.name] = _dec(v)
            elif f.name == "chosen":
                kw[f.name] = int(v["index"])
            else:
                kw[f.name] = v
        # Each value was decoded above by its field's rule; the JSON file is the plan's own.
        return cls(**kw)  # type: ignore[arg-type]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Plan):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                if a.shape != b.shape or a.dtype != b.dtype:
                    return False
                if not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
                    return False
            elif f.name == "collector_paths":
                if len(a) != len(b) or any(not np.array_equal(p, q) for p, q in zip(a, b)):
                    return False
            elif isinstance(a, float):
                if not (a == b or (math.isnan(a) and math.isnan(b))):
                    return False
            elif f.name == "configurations":
                if json.dumps(a, default=str) != json.dumps(b, default=str):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]
