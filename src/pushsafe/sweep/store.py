"""Where finished episodes are kept: a folder of Parquet files, or memory.

A :class:`ParquetStore` is a sweep's folder: ``sweep.json`` (the spec, so a
resume can refuse a change) and ``episodes/part-NNNNNN.parquet``, one file
per finished chunk, written to a temporary name and renamed, so a file is
whole or absent. A :class:`MemoryStore` keeps the rows of a run that writes
nothing (a P(failure) estimate without a folder). Both answer the same
questions: which tasks are done, how many episodes are kept, the rows.

Every check of a folder (a file in the way, no permission, another sweep
there, a resume's settings, damaged part files) runs before anything is
written. A folder this store made is removed again when a run fails or is
interrupted before any episode is kept (no empty folder is left behind); a
full disk is one :class:`~pushsafe.sweep.spec.SweepError`, never a
half-written file.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
from pathlib import Path
from typing import Any, Protocol

from .._util import make_dirs, remove_dirs
from ..errors import require
from ..sampling import Task
from .spec import SweepError

__all__ = [
    "EpisodeStore",
    "MemoryStore",
    "ParquetStore",
    "check_out",
    "read_episodes",
]

Key = tuple[float, float, int]


def _pa():
    pa = require("pyarrow", "sweep")
    import pyarrow.parquet as pq

    return pa, pq


def _episodes_dir(out: Path) -> Path:
    return out / "episodes"


def _parts(out: Path) -> list[Path]:
    d = _episodes_dir(out)
    return sorted(d.glob("part-*.parquet")) if d.is_dir() else []


def check_out(out: str | Path, param: str = "out") -> Path:
    """Refuse an ``out`` folder that is a file or cannot be made or written; make nothing.

    Returns ``out`` as a :class:`~pathlib.Path`.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"{param} {out}: exists and is not a folder", param=param)
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise SweepError(f"{param} {out}: {probe} is not a folder", param=param)
    if not os.access(probe, os.W_OK | os.X_OK):
        what = "cannot write there" if probe == out else f"cannot create it in {probe}"
        raise SweepError(f"{param} {out}: {what} (permission denied or read-only)", param=param)
    return out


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


def _reason(exc: BaseException) -> str:
    """The OS's words for a failed write (pyarrow wraps them in its own message)."""
    m = re.search(r"\[errno (\d+)\]", str(exc), re.IGNORECASE)
    if m:
        return os.strerror(int(m.group(1)))
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return str(exc).strip().splitlines()[-1]


def _keys(rows) -> set[Key]:
    return {Task(r["beta_deg"], r["phi_deg"], r["sample"]).key() for r in rows}


def _sorted(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted(rows, key=lambda r: (r["beta_deg"], r["phi_deg"], r["sample"]))


class EpisodeStore(Protocol):
    """What the runner needs of a store (:class:`ParquetStore`, :class:`MemoryStore`)."""

    #: Where the episodes are, in words (``None`` for memory).
    where: Path | None

    def check(self) -> None:
        """Refuse, before any work, a store that cannot take episodes."""
        ...

    def done(self, spec_doc: dict, resume: bool) -> set[Key]:
        """Keys of the tasks already kept, after checking the store may take this run."""
        ...

    def open(self, spec_doc: dict) -> None:
        """Make the store ready to take rows (a folder: made, with its ``sweep.json``)."""
        ...

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Keep one finished chunk's rows."""
        ...

    def count(self) -> int:
        """Episodes kept."""
        ...

    def rows(self) -> list[dict[str, Any]]:
        """Every kept row, sorted by ``(beta_deg, phi_deg, sample)``."""
        ...

    def discard_if_empty(self) -> None:
        """After a failed or interrupted run: leave nothing behind if nothing was kept."""
        ...


class MemoryStore:
    """Rows kept in memory (a run that writes nothing)."""

    where = None

    def __init__(self) -> None:
        self._rows: list[dict[str, Any]] = []

    def check(self) -> None:
        """Nothing to check."""

    def done(self, spec_doc: dict, resume: bool) -> set[Key]:
        """Nothing is done before the run."""
        return _keys(self._rows) if resume else set()

    def open(self, spec_doc: dict) -> None:
        """Nothing to open."""

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Keep the rows."""
        self._rows.extend(rows)

    def count(self) -> int:
        """Rows kept."""
        return len(self._rows)

    def rows(self) -> list[dict[str, Any]]:
        """Rows kept, sorted by task."""
        return _sorted(self._rows)

    def discard_if_empty(self) -> None:
        """Nothing to remove."""


class ParquetStore:
    """A sweep's folder: ``sweep.json`` and ``episodes/part-NNNNNN.parquet``.

    Parameters
    ----------
    out
        The folder (made when the run starts, with its parents).
    """

    def __init__(self, out: str | Path) -> None:
        self.where = Path(out)
        self._made: list[Path] = []  # folders this store created, deepest last
        self._new_manifest = False
        self._next = 0

    def check(self) -> None:
        """The storage extra (pyarrow) and a folder that can be written, before any work."""
        _pa()
        check_out(self.where)

    def done(self, spec_doc: dict, resume: bool) -> set[Key]:
        """Tasks already stored, after checking the folder may take this run."""
        out = self.where
        manifest = out / "sweep.json"
        started = bool(_parts(out))  # a manifest alone (a start that failed) is no sweep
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
            diff = sorted(k for k in set(spec_doc) | set(old) if old.get(k) != spec_doc.get(k))
            raise SweepError(
                f"resume {out}: the stored sweep differs in {', '.join(diff)}; "
                "resume with the same settings or use another folder",
                param="resume",
            )
        t = read_episodes(out)  # a damaged part file is named here, before any work
        if t is None:
            return set()
        return _keys(t.select(["beta_deg", "phi_deg", "sample"]).to_pylist())

    def open(self, spec_doc: dict) -> None:
        """Make the folder (remembering which folders are new) and write ``sweep.json``."""
        out = self.where
        manifest = out / "sweep.json"
        tmp = out / ".sweep.json.tmp"
        try:
            self._made += make_dirs(out)
            self._new_manifest = not manifest.exists()
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(json.dumps(spec_doc, indent=2))
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, manifest)
        except OSError as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            self.discard_if_empty()
            raise SweepError(
                f"out {out}: cannot write there ({exc.strerror or exc})", param="out"
            ) from None
        nums = [int(q.stem.split("-")[1]) for q in _parts(out)]
        self._next = max(nums) + 1 if nums else 0

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Write one chunk as a part file (a temporary name, then a rename).

        Raises
        ------
        SweepError
            The file cannot be written (a full disk, say); nothing half-written is left.
        """
        pa, pq = _pa()
        d = _episodes_dir(self.where)
        final = d / f"part-{self._next:06d}.parquet"
        tmp = d / f".part-{self._next:06d}.parquet.tmp"
        try:
            if not d.is_dir():
                d.mkdir()
                self._made.append(d)
            pq.write_table(pa.Table.from_pylist(rows), tmp)
            os.replace(tmp, final)
        except (OSError, pa.ArrowException) as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            kept = self.count()
            more = "; resume when there is room" if kept else ""
            raise SweepError(
                f"out {self.where}: cannot store episodes there ({_reason(exc)}); "
                f"{kept} episodes stored{more}",
                param="out",
            ) from None
        self._next += 1

    def count(self) -> int:
        """Episodes in the part files (from their footers; damaged files count 0)."""
        _, pq = _pa()
        n = 0
        for p in _parts(self.where):
            with contextlib.suppress(Exception):
                n += pq.read_metadata(p).num_rows
        return n

    def rows(self) -> list[dict[str, Any]]:
        """Every stored row, sorted by task."""
        t = read_episodes(self.where)
        return [] if t is None else t.to_pylist()

    def discard_if_empty(self) -> None:
        """Remove what this run made (folders, ``sweep.json``) if no episode is stored."""
        if _parts(self.where):
            return
        if self._new_manifest:
            with contextlib.suppress(OSError):
                (self.where / "sweep.json").unlink()
        remove_dirs(self._made)
        self._made, self._new_manifest = [], False
