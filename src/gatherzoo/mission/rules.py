"""The mission's rules as numba kernels (paper Sect. 3.1 and 6.2), one per rule.

Called by :meth:`gatherzoo.mission.world.World.step` in this order, over the world's arrays
(agents ``i`` in 0..N-1, request slots ``s`` in 0..M-1; roles 0 worker / 1 collector; slot
states 0 open / 1 held / 2 delivered, the last only until the world refills the slot):

1. :func:`motion` -- a move lasts ``length / speed`` seconds; the agent stays on its cell
   (in transit) until the move is complete; time left in the step of arrival carries into an
   immediately following move.
2. :func:`gather` -- resting workers keep or drop their claim, free ones claim the open
   request under them (lowest index first; the step counts if they rested there through it
   and the request was free through it), claims that reached the needed steps become held
   packages.
3. links -- the worker-collector pairs within ``d_com`` and line of sight, by the link rule's
   own kernel :func:`gatherzoo.grid.links.link_matrix` (one owner of the rule for env and policies).
4. :func:`transmit` -- transmissions in progress continue or break, complete ones hand the
   package over, idle senders holding packages start their oldest towards the OC or the
   nearest linked collector (the ``direct`` workers towards the OC only). Under
   ``tx_mode = "batch"`` a transmission carries every package its sender holds when it
   starts (marked in ``slot_tx``); they cross together after ``ceil(t_tx / dt)`` linked
   steps, a broken link unmarks them (none is lost), and packages received meanwhile wait
   for the next batch.
5. :func:`upload_sessions` -- the OC upload sessions behind the executed ``t_refresh``.

The rules themselves, and the choices the paper leaves open, are documented on the env's page
(:mod:`gatherzoo.mission.data_gathering`).
"""

from __future__ import annotations

import numba
import numpy as np

from gatherzoo.grid.arrays import EPS, BoolArray, FloatArray, Int8Array, IntArray

__all__ = [
    "DELIVERED",
    "NOBODY",
    "OC",
    "gather",
    "motion",
    "tally",
    "transmit",
    "upload_sessions",
]

#: Receiver id of the operation centre in ``tx_to``; ``NOBODY`` means no transmission.
OC = -1
NOBODY = -2
#: Slot state of a package just received by the OC (until the world issues a new request).
DELIVERED = 2

Ledger = tuple[
    IntArray,  # held
    IntArray,  # tx_slot
    IntArray,  # tx_to
    IntArray,  # tx_count
    Int8Array,  # slot_state
    IntArray,  # slot_holder
    IntArray,  # slot_hops
    BoolArray,  # slot_tx
    IntArray,  # out_slot
    IntArray,  # out_sender
]
"""The arrays a completed transmission writes, as one tuple for :func:`_hand_over`."""


@numba.njit(cache=True)
def motion(
    actions: IntArray,
    pos: IntArray,
    target: IntArray,
    move_left: FloatArray,
    credit: FloatArray,
    enabled: BoolArray,
    dt: float,
    inv_speed: float,
    moves: IntArray,
    lengths: FloatArray,
    arrived: BoolArray,
) -> None:
    for i in range(pos.shape[0]):
        arrived[i] = False
        if not enabled[i]:
            continue
        if move_left[i] <= 0.0:
            a = actions[i]
            if a == 0:
                credit[i] = 0.0
                continue
            target[i, 0] = pos[i, 0] + moves[a - 1, 0]
            target[i, 1] = pos[i, 1] + moves[a - 1, 1]
            move_left[i] = lengths[a - 1] * inv_speed - credit[i]
            credit[i] = 0.0
        move_left[i] -= dt
        if move_left[i] <= EPS:
            pos[i, 0] = target[i, 0]
            pos[i, 1] = target[i, 1]
            credit[i] = max(0.0, -move_left[i])
            move_left[i] = 0.0
            arrived[i] = True


@numba.njit(cache=True)
def gather(
    pos: IntArray,
    role: Int8Array,
    enabled: BoolArray,
    move_left: FloatArray,
    arrived: BoolArray,
    gather_slot: IntArray,
    gather_count: IntArray,
    need: int,
    req_at: IntArray,
    slot_state: Int8Array,
    slot_claim: IntArray,
    slot_holder: IntArray,
    slot_by: IntArray,
    slot_t_gathered: FloatArray,
    held: IntArray,
    t_now: float,
) -> int:
    n = pos.shape[0]
    released = np.zeros(slot_state.shape[0], dtype=np.bool_)
    for i in range(n):
        s = gather_slot[i]
        if s < 0:
            continue
        if enabled[i] and move_left[i] <= 0.0 and not arrived[i]:
            gather_count[i] += 1
        else:
            slot_claim[s] = -1
            released[s] = True
            gather_slot[i] = -1
            gather_count[i] = 0
    for i in range(n):
        if gather_slot[i] >= 0 or role[i] != 0 or not enabled[i] or move_left[i] > 0.0:
            continue
        s = req_at[pos[i, 0], pos[i, 1]]
        if s >= 0 and slot_claim[s] < 0:
            # A worker that rested here through the whole step, on a request that was free
            # all along, has already gathered for one step.
            slot_claim[s] = i
            gather_slot[i] = s
            gather_count[i] = 0 if (arrived[i] or released[s]) else 1
    got = 0
    for i in range(n):
        s = gather_slot[i]
        if s >= 0 and gather_count[i] >= need:
            slot_state[s] = 1
            slot_holder[s] = i
            slot_by[s] = i
            slot_claim[s] = -1
            slot_t_gathered[s] = t_now
            req_at[pos[i, 0], pos[i, 1]] = -1
            held[i] += 1
            gather_slot[i] = -1
            gather_count[i] = 0
            got += 1
    return got


@numba.njit(cache=True)
def _receiver(
    i: int,
    pos: IntArray,
    role: Int8Array,
    direct: BoolArray,
    enabled: BoolArray,
    oc_link: BoolArray,
    link: BoolArray,
    d2: IntArray,
) -> int:
    if oc_link[pos[i, 0], pos[i, 1]]:
        return OC
    best = NOBODY
    if role[i] == 0 and not direct[i]:
        bd = 1 << 62
        for j in range(pos.shape[0]):
            if role[j] == 1 and enabled[j] and link[i, j] and d2[i, j] < bd:
                bd = d2[i, j]
                best = j
    return best


@numba.njit(cache=True)
def _pass(
    i: int,
    s: int,
    j: int,
    nd: int,
    held: IntArray,
    slot_state: Int8Array,
    slot_holder: IntArray,
    slot_hops: IntArray,
    out_slot: IntArray,
    out_sender: IntArray,
) -> int:
    """Package ``s`` of ``i`` crosses to ``j`` (the OC or a collector)."""
    held[i] -= 1
    if j == OC:
        slot_state[s] = DELIVERED
        slot_holder[s] = -1
        out_slot[nd] = s
        out_sender[nd] = i
        nd += 1
    else:
        slot_holder[s] = j
        slot_hops[s] += 1
        held[j] += 1
    return nd


@numba.njit(cache=True)
def _hand_over(i: int, nd: int, ledger: Ledger, batch: bool) -> int:
    """Complete sender ``i``'s transmission: its package (or batch) crosses to ``tx_to[i]``."""
    held, tx_slot, tx_to, tx_count, slot_state, slot_holder, slot_hops, slot_tx = ledger[:8]
    out_slot, out_sender = ledger[8], ledger[9]
    j = tx_to[i]
    if batch:  # every package of the batch (marked when it started) crosses at once
        for s in range(slot_state.shape[0]):
            if slot_tx[s] and slot_holder[s] == i:
                slot_tx[s] = False
                nd = _pass(
                    i, s, j, nd, held, slot_state, slot_holder, slot_hops, out_slot, out_sender
                )
    else:
        nd = _pass(
            i, tx_slot[i], j, nd, held, slot_state, slot_holder, slot_hops, out_slot, out_sender
        )
    tx_slot[i] = -1
    tx_to[i] = NOBODY
    tx_count[i] = 0
    return nd


@numba.njit(cache=True)
def _drop_batch(i: int, slot_holder: IntArray, slot_tx: BoolArray) -> None:
    for s in range(slot_tx.shape[0]):
        if slot_tx[s] and slot_holder[s] == i:
            slot_tx[s] = False


@numba.njit(cache=True)
def transmit(
    pos: IntArray,
    role: Int8Array,
    direct: BoolArray,
    enabled: BoolArray,
    held: IntArray,
    tx_slot: IntArray,
    tx_to: IntArray,
    tx_count: IntArray,
    need: int,
    oc_link: BoolArray,
    link: BoolArray,
    d2: IntArray,
    slot_state: Int8Array,
    slot_holder: IntArray,
    slot_t: FloatArray,
    slot_hops: IntArray,
    slot_tx: BoolArray,
    batch: bool,
    out_slot: IntArray,
    out_sender: IntArray,
) -> int:
    n = pos.shape[0]
    m = slot_state.shape[0]
    sent = np.zeros(n, dtype=np.bool_)
    nd = 0
    ledger = (
        held, tx_slot, tx_to, tx_count, slot_state, slot_holder, slot_hops, slot_tx, out_slot,
        out_sender,
    )  # fmt: skip
    for i in range(n):  # contact sampled at the step end: continue or break
        if tx_slot[i] < 0:
            continue
        j = tx_to[i]
        if j == OC:
            ok = enabled[i] and oc_link[pos[i, 0], pos[i, 1]]
        else:
            ok = enabled[i] and enabled[j] and link[i, j]
        if ok:
            tx_count[i] += 1
        else:  # a broken link: the packages stay with the sender, nothing is lost
            if batch:
                _drop_batch(i, slot_holder, slot_tx)
            tx_slot[i] = -1
            tx_to[i] = NOBODY
            tx_count[i] = 0
    for i in range(n):  # complete
        if tx_slot[i] >= 0 and tx_count[i] >= need:
            nd = _hand_over(i, nd, ledger, batch)
            sent[i] = True
    for i in range(n):  # start the oldest held package (or all held: a batch) towards a receiver
        if tx_slot[i] >= 0 or held[i] == 0 or not enabled[i]:
            continue
        j = _receiver(i, pos, role, direct, enabled, oc_link, link, d2)
        if j == NOBODY:
            continue
        best = -1
        bt = np.inf
        for s in range(m):
            if slot_state[s] == 1 and slot_holder[s] == i:
                if batch:
                    slot_tx[s] = True
                if slot_t[s] < bt:
                    bt = slot_t[s]
                    best = s
        tx_slot[i] = best
        tx_to[i] = j
        tx_count[i] = 0
        if need == 0 and not sent[i]:
            nd = _hand_over(i, nd, ledger, batch)
            sent[i] = True
    return nd


@numba.njit(cache=True)
def upload_sessions(
    pos: IntArray,
    enabled: BoolArray,
    oc_link: BoolArray,
    nd: int,
    out_sender: IntArray,
    t: float,
    in_session: BoolArray,
    n_sessions: IntArray,
    t_first: FloatArray,
    t_last: FloatArray,
    packages: IntArray,
) -> None:
    """Bookkeeping of the OC upload sessions (see the env's page, "Metrics").

    A session of agent ``i`` is a maximal run of step ends at which ``i`` is enabled and in
    the OC's link area, with at least one package of ``i`` received by the OC in it; its time
    is that of its last such delivery. Per agent: ``n_sessions``, ``t_first`` (time of the
    first session), ``t_last`` (of the latest), ``packages`` (delivered in sessions).
    """
    for q in range(nd):
        i = out_sender[q]
        if not in_session[i]:
            in_session[i] = True
            n_sessions[i] += 1
        if n_sessions[i] == 1:
            t_first[i] = t
        t_last[i] = t
        packages[i] += 1
    for i in range(pos.shape[0]):
        if in_session[i] and not (enabled[i] and oc_link[pos[i, 0], pos[i, 1]]):
            in_session[i] = False


@numba.njit(cache=True)
def tally(
    slot_state: Int8Array, slot_t: FloatArray, tx_slot: IntArray
) -> tuple[int, float, float, int]:
    n_open = 0
    t_open = 0.0
    t_all = 0.0
    for s in range(slot_state.shape[0]):
        t_all += slot_t[s]
        if slot_state[s] == 0:
            n_open += 1
            t_open += slot_t[s]
    flying = 0
    for i in range(tx_slot.shape[0]):
        if tx_slot[i] >= 0:
            flying += 1
    return n_open, t_open, t_all, flying
