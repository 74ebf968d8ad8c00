"""Reset options of ``DataGathering-v0``, parsed and checked (paper Sect. 6.2 and 7).

The options let a caller fix what the paper's experiments fix by hand: the roles (workers and
collectors, Sect. 6.2), the workers that the plan's ``P_cw`` pairs with the OC (Sect. 3.1),
start cells, the request stream and agent faults (Sect. 7). They are
documented on the env's page (:mod:`gatherzoo.mission.data_gathering`, "Reset options"). Every
bad value raises :class:`OptionError` naming the option, the agent or cell and what was
expected, before anything in the env changes; unknown keys are ignored with a ``UserWarning``
(PettingZoo's conformance test passes ``{"options": 1}``).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from gatherzoo.mission import ENV_ID
from gatherzoo.mission.errors import OptionError
from gatherzoo.mission.layout import Layout
from gatherzoo.mission.world import Role
from gatherzoo.scenario.config import Scenario
from gatherzoo.utils.checks import fail, integer, integer_pair, number, one_of

__all__ = ["OPTION_KEYS", "ResetOptionParser"]

OPTION_KEYS = ("roles", "n_collectors", "direct", "positions", "requests", "faults")


class ResetOptionParser:
    """Turns ``reset(options=...)`` into the arrays :meth:`World.reset` takes."""

    def __init__(self, scenario: Scenario, layout: Layout, agents: Sequence[str]) -> None:
        self.scenario = scenario
        self.layout = layout
        self.possible_agents = list(agents)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}

    def parse(
        self, options: Mapping[str, Any] | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[int, int]], np.ndarray]:
        """``(roles, direct, positions, requests, faults)`` for :meth:`World.reset`."""
        sc = self.scenario
        n = sc.n_agents
        if options is None:
            options = {}
        if not isinstance(options, Mapping):
            raise OptionError(f"reset options: expected a dict or None, got {type(options)}")
        unknown = sorted(str(k) for k in options if k not in OPTION_KEYS)
        if unknown:
            warnings.warn(
                f"reset options {unknown} are not used by {ENV_ID}; known: {list(OPTION_KEYS)}",
                UserWarning,
                stacklevel=3,
            )
        roles = np.zeros(n, dtype=np.int8)
        if "roles" in options and "n_collectors" in options:
            raise OptionError("reset options 'roles' and 'n_collectors': give one, not both")
        if "roles" in options:
            roles = self._parse_roles(options["roles"])
        else:
            k = options.get("n_collectors", sc.n_collectors or 0)
            k = integer("reset option 'n_collectors' =", k, low=0, high=n - 1, error=OptionError)
            roles[n - k :] = Role.COLLECTOR
        if not np.any(roles == Role.WORKER):
            raise OptionError("reset option 'roles': expected at least one worker")
        direct = np.zeros(n, dtype=bool)
        if "direct" in options:
            for i, v in self._per_agent("direct", options["direct"]):
                if not isinstance(v, bool | np.bool_):
                    raise OptionError(
                        f"reset option 'direct' for agent_{i}: {v!r}, expected True or False"
                    )
                if v and roles[i] != Role.WORKER:
                    raise OptionError(
                        f"reset option 'direct' for agent_{i}: a collector sends to the OC "
                        "only anyway; expected True for workers only"
                    )
                direct[i] = bool(v)
        positions = np.tile(np.asarray(sc.oc, dtype=np.int64), (n, 1))
        if "positions" in options:
            for i, cell in self._per_agent("positions", options["positions"]):
                positions[i] = self._cell("positions", cell)
        requests = []
        if "requests" in options:
            raw = options["requests"]
            if isinstance(raw, str | bytes) or not isinstance(raw, Sequence | np.ndarray):
                raise OptionError("reset option 'requests': expected a sequence of (row, col)")
            requests = [self._cell("requests", c) for c in raw]
            first = requests[: sc.n_goals]
            if len(set(first)) != len(first):
                raise OptionError(
                    "reset option 'requests': the first M (initial) cells must be distinct"
                )
        faults = np.full(n, np.inf)
        if "faults" in options:
            raw = options["faults"]
            items = raw.items() if isinstance(raw, Mapping) else raw
            try:
                pairs = [(a, t) for a, t in items]
            except (TypeError, ValueError):
                raise OptionError(
                    "reset option 'faults': expected {agent: time_s} or [(agent, time_s), ...]"
                ) from None
            seen: set[int] = set()
            for a, t in pairs:
                i = self._agent_id("faults", a)
                if i in seen:
                    raise OptionError(
                        f"reset option 'faults' for {a!r}: two fault times for one agent; "
                        "expected at most one entry per agent"
                    )
                seen.add(i)
                field = f"reset option 'faults' for {a!r}: time (s)"
                faults[i] = number(field, t, low=0, finite=False, error=OptionError)
        return roles, direct, positions, requests, faults

    def _agent_id(self, option: str, agent: Any) -> int:
        one_of(f"reset option {option!r}: unknown agent", agent, self._index, OptionError)
        return self._index[agent]

    def _per_agent(self, option: str, raw: Any) -> list[tuple[int, Any]]:
        if isinstance(raw, Mapping):
            return [(self._agent_id(option, a), v) for a, v in raw.items()]
        if isinstance(raw, str | bytes) or not isinstance(raw, Sequence | np.ndarray):
            raise OptionError(
                f"reset option {option!r}: expected a sequence of N = {len(self._index)} "
                f"values or a dict {{agent: value}}, got {type(raw).__name__}"
            )
        if len(raw) != len(self._index):
            raise OptionError(
                f"reset option {option!r}: expected {len(self._index)} values (one per "
                f"agent), got {len(raw)}"
            )
        return list(enumerate(raw))

    def _parse_roles(self, raw: Any) -> np.ndarray:
        roles = np.zeros(len(self._index), dtype=np.int8)
        for i, v in self._per_agent("roles", raw):
            if isinstance(v, Role):
                roles[i] = v
            elif isinstance(v, str) and v.lower() in ("worker", "collector"):
                roles[i] = Role[v.upper()]
            else:
                raise OptionError(
                    f"reset option 'roles' for agent_{i}: {v!r}, expected 'worker' or 'collector'"
                )
        return roles

    def _cell(self, option: str, cell: Any) -> tuple[int, int]:
        rc = integer_pair(cell)
        if rc is None:
            fail(f"reset option {option!r}: cell", cell, "(row, col) ints", OptionError)
        if not self.layout.in_mission(rc):
            raise OptionError(
                f"reset option {option!r}: cell {rc} is not a free cell of the "
                f"mission space of {self.scenario.map!r} ({self.layout.rows}x{self.layout.cols})"
            )
        return rc
