"""Validate the statics model against a flown (or simulated) push.

Inputs: the sensor's wrench (bag or CSV), the vehicle attitude (a ULog, or a
bag/CSV), optionally the logged motor commands (ULog), the platform and the
surface orientation ``beta``.

Sensor frame to surface frame
-----------------------------
The force is turned into the surface frame with a fixed rotation
``f_surface = R f_sensor``, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (degrees,
``SensorMapping.rpy_deg``, default identity), and the normal force is its
component along ``normal_axis`` (default ``"z"``: the sensor's z axis is the
surface normal and a push reads positive; ``"-z"`` for a sensor that reads a
push as negative).

Contact windows (quasi-static)
------------------------------
The normal force is resampled on a uniform grid, smoothed with a moving
average of ``smooth_s`` seconds, and its rate is the difference of that average
across one smoothing span. A window is a run of at least ``min_duration_s``
seconds with the smoothed force above ``min_force`` N and ``|rate|`` below
``max_rate`` N/s; where the record has a gap longer than 5 sample periods no
window spans it. Each window's statistics use the raw samples inside it.

Time alignment
--------------
All series are put on the wrench file's clock: ``t_wrench = t_attitude + offset``.
``offset`` is a number of seconds, or ``"auto"``: 0 when the two time ranges
overlap (one bag, a simulator episode, two files stamped in Unix time);
otherwise, for a ULog whose GPS gives UTC and a wrench record stamped in
Unix time, the GPS offset; otherwise an error asks for ``--offset``.
``"onset"`` aligns the first contact (smoothed normal force above
``min_force``) with the first time the roll leaves its initial value
(median of the first second) by more than ``onset_roll_deg``. It assumes
the roll step starts at contact, which holds only for some procedures:
prefer a shared clock or a measured offset.

Prediction
----------
Per window: ``phi0 = |mean roll|`` (see :mod:`.series` for the roll sign),
``beta0 = |beta|``, ``f_e* = G_t sin(phi0) / sin(beta0 - phi0)``
(:func:`pushsafe.statics.contact_force`) and the rotor thrusts of
:func:`pushsafe.statics.equilibrium`. Rotor commands are compared as
normalised values under the proportional assumption
``u = thrust / T_max`` (or the inverse of ``(1-k) u + k u^2`` with a thrust
curve ``k``); platform rotor ``i`` is compared with log channel
``motor_order[i]`` (default ``i``, the ``CA_ROTOR`` order that
``identify geometry`` keeps).

:func:`validate` works on series already read; :func:`validate_logs` reads
the files (the attitude source through :func:`.sources.open_source`), parses
the text forms of the options, validates and writes the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready, true_runs
from ..errors import DomainError, InputFileError, PushsafeError
from ..platform import Platform, ThrustCurve, load_platform
from ..statics import contact_force, equilibrium
from .series import Attitude, Motors, WrenchSeries
from .sources import LogSource, describe_health, open_source

__all__ = [
    "AXES",
    "OFFSET_METHODS",
    "ContactWindow",
    "SensorMapping",
    "Validation",
    "ValidationSeries",
    "WindowOptions",
    "contact_onset",
    "contact_windows",
    "find_offset",
    "parse_motor_order",
    "parse_rpy",
    "roll_onset",
    "validate",
    "validate_logs",
]

AXES = ("x", "y", "z", "-x", "-y", "-z")
OFFSET_METHODS = ("auto", "onset")


def _rot(rpy_deg: tuple[float, float, float]) -> np.ndarray:
    r, p, y = np.radians(rpy_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class SensorMapping:
    """Sensor frame to surface frame: a rotation, then the normal axis.

    Attributes
    ----------
    rpy_deg : tuple of float
        ``(roll, pitch, yaw)`` of ``R = Rz(yaw) Ry(pitch) Rx(roll)``, deg,
        with ``f_surface = R f_sensor``.
    normal_axis : str
        Axis of the surface frame along the normal, into the surface: one of
        ``x, y, z, -x, -y, -z``.
    """

    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal_axis: str = "z"

    def __post_init__(self) -> None:
        if self.normal_axis not in AXES:
            raise PushsafeError(
                f"normal_axis {self.normal_axis!r}: allowed {', '.join(AXES)}", param="normal_axis"
            )
        if len(self.rpy_deg) != 3 or not all(math.isfinite(v) for v in self.rpy_deg):
            raise PushsafeError(
                f"sensor_rpy {self.rpy_deg!r}: expected three finite angles in deg",
                param="sensor_rpy",
            )

    def normal(self, force: np.ndarray) -> np.ndarray:
        """Normal force, N, shape ``(N,)``, from sensor-frame forces ``(N, 3)``."""
        f = np.asarray(force, float) @ _rot(self.rpy_deg).T
        sign = -1.0 if self.normal_axis.startswith("-") else 1.0
        return sign * f[:, "xyz".index(self.normal_axis[-1])]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"rpy_deg": list(self.rpy_deg), "normal_axis": self.normal_axis}


@dataclass(frozen=True)
class WindowOptions:
    """Thresholds that define a quasi-static contact window.

    Attributes
    ----------
    min_force : float
        Smoothed normal force above this, N.
    max_rate : float
        ``|d f / d t|`` of the smoothed force below this, N/s.
    min_duration_s : float
        Shortest window, s.
    smooth_s : float
        Moving-average span, s.
    """

    min_force: float = 0.5
    max_rate: float = 0.25
    min_duration_s: float = 1.0
    smooth_s: float = 0.2

    def __post_init__(self) -> None:
        units = {"min_force": "N", "max_rate": "N/s", "min_duration_s": "s", "smooth_s": "s"}
        for name, unit in units.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise PushsafeError(f"{name} = {v!r} {unit}: must be > 0 {unit}", param=name)

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict."""
        return {
            "min_force_N": self.min_force,
            "max_rate_N_per_s": self.max_rate,
            "min_duration_s": self.min_duration_s,
            "smooth_s": self.smooth_s,
        }


def _grid(t: np.ndarray, f: np.ndarray, smooth_s: float):
    """Uniform grid, interpolated and smoothed force, rate, and the no-gap mask."""
    dts = np.diff(t)
    dt = float(np.median(dts[dts > 0])) if np.any(dts > 0) else 1e-3
    dt = max(dt, 1e-4)
    n = int(math.floor((t[-1] - t[0]) / dt)) + 1
    if n > 2_000_000:
        dt = (t[-1] - t[0]) / 2_000_000
        n = 2_000_001
    tg = t[0] + dt * np.arange(n)
    fg = np.interp(tg, t, f)
    # grid points farther than 5 periods from a real sample are in a gap
    k = np.clip(np.searchsorted(t, tg), 1, t.size - 1)
    near = np.minimum(np.abs(tg - t[k - 1]), np.abs(t[k] - tg))
    ok = near <= 5 * dt
    h = max(1, int(round(smooth_s / dt / 2)))
    c = np.concatenate([[0.0], np.cumsum(fg)])
    ma = np.full(n, np.nan)
    if n > 2 * h:
        ma[h : n - h] = (c[2 * h + 1 :] - c[: n - 2 * h]) / (2 * h + 1)
    rate = np.full(n, np.nan)
    if n > 4 * h:
        rate[2 * h : n - 2 * h] = (ma[3 * h : n - h] - ma[h : n - 3 * h]) / (2 * h * dt)
    # a gap spoils every point whose averaging span touches it
    bad = np.concatenate([[0], np.cumsum(~ok)])
    lo = np.clip(np.arange(n) - 3 * h, 0, n)
    hi = np.clip(np.arange(n) + 3 * h + 1, 0, n)
    span_ok = (bad[hi] - bad[lo]) == 0
    return tg, ma, rate, span_ok


def contact_windows(
    t: np.ndarray, f_n: np.ndarray, opts: WindowOptions | None = None
) -> list[tuple[float, float]]:
    """Quasi-static contact windows ``(t_start, t_end)``, s (see the module docstring).

    Parameters
    ----------
    t, f_n
        Time, s, and normal force, N.
    opts
        Window thresholds (defaults of :class:`WindowOptions`).
    """
    o = opts or WindowOptions()
    if t.size < 3:
        return []
    tg, ma, rate, ok = _grid(t, f_n, o.smooth_s)
    with np.errstate(invalid="ignore"):
        m = ok & (ma > o.min_force) & (np.abs(rate) < o.max_rate)
    return [
        (float(tg[k]), float(tg[stop - 1]))
        for k, stop in zip(*true_runs(m), strict=True)
        if tg[stop - 1] - tg[k] >= o.min_duration_s
    ]


def contact_onset(
    t: np.ndarray, f_n: np.ndarray, opts: WindowOptions | None = None
) -> float | None:
    """First time the smoothed normal force exceeds ``min_force``, s; or None.

    Parameters
    ----------
    t, f_n
        Time, s, and normal force, N.
    opts
        Window thresholds (``min_force`` and ``smooth_s`` are used).
    """
    o = opts or WindowOptions()
    tg, ma, _, _ = _grid(t, f_n, o.smooth_s)
    with np.errstate(invalid="ignore"):
        above = np.flatnonzero(ma > o.min_force)
    return float(tg[above[0]]) if above.size else None


def roll_onset(att: Attitude, threshold_deg: float = 2.0) -> float | None:
    """First time the roll leaves its initial value by more than ``threshold_deg``, s.

    Parameters
    ----------
    att
        The attitude.
    threshold_deg
        Departure from the median roll of the first second, deg.
    """
    roll = np.degrees(att.roll)
    base = float(np.median(roll[att.t <= att.t[0] + 1.0]))
    away = np.flatnonzero(np.abs(roll - base) > threshold_deg)
    return float(att.t[away[0]]) if away.size else None


@dataclass(frozen=True)
class ContactWindow:
    """One quasi-static contact window and the model's prediction for it.

    Attributes
    ----------
    index : int
        1-based window number.
    t_start, t_end : float
        Window on the wrench clock, s.
    f_meas, f_meas_std : float
        Mean and standard deviation of the measured normal force, N.
    roll_deg, roll_std_deg : float
        Mean and standard deviation of the measured roll, deg (signed).
    phi0_deg : float
        ``|roll_deg|``.
    f_pred : float or None
        Predicted ``f_e`` for ``phi0`` (None outside the model's domain), N.
    f_error, f_rel_error : float or None
        ``f_meas - f_pred`` (N) and its ratio to ``f_pred``.
    thrust_pred : list of float or None
        Predicted rotor thrusts, N (platform order).
    u_pred : list of float or None
        Predicted normalised commands.
    u_logged : list of float or None
        Mean logged commands over the window (None without motor data).
    note : str
        Why a value is missing, if one is.
    """

    index: int
    t_start: float
    t_end: float
    f_meas: float
    f_meas_std: float
    roll_deg: float
    roll_std_deg: float
    phi0_deg: float
    f_pred: float | None
    f_error: float | None
    f_rel_error: float | None
    thrust_pred: list[float] | None
    u_pred: list[float] | None
    u_logged: list[float] | None
    note: str = ""

    @property
    def duration(self) -> float:
        """Window length, s."""
        return self.t_end - self.t_start

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (None for missing values)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["duration_s"] = self.duration
        return json_ready(d)


@dataclass(frozen=True, eq=False)
class ValidationSeries:
    """The aligned time series behind a validation (for the figure), wrench clock.

    Attributes
    ----------
    t_wrench, f_normal
        Wrench time, s, and normal force, N.
    t_attitude, roll_deg
        Attitude time, s (shifted onto the wrench clock), and roll, deg.
    t_motors, u_motors
        Motor time, s, and normalised commands in platform rotor order; None without motors.
    """

    t_wrench: np.ndarray
    f_normal: np.ndarray
    t_attitude: np.ndarray
    roll_deg: np.ndarray
    t_motors: np.ndarray | None
    u_motors: np.ndarray | None


@dataclass(frozen=True)
class Validation:
    """Measured vs predicted contact force and rotor commands.

    Attributes
    ----------
    windows : tuple of ContactWindow
    beta_deg : float
        Surface orientation used, deg.
    model : str
        Per-rotor model (``consistent`` / ``paper``).
    platform : str
        Platform name and source.
    offset_s : float
        Seconds added to the attitude/motor times to put them on the wrench clock.
    offset_method : str
        How the offset was found.
    mapping, window_options
        Sensor mapping and window thresholds used.
    sources : dict
        Files and topics read.
    thrust_model : str
        How rotor thrust and normalised commands were related.
    health : dict
        ULog corruption flag and dropouts (empty without a ULog).
    series : ValidationSeries
        Aligned series (not in :meth:`to_dict`).
    files : dict
        Files written by :meth:`write` or :func:`validate_logs` (``figure``, ``json``, ``report``).
    """

    windows: tuple[ContactWindow, ...]
    beta_deg: float
    model: str
    platform: str
    offset_s: float
    offset_method: str
    mapping: SensorMapping
    window_options: WindowOptions
    sources: dict[str, str]
    thrust_model: str
    health: dict[str, Any]
    series: ValidationSeries = field(repr=False, compare=False)
    files: dict[str, str] = field(default_factory=dict, compare=False)

    @property
    def health_text(self) -> str:
        """The log's health in words (see :func:`.sources.describe_health`)."""
        return describe_health(self.health)

    def stats(self) -> dict[str, Any]:
        """Error statistics over the windows with a prediction."""
        err = np.array([w.f_error for w in self.windows if w.f_error is not None])
        rel = np.array([w.f_rel_error for w in self.windows if w.f_rel_error is not None])
        out: dict[str, Any] = {
            "n_windows": len(self.windows),
            "n_predicted": int(err.size),
            "f_error_mean_N": float(np.mean(err)) if err.size else None,
            "f_error_rms_N": float(np.sqrt(np.mean(err**2))) if err.size else None,
            "f_error_max_abs_N": float(np.max(np.abs(err))) if err.size else None,
            "f_rel_error_mean": float(np.mean(rel)) if rel.size else None,
            "f_rel_error_max_abs": float(np.max(np.abs(rel))) if rel.size else None,
        }
        du = [
            np.asarray(w.u_logged) - np.asarray(w.u_pred)
            for w in self.windows
            if w.u_logged is not None and w.u_pred is not None
        ]
        if du:
            a = np.concatenate(du)
            out["u_error_rms"] = float(np.sqrt(np.mean(a**2)))
            out["u_error_max_abs"] = float(np.max(np.abs(a)))
        else:
            out["u_error_rms"] = out["u_error_max_abs"] = None
        return json_ready(out)

    def plot(self, path: str | Path | None = None):
        """Draw the validation figure (see :func:`pushsafe.viz.validation.validation_figure`).

        Parameters
        ----------
        path
            Where to save the PNG; None returns the open matplotlib figure.

        Returns
        -------
        list of Path or Figure
            The files written, or the figure when ``path`` is None.
        """
        from ..viz.validation import validation_figure

        return validation_figure(self, path)

    def to_table(self) -> str:
        """Human-readable per-window table and error statistics."""
        from .report import validation_table

        return validation_table(self)

    def write(self, out: str | Path) -> Validation:
        """Write ``validation.png``, ``validation.json`` and ``report.md`` into the folder ``out``.

        All three are written together and atomically: on any error (read-only
        folder, full disk) none of the previous files changes.

        Returns
        -------
        Validation
            This validation with :attr:`files` set.

        Raises
        ------
        OutputError
            One line naming the path and the reason.
        """
        from .report import write_validation_report

        paths = write_validation_report(self, out)
        return replace(self, files={k: str(v) for k, v in paths.items()})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (no NaN)."""
        return json_ready(
            {
                "beta_deg": self.beta_deg,
                "model": self.model,
                "platform": self.platform,
                "offset_s": self.offset_s,
                "offset_method": self.offset_method,
                "sensor_mapping": self.mapping.to_dict(),
                "window_options": self.window_options.to_dict(),
                "sources": dict(self.sources),
                "thrust_model": self.thrust_model,
                "health": dict(self.health),
                "health_text": self.health_text if self.health else None,
                "stats": self.stats(),
                "windows": [w.to_dict() for w in self.windows],
                **({"files": dict(self.files)} if self.files else {}),
            }
        )


def _check_cover(name: str, t: np.ndarray, t0: float, t1: float, what: str) -> None:
    tol = 0.5
    if t[0] > t0 + tol or t[-1] < t1 - tol:
        raise InputFileError(
            f"{name}: {what} covers {t[0]:.3f} .. {t[-1]:.3f} s (on the wrench clock) but the "
            f"contact windows need {t0:.3f} .. {t1:.3f} s (truncated file or wrong offset?)"
        )
    inside = t[(t >= t0) & (t <= t1)]
    if inside.size < 2 or float(np.max(np.diff(inside))) > 1.0:
        raise InputFileError(
            f"{name}: {what} has a gap of more than 1 s within {t0:.3f} .. {t1:.3f} s"
        )


def find_offset(
    wrench: WrenchSeries,
    f_n: np.ndarray,
    attitude: Attitude,
    method: float | str = "auto",
    *,
    utc_offset: float | None = None,
    opts: WindowOptions | None = None,
    onset_roll_deg: float = 2.0,
) -> tuple[float, str]:
    """Seconds to add to the attitude clock to reach the wrench clock, and how.

    See the module docstring for the methods.

    Parameters
    ----------
    wrench, f_n
        The wrench record and its normal force, N.
    attitude
        The attitude, on its own clock.
    method
        Seconds (a number or its text), ``"auto"`` or ``"onset"``.
    utc_offset
        Seconds from the attitude clock to UTC (a ULog's GPS), for ``"auto"``.
    opts
        Window thresholds (for ``"onset"``).
    onset_roll_deg
        Roll departure that marks the roll onset, deg.

    Raises
    ------
    PushsafeError
        A malformed ``method`` (``param="offset"``); :class:`InputFileError`
        when no offset can be found.
    """
    if not isinstance(method, str):
        v = float(method)
        if not math.isfinite(v):
            raise PushsafeError(f"offset {method!r}: must be finite", param="offset")
        return v, "given"
    if method not in OFFSET_METHODS:
        try:
            v = float(method)
        except ValueError:
            raise PushsafeError(
                f"offset {method!r}: expected a number of seconds, 'auto' or 'onset'",
                param="offset",
            ) from None
        return find_offset(wrench, f_n, attitude, v)
    tw, ta = wrench.t, attitude.t
    if method == "onset":
        on_w = contact_onset(tw, f_n, opts)
        on_a = roll_onset(attitude, onset_roll_deg)
        if on_w is None:
            raise InputFileError(
                f"{wrench.source}: no contact onset (the force never exceeds the threshold)"
            )
        if on_a is None:
            raise InputFileError(
                f"{attitude.source}: no roll onset (roll never leaves its initial value by "
                f"{onset_roll_deg:g} deg); give the offset in seconds"
            )
        return on_w - on_a, f"onset (contact at {on_w:.3f} s, roll step at {on_a:.3f} s)"
    overlap = min(tw[-1], ta[-1]) - max(tw[0], ta[0])
    if overlap > 0:
        return 0.0, "auto: the time ranges overlap, taken as one clock (offset 0)"
    if utc_offset is not None and tw[0] > 1e9:
        return utc_offset, "auto: ULog GPS time (UTC) to the wrench's Unix time"
    raise InputFileError(
        f"offset: {wrench.source} ({tw[0]:.3f} .. {tw[-1]:.3f} s) and {attitude.source} "
        f"({ta[0]:.3f} .. {ta[-1]:.3f} s) are on different clocks and cannot be aligned "
        "automatically; give the offset in seconds (added to the attitude times) or 'onset'",
        param="offset",
    )


def parse_rpy(value: str | tuple[float, float, float] | list[float]) -> tuple[float, float, float]:
    """Sensor rotation ``"R,P,Y"`` (deg) as a tuple of three finite floats.

    Parameters
    ----------
    value
        Text ``"R,P,Y"`` or a sequence of three numbers, deg.

    Raises
    ------
    PushsafeError
        Not three finite numbers (``param="sensor_rpy"``).

    Examples
    --------
    >>> parse_rpy("0, 90,0")
    (0.0, 90.0, 0.0)
    """
    parts = value.split(",") if isinstance(value, str) else list(value)
    try:
        rpy = tuple(float(x) for x in parts)
    except (TypeError, ValueError):
        rpy = ()
    if len(rpy) != 3 or not all(math.isfinite(v) for v in rpy):
        raise PushsafeError(
            f"sensor_rpy {value!r}: expected three finite angles R,P,Y in deg",
            param="sensor_rpy",
        )
    return rpy  # type: ignore[return-value]


def parse_motor_order(
    value: str | tuple[int, ...] | list[int] | None, n_rotors: int
) -> tuple[int, ...] | None:
    """Log channel of each platform rotor, from ``"2,0,3,1"`` or a sequence; None stays None.

    Parameters
    ----------
    value
        Channels (0-based, as the flight controller numbers them), one per rotor.
    n_rotors
        Rotor count of the platform.

    Raises
    ------
    PushsafeError
        Not integers, negative, the wrong count, or a channel given twice
        (``param="motor_order"``).

    Examples
    --------
    >>> parse_motor_order("2,0,3,1", 4)
    (2, 0, 3, 1)
    """
    if value is None:
        return None
    text = value if isinstance(value, str) else ",".join(str(v) for v in value)
    try:
        order = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise PushsafeError(
            f"motor_order = {text}: expected I,J,... integers (log channels from 0)",
            param="motor_order",
        ) from None
    if len(order) != n_rotors:
        raise PushsafeError(
            f"motor_order = {text}: lists {len(order)} channels; "
            f"the platform has {n_rotors} rotors",
            param="motor_order",
        )
    if min(order) < 0:
        raise PushsafeError(
            f"motor_order = {text}: channels are numbered from 0", param="motor_order"
        )
    dup = sorted({c for c in order if order.count(c) > 1})
    if dup:
        raise PushsafeError(
            f"motor_order = {text}: channel {dup[0]} is given for more than one rotor",
            param="motor_order",
        )
    return order


def _check_motor_range(mot: Motors, order: tuple[int, ...], windows) -> None:
    """Refuse normalised commands outside [0, 1] inside the contact windows."""
    for a, b in windows:
        sel = (mot.t >= a) & (mot.t <= b)
        u = mot.u[sel][:, list(order)]
        bad = np.isfinite(u) & ((u < -1e-9) | (u > 1 + 1e-9))
        if np.any(bad):
            r, c = (int(x[0]) for x in np.nonzero(bad))
            raise InputFileError(
                f"{mot.source}: channel {order[c]} (rotor {c + 1}) reads {u[r, c]:g} at "
                f"{mot.t[sel][r]:.3f} s (wrench clock), outside [0, 1]: not a normalised command"
            )


def validate(
    wrench: WrenchSeries,
    attitude: Attitude,
    platform: Platform,
    beta_deg: float,
    *,
    motors: Motors | None = None,
    model: str = "consistent",
    mapping: SensorMapping | None = None,
    window_options: WindowOptions | None = None,
    offset: float | str = "auto",
    utc_offset: float | None = None,
    thrust_curve: float | None = None,
    motor_order: tuple[int, ...] | str | None = None,
    coverage_check=None,
    health: dict[str, Any] | None = None,
) -> Validation:
    """Compare the measured normal force (and rotor commands) with the model.

    Parameters
    ----------
    wrench, attitude
        Sensor record and vehicle attitude, each on its own clock.
    platform
        The vehicle.
    beta_deg
        Surface orientation, deg (its magnitude is used).
    motors
        Logged normalised motor commands (same clock as ``attitude``).
    model
        ``consistent`` or ``paper``.
    mapping, window_options
        Sensor-to-surface mapping and window thresholds.
    offset
        Seconds, ``"auto"`` or ``"onset"``; ``utc_offset`` (from a ULog's
        GPS) helps ``"auto"``.
    thrust_curve
        ``k`` in ``thrust/T_max = (1-k) u + k u^2`` (:class:`~pushsafe.platform.ThrustCurve`);
        None: proportional.
    motor_order
        Log channel of each platform rotor (see :func:`parse_motor_order`).
    coverage_check
        A :class:`~.sources.LogSource` (its ``check_coverage``) or a function
        ``f(source, t, t0, t1)`` that raises for a log that does not cover a
        window, on the log's own clock.
    health
        File health to report.

    Raises
    ------
    InputFileError
        No contact window, or an input that does not cover the windows.
    """
    mapping = mapping or SensorMapping()
    opts = window_options or WindowOptions()
    if not math.isfinite(beta_deg) or not 0 < abs(beta_deg) <= 90:
        raise DomainError(
            f"beta_deg = {beta_deg:g} deg is out of range; allowed 0 < |beta| <= 90 deg",
            param="beta_deg",
        )
    curve = ThrustCurve(0.0 if thrust_curve is None else thrust_curve)
    n = platform.n_rotors
    given_order = parse_motor_order(motor_order, n)
    order = tuple(range(n)) if given_order is None else given_order
    beta0 = math.radians(abs(beta_deg))
    f_n = mapping.normal(wrench.force)
    windows = contact_windows(wrench.t, f_n, opts)
    if not windows:
        with np.errstate(invalid="ignore"):
            lo, hi = float(np.nanmin(f_n)), float(np.nanmax(f_n))
        raise InputFileError(
            f"{wrench.source}: no quasi-static contact window (normal force {lo:.3g} .. "
            f"{hi:.3g} N; a window needs > {opts.min_force:g} N, |rate| < {opts.max_rate:g} N/s "
            f"for {opts.min_duration_s:g} s; if pushes read negative, set the normal axis to "
            f"-{mapping.normal_axis.lstrip('-')})"
        )
    off, how = find_offset(wrench, f_n, attitude, offset, utc_offset=utc_offset, opts=opts)
    att = attitude.shifted(off)
    t0, t1 = windows[0][0], windows[-1][1]
    if isinstance(coverage_check, LogSource):
        coverage_check.check_coverage(attitude.t, t0 - off, t1 - off)
    elif coverage_check is not None:
        coverage_check(attitude.source, attitude.t, t0 - off, t1 - off)
    _check_cover(attitude.source, att.t, t0, t1, "the attitude")
    mot = None
    if motors is not None:
        have = motors.u.shape[1]
        if given_order is None and have < n:
            raise InputFileError(
                f"{motors.source}: {have} motor channel(s), the platform has {n} rotors"
            )
        if max(order) >= have:
            raise PushsafeError(
                f"motor_order = {','.join(map(str, order))}: the log has channels 0..{have - 1}",
                param="motor_order",
            )
        mot = motors.shifted(off)
        _check_cover(motors.source, mot.t, t0, t1, "the motor commands")
        _check_motor_range(mot, order, windows)
    roll_t = np.degrees(np.unwrap(att.roll))

    out = []
    for i, (a, b) in enumerate(windows, start=1):
        sel = (wrench.t >= a) & (wrench.t <= b)
        fm = f_n[sel]
        rs = (att.t >= a) & (att.t <= b)
        roll_w = roll_t[rs] if np.count_nonzero(rs) >= 2 else np.interp([a, b], att.t, roll_t)
        r_mean = float(np.mean(roll_w))
        phi0 = abs(math.radians(r_mean))
        note = ""
        f_pred = thrust = u_pred = None
        if phi0 >= beta0:
            note = (
                f"phi0 = {math.degrees(phi0):.3g} deg is not below beta0 = {abs(beta_deg):g} deg: "
                "outside the model's domain"
            )
        else:
            fp, _ = contact_force(platform, beta0, phi0)
            f_pred = float(fp)
            try:
                eq = equilibrium(platform, beta0, phi0, model)
                thrust = [float(x) for x in np.asarray(eq.thrust)]
                u_pred = [float(x) for x in curve.command(np.asarray(thrust) / platform.t_max)]
            except DomainError as exc:  # pragma: no cover - guarded by phi0 < beta0
                note = str(exc)
        u_log = None
        if mot is not None:
            ms = (mot.t >= a) & (mot.t <= b)
            if np.count_nonzero(ms):
                u_log = [float(np.nanmean(mot.u[ms, c])) for c in order]
        f_meas = float(np.mean(fm))
        f_err = None if f_pred is None else f_meas - f_pred
        rel = None if f_pred is None or f_pred == 0 else f_err / f_pred
        out.append(
            ContactWindow(
                index=i,
                t_start=a,
                t_end=b,
                f_meas=f_meas,
                f_meas_std=float(np.std(fm)),
                roll_deg=r_mean,
                roll_std_deg=float(np.std(roll_w)),
                phi0_deg=math.degrees(phi0),
                f_pred=f_pred,
                f_error=f_err,
                f_rel_error=rel,
                thrust_pred=thrust,
                u_pred=u_pred,
                u_logged=u_log,
                note=note,
            )
        )
    sources = {"wrench": wrench.source, "attitude": attitude.source}
    if motors is not None:
        sources["motors"] = motors.source
    series = ValidationSeries(
        t_wrench=wrench.t,
        f_normal=f_n,
        t_attitude=att.t,
        roll_deg=roll_t,
        t_motors=None if mot is None else mot.t,
        u_motors=None if mot is None else mot.u[:, list(order)],
    )
    return Validation(
        windows=tuple(out),
        beta_deg=float(beta_deg),
        model=model,
        platform=f"{platform.name} ({platform.source})",
        offset_s=float(off),
        offset_method=how,
        mapping=mapping,
        window_options=opts,
        sources=sources,
        thrust_model=curve.describe("thrust / T_max"),
        health=dict(health or {}),
        series=series,
    )


def validate_logs(
    wrench: str | Path,
    source: str | Path | LogSource,
    platform: str | Path | Platform,
    beta_deg: float,
    *,
    source_kind: str | None = None,
    motors: str | Path | None = None,
    model: str = "consistent",
    offset: float | str = "auto",
    wrench_topic: str | None = None,
    attitude_topic: str | None = None,
    columns: tuple[str, ...] | dict[str, str] = (),
    names: tuple[str, ...] = (),
    normal_axis: str = "z",
    sensor_rpy: str | tuple[float, float, float] = (0.0, 0.0, 0.0),
    min_force: float = 0.5,
    max_rate: float = 0.25,
    min_duration_s: float = 1.0,
    smooth_s: float = 0.2,
    thrust_curve: float | None = None,
    motor_order: str | tuple[int, ...] | None = None,
    allow_damaged: bool = False,
    out: str | Path | None = None,
) -> Validation:
    """Read a push's files, validate the model against them, and write the report.

    Parameters
    ----------
    wrench
        Force/torque record: ROS 1 ``.bag``, ROS 2 bag folder, ``.mcap`` or ``.csv``.
    source
        The attitude: a PX4 ULog (its motor commands too), a bag or a CSV, or
        an opened :class:`~.sources.LogSource` (see :func:`.sources.open_source`).
    platform
        Preset name, TOML path or :class:`~pushsafe.platform.Platform`.
    beta_deg
        Surface orientation, deg.
    source_kind
        ``"ulog"`` or ``"file"``; None decides by the suffix (``.ulg``).
    motors
        Motor-commands CSV for a bag / CSV attitude.
    model, offset, thrust_curve
        As in :func:`validate`.
    wrench_topic, attitude_topic
        Bag topics (None: the only topic of the right type).
    columns
        CSV column overrides, ``KEY=NAME`` strings or a dict.
    names
        ULog topic/field overrides, ``KEY=NAME`` strings.
    normal_axis, sensor_rpy
        :class:`SensorMapping`; ``sensor_rpy`` may be the text ``"R,P,Y"``.
    min_force, max_rate, min_duration_s, smooth_s
        :class:`WindowOptions`.
    motor_order
        Log channel of each platform rotor, ``"2,0,3,1"`` or a sequence.
    allow_damaged
        Use a truncated or corrupt-flagged ULog, with a warning.
    out
        Folder for ``validation.png``, ``validation.json`` and ``report.md``. It is
        checked to be writable before any file is read, and written atomically.

    Raises
    ------
    PushsafeError
        A bad option (``param`` names it); :class:`InputFileError` for an
        unusable file; :class:`~pushsafe.errors.OutputError` when ``out``
        cannot be written.
    """
    from .report import check_out_dir
    from .wrench import parse_columns, read_wrench

    out_dir = None if out is None else check_out_dir(out)
    mapping = SensorMapping(parse_rpy(sensor_rpy), normal_axis)
    opts = WindowOptions(min_force, max_rate, min_duration_s, smooth_s)
    if thrust_curve is not None:
        ThrustCurve(thrust_curve)
    cols = parse_columns(columns)
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    parse_motor_order(motor_order, plat.n_rotors)
    if not isinstance(source, LogSource):
        source = open_source(
            source,
            kind=source_kind,
            motors=motors,
            attitude_topic=attitude_topic,
            columns=cols,
            names=names,
            allow_damaged=allow_damaged,
        )
    w = read_wrench(wrench, wrench_topic, cols)
    result = validate(
        w,
        source.attitude(),
        plat,
        beta_deg,
        motors=source.motors(plat.n_rotors),
        model=model,
        mapping=mapping,
        window_options=opts,
        offset=offset,
        utc_offset=source.utc_offset(),
        thrust_curve=thrust_curve,
        motor_order=motor_order,
        coverage_check=source,
        health=source.health(),
    )
    return result if out_dir is None else result.write(out_dir)
