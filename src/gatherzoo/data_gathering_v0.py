"""``gatherzoo/DataGathering-v0``, published the PettingZoo way (like ``pistonball_v6``).

``from gatherzoo import data_gathering_v0`` then ``data_gathering_v0.parallel_env(...)``
(the ``ParallelEnv``), ``data_gathering_v0.env(...)`` (the AEC env with PettingZoo's usual
wrappers) or ``data_gathering_v0.raw_env(...)`` (the AEC env without them). The
documentation page is :mod:`gatherzoo.mission.data_gathering`, whose docstring this module
shares.
"""

from gatherzoo.mission import data_gathering as _page
from gatherzoo.mission.data_gathering import DataGatheringEnv, env, parallel_env, raw_env

__all__ = ["DataGatheringEnv", "env", "parallel_env", "raw_env"]
__doc__ = f"{__doc__}\n{_page.__doc__}"
