"""Uncertainty sweeps: sample what is uncertain, fly many pushes, map P(failure).

What is uncertain and each episode's identity live below this package, in
:mod:`pushsafe.sampling`. Here: :mod:`.spec` (what a run is: a grid or a list
of cases), :mod:`.store` (the Parquet folder, or memory), :mod:`.schedulers`
(this process, a local pool, Dask), :mod:`.runner` (the one runner: tasks in
chunks, kept as they finish, resumable, interruptible), :mod:`.backends`
(what decides each episode: the static model or the simulator),
:mod:`.estimate` (P(failure) of listed cases, the one estimator) and
:mod:`.analysis` (P(failure) maps and the numbers the paper judged by eye,
the report).

Examples
--------
>>> from pushsafe.sweep import MAX_EPISODES, SweepSpec
>>> MAX_EPISODES
1000000
"""

from .analysis import SweepAnalysis, SweepReport, analyse, run_and_report
from .backends import BACKENDS, make_backend
from .estimate import FailureEstimate, estimate_failures
from .runner import SweepInterrupted, SweepRun, run_episodes, run_sweep
from .spec import MAX_EPISODES, CaseSpec, SweepError, SweepSpec, parse_range
from .store import read_episodes

__all__ = [
    "BACKENDS",
    "MAX_EPISODES",
    "CaseSpec",
    "FailureEstimate",
    "SweepAnalysis",
    "SweepError",
    "SweepInterrupted",
    "SweepReport",
    "SweepRun",
    "SweepSpec",
    "analyse",
    "estimate_failures",
    "make_backend",
    "parse_range",
    "read_episodes",
    "run_and_report",
    "run_episodes",
    "run_sweep",
]
