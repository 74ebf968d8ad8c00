"""The grid (Sect. 3.1, 3.2): the bottom layer, what the mission and the planner stand on.

:mod:`.maps` (``GridMap``, readers and writers, the mission space), :mod:`.mapgen` (seeded
generated maps and map specs), :mod:`.fmm` (the Fast Marching Method on scikit-fmm), :mod:`.links`
(line of sight and the link rule), :mod:`.mapinfo` (a map's summary figures) and :mod:`.arrays`
(the array types of the public signatures).
"""
