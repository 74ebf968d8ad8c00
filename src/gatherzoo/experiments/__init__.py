"""Experiments (Sect. 7): seeded evaluation episodes, the paper's reproduction grid, recorded
episodes and the demo pipeline."""
