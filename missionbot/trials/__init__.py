"""Evaluation harnesses that judge the whole stack against the simulated truth (outside sim/)."""
