"""Where a flight's attitude (and rotor commands) come from: the log-source interface.

A :class:`LogSource` gives the validator what it needs from a flight, whatever
the file format: the attitude, the rotor commands if logged, the clock offset
to UTC if known, the file's health and a check that the log covers a time
window. :func:`open_source` picks the reader by the kind of file: a PX4 ULog
(``.ulg``, :class:`ULogSource`) or a bag / CSV attitude record with an
optional motor-commands CSV (:class:`FileSource`). To add a format, write a
class with these methods and a branch in :func:`open_source`; :mod:`.reader_template`
is a working example to copy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import PushsafeError
from .series import Attitude, Motors
from .ulog import FlightLog, ULogNames
from .wrench import read_attitude, read_motors_csv

__all__ = ["FileSource", "LogSource", "ULogSource", "describe_health", "open_source"]

#: Kinds of source :func:`open_source` knows.
SOURCE_KINDS = ("ulog", "file")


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
        ``"ulog"`` or ``"file"``; None: a ``.ulg`` suffix means a ULog.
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
        kind = "ulog" if Path(path).suffix.lower() == ".ulg" else "file"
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
