"""Evaluation harnesses that judge a run against the simulated truth (outside sim/)."""
