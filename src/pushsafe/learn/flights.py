"""Flown cases for ``pushsafe learn``: what was flown, how it ended, and what its logs measured.

A :class:`Flight` is one flown case: the angles (signed: a mirrored push has
both negative), the outcome and its reason, and where its logs are
(:class:`FlightLogs`: the F/T sensor's wrench, the attitude source, the
motor commands; any the readers of :mod:`pushsafe.logs` accept: a PX4 ULog
with a wrench file, or the simulator's CSV / MCAP / bag exports with a
``motors.csv``). :func:`read_flights` reads a set of them from

* a campaign folder (``pushsafe campaign --out``): ``campaign.csv`` and a
  folder per flown case, whose log files are found by name
  (``wrench.csv``, ``attitude.csv``, ``motors.csv``, ``episode_mcap/``,
  ``episode_sqlite3/``, ``episode.bag``, ``*.ulg``);
* a CSV manifest ``beta_deg,phi_deg,outcome`` with optional columns
  ``reason`` (or ``note``), ``wrench``, ``attitude``, ``motors`` and
  ``logs`` (files or folders separated by ``;``, sorted into those roles by
  name), paths relative to the manifest; the rig's export
  (``GET /api/outcomes.csv``) is such a manifest without logs.

:func:`read_windows` turns a flight's logs into :class:`Window` s: the
quasi-static contact windows that ``pushsafe validate`` finds (same
thresholds, :class:`~pushsafe.logs.validate.WindowOptions`) and hover
windows (no contact, level, commands steady), each with the median logged
command of every rotor.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready, true_runs
from ..errors import InputFileError, PushsafeError
from ..outcomes import EpisodeOutcome, Outcome
from ..planning import Case
from ..platform import Platform
from ..logs.series import Attitude, Motors
from ..logs.validate import SensorMapping, WindowOptions, contact_windows, find_offset

__all__ = [
    "Flight",
    "FlightLogs",
    "HoverOptions",
    "Window",
    "WindowSettings",
    "read_flights",
    "read_windows",
]

WINDOW_KINDS = ("contact", "hover")


@dataclass(frozen=True)
class FlightLogs:
    """Where one flight's logs are (each None when not logged).

    Attributes
    ----------
    wrench : Path or None
        The F/T sensor's record: a bag, a ROS 2 bag folder, an ``.mcap`` or a CSV.
    attitude : Path or None
        The attitude source: a PX4 ULog (which carries the motor commands too),
        a bag or a CSV.
    motors : Path or None
        The motor-commands CSV (``time_s,u1,...``) that goes with a bag / CSV attitude.
    """

    wrench: Path | None = None
    attitude: Path | None = None
    motors: Path | None = None

    @classmethod
    def from_paths(cls, paths: list[Path], where: str) -> FlightLogs:
        """Sort files into the three roles by name and kind (see the module docstring).

        A bag (``.bag``, ``.mcap``, a ROS 2 folder) holds the wrench and, unless a
        ULog or an attitude CSV is also given, the attitude.
        """
        wrench = attitude = motors = None
        bags = []
        for p in paths:
            name = p.name.lower()
            if not p.exists():
                raise InputFileError(f"{where}: log {p}: no such file or folder")
            if name.endswith(".ulg"):
                attitude = _one(attitude, p, "attitude", where)
            elif p.is_dir() or name.endswith((".bag", ".mcap")):
                bags.append(p)
            elif "motor" in name:
                motors = _one(motors, p, "motors", where)
            elif "wrench" in name or "ft" in name.split("."):
                wrench = _one(wrench, p, "wrench", where)
            elif "attitude" in name:
                attitude = _one(attitude, p, "attitude", where)
            else:
                raise InputFileError(
                    f"{where}: log {p}: cannot tell its role from its name; name it "
                    "*wrench*.csv, *attitude*.csv, *motors*.csv, a .ulg or a bag, or use the "
                    "manifest's wrench / attitude / motors columns"
                )
        if bags:
            wrench = wrench or bags[0]
            attitude = attitude or bags[0]
        return cls(wrench, attitude, motors)

    @property
    def empty(self) -> bool:
        """Whether no log is named."""
        return self.wrench is None and self.attitude is None and self.motors is None

    def to_dict(self) -> dict[str, str | None]:
        """JSON-ready dict of the paths."""
        return {k: None if v is None else str(v) for k, v in vars(self).items()}


def _one(have: Path | None, p: Path, role: str, where: str) -> Path:
    if have is not None:
        raise InputFileError(f"{where}: two {role} logs ({have.name}, {p.name}); give one")
    return p


@dataclass(frozen=True)
class Window:
    """A time span of a flight in which the statics hold, and what the motors did in it.

    Attributes
    ----------
    kind : str
        ``"contact"`` (a quasi-static push) or ``"hover"`` (free flight, level).
    t_start, t_end : float
        The span, s (the wrench's clock; the log's own clock without a wrench).
    phi0_deg : float
        ``|mean roll|`` over the span, deg (0 is used for a hover in the model).
    force_n : float or None
        Mean measured normal force, N (None without a wrench).
    u : tuple of float
        Median logged command of each rotor (platform order), normalised 0..1.
    u_spread : tuple of float
        Interquartile range of each rotor's command over the span.
    samples : int
        Motor samples in the span.
    """

    kind: str
    t_start: float
    t_end: float
    phi0_deg: float
    force_n: float | None
    u: tuple[float, ...]
    u_spread: tuple[float, ...]
    samples: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready({k: getattr(self, k) for k in self.__dataclass_fields__})


@dataclass(frozen=True)
class Flight:
    """One flown case: its angles, outcome, reason, logs and (once read) its windows.

    Attributes
    ----------
    beta_deg, phi_deg : float
        Surface orientation and planned roll, deg, signed (both negative for a
        mirrored push).
    outcome : Outcome
        ``success`` or ``failed``.
    reason : str
        How it ended, in words (``"rotor saturation (rotors 2 (out))"``), if known.
    logs : FlightLogs or None
        Its logs; None for an outcome without logs.
    label : str
        Where the record came from (file and row, or folder).
    windows : tuple of Window or None
        The windows of its logs; None until :func:`read_windows` ran.
    notes : tuple of str
        What could not be used, and why.
    """

    beta_deg: float
    phi_deg: float
    outcome: Outcome
    reason: str = ""
    logs: FlightLogs | None = None
    label: str = ""
    windows: tuple[Window, ...] | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def case(self) -> Case:
        """The case (magnitudes)."""
        return Case(abs(self.beta_deg), abs(self.phi_deg))

    @property
    def side(self) -> float:
        """``+1``, or ``-1`` for a mirrored push."""
        return -1.0 if self.beta_deg < 0 else 1.0

    @property
    def saturation(self) -> bool | None:
        """Whether a failure was a rotor saturation: True, False (another reason) or None.

        None means the record gives no reason (a failure with the bare word
        "failed"): the learner then takes it as the paper's failure, a saturation,
        and says so. Always False for a success.
        """
        if self.outcome is Outcome.SUCCESS:
            return False
        text = self.reason.lower()
        if "saturat" in text:
            return True
        others = [o.value for o in EpisodeOutcome if o not in (EpisodeOutcome.SUCCESS,)]
        if any(o in text for o in others if o != EpisodeOutcome.ROTOR_SATURATION.value):
            return False
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (windows included once read)."""
        return json_ready(
            {
                "beta_deg": self.beta_deg,
                "phi_deg": self.phi_deg,
                "outcome": self.outcome.value,
                "reason": self.reason,
                "label": self.label,
                "logs": None if self.logs is None else self.logs.to_dict(),
                "windows": None
                if self.windows is None
                else [w.to_dict() for w in self.windows],
                "notes": list(self.notes),
            }
        )


# -- reading the records ---------------------------------------------------
def read_flights(path: str | Path) -> list[Flight]:
    """The flown cases of a campaign folder or a CSV manifest (see the module docstring).

    Cases not flown (``not run``, ``to run``) are left out. Nothing is read
    from the logs yet (:func:`read_windows` does that).

    Raises
    ------
    InputFileError
        A missing or unreadable file, a row without the needed columns, an
        unknown outcome word, a log that does not exist.
    """
    p = Path(path)
    if p.is_dir():
        if not (p / "campaign.csv").is_file():
            raise InputFileError(
                f"flights {p}: a folder must be a campaign folder (pushsafe campaign --out) "
                "with campaign.csv; found none",
                param="flights",
            )
        return _read_csv_flights(p / "campaign.csv", campaign=True)
    if not p.is_file():
        raise InputFileError(f"flights {p}: no such file or folder", param="flights")
    return _read_csv_flights(p, campaign=False)


def _read_csv_flights(path: Path, *, campaign: bool) -> list[Flight]:
    what = "campaign file" if campaign else "flights file"
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{what} {path}: cannot be read ({exc})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(lines)
    need = ("beta_deg", "phi_deg", "outcome")
    cols = reader.fieldnames or []
    missing = [c for c in need if c not in cols]
    if missing:
        raise InputFileError(
            f"{what} {path}: needs the columns {','.join(need)}; found {','.join(cols) or 'none'}"
        )
    out: list[Flight] = []
    for n, rec in enumerate(reader, start=1):
        where = f"{what} {path}: row {n}"
        word = (rec.get("outcome") or "").strip().lower()
        if word not in ("success", "failed"):
            if campaign or word in ("to_run", "not_run_failure_zone", "not_run_stopped"):
                continue  # a case not flown
            if word.startswith("not_run") or word == "":
                continue
            raise InputFileError(f"{where}: outcome = {rec['outcome']!r}; allowed: success, failed")
        beta, phi = _angle(rec, "beta_deg", where), _angle(rec, "phi_deg", where)
        if phi != 0 and (beta < 0) != (phi < 0):
            raise InputFileError(
                f"{where}: beta = {beta:g}, phi = {phi:g} deg must have the same sign "
                "(a mirrored push has both negative)"
            )
        reason = (rec.get("reason") or rec.get("note") or "").strip()
        if campaign:
            logs = _case_folder_logs(path.parent, beta, phi, where)
        else:
            logs = _manifest_logs(rec, path.parent, where)
        out.append(Flight(beta, phi, Outcome(word), reason, logs, where))
    if not out:
        raise InputFileError(f"{what} {path}: no flown case (no row with success or failed)")
    return out


def _angle(rec: dict, key: str, where: str) -> float:
    try:
        v = float(rec[key])
    except (TypeError, ValueError):
        raise InputFileError(f"{where}: {key} = {rec.get(key)!r} is not a number (deg)") from None
    if not math.isfinite(v):
        raise InputFileError(f"{where}: {key} = {v} is not finite")
    return v


def _case_folder_logs(root: Path, beta: float, phi: float, where: str) -> FlightLogs | None:
    folders = [
        f for f in sorted(root.glob(f"case-*_beta{abs(beta):g}_phi{abs(phi):g}")) if f.is_dir()
    ]
    if not folders:
        return None
    folder = folders[0]

    def have(name: str) -> Path | None:
        return folder / name if (folder / name).exists() else None

    ulg = sorted(folder.glob("*.ulg"))
    bag = have("episode_mcap") or have("episode_sqlite3") or have("episode.bag")
    wrench = have("wrench.csv") or bag
    attitude = ulg[0] if ulg else (have("attitude.csv") or bag)
    motors = None if ulg else have("motors.csv")
    if wrench is None and attitude is None:
        return None
    return FlightLogs(wrench, attitude, motors)


def _manifest_logs(rec: dict, base: Path, where: str) -> FlightLogs | None:
    def path(v: str) -> Path:
        p = Path(v.strip())
        return p if p.is_absolute() else base / p

    listed = [path(v) for v in (rec.get("logs") or "").split(";") if v.strip()]
    logs = FlightLogs.from_paths(listed, where) if listed else FlightLogs()
    given = {}
    for role in ("wrench", "attitude", "motors"):
        v = (rec.get(role) or "").strip()
        if v:
            p = path(v)
            if not p.exists():
                raise InputFileError(f"{where}: {role} log {p}: no such file or folder")
            given[role] = p
    logs = replace(logs, **given)
    return None if logs.empty else logs


# -- windows ----------------------------------------------------------------
@dataclass(frozen=True)
class HoverOptions:
    """What makes a hover window: free flight, level, commands steady.

    Attributes
    ----------
    max_roll_deg : float
        ``|roll|`` below this, deg.
    max_rate : float
        Rate of every rotor's smoothed command below this, 1/s (normalised
        command per second): a vehicle that accelerates changes its commands.
    min_duration_s : float
        Shortest window, s (the simulator hovers about a second before a push).
    smooth_s : float
        Moving-average span, s.
    """

    max_roll_deg: float = 1.0
    max_rate: float = 0.04
    min_duration_s: float = 0.4
    smooth_s: float = 0.2

    def __post_init__(self) -> None:
        for name in ("max_roll_deg", "max_rate", "min_duration_s", "smooth_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise PushsafeError(f"{name} = {v!r}: must be > 0", param=name)


@dataclass(frozen=True)
class WindowSettings:
    """How windows are read from a flight's logs.

    Attributes
    ----------
    contact : WindowOptions
        The quasi-static contact windows (``pushsafe validate``'s thresholds).
    hover : HoverOptions
        The hover windows.
    mapping : SensorMapping
        Sensor frame to surface frame.
    offset : float or str
        Seconds added to the attitude clock to reach the wrench's, or ``"auto"``.
    motor_order : tuple of int or None
        Log channel of each platform rotor (None: the same order).
    """

    contact: WindowOptions = field(default_factory=WindowOptions)
    hover: HoverOptions = field(default_factory=HoverOptions)
    mapping: SensorMapping = field(default_factory=SensorMapping)
    offset: float | str = "auto"
    motor_order: tuple[int, ...] | None = None


def _median_u(mot: Motors, order: list[int], a: float, b: float):
    sel = (mot.t >= a) & (mot.t <= b)
    u = mot.u[sel][:, order]
    q1, q2, q3 = np.nanpercentile(u, [25, 50, 75], axis=0)
    return tuple(float(x) for x in q2), tuple(float(x) for x in q3 - q1), int(u.shape[0])


def _smooth(t: np.ndarray, x: np.ndarray, span: float) -> tuple[np.ndarray, np.ndarray]:
    """Moving average on a uniform grid and its rate (per second), NaN at the ends."""
    dts = np.diff(t)
    dt = float(np.median(dts[dts > 0])) if np.any(dts > 0) else 1e-3
    n = int(math.floor((t[-1] - t[0]) / dt)) + 1
    tg = t[0] + dt * np.arange(n)
    xg = np.column_stack([np.interp(tg, t, x[:, j]) for j in range(x.shape[1])])
    h = max(1, int(round(span / dt / 2)))
    c = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(xg, axis=0)])
    ma = np.full_like(xg, np.nan)
    if n > 2 * h:
        ma[h : n - h] = (c[2 * h + 1 :] - c[: n - 2 * h]) / (2 * h + 1)
    rate = np.full_like(xg, np.nan)
    if n > 4 * h:
        rate[2 * h : n - 2 * h] = (ma[3 * h : n - h] - ma[h : n - 3 * h]) / (2 * h * dt)
    return tg, rate


def _hover_windows(
    att: Attitude,
    mot: Motors,
    order: list[int],
    opts: HoverOptions,
    contact_t: np.ndarray | None,
    contact_f: np.ndarray | None,
    min_force: float,
) -> list[Window]:
    if mot.t.size < 4:
        return []
    tg, rate = _smooth(mot.t, mot.u[:, order], opts.smooth_s)
    roll = np.degrees(np.interp(tg, att.t, np.unwrap(att.roll)))
    inside = (tg >= att.t[0]) & (tg <= att.t[-1])
    with np.errstate(invalid="ignore"):
        ok = inside & (np.abs(roll) < opts.max_roll_deg)
        ok &= np.all(np.abs(rate) < opts.max_rate, axis=1)
    if contact_t is not None and contact_t.size:
        # contact, or no wrench record to tell: not a hover
        f = np.interp(tg, contact_t, contact_f)
        covered = (tg >= contact_t[0]) & (tg <= contact_t[-1])
        ok &= covered & (np.abs(f) < min_force)
    out = []
    for k, stop in zip(*true_runs(ok), strict=True):
        a, b = float(tg[k]), float(tg[stop - 1])
        if b - a < opts.min_duration_s:
            continue
        u, spread, n = _median_u(mot, order, a, b)
        if n < 3:
            continue
        sel = (tg >= a) & (tg <= b)
        out.append(Window("hover", a, b, float(abs(np.mean(roll[sel]))), None, u, spread, n))
    return out


def read_windows(
    flight: Flight, platform: Platform, settings: WindowSettings | None = None
) -> Flight:
    """``flight`` with its :attr:`Flight.windows` read from its logs (and notes on what was not).

    A flight without logs, or whose logs have no motor commands, gets no
    windows and a note; a flight whose windows were already read is returned
    as it is.

    Raises
    ------
    InputFileError
        A log that cannot be read (naming the file).
    """
    if flight.windows is not None:
        return flight
    s = settings or WindowSettings()
    logs = flight.logs
    if logs is None or logs.attitude is None:
        why = "no logs: its outcome alone is used" if logs is None else "no attitude log"
        return replace(flight, windows=(), notes=flight.notes + (why,))
    from ..logs.sources import open_source
    from ..logs.validate import parse_motor_order
    from ..logs.wrench import read_wrench

    src = open_source(logs.attitude, motors=logs.motors)
    n = platform.n_rotors
    att = src.attitude()
    mot = src.motors(n)
    if mot is None:
        return replace(
            flight,
            windows=(),
            notes=flight.notes + ("no motor commands in its logs: they cannot tell the ceiling",),
        )
    order = list(parse_motor_order(s.motor_order, n) or range(n))
    if max(order) >= mot.u.shape[1]:
        raise InputFileError(
            f"{mot.source}: {mot.u.shape[1]} motor channel(s), the platform has {n} rotors"
        )
    notes: list[str] = []
    windows: list[Window] = []
    wt = wf = None
    if logs.wrench is not None:
        w = read_wrench(logs.wrench)
        f_n = s.mapping.normal(w.force)
        off, _how = find_offset(w, f_n, att, s.offset, utc_offset=src.utc_offset())
        att, mot = att.shifted(off), mot.shifted(off)
        wt, wf = w.t, f_n
        roll_t = np.degrees(np.unwrap(att.roll))
        for a, b in contact_windows(w.t, f_n, s.contact):
            ms = (mot.t >= a) & (mot.t <= b)
            if np.count_nonzero(ms) < 3:
                notes.append(f"contact window {a:.2f}-{b:.2f} s: too few motor samples")
                continue
            rs = (att.t >= a) & (att.t <= b)
            roll = roll_t[rs] if np.count_nonzero(rs) >= 2 else np.interp([a, b], att.t, roll_t)
            u, spread, k = _median_u(mot, order, a, b)
            sel = (w.t >= a) & (w.t <= b)
            windows.append(
                Window(
                    "contact",
                    a,
                    b,
                    float(abs(np.mean(roll))),
                    float(np.mean(f_n[sel])),
                    u,
                    spread,
                    k,
                )
            )
        if not windows:
            notes.append("no quasi-static contact window in its wrench record")
    else:
        notes.append("no wrench record: hover windows only (contact cannot be told)")
    windows += _hover_windows(att, mot, order, s.hover, wt, wf, s.contact.min_force)
    windows.sort(key=lambda w: w.t_start)
    return replace(flight, windows=tuple(windows), notes=flight.notes + tuple(notes))
