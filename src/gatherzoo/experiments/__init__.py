"""Experiments (Sect. 7): seeded evaluation episodes and the paper's reproduction grid."""
