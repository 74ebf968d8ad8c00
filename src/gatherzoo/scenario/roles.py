"""The two roles of the team (paper Sect. 3.1): workers gather, collectors relay to the OC.

One definition for the env (whose world keeps one ``int8`` role per agent), the planner (a
plan's ``roles``) and the policies. An ``IntEnum`` so that it indexes numpy arrays and numba
kernels read it as 0/1; its name in lower case (``"worker"``, ``"collector"``) is the
spelling of files and reset options (:meth:`Role.parse` reads it back).
"""

from __future__ import annotations

from enum import IntEnum

from gatherzoo.utils.checks import fail

__all__ = ["Role"]


class Role(IntEnum):
    WORKER = 0
    COLLECTOR = 1

    @property
    def label(self) -> str:
        """``"worker"`` or ``"collector"``: the name written in plan files and options."""
        return self.name.lower()

    @classmethod
    def parse(cls, value: Role | str) -> Role:
        """A :class:`Role` from itself or its label (any case); ``ValueError`` otherwise."""
        if isinstance(value, Role):
            return value
        if isinstance(value, str) and value.upper() in cls.__members__:
            return cls[value.upper()]
        fail("role", value, f"one of {[r.label for r in cls]}")
