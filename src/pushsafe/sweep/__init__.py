"""Uncertainty sweeps: sample what is uncertain, fly many pushes, map P(failure).

:mod:`.uncertainty` reads the distributions, :mod:`.core` runs and stores the
episodes (resumable, deterministic per episode, local or on Dask),
:mod:`.backends` decides each episode's outcome (static model or simulator),
:mod:`.analysis` turns episodes into P(failure) maps and the numbers the paper
judged by eye.
"""
