"""Macro-action mode of ``DataGathering-v0``: temporally extended worker and collector actions.

:mod:`~gatherzoo.learning.macro.controller` (the macros, news, candidates, observation and
execution; its numba kernels in :mod:`~gatherzoo.learning.macro.kernels`, its grid searches and
walks in :mod:`~gatherzoo.learning.macro.paths` and :mod:`~gatherzoo.learning.macro.walks`),
:mod:`~gatherzoo.learning.macro.env` (:class:`MacroEnv`, the ParallelEnv wrapper, an
SMDP) and :mod:`~gatherzoo.learning.macro.policy` (:class:`MacroPolicy`, a chooser of macros as a
policy on the primitive env, and the scripted :class:`NearestMacro`).
"""

from gatherzoo.learning.macro.controller import (
    Macro,
    MacroConfig,
    MacroController,
    saved_config,
)
from gatherzoo.learning.macro.env import MacroEnv, macro_env
from gatherzoo.learning.macro.policy import MacroPolicy, NearestMacro

__all__ = [
    "Macro",
    "MacroConfig",
    "MacroController",
    "MacroEnv",
    "MacroPolicy",
    "NearestMacro",
    "macro_env",
    "saved_config",
]
