"""Validate the statics model against a flown (or simulated) push.

Inputs: the sensor's wrench (bag or CSV), the vehicle attitude (a ULog, or a
bag/CSV), optionally the logged motor commands (ULog), the platform and the
surface orientation ``beta``. The sensor mapping and the window thresholds are
:mod:`.options`; the contact windows and the common clock are :mod:`.windows`.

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

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready, prepare_out_dir, write_files
from ..errors import DomainError
from ..platform import Platform, ThrustCurve, load_platform
from ..statics import contact_force, equilibrium
from .align import CoverageCheck, align_flight
from .options import SensorMapping, WindowOptions, parse_motor_order, parse_rpy
from .report import validation_markdown, validation_table
from .series import Attitude, Motors, WrenchSeries
from .sources import LogSource, describe_health, open_source
from .windows import TimedWindow
from .wrench import parse_columns, read_wrench

__all__ = [
    "ContactWindow",
    "Validation",
    "ValidationSeries",
    "validate",
    "validate_logs",
]


@dataclass(frozen=True)
class ContactWindow(TimedWindow):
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
        """Per-window table and error statistics (see :func:`.report.validation_table`)."""
        return validation_table(self)

    def write(self, out: str | Path) -> Validation:
        """Write ``validation.png``, ``validation.json`` and ``report.md`` into the folder ``out``.

        The folder is checked first; the three files are drawn in memory (the figure
        by :func:`pushsafe.viz.validation.validation_png`, the report by
        :func:`.report.validation_markdown`), then written together and atomically
        (:func:`pushsafe._util.write_files`): on any error (read-only folder, full
        disk) none of the previous files changes.

        Returns
        -------
        Validation
            This validation with :attr:`files` set.

        Raises
        ------
        OutputError
            One line naming the path and the reason.
        """
        from ..viz.validation import validation_png

        folder = prepare_out_dir(out)
        paths = {
            "figure": folder / "validation.png",
            "json": folder / "validation.json",
            "report": folder / "report.md",
        }
        listed = replace(self, files={k: str(p) for k, p in paths.items()})
        text = json.dumps(listed.to_dict(), indent=2, allow_nan=False) + "\n"
        write_files(
            {
                paths["figure"]: validation_png(self),
                paths["json"]: text.encode("utf-8"),
                paths["report"]: validation_markdown(self, paths["figure"].name).encode("utf-8"),
            }
        )
        return listed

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
    coverage_check: LogSource | CoverageCheck | None = None,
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
        GPS) helps ``"auto"`` (see :func:`.windows.find_offset`).
    thrust_curve
        ``k`` in ``thrust/T_max = (1-k) u + k u^2`` (:class:`~pushsafe.platform.ThrustCurve`);
        None: the platform's ``thrust.curve`` (proportional unless the file states one).
    motor_order
        Log channel of each platform rotor (see :func:`.options.parse_motor_order`).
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
    curve = platform.thrust_curve if thrust_curve is None else ThrustCurve(thrust_curve)
    flight = align_flight(
        wrench,
        attitude,
        platform.n_rotors,
        motors=motors,
        mapping=mapping,
        window_options=opts,
        offset=offset,
        utc_offset=utc_offset,
        motor_order=motor_order,
        coverage_check=coverage_check,
    )
    beta0 = math.radians(abs(beta_deg))
    out = []
    for i, (a, b) in enumerate(flight.windows, start=1):
        fm = flight.force_in(a, b)
        roll_w = flight.roll_in(a, b)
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
        u_w = flight.commands_in(a, b)
        if u_w is not None and u_w.shape[0]:
            u_log = [float(np.nanmean(u_w[:, j])) for j in range(u_w.shape[1])]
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
    mot = flight.motors
    series = ValidationSeries(
        t_wrench=wrench.t,
        f_normal=flight.f_normal,
        t_attitude=flight.attitude.t,
        roll_deg=flight.roll_deg,
        t_motors=None if mot is None else mot.t,
        u_motors=None if mot is None else mot.u[:, list(flight.motor_order)],
    )
    return Validation(
        windows=tuple(out),
        beta_deg=float(beta_deg),
        model=model,
        platform=f"{platform.name} ({platform.source})",
        offset_s=flight.offset_s,
        offset_method=flight.offset_method,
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
    out_dir = None if out is None else prepare_out_dir(out)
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
