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
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..errors import PushsafeError, require
from ..platform import Platform
from .uncertainty import Sample, Uncertainty


class SweepError(PushsafeError):
    """A sweep cannot be set up or resumed as asked."""


@dataclass(frozen=True)
class Task:
    """One episode of a sweep (degrees, magnitudes)."""

    beta_deg: float
    phi_deg: float
    sample: int

    def key(self) -> tuple[float, float, int]:
        return (round(self.beta_deg, 9), round(self.phi_deg, 9), int(self.sample))


def parse_range(text: str, name: str) -> list[float]:
    """``"10:90:5"`` (inclusive), ``"10,30,60"`` or ``"60"`` -> list of degrees."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(x) for x in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            lo, hi, step = parts
            if step <= 0 or hi < lo:
                raise SweepError(
                    f"{name} {text!r}: need START:STOP:STEP with STEP > 0, STOP >= START"
                )
            n = int(math.floor((hi - lo) / step + 1e-9)) + 1
            return [round(lo + k * step, 9) for k in range(n)]
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise SweepError(
            f"{name} {text!r}: expected START:STOP:STEP (deg), a list 10,30,60 or one number"
        ) from None


def episode_rng(seed: int, task: Task) -> np.random.Generator:
    """The random stream of one episode: a function of ``(seed, beta0, phi0, sample)`` only."""
    b, f, s = task.key()
    entropy = [int(seed), int(round(b * 1_000_000)), int(round(f * 1_000_000)), s]
    return np.random.default_rng(np.random.SeedSequence(entropy))


class Backend(Protocol):
    """Runs a chunk of tasks and returns one row (a dict) per task."""

    name: str

    def run(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> list[dict[str, Any]]: ...


def _run_chunk(backend, platform, uncertainty, tasks, seed):
    return backend.run(platform, uncertainty, tasks, seed)


# -- storage --------------------------------------------------------------------
def _pa():
    pa = require("pyarrow", "sweep")
    import pyarrow.parquet as pq

    return pa, pq


def episodes_dir(out: Path) -> Path:
    return out / "episodes"


def write_chunk(out: Path, index: int, rows: list[dict[str, Any]]) -> Path:
    """Write one chunk atomically (temporary file, then rename)."""
    pa, pq = _pa()
    d = episodes_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    final = d / f"part-{index:06d}.parquet"
    tmp = d / f".part-{index:06d}.parquet.tmp"
    pq.write_table(pa.Table.from_pylist(rows), tmp)
    os.replace(tmp, final)
    return final


def read_episodes(out: str | Path):
    """All episodes written so far, as a ``pyarrow.Table`` sorted by task (None if none)."""
    pa, pq = _pa()
    d = episodes_dir(Path(out))
    parts = sorted(d.glob("part-*.parquet")) if d.is_dir() else []
    if not parts:
        return None
    tables = []
    for p in parts:
        try:
            tables.append(pq.read_table(p))
        except Exception as exc:  # noqa: BLE001 - pyarrow raises several types for damage
            raise SweepError(f"sweep file {p} is damaged ({exc}); delete it and --resume") from None
    t = pa.concat_tables(tables, promote_options="default")
    return t.sort_by([("beta_deg", "ascending"), ("phi_deg", "ascending"), ("sample", "ascending")])


# -- the sweep --------------------------------------------------------------------
@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs; stored in ``DIR/sweep.json`` and checked on resume."""

    betas_deg: tuple[float, ...]
    phis_deg: tuple[float, ...]
    samples: int
    seed: int
    backend: str
    platform: dict
    uncertainty: dict
    options: dict

    def tasks(self) -> list[Task]:
        """Every task of the grid inside the model's domain (``phi0 < beta0``)."""
        return [
            Task(b, f, s)
            for b in self.betas_deg
            for f in self.phis_deg
            if 0 < b <= 90 and 0 <= f < b
            for s in range(self.samples)
        ]


@dataclass(frozen=True)
class SweepRun:
    """What :func:`run_sweep` did."""

    out: Path
    total: int
    ran: int
    skipped: int
    seconds: float

    @property
    def episodes_per_second(self) -> float:
        return self.ran / self.seconds if self.seconds > 0 else math.inf


def _chunks(tasks: list[Task], size: int) -> list[tuple[int, list[Task]]]:
    return [(i, tasks[i : i + size]) for i in range(0, len(tasks), size)]


def _start_index(out: Path) -> int:
    d = episodes_dir(out)
    nums = [int(p.stem.split("-")[1]) for p in d.glob("part-*.parquet")] if d.is_dir() else []
    return max(nums) + 1 if nums else 0


def run_sweep(
    spec: SweepSpec,
    platform: Platform,
    uncertainty: Uncertainty,
    backend: Backend,
    out: str | Path,
    scheduler: str = "local",
    workers: int | None = None,
    resume: bool = False,
    chunk_size: int = 32,
    progress: Callable[[int, int], None] | None = None,
) -> SweepRun:
    """Run (or resume) a sweep, writing each finished chunk at once.

    Parameters
    ----------
    spec
        The grid, samples, seed and settings.
    out
        The sweep's folder: ``sweep.json`` and ``episodes/part-*.parquet``.
    scheduler
        ``"local"``, ``"dask-local"`` or ``"tcp://HOST:PORT"``.
    workers
        Worker processes for ``local`` and ``dask-local`` (default: all cores).
    resume
        Continue a sweep in ``out``: only the missing tasks run; the stored
        settings must equal ``spec``.
    progress
        Called with ``(episodes_done, episodes_total)`` after each chunk.

    Raises
    ------
    SweepError
        ``out`` holds another sweep, or a resume's settings differ.
    """
    out = Path(out)
    manifest = out / "sweep.json"
    spec_doc = json.loads(json.dumps(asdict(spec)))
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a folder")
    if int(spec.seed) < 0:
        raise SweepError(f"--seed {spec.seed}: must be >= 0")
    check_scheduler(scheduler)
    _pa()  # the storage extra, before anything is written
    started = _start_index(out) > 0  # a manifest alone (a start that failed) is no sweep
    if started and manifest.exists():
        if not resume:
            raise SweepError(f"--out {out} already holds a sweep: use --resume, or another folder")
        old = json.loads(manifest.read_text())
        if old != spec_doc:
            diff = sorted(k for k in spec_doc if old.get(k) != spec_doc[k])
            raise SweepError(
                f"--resume {out}: the stored sweep differs in {', '.join(diff)}; "
                "resume with the same settings or use another folder"
            )
    elif started:
        raise SweepError(f"--out {out}: holds episodes but no sweep.json; use another folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        manifest.write_text(json.dumps(spec_doc, indent=2))
    except OSError as exc:
        raise SweepError(f"--out {out}: cannot write there ({exc.strerror})") from None

    all_tasks = spec.tasks()
    done = set()
    if resume:
        t = read_episodes(out)
        if t is not None:
            cols = t.select(["beta_deg", "phi_deg", "sample"]).to_pydict()
            done = {
                Task(b, f, s).key()
                for b, f, s in zip(cols["beta_deg"], cols["phi_deg"], cols["sample"], strict=True)
            }
    todo = [t for t in all_tasks if t.key() not in done]
    skipped = len(all_tasks) - len(todo)
    start = time.perf_counter()
    n_done = skipped
    if progress:
        progress(n_done, len(all_tasks))
    first = _start_index(out)
    chunks = _chunks(todo, chunk_size)

    def finished(idx: int, rows: list[dict]) -> None:
        nonlocal n_done
        write_chunk(out, first + idx, rows)
        n_done += len(rows)
        if progress:
            progress(n_done, len(all_tasks))

    if chunks:
        _dispatch(chunks, backend, platform, uncertainty, spec.seed, scheduler, workers, finished)
    return SweepRun(out, len(all_tasks), len(todo), skipped, time.perf_counter() - start)


def check_scheduler(scheduler: str) -> None:
    if scheduler in ("local", "dask-local") or scheduler.startswith("tcp://"):
        return
    raise SweepError(f"--scheduler {scheduler!r}: allowed: local, dask-local, tcp://HOST:PORT")


def _dispatch(chunks, backend, platform, uncertainty, seed, scheduler, workers, finished):
    n_workers = workers or os.cpu_count() or 1
    if scheduler == "local":
        if n_workers == 1:
            for i, (_, tasks) in enumerate(chunks):
                finished(i, _run_chunk(backend, platform, uncertainty, tasks, seed))
            return
        with ProcessPoolExecutor(max_workers=n_workers) as pool:
            futs = {
                pool.submit(_run_chunk, backend, platform, uncertainty, tasks, seed): i
                for i, (_, tasks) in enumerate(chunks)
            }
            pending = set(futs)
            while pending:
                ready, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in ready:
                    finished(futs[f], f.result())
        return

    distributed = require("distributed", "sweep")
    if scheduler == "dask-local":
        cluster = distributed.LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = distributed.Client(cluster)
    else:
        try:
            client = distributed.Client(scheduler, timeout="10s")
        except OSError as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        cluster = None
    try:
        futs = {
            client.submit(_run_chunk, backend, platform, uncertainty, tasks, seed, pure=False): i
            for i, (_, tasks) in enumerate(chunks)
        }
        for fut in distributed.as_completed(list(futs)):
            finished(futs[fut], fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def base_row(task: Task, seed: int, values: Sample, backend: str) -> dict[str, Any]:
    """The columns every backend writes first: the task and the sampled values."""
    row: dict[str, Any] = {
        "beta_deg": float(task.beta_deg),
        "phi_deg": float(task.phi_deg),
        "sample": int(task.sample),
        "seed": int(seed),
        "backend": backend,
    }
    row.update((k, float(x)) for k, x in values.as_dict().items())
    return row


def iter_tasks_rng(tasks: Iterable[Task], seed: int, uncertainty: Uncertainty):
    """``(task, rng, sampled values)`` for each task, the values drawn first."""
    for t in tasks:
        rng = episode_rng(seed, t)
        yield t, rng, uncertainty.sample(rng)
