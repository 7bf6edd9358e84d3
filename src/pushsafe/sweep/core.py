"""Uncertainty sweeps: many pushes per grid point, written as they come, resumable.

Every episode is a :class:`Task` ``(beta0, phi0, sample)``; its random stream
is seeded from ``(seed, beta0, phi0, sample)`` alone (NumPy ``SeedSequence``),
so a result never depends on scheduling, worker count or resumption. Tasks
are grouped in chunks; each finished chunk is written at once as one Parquet
file under ``DIR/episodes/`` (write to a temporary name, then rename), so an
interrupted sweep loses at most the chunks in flight and ``resume`` runs only
what is missing.

Where chunks run (``scheduler``):

* ``"local"`` (default): this machine's cores, a process pool (no set-up);
* ``"dask-local"``: a local Dask distributed cluster started for the sweep;
* ``"tcp://HOST:PORT"``: an existing Dask distributed scheduler.

Every check (the grid and its size, the folder, a resume's stored settings,
damaged part files, the scheduler's address) runs before anything is written.
An interrupt (Ctrl-C) stops the workers at once and raises
:class:`SweepInterrupted`, which says how many episodes are stored. Local
workers ignore Ctrl-C (the main process stops them) and end themselves when
the main process dies, even by ``kill -9``.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._util import atomic_write
from ..errors import PushsafeError, require
from ..platform import Platform
from .uncertainty import Sample, Uncertainty

if TYPE_CHECKING:  # pragma: no cover
    from .backends import Backend

__all__ = [
    "MAX_EPISODES",
    "SweepError",
    "SweepInterrupted",
    "SweepRun",
    "SweepSpec",
    "Task",
    "base_row",
    "episode_rng",
    "iter_tasks_rng",
    "parse_range",
    "read_episodes",
    "run_sweep",
]

#: The most episodes one sweep may hold (and the most values one grid axis may
#: have); a larger grid is refused before any work. Split a bigger study into sweeps.
MAX_EPISODES = 1_000_000

#: Episodes per chunk when neither the caller nor the backend gives a size.
DEFAULT_CHUNK = 32


class SweepError(PushsafeError):
    """A sweep cannot be set up or resumed as asked."""


class SweepInterrupted(KeyboardInterrupt):
    """A sweep was interrupted (Ctrl-C); every finished chunk is stored.

    Parameters
    ----------
    out
        The sweep's folder.
    stored
        Episodes stored in ``out`` (finished before the interrupt, or earlier runs).
    total
        Episodes of the whole sweep.
    """

    def __init__(self, out: Path, stored: int, total: int) -> None:
        super().__init__(f"sweep in {out} interrupted: {stored} of {total} episodes stored")
        self.out = Path(out)
        self.stored = stored
        self.total = total


@dataclass(frozen=True)
class Task:
    """One episode of a sweep.

    Attributes
    ----------
    beta_deg, phi_deg
        The planned operating point, degrees.
    sample
        The sample's number at this point, ``0 .. samples - 1``.
    """

    beta_deg: float
    phi_deg: float
    sample: int

    def key(self) -> tuple[float, float, int]:
        """``(beta_deg, phi_deg, sample)`` rounded so stored and planned tasks compare equal."""
        return (round(self.beta_deg, 9), round(self.phi_deg, 9), int(self.sample))


def parse_range(text: str, param: str) -> list[float]:
    """Parse a grid axis: ``"10:90:5"`` (inclusive), ``"10,30,60"`` or ``"60"``, degrees.

    Parameters
    ----------
    text
        The axis as written.
    param
        The parameter it is for (``"beta"``, ``"phi"``): errors name it.

    Returns
    -------
    list of float
        The values, degrees.

    Raises
    ------
    SweepError
        Not a range, a list or a number; ``STOP < START`` or ``STEP <= 0``; or more
        than :data:`MAX_EPISODES` values (checked before the list is built).
    """
    text = str(text).strip()

    def bad(why: str) -> SweepError:
        return SweepError(f"{param} {text!r}: {why}", param=param)

    try:
        if ":" in text:
            parts = [float(x) for x in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            lo, hi, step = parts
            if not all(math.isfinite(x) for x in parts):
                raise bad("START, STOP and STEP must be finite numbers")
            if step <= 0:
                raise bad(f"STEP {step:g} must be > 0")
            if hi < lo:
                raise bad(f"STOP {hi:g} is below START {lo:g}")
            n = math.floor((hi - lo) / step + 1e-9) + 1
            if n > MAX_EPISODES:
                raise bad(f"{n} values, more than the limit of {MAX_EPISODES}; use a larger STEP")
            return [round(lo + k * step, 9) for k in range(n)]
        values = [float(x) for x in text.split(",")]
    except ValueError as exc:
        if isinstance(exc, SweepError):
            raise
        raise bad("expected START:STOP:STEP (deg), a list 10,30,60 or one number") from None
    if not all(math.isfinite(v) for v in values):
        raise bad("every value must be a finite number")
    return values


def episode_rng(seed: int, task: Task) -> np.random.Generator:
    """The random stream of one episode: a function of ``(seed, beta0, phi0, sample)`` only."""
    b, f, s = task.key()
    entropy = [int(seed), int(round(b * 1_000_000)), int(round(f * 1_000_000)), s]
    return np.random.default_rng(np.random.SeedSequence(entropy))


# -- storage --------------------------------------------------------------------
def _pa():
    pa = require("pyarrow", "sweep")
    import pyarrow.parquet as pq

    return pa, pq


def _episodes_dir(out: Path) -> Path:
    return out / "episodes"


def _parts(out: Path) -> list[Path]:
    d = _episodes_dir(out)
    return sorted(d.glob("part-*.parquet")) if d.is_dir() else []


def _write_chunk(out: Path, index: int, rows: list[dict[str, Any]]) -> Path:
    """Write one chunk atomically (temporary file, then rename)."""
    pa, pq = _pa()
    d = _episodes_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    final = d / f"part-{index:06d}.parquet"
    tmp = d / f".part-{index:06d}.parquet.tmp"
    pq.write_table(pa.Table.from_pylist(rows), tmp)
    os.replace(tmp, final)
    return final


def _stored_count(out: Path) -> int:
    """Episodes in the part files of ``out`` (from their footers; damaged files count 0)."""
    _, pq = _pa()
    n = 0
    for p in _parts(out):
        with contextlib.suppress(Exception):
            n += pq.read_metadata(p).num_rows
    return n


def read_episodes(out: str | Path):
    """All episodes written so far in the sweep folder ``out``.

    Returns
    -------
    pyarrow.Table or None
        Sorted by ``(beta_deg, phi_deg, sample)``; ``None`` if there are none.

    Raises
    ------
    SweepError
        A part file is damaged (its name and the fix are in the message).
    """
    pa, pq = _pa()
    parts = _parts(Path(out))
    if not parts:
        return None
    tables = []
    for p in parts:
        try:
            tables.append(pq.read_table(p))
        except Exception as exc:  # noqa: BLE001 - pyarrow raises several types for damage
            raise SweepError(
                f"out {out}: sweep file {p.name} is damaged ({exc}); delete it and resume",
                param="out",
            ) from None
    t = pa.concat_tables(tables, promote_options="default")
    return t.sort_by([("beta_deg", "ascending"), ("phi_deg", "ascending"), ("sample", "ascending")])


# -- the sweep --------------------------------------------------------------------
def _check_int(value: Any, param: str, lowest: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lowest:
        raise SweepError(f"{param} = {value!r}: must be an integer >= {lowest}", param=param)


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs; stored in ``DIR/sweep.json`` and checked on resume.

    The fields are checked on construction (:class:`SweepError` naming the
    parameter): every ``beta0`` in ``(0, 90]`` deg, every ``phi0`` in ``[0, 90)``
    deg, ``samples >= 1``, ``seed >= 0``, at least one point with
    ``phi0 < beta0`` and at most :data:`MAX_EPISODES` episodes.

    Attributes
    ----------
    betas_deg, phis_deg
        The grid axes, degrees; points with ``phi0 >= beta0`` are not flown.
    samples
        Episodes per grid point.
    seed
        Seed of every episode's random stream (with the task).
    backend
        The backend's registry name.
    platform, uncertainty, options
        The platform, the uncertainty and the backend's settings as dicts.
    """

    betas_deg: tuple[float, ...]
    phis_deg: tuple[float, ...]
    samples: int
    seed: int
    backend: str
    platform: dict
    uncertainty: dict
    options: dict

    def __post_init__(self) -> None:
        object.__setattr__(self, "betas_deg", tuple(float(b) for b in self.betas_deg))
        object.__setattr__(self, "phis_deg", tuple(float(f) for f in self.phis_deg))
        bad_b = [b for b in self.betas_deg if not 0 < b <= 90]
        if not self.betas_deg or bad_b:
            raise SweepError(
                f"beta = {bad_b[0] if bad_b else 'none'}: every beta0 must be in (0, 90] deg",
                param="beta",
            )
        bad_f = [f for f in self.phis_deg if not 0 <= f < 90]
        if not self.phis_deg or bad_f:
            raise SweepError(
                f"phi = {bad_f[0] if bad_f else 'none'}: every phi0 must be in [0, 90) deg",
                param="phi",
            )
        _check_int(self.samples, "samples", 1)
        _check_int(self.seed, "seed", 0)
        points = self.n_points
        if points == 0:
            raise SweepError("phi: the grid has no point with phi0 < beta0", param="phi")
        if points * self.samples > MAX_EPISODES:
            raise SweepError(
                f"samples = {self.samples}: {points} grid points x {self.samples} samples = "
                f"{points * self.samples} episodes, more than the limit of {MAX_EPISODES}",
                param="samples",
            )

    @classmethod
    def build(
        cls,
        *,
        betas: str | Sequence[float],
        phis: str | Sequence[float],
        samples: int,
        seed: int,
        platform: Platform,
        uncertainty: Uncertainty,
        backend: Backend,
        model: str = "consistent",
    ) -> SweepSpec:
        """The spec of a sweep of ``backend`` over a grid given as text or values.

        Parameters
        ----------
        betas, phis
            Grid axes, degrees: values, or text for :func:`parse_range`
            (``"10:90:5"``, ``"10,30,60"``, ``"60"``).
        samples, seed
            Episodes per grid point; the seed.
        platform, uncertainty, backend
            Stored as dicts (the backend's :meth:`~pushsafe.sweep.backends.Backend.options`
            with the statics ``model``), so a resume can refuse a change.
        """
        return cls(
            betas_deg=tuple(parse_range(betas, "beta") if isinstance(betas, str) else betas),
            phis_deg=tuple(parse_range(phis, "phi") if isinstance(phis, str) else phis),
            samples=samples,
            seed=seed,
            backend=backend.name,
            platform=platform.to_dict(),
            uncertainty=uncertainty.to_dict(),
            options={"model": model} | backend.options(),
        )

    @property
    def n_points(self) -> int:
        """Grid points that are flown (``phi0 < beta0``), counted without listing them."""
        phis = np.sort(np.asarray(self.phis_deg, float))
        return int(np.searchsorted(phis, np.asarray(self.betas_deg, float), side="left").sum())

    @property
    def n_tasks(self) -> int:
        """Episodes of the sweep: flown grid points times samples."""
        return self.n_points * self.samples

    def tasks(self) -> list[Task]:
        """Every task of the grid inside the model's domain (``phi0 < beta0``)."""
        return [
            Task(b, f, s)
            for b in self.betas_deg
            for f in self.phis_deg
            if 0 <= f < b
            for s in range(self.samples)
        ]

    def to_dict(self) -> dict[str, Any]:
        """The spec as stored in ``sweep.json`` (JSON types only)."""
        return json.loads(json.dumps(asdict(self)))


@dataclass(frozen=True)
class SweepRun:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out
        The sweep's folder.
    total, ran, skipped
        Episodes of the sweep, run now, and found stored (``resume``).
    seconds
        Wall time of the run, s.
    scheduler
        Where the chunks ran.
    """

    out: Path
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


def _start_index(out: Path) -> int:
    nums = [int(p.stem.split("-")[1]) for p in _parts(out)]
    return max(nums) + 1 if nums else 0


def _check_scheduler(scheduler: str) -> None:
    if scheduler in ("local", "dask-local") or str(scheduler).startswith("tcp://"):
        return
    raise SweepError(
        f"scheduler {scheduler!r}: allowed: local, dask-local, tcp://HOST:PORT", param="scheduler"
    )


def _check_out(out: Path) -> None:
    """Refuse an ``out`` that is a file or cannot be written, writing nothing."""
    if out.exists() and not out.is_dir():
        raise SweepError(f"out {out}: exists and is not a folder", param="out")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise SweepError(f"out {out}: {probe} is not a folder", param="out")
    if not os.access(probe, os.W_OK | os.X_OK):
        what = "cannot write there" if probe == out else f"cannot create it in {probe}"
        raise SweepError(f"out {out}: {what} (permission denied or read-only)", param="out")


def _done_keys(out: Path, spec_doc: dict, resume: bool) -> set[tuple[float, float, int]]:
    """Tasks already stored in ``out``, after checking the folder may take this sweep."""
    manifest = out / "sweep.json"
    started = _start_index(out) > 0  # a manifest alone (a start that failed) is no sweep
    if started and not manifest.exists():
        raise SweepError(
            f"out {out}: holds episodes but no sweep.json; use another folder", param="out"
        )
    if not started:
        return set()
    if not resume:
        raise SweepError(
            f"out {out} already holds a sweep: resume it, or use another folder", param="out"
        )
    try:
        old = json.loads(manifest.read_text())
    except (OSError, ValueError) as exc:
        raise SweepError(
            f"resume {out}: sweep.json cannot be read ({exc})", param="resume"
        ) from None
    if old != spec_doc:
        diff = sorted(k for k in spec_doc if old.get(k) != spec_doc[k])
        raise SweepError(
            f"resume {out}: the stored sweep differs in {', '.join(diff)}; "
            "resume with the same settings or use another folder",
            param="resume",
        )
    t = read_episodes(out)  # a damaged part file is named here, before any work
    if t is None:
        return set()
    cols = t.select(["beta_deg", "phi_deg", "sample"]).to_pydict()
    return {
        Task(b, f, s).key()
        for b, f, s in zip(cols["beta_deg"], cols["phi_deg"], cols["sample"], strict=True)
    }


def run_sweep(
    spec: SweepSpec,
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
    """Run (or resume) a sweep, writing each finished chunk at once.

    Parameters
    ----------
    spec
        The grid, samples, seed and settings.
    platform, uncertainty, backend
        What flies, what is uncertain, what decides each episode.
    out
        The sweep's folder: ``sweep.json`` and ``episodes/part-*.parquet``.
    scheduler
        ``"local"``, ``"dask-local"`` or ``"tcp://HOST:PORT"``.
    workers
        Worker processes for ``local`` and ``dask-local`` (default: all cores).
    resume
        Continue a sweep in ``out``: only the missing tasks run; the stored
        settings must equal ``spec``.
    chunk_size
        Episodes per chunk (one Parquet file); default the backend's ``default_chunk``.
    progress
        Called with ``(episodes_done, episodes_total)`` once every check has
        passed and the sweep is stored, then after each chunk.

    Returns
    -------
    SweepRun

    Raises
    ------
    SweepError
        A bad setting, ``out`` holds another sweep, a resume's settings differ,
        a part file is damaged or the scheduler cannot be reached; nothing is
        written then.
    SweepInterrupted
        Ctrl-C: the workers are stopped, the finished chunks are stored.
    """
    out = Path(out)
    _check_scheduler(scheduler)
    if workers is not None:
        _check_int(workers, "workers", 1)
    if chunk_size is None:
        chunk_size = int(getattr(backend, "default_chunk", DEFAULT_CHUNK))
    _check_int(chunk_size, "chunk_size", 1)
    check = getattr(backend, "check", None)
    if check is not None:
        check(spec)  # e.g. a too short duration fails here, before any work
    _pa()  # the storage extra, before anything is written
    _check_out(out)
    spec_doc = spec.to_dict()
    done = _done_keys(out, spec_doc, resume)
    all_tasks = spec.tasks()
    todo = [t for t in all_tasks if t.key() not in done]
    skipped = len(all_tasks) - len(todo)
    chunks = _chunks(todo, chunk_size)
    job = (backend, platform, uncertainty, spec.seed)
    with _open_runner(scheduler, workers, len(chunks)) as runner:  # reachable before writing
        try:
            out.mkdir(parents=True, exist_ok=True)
            atomic_write(out / "sweep.json", json.dumps(spec_doc, indent=2))
        except OSError as exc:
            raise SweepError(
                f"out {out}: cannot write there ({exc.strerror})", param="out"
            ) from None
        start = time.perf_counter()
        n_done = skipped
        first = _start_index(out)
        if progress:
            progress(n_done, len(all_tasks))

        def finished(idx: int, rows: list[dict]) -> None:
            nonlocal n_done
            _write_chunk(out, first + idx, rows)
            n_done += len(rows)
            if progress:
                progress(n_done, len(all_tasks))

        try:
            if chunks:
                runner.run(chunks, job, finished)
        except KeyboardInterrupt:
            previous = _ignore_sigint()
            try:
                runner.abort()
                stored = _stored_count(out)
            finally:
                _restore_sigint(previous)
            raise SweepInterrupted(out, stored, len(all_tasks)) from None
    return SweepRun(
        out, len(all_tasks), len(todo), skipped, time.perf_counter() - start, str(scheduler)
    )


def _ignore_sigint():
    if threading.current_thread() is threading.main_thread():
        return signal.signal(signal.SIGINT, signal.SIG_IGN)
    return None


def _restore_sigint(previous) -> None:
    if previous is not None:
        signal.signal(signal.SIGINT, previous)


# -- where chunks run ---------------------------------------------------------------
def _run_chunk(backend, platform, uncertainty, seed, tasks):
    return backend.run(platform, uncertainty, tasks, seed)


def _die_with_parent(parent: int) -> None:
    """In a worker: end this process when ``parent`` ends (even by ``kill -9``)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent ended before the line above
        os._exit(1)

    def watch() -> None:  # the portable fallback
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="pushsafe-parent-watch", daemon=True).start()


def _local_worker_init(parent: int) -> None:
    """Initializer of each local worker: Ctrl-C is the main process's job; die with it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent)


def _dask_worker_init() -> None:
    """Run on each worker of a ``dask-local`` cluster (its loop runs in the main thread)."""
    with contextlib.suppress(ValueError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Serial:
    """Chunks one after the other in this process."""

    def run(self, chunks, job, finished) -> None:
        for i, tasks in enumerate(chunks):
            finished(i, _run_chunk(*job, tasks))

    def abort(self) -> None:
        pass

    def close(self) -> None:
        pass


class _LocalPool:
    """A process pool whose workers ignore Ctrl-C and die with the main process."""

    def __init__(self, n_workers: int) -> None:
        self.pool = ProcessPoolExecutor(
            max_workers=n_workers, initializer=_local_worker_init, initargs=(os.getpid(),)
        )

    def run(self, chunks, job, finished) -> None:
        futs = {self.pool.submit(_run_chunk, *job, tasks): i for i, tasks in enumerate(chunks)}
        pending = set(futs)
        while pending:
            ready, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in ready:
                finished(futs[f], f.result())

    def abort(self) -> None:
        # shutdown(wait=True) would run every queued chunk: cancel them and end the
        # workers now (the pool has no public way to end a running worker).
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.kill()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(timeout=5)

    def close(self) -> None:
        self.pool.shutdown(wait=True)


#: Loggers that speak while a Dask sweep is stopped (children have their own levels).
_DASK_LOGGERS = ("distributed", "tornado")


class _Dask:
    """A Dask client on a local cluster started here, or on an existing scheduler."""

    def __init__(self, scheduler: str, n_workers: int) -> None:
        distributed = require("distributed", "sweep")
        self.distributed = distributed
        self.cluster = None
        self.futures: list = []
        if scheduler == "dask-local":
            self.cluster = distributed.LocalCluster(
                n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0"
            )
            self.client = distributed.Client(self.cluster)
            self.client.run(_dask_worker_init)
        else:
            try:
                self.client = distributed.Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise SweepError(
                    f"scheduler {scheduler}: cannot connect ({exc})", param="scheduler"
                ) from None

    def run(self, chunks, job, finished) -> None:
        futs = {
            self.client.submit(_run_chunk, *job, tasks, pure=False): i
            for i, tasks in enumerate(chunks)
        }
        self.futures = list(futs)
        # with_results: the loop thread fetches results, so Ctrl-C finds this thread
        # waiting on a queue, not inside Dask's sync() (which logs a traceback then)
        for fut, rows in self.distributed.as_completed(self.futures, with_results=True):
            finished(futs[fut], rows)

    def abort(self) -> None:
        # Quiet from here on: workers stopped mid-task and result fetches cut off by the
        # closing client are what was asked for, not errors to show (the loop thread may
        # log them after close() returns, so the levels are not restored).
        names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] in _DASK_LOGGERS]
        for name in {*names, *_DASK_LOGGERS}:
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        with contextlib.suppress(Exception):
            self.client.cancel(self.futures, force=True)
        if self.cluster is not None:
            for nanny in list(self.cluster.workers.values()):
                with contextlib.suppress(Exception):
                    os.kill(nanny.process.process.pid, signal.SIGKILL)
        self.close()

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close(timeout=5)
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close(timeout=5)


@contextlib.contextmanager
def _open_runner(scheduler: str, workers: int | None, n_chunks: int) -> Iterator[Any]:
    """The runner for ``scheduler``, open (a Dask scheduler is reached here)."""
    n_workers = workers or os.cpu_count() or 1
    if n_chunks == 0:
        runner: Any = _Serial()
        if str(scheduler).startswith("tcp://"):
            runner = _Dask(scheduler, n_workers)  # still check the address
    elif scheduler == "local":
        runner = _Serial() if n_workers == 1 else _LocalPool(n_workers)
    else:
        runner = _Dask(scheduler, n_workers)
    try:
        yield runner
    except BaseException as exc:
        if not isinstance(exc, SweepInterrupted):  # that one stopped the runner already
            runner.abort()
        raise
    else:
        runner.close()


def base_row(task: Task, seed: int, values: Sample, backend: str) -> dict[str, Any]:
    """The columns every backend writes first: the task and the sampled values.

    Parameters
    ----------
    task
        The episode.
    seed
        The sweep's seed.
    values
        The sampled uncertain quantities.
    backend
        The backend's registry name.
    """
    row: dict[str, Any] = {
        "beta_deg": float(task.beta_deg),
        "phi_deg": float(task.phi_deg),
        "sample": int(task.sample),
        "seed": int(seed),
        "backend": backend,
    }
    row.update((k, float(x)) for k, x in values.as_dict().items())
    return row


def iter_tasks_rng(
    tasks: Iterable[Task], seed: int, uncertainty: Uncertainty
) -> Iterator[tuple[Task, np.random.Generator, Sample]]:
    """``(task, rng, sampled values)`` for each task, the values drawn first.

    Parameters
    ----------
    tasks
        The episodes.
    seed
        The sweep's seed.
    uncertainty
        What to sample.
    """
    for t in tasks:
        rng = episode_rng(seed, t)
        yield t, rng, uncertainty.sample(rng)
