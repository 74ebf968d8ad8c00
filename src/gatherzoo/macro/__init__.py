"""Macro-action mode of ``DataGathering-v0``: temporally extended worker and collector actions.

:mod:`~gatherzoo.macro.controller` (the macros, news, candidates, observation and FMM
execution), :mod:`~gatherzoo.macro.env` (:class:`MacroEnv`, the ParallelEnv wrapper, an SMDP)
and :mod:`~gatherzoo.macro.policy` (:class:`MacroPolicy`, a chooser of macros as a policy on the
primitive env, and the scripted :class:`NearestMacro`).
"""

from gatherzoo.macro.controller import Macro, MacroConfig, MacroController
from gatherzoo.macro.env import MacroEnv, macro_env
from gatherzoo.macro.policy import MacroPolicy, NearestMacro

__all__ = [
    "Macro",
    "MacroConfig",
    "MacroController",
    "MacroEnv",
    "MacroPolicy",
    "NearestMacro",
    "macro_env",
]
