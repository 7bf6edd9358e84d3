"""Uncertainty sweeps: sample what is uncertain, fly many pushes, map P(failure).

:mod:`.uncertainty` reads the distributions, :mod:`.core` runs and stores the
episodes (resumable, deterministic per episode, local or on Dask),
:mod:`.backends` decides each episode's outcome (static model or simulator),
:mod:`.analysis` turns episodes into P(failure) maps and the numbers the paper
judged by eye, and writes the report.

Examples
--------
>>> from pushsafe.sweep import MAX_EPISODES, SweepSpec
>>> MAX_EPISODES
1000000
"""

from .analysis import SweepAnalysis, SweepReport, analyse, run_and_report
from .backends import BACKENDS, make_backend
from .core import (
    MAX_EPISODES,
    SweepError,
    SweepInterrupted,
    SweepRun,
    SweepSpec,
    parse_range,
    read_episodes,
    run_sweep,
)

__all__ = [
    "BACKENDS",
    "MAX_EPISODES",
    "SweepAnalysis",
    "SweepError",
    "SweepInterrupted",
    "SweepReport",
    "SweepRun",
    "SweepSpec",
    "analyse",
    "make_backend",
    "parse_range",
    "read_episodes",
    "run_and_report",
    "run_sweep",
]
