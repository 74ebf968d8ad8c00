"""Micro-benchmarks of the planner's building blocks."""
