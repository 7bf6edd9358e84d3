"""Learning at the rig: the uploaded logs of the flown cases, the posterior, the predictions.

:class:`RigLearner` turns the records and their uploaded log files (kept in
the campaign file, :mod:`.store`) into :class:`~pushsafe.learn.Flight` s and
calls :func:`pushsafe.learn.learn` on them: a record's note is its reason (a
failure noted "rotor saturation" is one; a bare failure is taken as a
saturation, as ``pushsafe learn`` does). The posterior is cached by what it
was learned from (the records and their latest uploads), so a page refresh
does not learn again; the windows of an upload are read once.

Log files are read from a private folder the bytes are written to (the
readers take paths); the campaign file is what keeps them. The folder,
``pushsafe-rig-logs-PID-XXXXXXXX`` in the temporary folder, is removed when
the console closes (Ctrl-C or SIGTERM); one left by a console that was
killed (``kill -9``, a power cut) is removed by the next console that starts:
:func:`sweep_stale_copies` removes every such folder whose owner no longer
runs (the owner holds a lock on its ``.owner`` file while it runs, which the
kernel releases when the process dies; never the folder of a live console).

The learning runs in the background (:class:`LearningRuns`): one run at a time, in a
daemon thread, and the newest state wins: a change (a record, an undo, an upload) while a
run is under way asks for one more run, which learns from the file as it is when it starts,
so the states in between are never learned. A request answers at once with the latest
state learned (``learning.running`` saying a run is under way); what the learning reads is in
the campaign file before the request is answered, so a console killed mid-learn loses
nothing: the next one learns again from the file when it starts.

An aborted record is a flight with ``aborted_at_phi_deg`` and ``guard_level`` (a censored
observation for the learner); a record keeps the abort level it was flown with.

Every file of an upload is read by its reader when it is uploaded (the
wrench by :func:`~pushsafe.logs.wrench.read_wrench`, the attitude source by
:func:`~pushsafe.logs.sources.open_source`, the motor commands by
:func:`~pushsafe.logs.wrench.read_motors_csv`): a file no reader can parse is
refused (:class:`LogRefused`, HTTP 400), naming it. Logs whose roll in their
quasi-static contact windows is far from the case's planned ``phi0`` belong
to another case (:func:`check_case`, :class:`LogMisfiled`, HTTP 409).
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import threading
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..errors import PushsafeError, without_switches
from ..learn.forward import ROLL_TOLERANCE_DEG_CASE as ROLL_TOLERANCE_DEG
from ..learn.forward import ROLL_TOLERANCE_SHARE, contact_roll, roll_tolerance
from ..planning import Case
from ..platform import Platform
from .store import Record, RigStore

__all__ = [
    "COPIES_PREFIX",
    "ROLL_TOLERANCE_DEG",
    "ROLL_TOLERANCE_SHARE",
    "LearnedState",
    "LearningRuns",
    "LearningStopped",
    "LogCopyFailed",
    "LogMisfiled",
    "LogRefused",
    "RigLearner",
    "check_case",
    "check_log_name",
    "contact_roll",
    "measured_command",
    "roll_tolerance",
    "sweep_stale_copies",
]

#: What a file name may hold (the readers tell a file's role by its name).
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
#: Start of the name of a console's private folder of log copies (then its PID and ``-``).
COPIES_PREFIX = "pushsafe-rig-logs-"
_COPIES = re.compile(rf"^{re.escape(COPIES_PREFIX)}(\d+)-[A-Za-z0-9_]+$")
_OWNER = ".owner"


class LogRefused(PushsafeError):
    """An uploaded file that the readers refuse (HTTP 400), naming it."""


class LogCopyFailed(PushsafeError):
    """The console cannot copy an upload's files to its temporary folder (HTTP 503)."""


class LogMisfiled(PushsafeError):
    """Logs that evidently belong to another case than the one named (HTTP 409)."""


def check_case(flight, records: Sequence[Record] = ()) -> None:
    """Raise :class:`LogMisfiled` where the flight's logs are evidently another case's.

    The evidence is the roll: the median ``|roll|`` of the logs' quasi-static
    contact windows further than :func:`roll_tolerance` from the case's
    ``phi0``. Logs without a contact window cannot tell, and pass.
    ``records`` (the flown cases) are named where one fits the roll.
    """
    got = contact_roll(flight)
    if got is None:
        return
    roll, n = got
    phi0 = abs(flight.phi_deg)
    if abs(roll - phi0) <= roll_tolerance(phi0):
        return
    reached = getattr(flight, "aborted_at_phi_deg", None)
    if flight.aborted and reached is not None and roll <= reached + roll_tolerance(phi0):
        return  # an aborted push held short of phi0, at most at the roll it reached
    fits = [
        f"({r.beta_deg:g}, {r.phi_deg:g})"
        for r in records
        if abs(roll - r.phi_deg) <= roll_tolerance(r.phi_deg)
    ]
    hint = f"; flown cases with that roll: {', '.join(fits)}" if fits else ""
    raise LogMisfiled(
        f"case ({abs(flight.beta_deg):g}, {phi0:g}): these logs are another case's: their roll "
        f"in contact is {roll:.1f} deg (median of {n} quasi-static contact window"
        f"{'s' if n != 1 else ''}), {abs(roll - phi0):.1f} deg from its phi0 = {phi0:g} deg "
        f"(at most max({ROLL_TOLERANCE_DEG:g} deg, {100 * ROLL_TOLERANCE_SHARE:g} % of phi0) "
        f"apart); choose the case they belong to{hint}"
    )


def _lock(fh, block: bool) -> bool:
    """Take an exclusive lock on an open file; False where another process holds it."""
    import fcntl

    try:
        fcntl.flock(fh, fcntl.LOCK_EX | (0 if block else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    return True


def _owner_runs(folder: Path, pid: int) -> bool:
    """Whether the console that made ``folder`` (process ``pid``) still runs."""
    try:
        with open(folder / _OWNER, "rb") as fh:
            return not _lock(fh, block=False)  # its owner holds the lock while it runs
    except FileNotFoundError:  # not yet made (or an older console's): its PID tells
        pass
    except OSError:
        return True  # cannot tell: keep it
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process: it runs
        return True
    return True


def sweep_stale_copies(where: str | Path | None = None) -> list[Path]:
    """Remove the log-copy folders of consoles that no longer run; the folders removed.

    ``where``: the folder to look in (None: the temporary folder, ``$TMPDIR``).
    A folder whose owner runs (or whose owner cannot be told) is kept.
    """
    if os.name != "posix":  # the owner's lock needs flock(2)
        return []
    root = Path(tempfile.gettempdir() if where is None else where)
    gone = []
    try:
        found = sorted(root.glob(COPIES_PREFIX + "*"))
    except OSError:
        return []
    for folder in found:
        m = _COPIES.match(folder.name)
        if m is None or folder.is_symlink() or not folder.is_dir():
            continue
        pid = int(m.group(1))
        if pid == os.getpid() or _owner_runs(folder, pid):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        if not folder.exists():
            gone.append(folder)
    return gone


def check_log_name(name: Any) -> str:
    """The file's name if it is a plain one (no folder, no odd characters), else raise."""
    if not isinstance(name, str) or not _NAME.match(name) or name in (".", ".."):
        raise LogRefused(
            f"file name {name!r}: a plain name of letters, digits, '.', '_' or '-' (up to "
            "100 characters), such as wrench.csv, attitude.csv, motors.csv or flight.ulg"
        )
    return name


def _read_each(logs, prefix: str) -> None:
    """Read every file of ``logs`` with its reader; :class:`LogRefused` naming the first that
    cannot be read (``prefix``, the private folder, is taken out of the message).

    A file set without an attitude or a wrench is never read for windows, so it is read here.
    A bag that also stands for the attitude is read as the wrench it holds (its attitude is
    the windows' concern).
    """
    from ..logs.sources import open_source
    from ..logs.wrench import read_motors_csv, read_wrench

    def read(path, how) -> None:
        try:
            how(path)
        except PushsafeError as exc:  # the page has no library switches to offer
            raise LogRefused(without_switches(str(exc).replace(prefix, ""))) from None
        except Exception as exc:  # a reader's own error on a damaged file: name the file
            detail = str(exc).replace(prefix, "")
            raise LogRefused(
                f"{path.name}: no log reader can read it ({type(exc).__name__}: {detail})"
            ) from None

    if logs.wrench is not None:
        read(logs.wrench, read_wrench)
    if logs.attitude is not None and logs.attitude != logs.wrench:
        read(logs.attitude, lambda p: open_source(p, motors=logs.motors).attitude())
    if logs.motors is not None:
        read(logs.motors, read_motors_csv)


def measured_command(flight, rotor: int | None = None) -> float | None:
    """The largest median command over the flight's quasi-static contact windows: of rotor
    ``rotor`` (1-based: the one predicted critical, so that like is compared with like), or
    of the largest rotor."""
    us = [
        (max(w.u) if rotor is None else w.u[rotor - 1])
        for w in flight.windows or ()
        if w.kind == "contact" and w.u
    ]
    return max(us) if us else None


@dataclass(frozen=True)
class LearnedState:
    """What was learned from one set of records and uploads.

    ``vehicle`` is None (with ``why``) where nothing could be learned yet.
    """

    key: tuple
    vehicle: Any = None
    flights: tuple = ()
    measured: dict | None = None
    why: str = ""


class RigLearner:
    """Learns the vehicle from the campaign file's records and uploaded logs.

    Parameters
    ----------
    platform
        The belief.
    headroom
        A :class:`~pushsafe.learn.Headroom` (measured or given); None: logs are
        read and kept, but nothing is learned.
    model
        The statics' per-rotor model.
    seed
        The sampler's seed (same records, same posterior).
    """

    def __init__(self, platform: Platform, headroom, model: str = "consistent", seed: int = 0):
        self.platform = platform
        self.headroom = headroom
        self.model = model
        self.seed = seed
        self._lock = threading.Lock()  # the caches only (never held while learning)
        self._cache: dict[tuple, LearnedState] = {}
        self._flights: dict[int, Any] = {}  # upload -> Flight with its windows read
        self._predicted: dict[tuple, dict] = {}  # (state's key, cases) -> predictions
        self._dir: Path | None = None  # private copies of the uploads, made at the first one
        self._owner = None  # the open, locked .owner file of that folder
        self._dir_lock = threading.Lock()
        self._closed = False

    @property
    def on(self) -> bool:
        """Whether it learns (a headroom was given)."""
        return self.headroom is not None

    def close(self) -> None:
        """Remove the private copies of the uploaded logs (the campaign file keeps them)."""
        with self._dir_lock:
            self._closed = True  # a learning still running makes no new folder
            if self._dir is not None:
                shutil.rmtree(self._dir, ignore_errors=True)
                self._dir = None
            if self._owner is not None:
                self._owner.close()
                self._owner = None

    def _folder(self) -> Path:
        """The private folder of copies (made at the first call), its owner file locked."""
        with self._dir_lock:
            if self._closed:
                raise OSError("the console is closing")
            if self._dir is None:
                folder = Path(tempfile.mkdtemp(prefix=f"{COPIES_PREFIX}{os.getpid()}-"))
                if os.name == "posix":
                    owner = open(folder / _OWNER, "w")  # noqa: SIM115 (held while it runs)
                    owner.write(f"{os.getpid()}\n")
                    owner.flush()
                    _lock(owner, block=True)
                    self._owner = owner
                self._dir = folder
            return self._dir

    # -- reading one upload ---------------------------------------------------
    def read_upload(self, record: Record, files: Sequence[tuple[str, bytes]], tag: str):
        """The flight of ``record`` with the windows of these files, or :class:`LogRefused`.

        Every file is read by its reader (:class:`LogRefused` names the first
        that none can read). ``tag`` names a private folder for the files (an
        upload number, or a trial name before the upload is kept); it is
        removed once they are read (the flight keeps their windows).
        """
        from ..learn import Flight, FlightLogs, read_windows

        names = [check_log_name(name) for name, _ in files]
        try:
            folder = self._folder() / tag
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir(parents=True)
            paths = [folder / name for name in names]
            for p, (_, data) in zip(paths, files, strict=True):
                p.write_bytes(data)
        except OSError as exc:
            if self._dir is not None:
                shutil.rmtree(self._dir / tag, ignore_errors=True)
            raise LogCopyFailed(
                f"the logs cannot be copied to the temporary folder {tempfile.gettempdir()} "
                f"to be read ({exc.strerror or exc}); nothing kept"
            ) from None
        prefix = str(folder) + os.sep
        try:
            where = f"case ({record.beta_deg:g}, {record.phi_deg:g})"
            logs = FlightLogs.from_paths(paths, where)
            _read_each(logs, prefix)
            flight = Flight(
                record.beta_deg,
                record.phi_deg,
                record.outcome,
                record.note,
                logs,
                f"record {record.id} {where}",
                aborted_at_phi_deg=record.aborted_at_phi_deg,
                guard_level=record.guard_level,
            )
            flight = read_windows(flight, self.platform)
        except LogRefused:
            raise
        except PushsafeError as exc:
            raise LogRefused(without_switches(str(exc).replace(prefix, ""))) from None
        except Exception as exc:  # a reader's own error on a damaged file: say which files
            names = ", ".join(n for n, _ in files)
            raise LogRefused(
                f"{names}: the log readers cannot read them ({type(exc).__name__}: "
                f"{str(exc).replace(prefix, '')})"
            ) from None
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        # the notes name the files, not the private folder they were read from
        return replace(flight, notes=tuple(n.replace(prefix, "") for n in flight.notes))

    def _flight(self, store: RigStore, record: Record, upload: int | None):
        from ..learn import Flight

        if upload is None:
            where = f"case ({record.beta_deg:g}, {record.phi_deg:g})"
            return Flight(
                record.beta_deg,
                record.phi_deg,
                record.outcome,
                record.note,
                None,
                f"record {record.id} {where}",
                aborted_at_phi_deg=record.aborted_at_phi_deg,
                guard_level=record.guard_level,
            )
        with self._lock:
            fl = self._flights.get(upload)
        if fl is None:
            files = [(f.name, f.data) for f in store.log_files(upload)]
            try:
                fl = self.read_upload(record, files, f"upload-{upload}")
            except LogRefused as exc:  # kept, but no longer readable: its outcome alone
                fl = replace(self._flight(store, record, None), notes=(str(exc),))
            except LogCopyFailed as exc:  # not read now (the temporary folder): read again later
                return replace(self._flight(store, record, None), notes=(str(exc),))
            with self._lock:
                self._flights[upload] = fl
        # the outcome, note and abort are the record's (an upload keeps its windows)
        return replace(
            fl,
            outcome=record.outcome,
            reason=record.note,
            aborted_at_phi_deg=record.aborted_at_phi_deg,
            guard_level=record.guard_level,
        )

    def remember(self, upload: int, flight) -> None:
        """Keep the flight read at upload time (its windows are not read again)."""
        with self._lock:
            self._flights[upload] = flight

    # -- learning ---------------------------------------------------------------
    @staticmethod
    def key(records: Sequence[Record], uploads: dict[int, int]) -> tuple:
        """What a learned state is of: each record (its id first) and its latest upload."""
        return tuple(
            (r.id, r.outcome.value, r.note, uploads.get(r.id), r.aborted_at_phi_deg, r.guard_level)
            for r in records
        )

    def cached(self, key: tuple) -> LearnedState | None:
        with self._lock:
            return self._cache.get(key)

    def learned(self, store: RigStore, records: Sequence[Record]) -> LearnedState:
        """The posterior from these records and the file's uploads (cached by what it used).

        Takes seconds where not cached: :class:`LearningRuns` calls it, one run at a time.
        """
        uploads = store.uploads()
        key = self.key(records, uploads)
        with self._lock:
            hit = self._cache.get(key)
        if hit is not None:
            return hit
        if not records:
            st = LearnedState(key, why="nothing flown yet: nothing to learn from")
        else:
            flights = [self._flight(store, r, uploads.get(r.id)) for r in records]
            st = self._learn(key, records, flights, store)
        with self._lock:
            self._cache = {key: st}  # only the latest: an undo relearns (a second or so)
        return st

    def _learn(
        self, key: tuple, records: Sequence[Record], flights: list, store: RigStore | None = None
    ) -> LearnedState:
        from ..learn import learn

        if self.headroom is None:
            return LearnedState(key, flights=tuple(flights), why="learning is off")
        try:
            lv = learn(
                flights, self.platform, headroom=self.headroom, model=self.model, seed=self.seed
            )
        except PushsafeError as exc:
            return LearnedState(key, flights=tuple(flights), why=f"not learned: {exc}")
        from ..learn import prequential_fit
        from ..learn.result import CasePrediction

        before = self._before(store) if store is not None else {}
        fields = CasePrediction.__dataclass_fields__
        measured, checked = {}, []
        for r, f in zip(records, lv.flights, strict=True):
            p = before.get(r.id)
            rotor = p.get("rotor") if p else None
            measured[r.id] = measured_command(f, rotor)
            if p and p.get("command") is not None and measured[r.id] is not None:
                pred = CasePrediction(**{k: p[k] for k in fields if k in p})
                checked.append((pred, measured[r.id]))
        if checked:  # the predictions made before each flight: the prequential check
            lv = lv.with_fit(prequential_fit(checked))
        return LearnedState(key, lv, tuple(lv.flights), measured)

    @staticmethod
    def _before(store: RigStore) -> dict:
        try:
            return store.predictions()
        except Exception:  # noqa: BLE001 - the check is skipped, the learning stands
            return {}

    def predict(self, st: LearnedState, cases: Sequence[Case]) -> dict:
        """``(beta, phi) -> CasePrediction`` of ``cases`` under ``st`` (none without a vehicle)."""
        if st is None or st.vehicle is None or not cases:
            return {}
        memo = (st.key, tuple((c.beta_deg, c.phi_deg) for c in cases))
        with self._lock:
            hit = self._predicted.get(memo)
        if hit is not None:
            return dict(hit)
        preds = st.vehicle.predict(list(cases))
        out = {(p.beta_deg, p.phi_deg): p for p in preds}
        with self._lock:
            if len(self._predicted) > 16:  # of the latest states only
                self._predicted.clear()
            self._predicted[memo] = out
        return dict(out)


class LearningRuns:
    """The learning of a console, in the background: one run at a time; the newest wins.

    :meth:`request` (after every change to the file, and when the console starts) asks
    for a run; a run learns from the records and uploads in the file when it starts
    (:meth:`RigLearner.learned`) in a daemon thread. A request while a run is under way
    asks for one more run after it, from the file as it is then: the states in between
    are not learned. :meth:`latest` is the latest state learned (None before the first
    run ends); :meth:`running` says whether it is not of the file as it is now.
    :meth:`current` waits for the state of the file now (a record is checked against
    it). After :meth:`stop` (the console stops) no run starts, and a wait ends at once
    with :class:`LearningStopped`.
    """

    def __init__(self, learner: RigLearner, store: RigStore) -> None:
        self.learner = learner
        self.store = store
        self._cond = threading.Condition()
        self._latest: LearnedState | None = None
        self._thread: threading.Thread | None = None
        self._wanted = False
        self._stopped = False
        self._runs = 0  # runs ended, for the waits

    def key_now(self) -> tuple:
        """The key of what the file holds now (records and their latest uploads)."""
        return self.learner.key(self.store.records(), self.store.uploads())

    def latest(self) -> LearnedState | None:
        with self._cond:
            return self._latest

    def running(self, key: tuple | None = None) -> bool:
        """Whether the latest state learned is not of ``key`` (default: the file now)."""
        key = self.key_now() if key is None else key
        with self._cond:
            return self._latest is None or self._latest.key != key

    def request(self, *, if_idle: bool = False) -> None:
        """Ask for a run (one more after the one under way, if any; with ``if_idle``, only
        where none is under way: a page's read of a state not yet learned)."""
        with self._cond:
            if self._stopped or (if_idle and self._thread is not None):
                return
            self._wanted = True
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._loop, name="pushsafe-rig-learn", daemon=True
                )
                self._thread.start()

    def _loop(self) -> None:
        while True:
            with self._cond:
                if self._stopped or not self._wanted:
                    self._thread = None
                    self._cond.notify_all()
                    return
                self._wanted = False
            try:
                records = self.store.records()
                key = self.learner.key(records, self.store.uploads())
            except Exception:  # noqa: BLE001 - the file cannot be read: the requests say why
                with self._cond:
                    self._thread = None
                    self._runs += 1
                    self._cond.notify_all()
                return
            try:
                st = self.learner.learned(self.store, records)
            except Exception as exc:  # noqa: BLE001 - say it, and keep the console up
                st = LearnedState(key, why=f"not learned: {type(exc).__name__}: {exc}")
            with self._cond:
                if not self._stopped:
                    self._latest = st
                self._runs += 1
                self._cond.notify_all()

    def current(self) -> LearnedState:
        """The state learned from the file as it is now, once learned (blocks meanwhile).

        Raises
        ------
        LearningStopped
            The console is stopping.
        RigStoreUnavailable
            The file cannot be read.
        """
        while True:
            key = self.key_now()
            with self._cond:
                if self._stopped:
                    raise LearningStopped()
                if self._latest is not None and self._latest.key == key:
                    return self._latest
                runs = self._runs
                idle = self._thread is None
            if idle:
                self.request()
            with self._cond:
                self._cond.wait_for(lambda r=runs: self._runs != r or self._stopped, timeout=1.0)

    def stop(self) -> None:
        """No run starts from now on; every wait in :meth:`current` ends."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()


class LearningStopped(Exception):
    """The console is stopping: the learning waited on will not come."""
