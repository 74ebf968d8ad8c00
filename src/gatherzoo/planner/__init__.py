"""The paper's planner (Sect. 4-6)."""
