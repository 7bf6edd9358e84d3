"""The one runner of episodes: a spec's tasks, in chunks, on a scheduler, into a store.

:func:`run_episodes` is what every command that flies episodes uses (a
sweep, a P(failure) estimate, a calibration): the spec lists the tasks
(:mod:`.spec`), the store says which are done (:mod:`.store`), the missing
ones run in chunks on a scheduler (:mod:`.schedulers`), and each finished
chunk is kept at once. Each episode's random stream depends on its task and
the seed only (:func:`pushsafe.sampling.episode_rng`), so the rows never
depend on the scheduler, the worker count, the chunking or a resume.

Chunks are the backend's ``default_chunk`` episodes, sized by time (a few
seconds of one core: 16 MuJoCo episodes, 256 static ones), so an interrupt
loses at most the chunk each worker was running. Ctrl-C stops the workers at
once and raises :class:`SweepInterrupted`, which says how many episodes are
kept; a failure (a full disk, say) stops them too. A run that fails or is
interrupted before any episode is kept leaves no new folder behind.
:func:`run_sweep` is :func:`run_episodes` into a sweep's folder.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..platform import Platform
from ..sampling import Task, Uncertainty
from .schedulers import (
    check_scheduler,
    check_workers,
    ignore_sigint,
    open_scheduler,
    restore_sigint,
)
from .spec import Spec, check_int
from .store import EpisodeStore, ParquetStore

if TYPE_CHECKING:  # pragma: no cover
    from .backends import Backend

__all__ = ["DEFAULT_CHUNK", "SweepInterrupted", "SweepRun", "run_episodes", "run_sweep"]

#: Episodes per chunk when neither the caller nor the backend gives a size.
DEFAULT_CHUNK = 32


class SweepInterrupted(KeyboardInterrupt):
    """A run of episodes was interrupted (Ctrl-C); every finished chunk is kept.

    Parameters
    ----------
    out
        The folder the episodes are stored in, or ``None`` (kept in memory, now lost).
    stored
        Episodes kept (finished before the interrupt, or by earlier runs).
    total
        Episodes of the whole run.
    """

    def __init__(self, out: Path | None, stored: int, total: int) -> None:
        where = f"in {out}" if out is not None else "(in memory, not stored)"
        super().__init__(f"run {where} interrupted: {stored} of {total} episodes finished")
        self.out = None if out is None else Path(out)
        self.stored = stored
        self.total = total


@dataclass(frozen=True)
class SweepRun:
    """What :func:`run_episodes` did.

    Attributes
    ----------
    out
        The folder the episodes are stored in (``None``: in memory).
    total, ran, skipped
        Episodes of the run, run now, and found stored (``resume``).
    seconds
        Wall time of the run, s.
    scheduler
        Where the chunks ran.
    """

    out: Path | None
    total: int
    ran: int
    skipped: int
    seconds: float
    scheduler: str = "local"

    @property
    def episodes_per_second(self) -> float:
        """Episodes run per wall-clock second."""
        return self.ran / self.seconds if self.seconds > 0 else math.inf


def _chunks(tasks: list[Task], size: int) -> list[list[Task]]:
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


def run_episodes(
    spec: Spec,
    platform: Platform,
    uncertainty: Uncertainty,
    backend: Backend,
    store: EpisodeStore,
    *,
    scheduler: str = "local",
    workers: int | None = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepRun:
    """Run (or resume) the episodes of ``spec`` that ``store`` lacks, keeping each chunk at once.

    Parameters
    ----------
    spec
        The tasks, the seed and the settings (:class:`~.spec.SweepSpec` or
        :class:`~.spec.CaseSpec`).
    platform, uncertainty, backend
        What flies, what is uncertain, what decides each episode.
    store
        Where finished chunks go (:class:`~.store.ParquetStore` or
        :class:`~.store.MemoryStore`).
    scheduler
        ``"local"``, ``"dask-local"`` or ``"tcp://HOST:PORT"``.
    workers
        Worker processes for ``local`` and ``dask-local`` (default: all cores;
        at most :data:`~.schedulers.WORKERS_PER_CORE` per core; never more
        than there are chunks).
    resume
        Continue: only the missing tasks run; the stored settings must equal ``spec``.
    chunk_size
        Episodes per chunk (one Parquet file); default the backend's ``default_chunk``.
    progress
        Called with ``(episodes_done, episodes_total)`` once every check has
        passed and the store is open, then after each chunk.

    Returns
    -------
    SweepRun

    Raises
    ------
    SweepError
        A bad setting, a store that holds another run, a resume's settings
        differ, a part file is damaged, the scheduler cannot be reached
        (nothing is written then), or a chunk cannot be stored (the workers
        are stopped; what was stored stays).
    SweepInterrupted
        Ctrl-C: the workers are stopped, the finished chunks are kept.
    """
    check_scheduler(scheduler)
    check_workers(workers)
    if chunk_size is None:
        chunk_size = int(getattr(backend, "default_chunk", DEFAULT_CHUNK))
    check_int(chunk_size, "chunk_size", 1)
    check = getattr(backend, "check", None)
    if check is not None:
        check(spec)  # e.g. a too short duration fails here, before any work
    store.check()
    spec_doc = spec.to_dict()
    done = store.done(spec_doc, resume)
    all_tasks = spec.tasks()
    todo = [t for t in all_tasks if t.key() not in done]
    skipped = len(all_tasks) - len(todo)
    chunks = _chunks(todo, chunk_size)
    job = (backend, platform, uncertainty, spec.seed)
    try:
        with open_scheduler(scheduler, workers, len(chunks)) as runner:  # reachable first
            store.open(spec_doc)
            start = time.perf_counter()
            n_done = skipped

            def finished(idx: int, rows: list[dict]) -> None:
                nonlocal n_done
                store.add(rows)
                n_done += len(rows)
                if progress:
                    progress(n_done, len(all_tasks))

            try:
                if progress:
                    progress(n_done, len(all_tasks))
                if chunks:
                    runner.run(chunks, job, finished)
            except KeyboardInterrupt:
                previous = ignore_sigint()
                try:
                    runner.abort()
                    stored = store.count()
                finally:
                    restore_sigint(previous)
                raise SweepInterrupted(store.where, stored, len(all_tasks)) from None
    except BaseException:
        store.discard_if_empty()
        raise
    return SweepRun(
        store.where, len(all_tasks), len(todo), skipped, time.perf_counter() - start, str(scheduler)
    )


def run_sweep(
    spec: Spec,
    platform: Platform,
    uncertainty: Uncertainty,
    backend: Backend,
    out: str | Path,
    *,
    scheduler: str = "local",
    workers: int | None = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepRun:
    """:func:`run_episodes` into the sweep folder ``out`` (``sweep.json``, ``episodes/``)."""
    return run_episodes(
        spec, platform, uncertainty, backend, ParquetStore(out), scheduler=scheduler,
        workers=workers, resume=resume, chunk_size=chunk_size, progress=progress,
    )  # fmt: skip
