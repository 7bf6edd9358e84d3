"""Flown cases for ``pushsafe learn``: what was flown, how it ended, and what its logs measured.

A :class:`Flight` is one flown case: the angles (signed: a mirrored push has
both negative), the outcome and its reason, and where its logs are
(:class:`FlightLogs`: the F/T sensor's wrench, the attitude source, the
motor commands; any the readers of :mod:`pushsafe.logs` accept: a PX4 ULog
with a wrench file, or the simulator's CSV / MCAP / bag exports with a
``motors.csv``). :func:`read_flights` reads a set of them from

* a campaign folder (``pushsafe campaign --out``): ``campaign.csv`` and a
  folder per flown case, whose log files are found by kind and name
  (:func:`pushsafe.logs.sources.folder_logs`: ``wrench.csv``, ``attitude.csv``,
  ``motors.csv``, ``episode_mcap/``, ``episode_sqlite3/``, ``episode.bag``,
  ``*.ulg``);
* a CSV manifest ``beta_deg,phi_deg,outcome`` with optional columns
  ``reason`` (or ``note``), ``offset`` (seconds from the attitude log's clock to the
  wrench's, ``auto`` or ``onset``: a ULog and a wrench on different clocks), ``wrench``,
  ``attitude``, ``motors`` and
  ``logs`` (files or folders separated by ``;``, sorted into those roles by
  kind and name: :func:`pushsafe.logs.sources.sort_logs`), paths relative to
  the manifest; the rig's export (``GET /api/outcomes.csv``) is such a
  manifest without logs.

What a log file is (which reader, which role) is decided in one place, the
readers' table :data:`pushsafe.logs.sources.LOG_KINDS`; this module only asks it.

:func:`read_windows` turns a flight's logs into :class:`Window` s: the
quasi-static contact windows that ``pushsafe validate`` finds (same
thresholds, :class:`~pushsafe.logs.validate.WindowOptions`) and hover
windows (no contact, level, commands steady), each with the median logged
command of every rotor (:func:`pushsafe.logs.windows.find_flight_windows`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready
from ..errors import InputFileError, PushsafeError
from ..logs.align import parse_offset
from ..logs.options import HoverWindowOptions, SensorMapping, WindowOptions
from ..logs.sources import folder_logs, open_source, sort_logs
from ..logs.windows import find_flight_windows
from ..logs.wrench import read_wrench
from ..outcomes import OUTCOME_WORDS, EpisodeOutcome, Outcome
from ..planning import OUTCOME_WORDS_SET, Case
from ..platform import Platform
from .prior import CEILING_MAX

__all__ = [
    "CARRY_MARGIN",
    "MAX_FLIGHTS",
    "Flight",
    "FlightLogs",
    "Window",
    "WindowSettings",
    "flight_charges",
    "least_carrying_command",
    "read_flights",
    "read_windows",
]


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
        """Sort files into the three roles by kind and name
        (:func:`pushsafe.logs.sources.sort_logs`, the readers' one table).

        A bag (``.bag``, ``.mcap``, a ROS 2 folder) holds the wrench and, unless a
        ULog or an attitude CSV is also given, the attitude.
        """
        return cls(**sort_logs(paths, where))

    @classmethod
    def in_folder(cls, folder: str | Path) -> FlightLogs | None:
        """The logs a folder holds (:func:`pushsafe.logs.sources.folder_logs`), or None."""
        found = folder_logs(folder)
        return None if found is None else cls(**found)

    @property
    def empty(self) -> bool:
        """Whether no log is named."""
        return self.wrench is None and self.attitude is None and self.motors is None

    def to_dict(self) -> dict[str, str | None]:
        """JSON-ready dict of the paths."""
        return {k: None if v is None else str(v) for k, v in vars(self).items()}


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
    samples : int
        Motor samples in the span.
    """

    kind: str
    t_start: float
    t_end: float
    phi0_deg: float
    force_n: float | None
    u: tuple[float, ...]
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
        ``success``, ``failed`` or ``aborted`` (the run-time guard stopped the push).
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
    offset : float, str or None
        Seconds added to its attitude log's clock to reach the wrench's, ``"auto"`` or
        ``"onset"`` (the manifest's ``offset`` column); None: the settings'.
    px4 : dict or None
        What a PX4 log says of the vehicle (read with the windows): ``thr_mdl_fac`` (the
        thrust model PX4 was configured with, None where the log lacks it) and
        ``hover_thrust`` (the median of PX4's valid ``hover_thrust_estimate``, None without).
    aborted_at_phi_deg : float or None
        For an aborted flight: the roll (deg, magnitude) the push had reached when the guard
        acted (the manifest's or ``campaign.csv``'s ``aborted_at_phi_deg``); None otherwise
        or when not recorded.
    guard_level : float or None
        The abort level the flight was guarded with (normalised command, 0..1), if any.
    charge : float or None
        The battery's charge at the start of the flight (1 full, 0 empty: the share of its
        flight time left), where the record carries it (``campaign.csv``'s or the
        manifest's ``charge`` column); None: not recorded.
    battery : str or None
        Which battery flew it (``battery`` column), where recorded: the flights of one
        battery tell how much charge a flight uses (:func:`flight_charges`).
    """

    beta_deg: float
    phi_deg: float
    outcome: Outcome
    reason: str = ""
    logs: FlightLogs | None = None
    label: str = ""
    windows: tuple[Window, ...] | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    offset: float | str | None = None
    px4: dict[str, Any] | None = None
    aborted_at_phi_deg: float | None = None
    guard_level: float | None = None
    charge: float | None = None
    battery: str | None = None

    @property
    def aborted(self) -> bool:
        """Whether the guard stopped this push (a censored observation, not a failure)."""
        return self.outcome is Outcome.ABORTED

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
        if self.outcome is not Outcome.FAILED:
            return False
        text = self.reason.lower()
        sat = EpisodeOutcome.ROTOR_SATURATION
        if "saturat" in text or sat.message.lower() in text:
            return True
        for o in EpisodeOutcome:
            if o not in (EpisodeOutcome.SUCCESS, sat) and (
                o.value in text or o.message.lower() in text
            ):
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
                "windows": None if self.windows is None else [w.to_dict() for w in self.windows],
                "notes": list(self.notes),
                "px4": self.px4,
                "aborted_at_phi_deg": self.aborted_at_phi_deg,
                "guard_level": self.guard_level,
                "offset": self.offset,
                "charge": self.charge,
                "battery": self.battery,
            }
        )


def flight_charges(flights) -> tuple[np.ndarray, str]:
    """Each flight's battery charge in the air (NaN where it carries none) and how it was had.

    A record holds the charge at the start of a flight; the ceiling the flight met is the
    one of the charge it flew at, about the middle. Where a battery flew several flights,
    the drop from one flight's charge to the next (the same battery's next lower charge)
    is the charge a flight uses: each flight is taken at its start charge less half of
    it (the last flight of a battery: half the median drop of the others). Without a
    battery that flew twice the start charge is taken for the whole flight.
    """
    c = np.array([math.nan if f.charge is None else f.charge for f in flights], float)
    if not np.any(np.isfinite(c)):
        return c, ""
    by: dict[str, list[int]] = {}
    for i, f in enumerate(flights):
        if f.battery is not None and math.isfinite(c[i]):
            by.setdefault(f.battery, []).append(i)
    drop = np.full(c.size, math.nan)
    for idx in by.values():
        idx = sorted(idx, key=lambda i: -c[i])
        for a, b in zip(idx, idx[1:], strict=False):
            if c[a] > c[b]:
                drop[a] = c[a] - c[b]
    known = drop[np.isfinite(drop)]
    if not known.size:
        return c, (
            "each flight taken at the charge it started with (no battery flew two flights "
            "with their charges recorded, to tell the charge a flight uses)"
        )
    typical = float(np.median(known))
    drop = np.where(np.isfinite(drop), drop, typical)
    mid = np.where(np.isfinite(c), np.clip(c - 0.5 * drop, 0.0, 1.0), math.nan)
    return mid, (
        f"each flight taken at its start charge less half the charge a flight uses (from "
        f"each battery's successive flights; median {typical:.3f})"
    )


#: The most flights one learning reads (a file's flown rows, :func:`.model.learn`'s
#: flights): on this project's 2-core machine 100,000 outcome-only rows take about 11 s
#: and 0.2 GB (0.5 GB for ``--format json``, whose ``flights`` lists each); time and
#: memory grow linearly with them.
MAX_FLIGHTS = 100_000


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
    seen: dict[tuple, str] = {}
    for n, rec in enumerate(reader, start=1):
        where = f"{what} {path}: row {n}"
        word = (rec.get("outcome") or "").strip().lower()
        if word not in OUTCOME_WORDS_SET:
            if campaign or word in ("to_run", "not_run_failure_zone", "not_run_stopped"):
                continue  # a case not flown
            if word.startswith("not_run") or word == "":
                continue
            raise InputFileError(f"{where}: outcome = {rec['outcome']!r}; allowed: {OUTCOME_WORDS}")
        beta, phi = _angle(rec, "beta_deg", where), _angle(rec, "phi_deg", where)
        if phi != 0 and (beta < 0) != (phi < 0):
            raise InputFileError(
                f"{where}: beta = {beta:g}, phi = {phi:g} deg must have the same sign "
                "(a mirrored push has both negative)"
            )
        reason = (rec.get("reason") or rec.get("note") or "").strip()
        offset = _offset(rec.get("offset"), where)
        if campaign:
            logs = _case_folder_logs(path.parent, beta, phi, where)
        else:
            logs = _manifest_logs(rec, path.parent, where)
        key = (beta, phi, word, reason, None if logs is None else tuple(logs.to_dict().items()))
        if logs is not None and key in seen:
            raise InputFileError(
                f"{where}: the same flight as {seen[key]} (case ({beta:g}, {phi:g}), the same "
                "logs): a flight listed twice would count twice and narrow every interval; list "
                "it once"
            )
        seen.setdefault(key, where)
        if len(out) >= MAX_FLIGHTS:
            raise InputFileError(
                f"{what} {path}: more than {MAX_FLIGHTS:,} flown rows (row {n} is one more); "
                f"at most {MAX_FLIGHTS:,}: what learning keeps and writes grows with each "
                "(learn.json holds every flight); split the file or merge repeated rows"
            )
        out.append(
            Flight(
                beta,
                phi,
                Outcome(word),
                reason,
                logs,
                where,
                offset=offset,
                aborted_at_phi_deg=_optional_number(
                    rec, "aborted_at_phi_deg", where, 0.0, 90.0, "deg"
                ),
                guard_level=_optional_number(rec, "guard_level", where, 0.0, 1.0, ""),
                charge=_optional_number(rec, "charge", where, 0.0, 1.0, "", magnitude=False),
                battery=_battery(rec, where),
            )
        )
    if not out:
        raise InputFileError(
            f"{what} {path}: no flown case (no row with success, failed or aborted)"
        )
    return out


def _optional_number(
    rec: dict, key: str, where: str, lo: float, hi: float, unit: str, magnitude: bool = True
) -> float | None:
    """An optional numeric column in ``[lo, hi]`` (its magnitude, unless ``magnitude`` is
    False); None when absent or empty."""
    text = (rec.get(key) or "").strip()
    if not text:
        return None
    try:
        v = float(text)
        v = abs(v) if magnitude else v
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and lo <= v <= hi):
        u = f" {unit}" if unit else ""
        raise InputFileError(f"{where}: {key} = {text!r}: must be a number in [{lo:g}, {hi:g}]{u}")
    return v


#: The longest battery name a record may give (a label, not a text).
BATTERY_NAME_MAX = 64


def _battery(rec: dict, where: str) -> str | None:
    """The optional ``battery`` column: which battery flew (a number or a short name)."""
    text = (rec.get("battery") or "").strip()
    if not text:
        return None
    if len(text) > BATTERY_NAME_MAX:
        raise InputFileError(
            f"{where}: battery = {text[:20]!r}...: a name of at most {BATTERY_NAME_MAX} "
            "characters (the battery's number or label)"
        )
    return text


def _offset(text: str | None, where: str) -> float | str | None:
    """The manifest's ``offset`` (:func:`pushsafe.logs.align.parse_offset`); None when empty."""
    if not (text or "").strip():
        return None
    try:
        return parse_offset(text)
    except PushsafeError as exc:
        raise InputFileError(f"{where}: {exc}") from None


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
    return FlightLogs.in_folder(folders[0])


def _manifest_logs(rec: dict, base: Path, where: str) -> FlightLogs | None:
    def path(v: str) -> Path:
        p = Path(v.strip())
        return p if p.is_absolute() else base / p

    listed = [path(v) for v in (rec.get("logs") or "").split(";") if v.strip()]
    # a case's folder (not a ROS 2 bag): the logs it holds, as a campaign folder's are found
    if len(listed) == 1 and listed[0].is_dir() and not (listed[0] / "metadata.yaml").exists():
        held = FlightLogs.in_folder(listed[0])
        if held is None:
            raise InputFileError(
                f"{where}: logs {listed[0]}: a folder with no log the readers take (wrench.csv "
                "with attitude.csv and motors.csv, a .ulg, or a bag)"
            )
        listed, logs = [], held
    else:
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
#: A window whose mean rotor command is below this share of the least command that can carry
#: the vehicle (every rotor at the largest ceiling any prior allows, ``CEILING_MAX`` of the
#: file's ``T_max``, on the most convex thrust curve) cannot have flown it.
CARRY_MARGIN = 0.8


def least_carrying_command(platform: Platform) -> float:
    """The least mean rotor command with which the rotors can carry the vehicle's weight.

    In every window the statics describe (a hover, or a push on a surface with
    ``beta0 <= 90 deg``) the rotors' total thrust is at least the weight ``G_t``
    (``T_sum cos(phi0) = G_t + f_e cos(beta0)``). A rotor's thrust share is at most
    its command on any curve ``(1 - k) u + k u^2`` with ``0 <= k <= 1``, and its
    ceiling at most :data:`~.prior.CEILING_MAX` of the file's ``T_max``: so the
    mean command is at least ``G_t / (n CEILING_MAX T_max)``.
    """
    return platform.total_weight / (platform.n_rotors * CEILING_MAX * platform.t_max)


def _check_commands_carry(windows, platform: Platform, source: str) -> None:
    """Refuse logs whose commands cannot have flown the vehicle (module docstring)."""
    least = least_carrying_command(platform)
    for w in windows:
        mean = sum(w.u) / len(w.u)
        if mean < CARRY_MARGIN * least:
            raise InputFileError(
                f"{source}: the {w.kind} window at {w.t_start:.2f} .. {w.t_end:.2f} s "
                f"(wrench clock) has a mean rotor command of {mean:.3f}, but carrying this "
                "vehicle needs at least "
                f"{least:.3f} (weight {platform.total_weight:.3g} N on {platform.n_rotors} "
                f"rotors at {CEILING_MAX:g} x {platform.t_max:.3g} N): these are not the "
                "commands that flew it (wrong topic, channels or platform?); not fitted"
            )


@dataclass(frozen=True)
class WindowSettings:
    """How windows are read from a flight's logs (see :func:`.read_windows`).

    Attributes
    ----------
    contact : WindowOptions
        The quasi-static contact windows (``pushsafe validate``'s thresholds).
    hover : HoverWindowOptions
        The hover windows.
    mapping : SensorMapping
        Sensor frame to surface frame.
    offset : float or str
        Seconds added to the attitude clock to reach the wrench's, ``"auto"`` or ``"onset"``.
    motor_order : tuple of int or None
        Log channel of each platform rotor (None: the same order).
    """

    contact: WindowOptions = field(default_factory=WindowOptions)
    hover: HoverWindowOptions = field(default_factory=HoverWindowOptions)
    mapping: SensorMapping = field(default_factory=SensorMapping)
    offset: float | str = "auto"
    motor_order: tuple[int, ...] | None = None


def read_windows(
    flight: Flight, platform: Platform, settings: WindowSettings | None = None
) -> Flight:
    """``flight`` with its :attr:`Flight.windows` read from its logs (and notes on what was not).

    The windows are those of :func:`pushsafe.logs.windows.find_flight_windows`.
    A flight without logs, without a wrench record or without motor commands,
    or whose logs hold no window, gets no windows and a note saying why; a
    flight whose windows were already read is returned as it is.

    Raises
    ------
    InputFileError
        A log that cannot be read at all (naming the file), or one whose commands
        cannot have flown the vehicle: a window's mean command below
        :data:`CARRY_MARGIN` of :func:`least_carrying_command` (naming the file and
        the topic): such a log is refused, never fitted.
    """
    if flight.windows is not None:
        return flight
    s = settings or WindowSettings()
    logs = flight.logs
    if logs is None or logs.attitude is None or logs.wrench is None:
        why = (
            "no logs: its outcome alone is used"
            if logs is None
            else "no attitude log: its outcome alone is used"
            if logs.attitude is None
            else "no wrench record (the windows are found on it): its outcome alone is used"
        )
        return replace(flight, windows=(), notes=flight.notes + (why,))
    src = open_source(logs.attitude, motors=logs.motors)
    if src.motors(platform.n_rotors) is None:
        why = "no motor commands in its logs (they are what tells the ceiling): outcome only"
        return replace(flight, windows=(), notes=flight.notes + (why,))
    wrench = read_wrench(logs.wrench)
    try:
        fw = find_flight_windows(
            wrench,
            src,
            platform,
            mapping=s.mapping,
            window_options=s.contact,
            hover_options=s.hover,
            offset=s.offset if flight.offset is None else flight.offset,
            motor_order=s.motor_order,
        )
    except InputFileError as exc:
        return replace(flight, windows=(), notes=flight.notes + (f"no window used: {exc}",))
    windows = [
        Window(
            "contact",
            w.t_start,
            w.t_end,
            abs(w.roll_deg),
            w.f_meas,
            w.u_median,
            w.n_motor_samples,
        )
        for w in fw.quasi_static
    ]
    windows += [
        Window("hover", w.t_start, w.t_end, abs(w.roll_deg), None, w.u_median, w.n_motor_samples)
        for w in fw.hover
    ]
    windows.sort(key=lambda w: w.t_start)
    where = fw.sources.get("motors", str(logs.attitude)).split(" (")[0]  # file:topic.field
    _check_commands_carry(windows, platform, where)
    notes = () if fw.quasi_static else ("no quasi-static contact window: hover windows only",)
    return replace(flight, windows=tuple(windows), notes=flight.notes + notes, px4=_px4_of(src))


def _px4_of(src) -> dict[str, Any] | None:
    """``thr_mdl_fac`` and ``hover_thrust`` of a ULog source (None for other sources)."""
    log = getattr(src, "log", None)
    if log is None or not hasattr(log, "thrust_model_factor"):
        return None
    fac = log.parameters.get("THR_MDL_FAC")
    hover = None
    if log.has(log.names.hover):
        try:
            _t, h, _var, valid = log.hover_estimate()
            ok = valid & np.isfinite(h) & (h > 0)
            hover = float(np.median(h[ok])) if np.any(ok) else None
        except InputFileError:
            hover = None
    return {"thr_mdl_fac": None if fac is None else float(fac), "hover_thrust": hover}
