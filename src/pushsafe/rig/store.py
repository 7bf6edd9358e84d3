"""The campaign's SQLite file: every outcome recorded at the rig, nothing lost.

Each record (and each undo) is one committed transaction in WAL mode with
``synchronous = FULL``: once the server has answered, the record is on disk,
and a ``kill -9`` of the server (or a power cut) at any moment loses no
acknowledged record. Undo does not delete: it marks the last record undone,
so the file keeps the whole history of the campaign.

A record is acknowledged only when it is in the ``--db`` file itself: each
write checks that the file (and its WAL) is still the one opened (same device
and inode), before and after its commit, so a file deleted or replaced under
the running server gives :class:`RigStoreUnavailable` (HTTP 503), not a record
that a restart would not find. A full disk, a read-only file or an I/O error
is the same error, saying which.

Log files uploaded for a recorded case are kept in the same file (table
``log_files``, the bytes as BLOBs), one committed transaction per upload; a
later upload for the same record supersedes the earlier one (both are kept).
The prediction the console made for a case before it flew is kept with its
record (table ``predictions``), in the record's own transaction.

The file remembers what it was made for (the platform's physics, the cases,
the zone source): opening it for anything else is refused with one line.

Schema 2 (this version) records ``aborted`` outcomes (a guarded push the run-time guard
stopped, with the roll it had reached, ``aborted_at_phi_deg``) and the abort level every
case was flown with (``guard_level``, None unguarded). A file of schema 1 (before aborts)
is migrated when it is opened, in one transaction: its records table is rebuilt with the
new columns and outcome check, every row (undone ones included) kept with its id.
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ..errors import PushsafeError
from ..planning import Outcome

__all__ = [
    "SCHEMA_VERSION",
    "LogFile",
    "Record",
    "RigStore",
    "RigStoreError",
    "RigStoreUnavailable",
]

SCHEMA_VERSION = 2
#: The schemas an older pushsafe wrote that this one migrates when it opens the file.
MIGRATES = ("1",)

_RECORDS = """
CREATE TABLE IF NOT EXISTS {name} (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    beta_deg REAL NOT NULL,
    phi_deg REAL NOT NULL,
    outcome TEXT NOT NULL CHECK (outcome IN ('success', 'failed', 'aborted')),
    f_measured_n REAL,
    note TEXT NOT NULL DEFAULT '',
    recorded_at TEXT NOT NULL,
    undone_at TEXT,
    aborted_at_phi_deg REAL CHECK (aborted_at_phi_deg IS NULL OR outcome = 'aborted'),
    guard_level REAL
);
"""

_SCHEMA = (
    """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
"""
    + _RECORDS.format(name="records")
    + """
CREATE TABLE IF NOT EXISTS log_files (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    record_id INTEGER NOT NULL REFERENCES records (id),
    upload INTEGER NOT NULL,
    name TEXT NOT NULL,
    data BLOB NOT NULL,
    uploaded_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS predictions (
    record_id INTEGER PRIMARY KEY REFERENCES records (id),
    prediction TEXT NOT NULL
);
"""
)
#: the columns of schema 1's records table, copied into schema 2's
_V1_COLUMNS = "id, beta_deg, phi_deg, outcome, f_measured_n, note, recorded_at, undone_at"
_COLUMNS = _V1_COLUMNS + ", aborted_at_phi_deg, guard_level"


class RigStoreError(PushsafeError):
    """The campaign file cannot be used as asked."""


class RigStoreUnavailable(RigStoreError):
    """The running console cannot keep a record in its file now (HTTP 503); nothing was kept."""


@dataclass(frozen=True)
class Record:
    """One outcome recorded at the rig.

    Attributes
    ----------
    id : int
        Row id (increasing in recording order).
    beta_deg, phi_deg : float
        The case, deg (magnitudes).
    outcome : Outcome
        Success, failed or aborted.
    f_measured_n : float or None
        Contact force measured at the rig, N.
    note : str
        The person's note.
    recorded_at : str
        UTC time, ISO 8601.
    aborted_at_phi_deg : float or None
        For an aborted case: the roll the push had reached when the guard acted, deg.
    guard_level : float or None
        The abort level the case was flown with (normalised motor command; None: unguarded).
    """

    id: int
    beta_deg: float
    phi_deg: float
    outcome: Outcome
    f_measured_n: float | None
    note: str
    recorded_at: str
    aborted_at_phi_deg: float | None = None
    guard_level: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "beta_deg": self.beta_deg,
            "phi_deg": self.phi_deg,
            "outcome": self.outcome.value,
            "f_measured_n": self.f_measured_n,
            "note": self.note,
            "recorded_at": self.recorded_at,
            "aborted_at_phi_deg": self.aborted_at_phi_deg,
            "guard_level": self.guard_level,
        }


@dataclass(frozen=True)
class LogFile:
    """One uploaded log file of a recorded case.

    Attributes
    ----------
    record_id : int
        The record (flown case) it belongs to.
    upload : int
        Which upload it came in (increasing; the latest upload of a record counts).
    name : str
        The file's name as uploaded (it tells the readers its role).
    data : bytes
        Its content.
    """

    record_id: int
    upload: int
    name: str
    data: bytes = field(repr=False)


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


#: what each fingerprint key is called in a refusal
_WHAT = {"platform": "another platform", "cases": "other cases", "zones": "other zones"}


class RigStore:
    """Records of one campaign in a SQLite file.

    Parameters
    ----------
    path
        The ``--db`` file; created (with its fingerprint) when absent.
    fingerprint
        ``{"platform": ..., "cases": ..., "zones": ...}``: JSON-ready values
        saying what the campaign is; an existing file must match them.

    Raises
    ------
    RigStoreError
        If the file is not a campaign database, cannot be written, or was
        made for another platform, other cases or other zones.
    """

    def __init__(self, path: str | Path, fingerprint: dict[str, Any]) -> None:
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise RigStoreError(
                f"db = {path}: folder {self.path.parent} does not exist", param="db"
            )
        if self.path.is_dir():
            raise RigStoreError(f"db = {path}: is a folder, not a database file", param="db")
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(
                self.path, isolation_level=None, check_same_thread=False, timeout=10.0
            )
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(_SCHEMA)
            self._check_fingerprint(fingerprint)
            self._files = {f: _identity(f) for f in (self.path, self._wal)}
        except sqlite3.OperationalError as exc:
            self._close_quietly()
            raise RigStoreError(
                f"db = {path}: cannot be opened for writing ({exc})", param="db"
            ) from None
        except sqlite3.DatabaseError as exc:
            self._close_quietly()
            raise RigStoreError(
                f"db = {path}: not a pushsafe campaign database ({exc})", param="db"
            ) from None
        except RigStoreError:
            self._close_quietly()
            raise

    def _close_quietly(self) -> None:
        db = getattr(self, "_db", None)
        if db is not None:
            db.close()

    def _check_fingerprint(self, fingerprint: dict[str, Any]) -> None:
        want = {k: json.dumps(v, sort_keys=True) for k, v in fingerprint.items()}
        want["schema"] = str(SCHEMA_VERSION)
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                have = dict(self._db.execute("SELECT key, value FROM meta").fetchall())
                if not have:
                    self._db.executemany(
                        "INSERT INTO meta (key, value) VALUES (?, ?)",
                        list(want.items()) + [("created_at", _now())],
                    )
                self._db.execute("COMMIT")
            except BaseException:
                self._rollback()
                raise
        if not have:
            return
        schema = have.get("schema")
        if schema != want["schema"] and schema not in MIGRATES:
            raise RigStoreError(
                f"db = {self.path}: schema {schema!r}; this pushsafe writes "
                f"{SCHEMA_VERSION} (and opens {', '.join(MIGRATES)})",
                param="db",
            )
        for key, value in want.items():
            if key != "schema" and have.get(key) != value:
                was, now = _summary(key, have.get(key)), _summary(key, value)
                diff = f"{was}, now {now}" if was != now else f"{was}, with other values"
                raise RigStoreError(
                    f"db = {self.path} was made for {_WHAT.get(key, key)} ({diff}); "
                    "use a new --db for this campaign",
                    param="db",
                )
        if schema != want["schema"]:
            self._migrate(schema)

    def _migrate(self, schema: str) -> None:
        """Bring a file of an older schema to :data:`SCHEMA_VERSION`, in one transaction.

        Schema 1 to 2: SQLite cannot change a table's CHECK, so the records table is made
        anew (the outcome ``aborted``, the columns ``aborted_at_phi_deg`` and
        ``guard_level``), every row copied with its id, the old table dropped and the new one
        renamed (SQLite's documented way; the uploads and predictions keep their record ids).
        """
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                now = self._db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
                if now is not None and now[0] == schema:  # not migrated meanwhile by another
                    self._db.execute(_RECORDS.format(name="records_v2"))
                    self._db.execute(
                        f"INSERT INTO records_v2 ({_V1_COLUMNS}) SELECT {_V1_COLUMNS} FROM records"
                    )
                    self._db.execute("DROP TABLE records")
                    self._db.execute("ALTER TABLE records_v2 RENAME TO records")
                    self._db.executemany(
                        "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                        [
                            ("schema", str(SCHEMA_VERSION)),
                            (f"migrated_from_{schema}_at", _now()),
                        ],
                    )
                self._db.execute("COMMIT")
            except BaseException:
                self._rollback()
                raise

    # -- reading ------------------------------------------------------------------
    def records(self) -> list[Record]:
        """Records not undone, in recording order.

        Raises
        ------
        RigStoreUnavailable
            If the file cannot be read (its connection is gone, an I/O error).
        """
        with self._lock:
            try:
                return self._records()
            except sqlite3.Error as exc:
                raise RigStoreUnavailable(_why(self.path, exc), param="db") from None

    def _records(self) -> list[Record]:
        rows = self._db.execute(
            "SELECT id, beta_deg, phi_deg, outcome, f_measured_n, note, recorded_at, "
            "aborted_at_phi_deg, guard_level FROM records WHERE undone_at IS NULL ORDER BY id"
        ).fetchall()
        return [Record(r[0], r[1], r[2], Outcome(r[3]), r[4], r[5], r[6], r[7], r[8]) for r in rows]

    def history(self) -> list[dict[str, Any]]:
        """Every record ever made, undone ones included (``undone_at`` set)."""
        with self._lock:
            rows = self._db.execute(f"SELECT {_COLUMNS} FROM records ORDER BY id").fetchall()
        keys = [k.strip() for k in _COLUMNS.split(",")]
        return [dict(zip(keys, r, strict=True)) for r in rows]

    # -- writing ------------------------------------------------------------------
    @property
    def _wal(self) -> Path:
        return self.path.with_name(self.path.name + "-wal")

    def check_file(self) -> None:
        """Raise :class:`RigStoreUnavailable` if the file is no longer the one opened."""
        with self._lock:
            self._check_file()

    def _check_file(self) -> None:
        """Raise :class:`RigStoreUnavailable` if the file is no longer the one opened.

        The connection keeps writing to a deleted (or renamed-over) file, so
        without this check a record would be acknowledged that no restart
        finds. The WAL file counts too (deleting it loses what is not yet
        checkpointed into the database file).
        """
        for f, was in self._files.items():
            now = _identity(f)
            if now == was:
                continue
            if was is None:  # the WAL appeared after the file was opened: from now on, it
                self._files[f] = now
                continue
            how = "was deleted" if now is None else "was replaced by another file"
            what = f"db = {self.path}" if f == self.path else f"db = {self.path}: its WAL {f}"
            raise RigStoreUnavailable(
                f"{what} {how} while the console ran; nothing more can be kept in it. The "
                "records so far are still in outcomes.csv: download it, then restart "
                "pushsafe rig on the restored file or on a new --db",
                param="db",
            )

    def _write(self, body: Callable[[], Any]) -> Any:
        """Run ``body`` in one committed transaction on the file as opened, or raise.

        Failures of SQLite (full disk, read-only file, I/O error, a closed
        connection) become :class:`RigStoreUnavailable`, naming the file and
        the cause; nothing of the transaction is kept then.
        """
        with self._lock:
            try:
                self._check_file()
                self._db.execute("BEGIN IMMEDIATE")
                try:
                    out = body()
                    self._check_file()
                    self._db.execute("COMMIT")
                except BaseException:
                    self._rollback()
                    raise
                self._check_file()  # committed to a file deleted meanwhile: not kept
            except sqlite3.Error as exc:
                raise RigStoreUnavailable(_why(self.path, exc), param="db") from None
        return out

    def _rollback(self) -> None:
        """Undo an open transaction, if SQLite has not already (it has, on a full disk)."""
        try:
            if self._db.in_transaction:
                self._db.execute("ROLLBACK")
        except sqlite3.Error:  # the original error is the one to report
            pass

    def add(
        self,
        beta_deg: float,
        phi_deg: float,
        outcome: Outcome,
        f_measured_n: float | None = None,
        note: str = "",
        check: Callable[[list[Record]], None] | None = None,
        prediction: dict[str, Any] | None = None,
        aborted_at_phi_deg: float | None = None,
        guard_level: float | None = None,
    ) -> Record:
        """Record one outcome in one committed transaction.

        ``check(records)`` runs inside the transaction, on the records as they
        are on disk, and may raise to refuse the record (nothing is written).
        ``prediction`` (JSON-ready), made before the case flew, is kept with
        the record in the same transaction. ``aborted_at_phi_deg``: the roll an
        aborted push reached; ``guard_level``: the abort level it was flown with.

        Raises
        ------
        RigStoreUnavailable
            If the record cannot be kept in the file (nothing was recorded).
        """

        def body() -> tuple[int, str]:
            if check is not None:
                check(self._records())
            at = _now()
            cur = self._db.execute(
                "INSERT INTO records (beta_deg, phi_deg, outcome, f_measured_n, note, "
                "recorded_at, aborted_at_phi_deg, guard_level) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    beta_deg,
                    phi_deg,
                    outcome.value,
                    f_measured_n,
                    note,
                    at,
                    aborted_at_phi_deg,
                    guard_level,
                ),
            )
            if prediction is not None:
                self._db.execute(
                    "INSERT INTO predictions (record_id, prediction) VALUES (?, ?)",
                    (cur.lastrowid, json.dumps(prediction, allow_nan=False)),
                )
            return cur.lastrowid, at

        rid, at = self._write(body)
        return Record(
            rid, beta_deg, phi_deg, outcome, f_measured_n, note, at, aborted_at_phi_deg, guard_level
        )

    def undo_last(self) -> Record | None:
        """Mark the last record undone (one transaction); ``None`` if there is none.

        Raises
        ------
        RigStoreUnavailable
            If the file cannot be written (nothing was undone).
        """

        def body() -> Record | None:
            recs = self._records()
            if recs:
                self._db.execute(
                    "UPDATE records SET undone_at = ? WHERE id = ?", (_now(), recs[-1].id)
                )
            return recs[-1] if recs else None

        return self._write(body)

    def add_logs(
        self,
        record_id: int,
        files: list[tuple[str, bytes]],
        check: Callable[[list[Record]], None] | None = None,
    ) -> int:
        """Keep the log files of a recorded case, all in one committed transaction.

        ``check(records)`` runs inside the transaction and may raise to refuse
        them (nothing is written). Returns the upload's number.

        Raises
        ------
        RigStoreUnavailable
            If the files cannot be kept in the file (nothing was kept).
        """

        def body() -> int:
            if check is not None:
                check(self._records())
            row = self._db.execute("SELECT COALESCE(MAX(upload), 0) + 1 FROM log_files")
            upload = int(row.fetchone()[0])
            at = _now()
            self._db.executemany(
                "INSERT INTO log_files (record_id, upload, name, data, uploaded_at) "
                "VALUES (?, ?, ?, ?, ?)",
                [(record_id, upload, name, sqlite3.Binary(data), at) for name, data in files],
            )
            return upload

        return self._write(body)

    def uploads(self) -> dict[int, int]:
        """``record id -> number of its latest upload``, for records not undone."""
        with self._lock:
            rows = self._db.execute(
                "SELECT l.record_id, MAX(l.upload) FROM log_files l JOIN records r "
                "ON r.id = l.record_id WHERE r.undone_at IS NULL GROUP BY l.record_id"
            ).fetchall()
        return {int(a): int(b) for a, b in rows}

    def upload_history(self) -> dict[int, list[int]]:
        """``record id -> the numbers of its uploads``, oldest first, for records not undone.

        The last of each list is the one :meth:`uploads` gives (the one learned from).
        """
        with self._lock:
            rows = self._db.execute(
                "SELECT DISTINCT l.record_id, l.upload FROM log_files l JOIN records r "
                "ON r.id = l.record_id WHERE r.undone_at IS NULL ORDER BY l.upload"
            ).fetchall()
        out: dict[int, list[int]] = {}
        for rid, up in rows:
            out.setdefault(int(rid), []).append(int(up))
        return out

    def log_files(self, upload: int) -> list[LogFile]:
        """The files of one upload, in the order given."""
        with self._lock:
            rows = self._db.execute(
                "SELECT record_id, upload, name, data FROM log_files WHERE upload = ? ORDER BY id",
                (upload,),
            ).fetchall()
        return [LogFile(int(r[0]), int(r[1]), r[2], bytes(r[3])) for r in rows]

    def log_names(self) -> dict[int, list[str]]:
        """``record id -> names of the files of its latest upload``, records not undone."""
        latest = self.uploads()
        with self._lock:  # the names only: the bytes stay in the file
            rows = self._db.execute("SELECT upload, name FROM log_files ORDER BY id").fetchall()
        names: dict[int, list[str]] = {}
        for up, name in rows:
            names.setdefault(int(up), []).append(name)
        return {rid: names.get(up, []) for rid, up in latest.items()}

    def predictions(self) -> dict[int, dict[str, Any]]:
        """``record id -> the prediction made before that case flew`` (where one was made)."""
        with self._lock:
            rows = self._db.execute("SELECT record_id, prediction FROM predictions").fetchall()
        return {int(a): json.loads(b) for a, b in rows}

    def close(self) -> None:
        with self._lock:
            self._db.close()


def _identity(path: Path) -> tuple[int, int] | None:
    """``(device, inode)`` of a file, ``None`` where there is none."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return st.st_dev, st.st_ino


#: SQLite's primary result codes that a person can act on, and what they mean here
_CAUSES = {
    sqlite3.SQLITE_FULL: "the disk holding it is full: free space there, then record again",
    sqlite3.SQLITE_READONLY: "it cannot be written (read-only file or folder)",
    sqlite3.SQLITE_IOERR: "the disk reports an input/output error",
    sqlite3.SQLITE_BUSY: "another program holds it locked",
    sqlite3.SQLITE_CANTOPEN: "it cannot be opened (its folder may be gone)",
}


def _why(path: Path, exc: sqlite3.Error) -> str:
    """One line saying why the file did not take a write."""
    code = getattr(exc, "sqlite_errorcode", None)
    cause = _CAUSES.get(code & 0xFF) if isinstance(code, int) else None
    if cause is None:
        cause = "it cannot be written"
    return f"db = {path}: {cause} ({exc})"


def _summary(key: str, value: str | None) -> str:
    """A short reading of a fingerprint value for a refusal."""
    if value is None:
        return "none"
    try:
        v = json.loads(value)
    except ValueError:
        return value
    if key == "platform" and isinstance(v, dict):
        return str(v.get("name", "?"))
    if key == "cases" and isinstance(v, list):
        head = f", first ({v[0][0]:g}, {v[0][1]:g})" if v else ""
        return f"{len(v)} case{'s' if len(v) != 1 else ''}{head}"
    return str(v)
