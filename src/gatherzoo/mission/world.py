"""The mission's dynamics over a world state (paper Sect. 3.1, 6.2 and 7).

:class:`World` holds the agents, the M request slots and the delivery ledger as plain numpy
arrays (structure of arrays) and advances them one step of ``dt`` seconds. The rules are
documented, with the choices the paper leaves open, in :mod:`gatherzoo.mission.data_gathering`
(the env's documentation page); :mod:`gatherzoo.mission.rules` implements them as numba kernels,
one per rule, called in this order every step:

1. ``motion`` -- moves take ``length / speed`` seconds (a diagonal is sqrt(2) times an
   orthogonal move); an agent is *in transit* until its move is complete, and time left over
   in the step of arrival carries into an immediately following move.
2. ``gather`` -- a resting worker on an open request claims it (one gatherer per
   request, lowest agent index first) and holds its package after ``ceil(t_gather / dt)``
   resting steps there; moving or being disabled drops the claim and the progress.
3. ``transmit`` -- links are sampled at step ends; a package (``tx_mode = "package"``) or
   everything the sender holds when it starts (``"batch"``) crosses a link after
   ``ceil(t_tx / dt)`` steps of unbroken contact, a broken link resets it (the packages stay
   with the sender); workers send to the OC or a collector, collectors to the OC only.
4. ``upload_sessions`` -- each agent's OC upload sessions, from which the executed
   ``t_refresh`` (the paper's mean period of the uploaders, Sect. 3.1) is measured.

Every request lives in exactly one slot from its issue to its delivery, so the ledger cannot
lose a package: a slot is OPEN (on the map, maybe being gathered) or HELD (a package held by
``slot_holder``, maybe in flight); when the OC receives it the slot is refilled by a new
request at that instant. :meth:`World.check_invariants` verifies this bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np

from gatherzoo.grid.arrays import EPS
from gatherzoo.grid.fmm import MOVE_LENGTHS, MOVES
from gatherzoo.grid.links import link_matrix
from gatherzoo.mission import rules
from gatherzoo.mission.layout import Layout
from gatherzoo.mission.records import Metrics, WorldSummary
from gatherzoo.mission.reward import delivery_reward
from gatherzoo.mission.rules import NOBODY, OC
from gatherzoo.scenario.config import Scenario
from gatherzoo.scenario.roles import Role
from gatherzoo.scenario.utility import Weighting, refresh_time

__all__ = ["OC", "Action", "RequestState", "Role", "Snapshot", "World"]


class RequestState(IntEnum):
    OPEN = 0
    HELD = 1


class Action(IntEnum):
    """The 9 actions: stay, then the 8 moves of :data:`gatherzoo.grid.fmm.MOVES`."""

    STAY = 0
    N = 1
    NE = 2
    E = 3
    SE = 4
    S = 5
    SW = 6
    W = 7
    NW = 8


# ------------------------------------------------------------------------------------ state
@dataclass(frozen=True)
class Snapshot:
    """A read-only copy of what the OC broadcasts and the team's telemetry at one instant.

    Agents are indexed 0..N-1 (``agent_i``); requests by slot 0..M-1. ``request_taken`` is
    True when the request's data is already held by an agent (not yet at the OC);
    ``transmitting_to`` is -2 (none), -1 (the OC) or an agent index.
    """

    t: float
    step: int
    positions: np.ndarray
    roles: np.ndarray
    enabled: np.ndarray
    in_transit: np.ndarray
    held: np.ndarray
    gathering: np.ndarray
    transmitting_to: np.ndarray
    request_ids: np.ndarray
    request_cells: np.ndarray
    request_times: np.ndarray
    request_taken: np.ndarray
    request_claimed_by: np.ndarray

    @property
    def open_mask(self) -> np.ndarray:
        """Requests still to be gathered (on the map)."""
        return ~self.request_taken


class World:
    """Agents, request slots and the delivery ledger of one mission; see the module docstring."""

    def __init__(self, scenario: Scenario, layout: Layout, t_ref: float) -> None:
        self.scenario = scenario
        self.layout = layout
        self.n = int(scenario.n_agents)
        self.m = int(scenario.n_goals)
        self.dt = float(scenario.step_seconds)
        self.t_ref = float(t_ref)
        self.gather_steps = scenario.steps(scenario.t_gather)
        self.tx_steps = scenario.steps(scenario.t_tx)
        self.batch = scenario.tx_mode == "batch"
        self.n_steps = max(1, scenario.steps(scenario.t_mission))
        self._d_com = float(scenario.d_com)
        self._inv_speed = 1.0 / float(scenario.speed)
        n, m = self.n, self.m
        self.pos = np.zeros((n, 2), dtype=np.int64)
        self.target = np.zeros((n, 2), dtype=np.int64)
        self.move_left = np.zeros(n)
        self.credit = np.zeros(n)
        self.arrived = np.zeros(n, dtype=bool)
        self.role = np.zeros(n, dtype=np.int8)
        self.direct = np.zeros(n, dtype=bool)
        """Workers that send to the OC only (reset option ``direct``)."""
        self.enabled = np.ones(n, dtype=bool)
        self.fault_time = np.full(n, np.inf)
        self.gather_slot = np.full(n, -1, dtype=np.int64)
        self.gather_count = np.zeros(n, dtype=np.int64)
        self.tx_slot = np.full(n, -1, dtype=np.int64)
        self.tx_to = np.full(n, NOBODY, dtype=np.int64)
        self.tx_count = np.zeros(n, dtype=np.int64)
        self.held = np.zeros(n, dtype=np.int64)
        self.link = np.zeros((n, n), dtype=bool)
        self.d2 = np.zeros((n, n), dtype=np.int64)
        self._wc_pairs = np.zeros((n, n), dtype=bool)
        self._free = np.ascontiguousarray(layout.grid.free)
        self._next_fault = np.inf
        self._tau_sum = 0.0
        self.slot_id = np.zeros(m, dtype=np.int64)
        self.slot_cell = np.zeros((m, 2), dtype=np.int64)
        self.slot_t = np.zeros(m)
        self.slot_state = np.zeros(m, dtype=np.int8)
        self.slot_claim = np.full(m, -1, dtype=np.int64)
        self.slot_holder = np.full(m, -1, dtype=np.int64)
        self.slot_by = np.full(m, -1, dtype=np.int64)
        self.slot_t_gathered = np.full(m, np.nan)
        self.slot_hops = np.zeros(m, dtype=np.int64)
        self.slot_tx = np.zeros(m, dtype=bool)
        self.in_session = np.zeros(n, dtype=bool)
        self.sessions = np.zeros(n, dtype=np.int64)
        self.session_first = np.zeros(n)
        self.session_last = np.zeros(n)
        self.session_packages = np.zeros(n, dtype=np.int64)
        self._t_refresh = 0.0
        self.req_at = np.full((layout.rows, layout.cols), -1, dtype=np.int64)
        # At most one package per sender a step under "package", every held one under "batch":
        # never more than the M slots.
        self._out_slot = np.zeros(max(n, m), dtype=np.int64)
        self._out_sender = np.zeros(max(n, m), dtype=np.int64)
        self.k = 0
        self.ledger: dict[str, list[Any]] = {}
        self._rng: np.random.Generator = np.random.default_rng(0)
        self._queue: list[tuple[int, int]] = []

    # ----------------------------------------------------------------------------- episode
    @property
    def t(self) -> float:
        return self.k * self.dt

    @property
    def done(self) -> bool:
        return self.k >= self.n_steps

    def reset(
        self,
        rng: np.random.Generator,
        roles: np.ndarray,
        direct: np.ndarray,
        positions: np.ndarray,
        requests: list[tuple[int, int]],
        faults: np.ndarray,
    ) -> None:
        """Start a mission (inputs already validated by the env)."""
        self._rng = rng
        self.k = 0
        self.pos[:] = positions
        self.target[:] = positions
        self.move_left[:] = 0.0
        self.credit[:] = 0.0
        self.arrived[:] = False
        self.role[:] = roles
        self.direct[:] = direct
        self.enabled[:] = True
        self.fault_time[:] = faults
        self.gather_slot[:] = -1
        self.gather_count[:] = 0
        self.tx_slot[:] = -1
        self.tx_to[:] = NOBODY
        self.tx_count[:] = 0
        self.held[:] = 0
        self._wc_pairs[:] = np.triu(self.role[:, None] != self.role[None, :], 1)
        self.req_at[:] = -1
        self.slot_state[:] = RequestState.OPEN
        self.slot_claim[:] = -1
        self.slot_holder[:] = -1
        self.slot_by[:] = -1
        self.slot_t_gathered[:] = np.nan
        self.slot_hops[:] = 0
        self.slot_tx[:] = False
        self.in_session[:] = False
        self.sessions[:] = 0
        self.session_first[:] = 0.0
        self.session_last[:] = 0.0
        self.session_packages[:] = 0
        self._t_refresh = 0.0
        self.ledger = {
            k: []
            for k in (
                "id",
                "t_request",
                "t_gathered",
                "t_delivered",
                "tau",
                "gatherer",
                "sender",
                "hops",
                "reward",
            )
        }
        self._next_id = 0
        self._tau_sum = 0.0
        self._queue = [(int(r), int(c)) for r, c in requests]
        for s in range(self.m):
            self._issue(s)
        self._apply_faults()
        self.compute_links()

    def _draw_cell(self) -> tuple[int, int]:
        while self._queue:
            r, c = self._queue.pop(0)
            if self.req_at[r, c] < 0:
                return r, c
        cells = self.layout.free_cells
        while True:
            r, c = cells[self._rng.integers(len(cells))]
            if self.req_at[r, c] < 0:
                return int(r), int(c)

    def _issue(self, s: int) -> None:
        r, c = self._draw_cell()
        self.slot_id[s] = self._next_id
        self._next_id += 1
        self.slot_cell[s] = (r, c)
        self.slot_t[s] = self.t
        self.slot_state[s] = RequestState.OPEN
        self.slot_claim[s] = -1
        self.slot_holder[s] = -1
        self.slot_by[s] = -1
        self.slot_t_gathered[s] = np.nan
        self.slot_hops[s] = 0
        self.req_at[r, c] = s

    def _apply_faults(self) -> None:
        newly = self.enabled & (self.fault_time <= self.t + EPS)
        pending = self.fault_time[self.enabled & ~newly]
        self._next_fault = float(pending.min()) if len(pending) else np.inf
        for i in np.flatnonzero(newly):
            self.enabled[i] = False
            if self.gather_slot[i] >= 0:
                self.slot_claim[self.gather_slot[i]] = -1
            self.gather_slot[i] = -1
            self.gather_count[i] = 0
            self.tx_slot[i] = -1
            self.tx_to[i] = NOBODY
            self.tx_count[i] = 0
            self.slot_tx[self.slot_holder == i] = False
            self.move_left[i] = 0.0
            self.credit[i] = 0.0
            self.target[i] = self.pos[i]

    def compute_links(self) -> None:
        """Worker-collector links at this instant: the link rule,
        :func:`gatherzoo.grid.links.linked`."""
        link_matrix(
            self._free,
            self.pos,
            self._d_com,
            pairs=self._wc_pairs,
            active=self.enabled,
            d2=self.d2,
            link=self.link,
        )

    def step(self, actions: np.ndarray) -> float:
        """Advance one step with validated actions (int64, one per agent); returns the reward."""
        rules.motion(
            actions,
            self.pos,
            self.target,
            self.move_left,
            self.credit,
            self.enabled,
            self.dt,
            self._inv_speed,
            MOVES,
            MOVE_LENGTHS,
            self.arrived,
        )
        t_next = (self.k + 1) * self.dt
        rules.gather(
            self.pos,
            self.role,
            self.enabled,
            self.move_left,
            self.arrived,
            self.gather_slot,
            self.gather_count,
            self.gather_steps,
            self.req_at,
            self.slot_state,
            self.slot_claim,
            self.slot_holder,
            self.slot_by,
            self.slot_t_gathered,
            self.held,
            t_next,
        )
        self.compute_links()
        nd = rules.transmit(
            self.pos,
            self.role,
            self.direct,
            self.enabled,
            self.held,
            self.tx_slot,
            self.tx_to,
            self.tx_count,
            self.tx_steps,
            self.layout.oc_link,
            self.link,
            self.d2,
            self.slot_state,
            self.slot_holder,
            self.slot_t,
            self.slot_hops,
            self.slot_tx,
            self.batch,
            self._out_slot,
            self._out_sender,
        )
        self.k += 1
        rules.upload_sessions(
            self.pos,
            self.enabled,
            self.layout.oc_link,
            nd,
            self._out_sender,
            self.t,
            self.in_session,
            self.sessions,
            self.session_first,
            self.session_last,
            self.session_packages,
        )
        reward = self._deliver(nd) if nd else 0.0
        if self.t + EPS >= self._next_fault:
            self._apply_faults()
        return reward

    def _deliver(self, nd: int) -> float:
        sc = self.scenario
        t = self.t
        total = 0.0
        led = self.ledger
        for q in range(nd):
            s = int(self._out_slot[q])
            tau = t - float(self.slot_t[s])
            r = delivery_reward(tau, m=self.m, alpha=sc.alpha, beta=sc.beta, t_ref=self.t_ref)
            total += r
            led["id"].append(int(self.slot_id[s]))
            led["t_request"].append(float(self.slot_t[s]))
            led["t_gathered"].append(float(self.slot_t_gathered[s]))
            led["t_delivered"].append(t)
            led["tau"].append(tau)
            self._tau_sum += tau
            led["gatherer"].append(int(self.slot_by[s]))
            led["sender"].append(int(self._out_sender[q]))
            led["hops"].append(int(self.slot_hops[s]))
            led["reward"].append(r)
            self._issue(s)
        t_ref = self.t_refresh()
        self._t_refresh = t_ref if t_ref is not None else 0.0
        return total

    def upload_periods(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(uploaders, periods, packages)``: the agents with at least two OC upload sessions,
        the mean interval between their sessions (s) and their packages per session.

        The mean of consecutive intervals is ``(t_last - t_first) / (sessions - 1)``."""
        up = np.flatnonzero(self.sessions >= 2)
        n = self.sessions[up]
        periods = (self.session_last[up] - self.session_first[up]) / (n - 1)
        return up, periods, self.session_packages[up] / n

    def t_refresh(self, weighting: Weighting = "uploaders") -> float | None:
        """The executed ``T_refresh`` (the env's page, "Metrics"); None without an uploader."""
        up, periods, packages = self.upload_periods()
        return refresh_time(periods, packages, weighting) if up.size else None

    # ------------------------------------------------------------------------------- views
    def action_masks(self) -> np.ndarray:
        """``(N, 9)`` int8: 1 where an action is allowed (stay only when in transit/disabled)."""
        mask = self.layout.move_mask[self.pos[:, 0], self.pos[:, 1]].astype(np.int8)
        mask[~self.enabled | (self.move_left > 0.0), 1:] = 0
        return mask

    def snapshot(self) -> Snapshot:
        def ro(a: np.ndarray) -> np.ndarray:
            a = a.copy()
            a.setflags(write=False)
            return a

        return Snapshot(
            t=self.t,
            step=self.k,
            positions=ro(self.pos),
            roles=ro(self.role),
            enabled=ro(self.enabled),
            in_transit=ro(self.move_left > 0.0),
            held=ro(self.held),
            gathering=ro(self.gather_slot),
            transmitting_to=ro(np.where(self.tx_slot >= 0, self.tx_to, NOBODY)),
            request_ids=ro(self.slot_id),
            request_cells=ro(self.slot_cell),
            request_times=ro(self.slot_t),
            request_taken=ro(self.slot_state == RequestState.HELD),
            request_claimed_by=ro(self.slot_claim),
        )

    def metrics(self) -> Metrics:
        """Team metrics at the current instant (see the env docstring, "Metrics"): the same keys
        at every instant, Python numbers and one int64 array, 0.0 for a mean over nothing."""
        md = len(self.ledger["tau"])
        n_open, t_open, t_all, flying = rules.tally(self.slot_state, self.slot_t, self.tx_slot)
        t = self.t
        held = self.held.copy()  # int64, a fresh array each call
        return {
            "t": t,
            "step": self.k,
            "deliveries": md,
            "t_refresh": self._t_refresh,
            "mean_tau": self._tau_sum / md if md else 0.0,
            "open_requests": n_open,
            "open_age_mean": t - t_open / n_open if n_open else 0.0,
            "outstanding_age_mean": t - t_all / self.m,
            "held": held,
            "held_total": sum(held.tolist()),
            "in_flight": flying,
        }

    def summary(self, weighting: Weighting = "uploaders") -> WorldSummary:
        """The episode summary: deliveries, refresh times, return and its eq. (5) terms;
        ``weighting`` averages the uploaders' periods into ``t_refresh`` as the planner does."""
        led = self.ledger
        md = len(led["tau"])
        mean_tau = (sum(led["tau"]) / md) if md else None
        sc = self.scenario
        gathered = np.bincount(np.asarray(led["gatherer"], dtype=np.int64), minlength=self.n)
        up, periods, _ = self.upload_periods()
        period_of: list[float | None] = [None] * self.n
        for i, p in zip(up.tolist(), periods.tolist()):
            period_of[i] = float(p)
        return {
            "t": self.t,
            "steps": self.k,
            "deliveries": md,
            "t_refresh": self.t_refresh(weighting),
            "t_refresh_weighting": weighting,
            "uploaders": tuple(int(i) for i in up),
            "upload_sessions": tuple(int(k) for k in self.sessions),
            "upload_periods": tuple(period_of),
            "mean_tau": mean_tau,
            "max_tau": max(led["tau"]) if md else None,
            "return": float(sum(led["reward"])),
            "delivery_term": sc.beta * md / self.m,
            "refresh_term": (
                (sc.alpha * md / self.m * (1.0 - mean_tau / self.t_ref))
                if mean_tau is not None
                else 0.0
            ),
            "t_ref": self.t_ref,
            "relayed": int(sum(1 for h in led["hops"] if h > 0)),
            "gathered_by_agent": tuple(int(g) for g in gathered),
            "held_at_end": int(self.held.sum()),
            "open_at_end": int((self.slot_state == RequestState.OPEN).sum()),
            "n_collectors": int((self.role == Role.COLLECTOR).sum()),
            "disabled": tuple(int(i) for i in np.flatnonzero(~self.enabled)),
        }

    # -------------------------------------------------------------------------- invariants
    def check_invariants(self) -> None:
        """Raise ``AssertionError`` naming the first broken bookkeeping rule."""
        open_ = self.slot_state == RequestState.OPEN
        held_ = self.slot_state == RequestState.HELD
        assert np.all(open_ | held_), "a slot is neither open nor held (a lost package)"
        ids = self.slot_id.tolist()
        delivered = self.ledger["id"]
        assert len(set(ids)) == self.m, "two slots carry the same request id"
        assert len(set(delivered)) == len(delivered), "a package was delivered twice"
        assert not set(ids) & set(delivered), "a delivered request is still open or held"
        assert set(ids) | set(delivered) == set(range(self._next_id)), "an issued request is lost"
        assert np.all(self.slot_holder[open_] == -1), "an open request has a holder"
        assert np.all(self.slot_holder[held_] >= 0), "a held package has no holder"
        counts = np.bincount(self.slot_holder[held_], minlength=self.n)
        assert np.array_equal(counts, self.held), f"held counts {self.held} != ledger {counts}"
        cells = self.slot_cell[open_]
        assert np.array_equal(self.req_at[cells[:, 0], cells[:, 1]], np.flatnonzero(open_)), (
            "the request map disagrees with the open slots"
        )
        assert int((self.req_at >= 0).sum()) == int(open_.sum()), "a stale request on the map"
        assert np.all(self.layout.mission[self.pos[:, 0], self.pos[:, 1]]), "an agent left"
        for i in range(self.n):
            s = self.gather_slot[i]
            if s >= 0:
                assert open_[s] and self.slot_claim[s] == i, f"agent {i} gathers a bad slot"
                assert self.enabled[i] and self.role[i] == Role.WORKER, f"agent {i} gathers"
            s = self.tx_slot[i]
            if s >= 0:
                assert held_[s] and self.slot_holder[s] == i, f"agent {i} sends a package it lacks"
                assert self.enabled[i], f"disabled agent {i} transmits"
                j = self.tx_to[i]
                assert j == OC or (
                    self.role[i] == Role.WORKER and self.role[j] == Role.COLLECTOR
                ), f"agent {i} transmits to {j}, against the role rules"
        if self.batch:
            batch_of = self.slot_holder[self.slot_tx]
            assert np.all(held_[self.slot_tx]), "a package in a batch is not held"
            assert np.all(self.tx_slot[batch_of] >= 0), "a batch of a sender that is not sending"
        else:
            assert not self.slot_tx.any(), "a batch mark under tx_mode 'package'"
        claims = self.slot_claim[self.slot_claim >= 0]
        assert len(set(claims.tolist())) == len(claims), "one agent claims two requests"
        tg = self.scenario.t_gather - 1e-6
        assert all(x >= tg for x in self.ledger["tau"]), "a refresh time below t_gather"
        gt = self.slot_t_gathered[held_] - self.slot_t[held_]
        assert np.all(gt >= tg), "a package gathered faster than t_gather"
