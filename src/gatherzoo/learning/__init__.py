"""Learning (above the scripted policies and the experiments that compare them).

:mod:`.macro` (macro-action mode, an SMDP), :mod:`.sb3` (the Stable-Baselines3 bridge),
:mod:`.rllib` (RLlib's conventions), :mod:`.saved` and :mod:`.rllib_policy` (saved policies
behind the one policy interface), :mod:`.smdp` (discounting by elapsed time), :mod:`.shaping`
(potential-based reward shaping), :mod:`.geodesic` (geodesic request features),
:mod:`.redrawn` (an env that draws a new scenario of a family per episode) and
:mod:`.training` (what the training scripts share).
"""
