"""Where chunks of episodes run: in this process, a local process pool, or Dask.

``scheduler`` names one:

* ``"local"`` (default): this machine's cores, a process pool (no set-up);
  one worker runs the chunks in this process;
* ``"dask-local"``: a local Dask distributed cluster started for the run;
* ``"tcp://HOST:PORT"``: an existing Dask distributed scheduler.

Workers are bounded: at most :data:`WORKERS_PER_CORE` per core of this
machine (more is refused, naming ``workers``), and never more than there are
chunks to run. Local workers ignore Ctrl-C (the main process stops them at
once) and end themselves when the main process dies, even by ``kill -9``
(Linux ``PR_SET_PDEATHSIG``, and a thread watching the parent elsewhere).
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Protocol

from ..errors import require
from ..sampling import Task
from .spec import SweepError, check_int

__all__ = [
    "WORKERS_PER_CORE",
    "Scheduler",
    "check_scheduler",
    "check_workers",
    "ignore_sigint",
    "open_scheduler",
    "restore_sigint",
]

#: The most worker processes per core of this machine (a larger ``workers`` is refused).
WORKERS_PER_CORE = 4

#: ``(backend, platform, uncertainty, seed)``: what every chunk of a run shares.
Job = tuple[Any, Any, Any, int]
#: Called with ``(chunk_index, rows)`` in the main process as each chunk finishes.
Finished = Callable[[int, list[dict]], None]


class Scheduler(Protocol):
    """Runs chunks of tasks and hands each chunk's rows back as it finishes."""

    def run(self, chunks: Sequence[Sequence[Task]], job: Job, finished: Finished) -> None:
        """Run every chunk; call ``finished(index, rows)`` in this thread as each one ends."""
        ...

    def abort(self) -> None:
        """Stop at once: drop queued chunks, end the workers."""
        ...

    def close(self) -> None:
        """Release the workers after a complete run."""
        ...


def check_scheduler(scheduler: str) -> None:
    """Refuse a ``scheduler`` that is none of ``local``, ``dask-local``, ``tcp://HOST:PORT``."""
    if scheduler in ("local", "dask-local") or str(scheduler).startswith("tcp://"):
        return
    raise SweepError(
        f"scheduler {scheduler!r}: allowed: local, dask-local, tcp://HOST:PORT", param="scheduler"
    )


def check_workers(workers: int | None) -> None:
    """Refuse a ``workers`` below 1 or above :data:`WORKERS_PER_CORE` per core."""
    if workers is None:
        return
    check_int(workers, "workers", 1)
    cores = os.cpu_count() or 1
    if workers > WORKERS_PER_CORE * cores:
        raise SweepError(
            f"workers = {workers}: at most {WORKERS_PER_CORE} per core, "
            f"{WORKERS_PER_CORE * cores} on this machine ({cores} cores)",
            param="workers",
        )


def ignore_sigint():
    """Ignore Ctrl-C in this (main) thread while a run is being stopped; the old handler."""
    if threading.current_thread() is threading.main_thread():
        return signal.signal(signal.SIGINT, signal.SIG_IGN)
    return None


def restore_sigint(previous) -> None:
    """Put back the handler :func:`ignore_sigint` returned."""
    if previous is not None:
        signal.signal(signal.SIGINT, previous)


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


@contextlib.contextmanager
def _interrupt_between_waits() -> Iterator[Callable[[], bool]]:
    """Ctrl-C noted, not raised, while waiting on futures; the caller raises it between waits.

    ``concurrent.futures.wait`` holds every future's lock while it looks at them: a
    KeyboardInterrupt raised in there can leave a lock held, and the pool's manager
    thread then blocks on it for ever, so the process never exits (seen under load).
    Off the main thread, Ctrl-C is left as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    seen = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: seen.set())
    try:
        yield seen.is_set
    finally:
        signal.signal(signal.SIGINT, previous)


class _LocalPool:
    """A process pool whose workers ignore Ctrl-C and die with the main process."""

    def __init__(self, n_workers: int) -> None:
        self.pool = ProcessPoolExecutor(
            max_workers=n_workers, initializer=_local_worker_init, initargs=(os.getpid(),)
        )

    def run(self, chunks, job, finished) -> None:
        futs = {self.pool.submit(_run_chunk, *job, tasks): i for i, tasks in enumerate(chunks)}
        pending = set(futs)
        with _interrupt_between_waits() as asked:
            while pending:
                ready, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
                for f in sorted(ready, key=futs.__getitem__):
                    finished(futs[f], f.result())
                if asked():
                    raise KeyboardInterrupt

    def abort(self) -> None:
        # shutdown(wait=True) would run every queued chunk: cancel them and end the
        # workers now (the pool has no public way to end a running worker).
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        manager = getattr(self.pool, "_executor_manager_thread", None)  # shutdown drops it
        self.pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.kill()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(timeout=5)
        # The pool's manager thread sees its workers gone and ends; until it has, the
        # interpreter's exit hook for process pools may write to the wake-up pipe that thread
        # is closing, and prints "Exception ignored ... Bad file descriptor" after the one
        # line (seen under load). Joined here, the hook finds the pipe closed and is quiet.
        if manager is not None:
            with contextlib.suppress(Exception):
                manager.join(timeout=5)

    def close(self) -> None:
        self.pool.shutdown(wait=True)


#: Loggers that speak while a Dask run is stopped (children have their own levels).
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
def open_scheduler(scheduler: str, workers: int | None, n_chunks: int) -> Iterator[Scheduler]:
    """The scheduler for ``scheduler``, open (a Dask scheduler is reached here).

    ``workers`` (default: all cores) is cut to ``n_chunks``: a worker without a
    chunk is never started. On an exception the workers are stopped at once
    (:meth:`Scheduler.abort`); after a complete run they are released.
    """
    n_workers = max(1, min(workers or os.cpu_count() or 1, n_chunks))
    runner: Scheduler
    if n_chunks == 0:
        runner = _Serial()
        if str(scheduler).startswith("tcp://"):
            runner = _Dask(scheduler, n_workers)  # still check the address
    elif scheduler == "local":
        runner = _Serial() if n_workers == 1 else _LocalPool(n_workers)
    else:
        runner = _Dask(scheduler, n_workers)
    try:
        yield runner
    except BaseException:
        runner.abort()
        raise
    else:
        runner.close()
