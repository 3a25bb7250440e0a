"""Evaluations of the whole build (metrics as pure functions, and the loops that score a dataset)."""
