"""Where a flight's attitude (and rotor commands) come from: the log-source interface.

A :class:`LogSource` gives the validator what it needs from a flight, whatever
the file format: the attitude, the rotor commands if logged, the clock offset
to UTC if known, the file's health and a check that the log covers a time
window. :func:`open_source` picks the reader by the kind of file: a PX4 ULog
(``.ulg``, :class:`ULogSource`) or a bag / CSV attitude record with an
optional motor-commands CSV (:class:`FileSource`). To add a format, write a
class with these methods and a branch in :func:`open_source`; :mod:`.reader_template`
is a working example to copy.

What a log file *is* is decided here, once: :data:`LOG_KINDS` (by suffix, or a
folder for a ROS 2 bag) says which reader opens it and which of a flight's three
records (:data:`ROLES`: the F/T sensor's wrench, the attitude, the rotor commands)
it can hold; :func:`log_role` names the role of one file (a CSV by its name),
:func:`sort_logs` sorts a list of files into the roles (``pushsafe learn``'s
manifests, the rig's uploads) and :func:`folder_logs` finds them in a folder (a
campaign's case folder). ``validate`` opens its attitude source by the same
table (:func:`open_source`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import InputFileError, PushsafeError
from .series import Attitude, Motors
from .ulog import FlightLog, ULogNames
from .wrench import read_attitude, read_motors_csv

__all__ = [
    "LOG_KINDS",
    "ROLES",
    "FileSource",
    "LogKind",
    "LogSource",
    "ULogSource",
    "describe_health",
    "folder_logs",
    "log_kind",
    "log_role",
    "open_source",
    "sort_logs",
]

#: Kinds of source :func:`open_source` knows.
SOURCE_KINDS = ("ulog", "file")

#: The records of one flight: the F/T sensor's wrench, the attitude, the rotor commands.
ROLES = ("wrench", "attitude", "motors")


@dataclass(frozen=True)
class LogKind:
    """One kind of log file.

    Attributes
    ----------
    name : str
        ``"ulog"``, ``"bag"`` or ``"csv"``.
    suffixes : tuple of str
        File name endings, lower case (a folder is a ROS 2 bag).
    source : str
        The reader :func:`open_source` opens it with, as an attitude source: ``"ulog"``
        (:class:`ULogSource`) or ``"file"`` (:class:`FileSource`).
    holds : tuple of str
        The roles (:data:`ROLES`) one file of this kind fills: a ULog the attitude and the
        commands, a bag the wrench and the attitude; a CSV holds one, told by its name
        (:func:`log_role`).
    summary : str
        In words.
    """

    name: str
    suffixes: tuple[str, ...]
    source: str
    holds: tuple[str, ...]
    summary: str


#: Every kind of log file, by name; the first whose suffix matches decides.
LOG_KINDS: dict[str, LogKind] = {
    k.name: k
    for k in (
        LogKind("ulog", (".ulg",), "ulog", ("attitude", "motors"), "PX4 ULog"),
        LogKind(
            "bag",
            (".bag", ".mcap"),
            "file",
            ("wrench", "attitude"),
            "ROS 1 .bag, ROS 2 bag folder or .mcap",
        ),
        LogKind(
            "csv",
            (".csv", ".txt"),
            "file",
            (),
            "CSV: *wrench*.csv (or *.ft.csv), *attitude*.csv, *motor*.csv",
        ),
    )
}


def log_kind(path: str | Path) -> LogKind | None:
    """The :class:`LogKind` of ``path`` by its suffix (a folder: a ROS 2 bag), or None."""
    p = Path(path)
    if p.is_dir():
        return LOG_KINDS["bag"]
    name = p.name.lower()
    return next((k for k in LOG_KINDS.values() if name.endswith(k.suffixes)), None)


def log_role(path: str | Path) -> str | None:
    """What ``path`` holds: ``"ulog"``, ``"bag"``, or a CSV's role (``"wrench"``,
    ``"attitude"``, ``"motors"``) told by its name; None when it cannot be told.

    A CSV whose name holds ``motor`` is the rotor commands, ``wrench`` (or an ``ft``
    word: ``push.ft.csv``) the wrench, ``attitude`` the attitude, in that order.

    >>> [log_role(n) for n in ("flight.ulg", "push.mcap", "motors.csv", "x.ft.csv", "a.csv")]
    ['ulog', 'bag', 'motors', 'wrench', None]
    """
    p = Path(path)
    kind = log_kind(p)
    if kind is None:
        return None
    if kind.holds:
        return kind.name
    name = p.name.lower()
    if "motor" in name:
        return "motors"
    if "wrench" in name or "ft" in name.split("."):
        return "wrench"
    if "attitude" in name:
        return "attitude"
    return None


def _assign(found: dict[str, Path | None], role: str, p: Path, where: str) -> None:
    if found[role] is not None:
        raise InputFileError(f"{where}: two {role} logs ({found[role].name}, {p.name}); give one")
    found[role] = p


def sort_logs(paths: Iterable[str | Path], where: str) -> dict[str, Path | None]:
    """The files of one flight sorted into :data:`ROLES` (``{role: path or None}``).

    A ULog is the attitude (its commands come with it); a bag holds the wrench and,
    unless a ULog or an attitude CSV is also given, the attitude (the first bag
    given, when several are); a CSV fills the role its name tells (:func:`log_role`).

    Raises
    ------
    InputFileError
        A missing path, a file whose role cannot be told, two files of one role;
        each message starts with ``where``.
    """
    found: dict[str, Path | None] = dict.fromkeys(ROLES)
    bags: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise InputFileError(f"{where}: log {p}: no such file or folder")
        role = log_role(p)
        if role is None:
            raise InputFileError(
                f"{where}: log {p}: cannot tell its role from its name; name it "
                "*wrench*.csv, *attitude*.csv, *motors*.csv, a .ulg or a bag, or use the "
                "manifest's wrench / attitude / motors columns"
            )
        if role == "bag":
            bags.append(p)
        else:
            _assign(found, "attitude" if role == "ulog" else role, p, where)
    if bags:
        found["wrench"] = found["wrench"] or bags[0]
        found["attitude"] = found["attitude"] or bags[0]
    return found


def folder_logs(folder: str | Path) -> dict[str, Path | None] | None:
    """The logs one folder holds (a campaign's case folder), or None if it holds none.

    Every entry whose role can be told (:func:`log_role`) counts and the others
    (``timeseries.csv``, ``episode.json``, figures, a folder without ROS 2's
    ``metadata.yaml``) are passed over. Where several
    files fill a role the first by name wins, and bags are taken ROS 2 folders
    first, then ``.mcap``, then ``.bag``: ``simulate --export``'s ``episode_mcap``
    before ``episode_sqlite3`` before ``episode.bag``. A ULog is the attitude and
    its commands, so a motors CSV beside one is not used.
    """
    f = Path(folder)
    if not f.is_dir():
        return None
    entries = sorted(f.iterdir(), key=lambda p: p.name)
    roles = {
        p: log_role(p)
        for p in entries
        if not p.name.startswith(".") and (not p.is_dir() or (p / "metadata.yaml").is_file())
    }

    def first(role: str) -> Path | None:
        return next((p for p, r in roles.items() if r == role), None)

    def bag_rank(p: Path) -> int:
        return 0 if p.is_dir() else 1 if p.name.lower().endswith(".mcap") else 2

    bags = sorted((p for p, r in roles.items() if r == "bag"), key=bag_rank)
    bag = bags[0] if bags else None
    ulog = first("ulog")
    wrench = first("wrench") or bag
    attitude = ulog or first("attitude") or bag
    motors = None if ulog else first("motors")
    if wrench is None and attitude is None:
        return None
    return {"wrench": wrench, "attitude": attitude, "motors": motors}


@runtime_checkable
class LogSource(Protocol):
    """What the validator reads from a flight log (each time on the source's own clock)."""

    @property
    def name(self) -> str:
        """The file the source reads."""
        ...

    def attitude(self) -> Attitude:
        """The vehicle attitude."""
        ...

    def motors(self, n_rotors: int) -> Motors | None:
        """Normalised rotor commands of at least ``n_rotors`` channels, or None if not logged."""
        ...

    def utc_offset(self) -> float | None:
        """Seconds to add to the source's times to get UTC (Unix time), or None if unknown."""
        ...

    def health(self) -> dict[str, Any]:
        """File health to report (corruption flag, truncation, dropouts); ``{}`` if none."""
        ...

    def check_coverage(self, t: np.ndarray, t0: float, t1: float) -> None:
        """Raise :class:`~pushsafe.errors.InputFileError` unless ``t`` covers ``[t0, t1]``, s."""
        ...


def describe_health(health: dict[str, Any]) -> str:
    """A log's health in words, e.g. ``"intact (no corruption flag, not truncated, ...)"``.

    Parameters
    ----------
    health
        As returned by :meth:`LogSource.health`: ``file_corruption``, ``truncated``,
        ``dropouts`` and ``dropout_total_s``.

    Examples
    --------
    >>> describe_health({"file_corruption": False, "truncated": False, "dropouts": 0})
    'intact (no corruption flag, not truncated, no logging dropouts)'
    >>> describe_health({"file_corruption": True, "truncated": False, "dropouts": 2,
    ...                  "dropout_total_s": 0.25})
    'pyulog flags the file as corrupt; 2 logging dropouts (0.25 s in all)'
    """
    if not health:
        return "not checked (not a ULog)"
    bad = []
    if health.get("file_corruption"):
        bad.append("pyulog flags the file as corrupt")
    if health.get("truncated"):
        bad.append("its last message is cut off (truncated)")
    n = int(health.get("dropouts") or 0)
    if n:
        bad.append(
            f"{n} logging dropout{'s' if n > 1 else ''} "
            f"({float(health.get('dropout_total_s') or 0):.3g} s in all)"
        )
    if bad:
        return "; ".join(bad)
    return "intact (no corruption flag, not truncated, no logging dropouts)"


class ULogSource:
    """A PX4 ULog as a :class:`LogSource`.

    Parameters
    ----------
    log
        The loaded log (:class:`~pushsafe.logs.ulog.FlightLog`).
    """

    def __init__(self, log) -> None:
        self.log = log

    @property
    def name(self) -> str:
        """The ``.ulg`` file."""
        return str(self.log.path)

    def attitude(self) -> Attitude:
        """``vehicle_attitude.q`` (see :meth:`~pushsafe.logs.ulog.FlightLog.attitude`)."""
        return self.log.attitude()

    def motors(self, n_rotors: int) -> Motors | None:
        """``actuator_motors`` (or older ``actuator_outputs``) if logged, else None."""
        nm = self.log.names
        if not (self.log.has(nm.motors) or self.log.has(nm.outputs)):
            return None
        return self.log.motors(n_rotors)

    def utc_offset(self) -> float | None:
        """GPS time minus log time, s, or None without a GPS fix."""
        return self.log.utc_offset()

    def health(self) -> dict[str, Any]:
        """Corruption flag, truncation and dropouts."""
        return self.log.health()

    def check_coverage(self, t: np.ndarray, t0: float, t1: float) -> None:
        """The attitude topic must span ``[t0, t1]`` (log clock) without a gap over 1 s."""
        self.log.check_coverage(self.log.names.attitude, t, t0, t1)


class FileSource:
    """An attitude record (bag or CSV) and, optionally, a motor-commands CSV.

    Parameters
    ----------
    path
        ROS 1 ``.bag``, ROS 2 bag folder, ``.mcap`` or ``.csv`` with the attitude.
    motors
        ``time_s,u1,...,un`` CSV (normalised 0..1, platform rotor order), or None.
    attitude_topic
        Attitude topic in a bag (None: the only topic of an accepted type).
    columns
        CSV column names that differ from the defaults (``{"qw": "q0"}``).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        motors: str | Path | None = None,
        attitude_topic: str | None = None,
        columns: dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.motors_path = None if motors is None else Path(motors)
        self.attitude_topic = attitude_topic
        self.columns = dict(columns or {})

    @property
    def name(self) -> str:
        """The attitude file."""
        return str(self.path)

    def attitude(self) -> Attitude:
        """The attitude (see :func:`~pushsafe.logs.wrench.read_attitude`)."""
        return read_attitude(self.path, self.attitude_topic, self.columns)

    def motors(self, n_rotors: int) -> Motors | None:
        """The motor-commands CSV, or None when none was given."""
        return None if self.motors_path is None else read_motors_csv(self.motors_path)

    def utc_offset(self) -> float | None:
        """Unknown for a bag or CSV: None."""
        return None

    def health(self) -> dict[str, Any]:
        """Not checked for a bag or CSV: ``{}``."""
        return {}

    def check_coverage(self, t: np.ndarray, t0: float, t1: float) -> None:
        """Nothing beyond the validator's own check (a bag or CSV is read whole)."""


def open_source(
    path: str | Path,
    *,
    kind: str | None = None,
    motors: str | Path | None = None,
    attitude_topic: str | None = None,
    columns: dict[str, str] | None = None,
    names: tuple[str, ...] | list[str] = (),
    allow_damaged: bool = False,
) -> LogSource:
    """Open the attitude source ``path`` with the reader its kind needs.

    Parameters
    ----------
    path
        A PX4 ULog (``.ulg``), or a bag / CSV with the attitude.
    kind
        ``"ulog"`` or ``"file"``; None: the file's :class:`LogKind` decides (a ``.ulg``
        is a ULog).
    motors
        Motor-commands CSV for a bag / CSV source (a ULog carries its own).
    attitude_topic, columns
        Bag topic and CSV column names of a file source.
    names
        ``KEY=NAME`` ULog topic/field overrides (see :class:`~pushsafe.logs.ulog.ULogNames`).
    allow_damaged
        Use a truncated or corrupt-flagged ULog, with a warning.

    Raises
    ------
    PushsafeError
        ``motors`` with a ULog, or an unknown ``kind``;
        :class:`~pushsafe.errors.InputFileError` for an unreadable ULog.
    """
    if kind is None:
        found = log_kind(path)
        kind = found.source if found is not None else "file"
    if kind not in SOURCE_KINDS:
        raise PushsafeError(
            f"kind = {kind!r}: unknown source kind; allowed: {', '.join(SOURCE_KINDS)}",
            param="kind",
        )
    if kind == "ulog":
        if motors is not None:
            raise PushsafeError(
                f"motors {motors}: a ULog carries its own motor commands; a motors CSV goes "
                "with a bag or CSV attitude",
                param="motors",
            )
        return ULogSource(
            FlightLog(path, ULogNames.with_overrides(names), allow_damaged=allow_damaged)
        )
    return FileSource(path, motors=motors, attitude_topic=attitude_topic, columns=columns)
