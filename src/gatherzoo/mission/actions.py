"""Joint actions of ``DataGathering-v0``, parsed and checked (the env's page, "Masked actions").

One step's ``{agent: action}`` dict becomes the int64 array :meth:`World.step` takes. An action
is an ``int`` or numpy integer in ``[0, 8]`` or an integer array of size 1 (shape ``()`` or
``(1,)``, as AgileRL sends); anything else raises :class:`ActionError` naming the
agent and what was expected. A masked action follows the env's ``masked_action`` mode: a
counted stay (``"stay"``, default), the same with a ``UserWarning`` (``"warn"``), or an
:class:`ActionError` naming the agent, the action and why it is masked (``"raise"``, the state
left as it was). The common case (plain integers, nothing masked) is one numba pass.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numba
import numpy as np

from gatherzoo.grid.arrays import Int8Array, IntArray
from gatherzoo.mission.errors import ActionError
from gatherzoo.mission.records import MaskedAction
from gatherzoo.mission.world import Action, World

__all__ = ["ActionParser"]

_INT_TYPES = frozenset(
    {int, np.int64, np.int32, np.int16, np.int8, np.uint8, np.uint16, np.uint32, np.uint64, np.intp}
)
_ACTION_NAMES = [a.name for a in Action]


class ActionParser:
    """Turns ``step(actions)`` into the world's action array, applying the masked-action mode."""

    def __init__(self, agents: Sequence[str], mode: MaskedAction) -> None:
        self.possible_agents = list(agents)
        self.mode: MaskedAction = mode
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._agent_set = frozenset(self.possible_agents)
        self._ar = np.arange(len(self.possible_agents))

    def parse(
        self,
        actions: object,
        live: Sequence[str],
        masks: Int8Array,
        world: World,
        masked_counts: IntArray,
    ) -> IntArray:
        """The action array; masked actions become stays counted in ``masked_counts``."""
        if not isinstance(actions, Mapping):
            raise ActionError(f"actions: expected a dict {{agent: action}}, got {type(actions)}")
        agents = self.possible_agents
        if actions.keys() != self._agent_set:
            unknown = [a for a in actions if a not in self._index]
            if unknown:
                raise ActionError(
                    f"actions: unknown agent key(s) {unknown}; expected the agents {agents}"
                )
            missing = [a for a in live if a not in actions]
            raise ActionError(f"actions: no action for live agent(s) {missing}")
        vals = list(map(actions.__getitem__, agents))
        if not _INT_TYPES.issuperset(map(type, vals)):
            vals = [_as_int(a, v) for a, v in zip(agents, vals)]
        try:
            acts = np.array(vals, dtype=np.int64)
        except OverflowError:
            raise ActionError(
                "actions: an action is out of range; expected integers in [0, 8]"
            ) from None
        first_bad, n_masked = _check_actions(acts, masks)
        if first_bad >= 0:
            raise ActionError(
                f"actions[{agents[first_bad]!r}] = {vals[first_bad]!r}: expected "
                "an integer in [0, 8] (0 stay, 1..8 N, NE, E, SE, S, SW, W, NW)"
            )
        if n_masked:
            masked = np.flatnonzero(masks[self._ar, acts] == 0)
            if self.mode == "raise":
                i = int(masked[0])
                raise ActionError(_masked_message(world, agents[i], i, int(acts[i])))
            if self.mode == "warn":
                warnings.warn(
                    "masked actions replaced by stay: "
                    + "; ".join(
                        _masked_message(world, agents[i], int(i), int(acts[i])) for i in masked
                    ),
                    UserWarning,
                    stacklevel=4,
                )
            acts[masked] = Action.STAY
            masked_counts[masked] += 1
        return acts


def _as_int(agent: str, v: object) -> int:
    if isinstance(v, np.ndarray) and v.shape in ((), (1,)) and np.issubdtype(v.dtype, np.integer):
        return int(v.reshape(()))
    if isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_):
        return int(v)
    raise ActionError(
        f"actions[{agent!r}] = {v!r} ({type(v).__name__}): expected an integer in [0, 8] "
        "(an int, a numpy integer or an integer array of size 1)"
    )


def _masked_message(world: World, agent: str, i: int, a: int) -> str:
    if not world.enabled[i]:
        why = "the agent is disabled (only 0 stay is allowed)"
    elif world.move_left[i] > 0:
        why = "the agent is in transit (a diagonal move is not complete; only 0 stay)"
    else:
        why = "the move leaves the mission space or cuts a blocked corner"
    r, c = (int(x) for x in world.pos[i])
    return f"actions[{agent!r}] = {a} ({_ACTION_NAMES[a]}) at cell {(r, c)} is masked: {why}"


@numba.njit(cache=True)
def _check_actions(acts: IntArray, masks: Int8Array) -> tuple[int, int]:
    """(first out-of-range index or -1, number of masked actions)."""
    masked = 0
    for i in range(acts.shape[0]):
        if acts[i] < 0 or acts[i] > 8:
            return i, 0
        if masks[i, acts[i]] == 0:
            masked += 1
    return -1, masked
