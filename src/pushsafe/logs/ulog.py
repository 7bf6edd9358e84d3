"""PX4 ULog reader (pyulog) with the checks a damaged log needs.

pyulog loads a truncated log without raising, and often without setting its
``file_corruption`` flag: the data are just shorter. :class:`FlightLog`
therefore checks that every topic it is asked for exists, has samples and,
where a time window is asked for, covers it; each failure is one
:class:`~pushsafe.errors.InputFileError` naming the file and what is wrong
(for a missing topic, the topics that are there), with the corruption flag
and the dropouts appended when the log has any.

Time stamps become seconds (float) on the log's own clock: microseconds since
boot on hardware, often an epoch in SITL.
"""

from __future__ import annotations

import contextlib
import io
import warnings
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputFileError, PushsafeError, require
from .series import Attitude, LogWarning, Motors

__all__ = ["FlightLog", "ULogNames", "open_log"]


@dataclass(frozen=True)
class ULogNames:
    """Topic and field names read from a ULog (PX4 defaults; each can be overridden).

    Array fields are given by their prefix (``q`` reads ``q[0]`` .. ``q[3]``).
    """

    attitude: str = "vehicle_attitude"
    attitude_q: str = "q"
    motors: str = "actuator_motors"
    motors_field: str = "control"
    outputs: str = "actuator_outputs"
    outputs_field: str = "output"
    controls: str = "actuator_controls_0"
    controls_thrust: str = "control[3]"
    thrust_setpoint: str = "vehicle_thrust_setpoint"
    thrust_setpoint_field: str = "xyz[2]"
    rates_setpoint: str = "vehicle_rates_setpoint"
    hover: str = "hover_thrust_estimate"
    hover_field: str = "hover_thrust"
    hover_var: str = "hover_thrust_var"
    hover_valid: str = "valid"
    local_position: str = "vehicle_local_position"
    land_detected: str = "vehicle_land_detected"
    gps: str = "sensor_gps"

    @classmethod
    def with_overrides(cls, items: list[str] | tuple[str, ...] = ()) -> ULogNames:
        """Defaults with ``KEY=NAME`` overrides (``attitude=vehicle_attitude_groundtruth``).

        Raises
        ------
        PushsafeError
            For a malformed item or an unknown key (the message lists the keys).
        """
        allowed = [f.name for f in fields(cls)]
        kw: dict[str, str] = {}
        for item in items:
            key, sep, value = item.partition("=")
            key, value = key.strip(), value.strip()
            if not sep or not value:
                raise PushsafeError(f"names {item!r}: expected KEY=NAME", param="names")
            if key not in allowed:
                raise PushsafeError(
                    f"names {item!r}: unknown key {key!r}; keys: {', '.join(allowed)}",
                    param="names",
                )
            kw[key] = value
        return cls(**kw)

    def to_dict(self) -> dict[str, str]:
        """The names as a plain dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def overrides(self) -> dict[str, str]:
        """The names that differ from PX4's defaults, ``{key: name}``."""
        default = ULogNames()
        return {k: v for k, v in self.to_dict().items() if getattr(default, k) != v}


class FlightLog:
    """One PX4 ULog file, loaded and checked.

    Parameters
    ----------
    path
        The ``.ulg`` file.
    names
        Topic and field names (PX4 defaults).
    allow_damaged
        Use a log that is truncated (it ends inside a message) or that pyulog
        flags as corrupt, with a warning; by default such a log is refused.

    Raises
    ------
    InputFileError
        If the file is missing, empty, not a readable ULog, or damaged
        (without ``allow_damaged``).
    """

    def __init__(
        self, path: str | Path, names: ULogNames | None = None, *, allow_damaged: bool = False
    ) -> None:
        pyulog = require("pyulog", "logs")
        self.path = Path(path)
        self.names = names or ULogNames()
        if not self.path.is_file():
            raise InputFileError(f"{self.path}: no such file")
        if self.path.stat().st_size == 0:
            raise InputFileError(f"{self.path}: the file is empty")
        chatter = io.StringIO()
        try:
            # pyulog prints its complaints about a damaged file on stdout
            with contextlib.redirect_stdout(chatter):
                self.ulog = pyulog.ULog(str(self.path))
        except Exception as exc:  # pyulog raises many types on damaged input
            raise InputFileError(
                f"{self.path}: not a readable ULog file ({type(exc).__name__}: {exc})"
            ) from None
        self.reader_messages = [ln for ln in chatter.getvalue().splitlines() if ln.strip()]
        self._data = {}
        for d in self.ulog.data_list:
            self._data.setdefault(d.name, d)  # instance 0 comes first
        if not self._data:
            raise InputFileError(f"{self.path}: the ULog holds no logged data (damaged file?)")
        stamps = [
            np.asarray(d.data["timestamp"], dtype=np.float64)
            for d in self.ulog.data_list
            if len(d.data.get("timestamp", ()))
        ]
        #: Log start (the file header's time stamp) and last time stamp of any topic,
        #: s on the log clock (some topics carry unset, zero stamps: not used).
        self.t_start = float(self.ulog.start_timestamp) * 1e-6
        self.t_end = max([float(t.max()) * 1e-6 for t in stamps] + [self.t_start])
        self.cut_at = _end_inside_message(self.path)
        damaged = self.file_corruption or self.cut_at is not None
        if damaged and not allow_damaged:
            raise InputFileError(
                f"{self.path}: {self.health_note()}; allow_damaged=True reads what could be read"
            )
        if damaged or self.ulog.dropouts:
            warnings.warn(f"{self.path}: {self.health_note()}", LogWarning, stacklevel=2)
        for key, name in self.names.overrides().items():
            is_topic = not any(key.endswith(s) for s in ("_q", "_field", "_thrust", "_var"))
            if is_topic and key != "hover_valid" and name not in self._data:
                warnings.warn(
                    f"{self.path}: names {key}={name}: no such topic in the log; "
                    "what needs it falls back or fails",
                    LogWarning,
                    stacklevel=2,
                )

    # -- file health ------------------------------------------------------
    @property
    def topics(self) -> list[str]:
        """Names of the topics that have data."""
        return sorted(self._data)

    @property
    def parameters(self) -> dict[str, Any]:
        """Initial parameters (``CA_ROTOR_COUNT``, ``MPC_THR_HOVER``, ...)."""
        return dict(self.ulog.initial_parameters)

    @property
    def file_corruption(self) -> bool:
        """pyulog's corruption flag (a truncated file often does NOT set it)."""
        return bool(self.ulog.file_corruption)

    @property
    def dropouts(self) -> tuple[int, float]:
        """Number of logging dropouts and their total duration, s."""
        d = self.ulog.dropouts
        return len(d), float(sum(x.duration for x in d)) / 1000.0

    def health(self) -> dict[str, Any]:
        """``file_corruption``, ``truncated``, ``dropouts`` and ``dropout_total_s``."""
        n, total = self.dropouts
        return {
            "file_corruption": self.file_corruption,
            "truncated": self.cut_at is not None,
            "dropouts": n,
            "dropout_total_s": total,
        }

    def health_note(self) -> str:
        """A short text on truncation, corruption and dropouts ('' when the log is clean)."""
        parts = []
        if self.cut_at is not None:
            size = self.path.stat().st_size
            parts.append(
                f"its last message is cut off (at byte {self.cut_at} of {size}): "
                "truncated or damaged"
            )
        if self.file_corruption:
            parts.append("pyulog flags the file as corrupt")
        n, total = self.dropouts
        if n:
            parts.append(f"{n} logging dropouts ({total:.3g} s in all)")
        if self.reader_messages:
            parts.append(
                f"pyulog reported {len(self.reader_messages)} problem(s), first: "
                f"{self.reader_messages[0][:120]!r}"
            )
        return "; ".join(parts)

    def _fail(self, what: str) -> InputFileError:
        note = self.health_note()
        return InputFileError(f"{self.path}: {what}" + (f" ({note})" if note else ""))

    # -- raw access -------------------------------------------------------
    def has(self, topic: str) -> bool:
        """Whether ``topic`` has data in the log."""
        return topic in self._data

    def dataset(self, topic: str, names: list[str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Time (s) and the named fields of ``topic`` (instance 0).

        A name ending in ``[]`` (``"q[]"``) returns the whole array field,
        shape ``(N, k)``.

        Raises
        ------
        InputFileError
            Missing topic (lists those present), missing field (lists the
            fields), or a topic without samples.
        """
        if topic not in self._data:
            raise self._fail(
                f"topic {topic!r} is not in the log; topics present: {', '.join(self.topics)}"
            )
        data = self._data[topic].data
        t_us = np.asarray(data["timestamp"], dtype=np.float64)
        if t_us.size == 0:
            raise self._fail(f"topic {topic!r} has no samples")
        out = {}
        for name in names:
            if name.endswith("[]"):
                prefix = name[:-2]
                cols = []
                k = 0
                while f"{prefix}[{k}]" in data:
                    cols.append(np.asarray(data[f"{prefix}[{k}]"], dtype=float))
                    k += 1
                if not cols:
                    raise self._fail(
                        f"topic {topic!r} has no array field {prefix!r}; "
                        f"fields: {', '.join(_field_names(data))}"
                    )
                out[name] = np.column_stack(cols)
            else:
                if name not in data:
                    raise self._fail(
                        f"topic {topic!r} has no field {name!r}; "
                        f"fields: {', '.join(_field_names(data))}"
                    )
                out[name] = np.asarray(data[name], dtype=float)
        order = np.argsort(t_us, kind="stable")
        t = t_us[order] * 1e-6
        return t, {k: v[order] for k, v in out.items()}

    def span(self, t0: float, t1: float) -> str:
        """``t0 .. t1`` (log clock, s) as seconds from the log start, with the clock time.

        For example ``"0.000 .. 10.000 s from the log start (log clock 1710773350.434 ..
        1710773360.434 s)"``.
        """
        a, b = t0 - self.t_start, t1 - self.t_start
        return f"{a:.3f} .. {b:.3f} s from the log start (log clock {t0:.3f} .. {t1:.3f} s)"

    def check_coverage(self, topic: str, t: np.ndarray, t0: float, t1: float) -> None:
        """Raise unless ``t`` (s, log clock) spans ``[t0, t1]`` without a gap longer than 1 s.

        This is how a truncated log is caught: pyulog loads it silently. A window
        outside the whole log is said to be so (a wrong window or offset), not
        blamed on the file.
        """
        tol = 0.5
        if t.size == 0 or t[0] > t0 + tol or t[-1] < t1 - tol:
            have = self.span(float(t[0]), float(t[-1])) if t.size else "nothing"
            need = self.span(t0, t1)
            if t1 < self.t_start + tol or t0 > self.t_end - tol:
                hint = (
                    f"the window lies outside the log, which spans "
                    f"{self.t_end - self.t_start:.3f} s: wrong window or time offset?"
                )
            elif t.size and (t[0] > self.t_start + 1.0 or t[-1] < self.t_end - 1.0):
                hint = "the topic stops or starts inside the log: truncated or damaged file?"
            else:
                hint = (
                    "the window reaches past the start or end of the log: wrong window or offset?"
                )
            raise self._fail(f"topic {topic!r} covers {have} but {need} is needed ({hint})")
        inside = t[(t >= t0) & (t <= t1)]
        if inside.size > 1:
            gap = float(np.max(np.diff(inside)))
            if gap > 1.0:
                raise self._fail(
                    f"topic {topic!r} has a {gap:.2f} s gap within {self.span(t0, t1)}"
                )

    # -- what pushsafe needs ------------------------------------------------
    def attitude(self) -> Attitude:
        """``vehicle_attitude.q`` (FRD body to NED; see :mod:`.series` for the roll)."""
        n = self.names
        t, d = self.dataset(n.attitude, [f"{n.attitude_q}[]"])
        q = d[f"{n.attitude_q}[]"]
        if q.shape[1] != 4:
            raise self._fail(f"{n.attitude}.{n.attitude_q} has {q.shape[1]} elements, expected 4")
        ok = np.all(np.isfinite(q), axis=1) & (np.linalg.norm(q, axis=1) > 0.5)
        if not np.any(ok):
            raise self._fail(f"{n.attitude}.{n.attitude_q} holds no valid quaternion")
        return Attitude(t[ok], q[ok], f"{self.path}:{n.attitude}")

    def thrust_model_factor(self) -> tuple[float, str]:
        """PX4's thrust model ``THR_MDL_FAC`` of this log, and where it came from.

        ``rel_thrust = f u^2 + (1 - f) u`` with ``u`` the motor signal, 0..1 (PX4's
        parameter reference); pushsafe calls ``f`` the thrust curve ``k``. A log without
        the parameter gets PX4's default, 0 (linear), and says so.
        """
        p = self.parameters
        if "THR_MDL_FAC" in p:
            f = float(p["THR_MDL_FAC"])
            if not 0.0 <= f <= 1.0:
                raise self._fail(f"THR_MDL_FAC = {f:g} is outside PX4's range [0, 1]")
            return f, f"THR_MDL_FAC = {f:g} (from the log)"
        return 0.0, "THR_MDL_FAC not in the log: PX4's default 0 (linear)"

    def motor_channels(self, n_rotors: int) -> tuple[list[int], str]:
        """``actuator_outputs`` channel of motor 1..n and how it was found.

        PX4 >= 1.13 names each output's function: ``PWM_MAIN_FUNCn = 101`` is motor 1,
        102 motor 2, ... (also ``PWM_AUX_FUNCn``, ``UAVCAN_EC_FUNCn``). Without those
        parameters the first ``n_rotors`` channels are the motors, in order.
        """
        p = self.parameters
        found: dict[int, int] = {}
        for group in ("PWM_MAIN_FUNC", "PWM_AUX_FUNC", "UAVCAN_EC_FUNC"):
            for key, v in p.items():
                if key.startswith(group) and key[len(group) :].isdigit():
                    motor = int(v) - 100
                    if 1 <= motor <= n_rotors and motor not in found:
                        found[motor] = int(key[len(group) :]) - 1
            if found:
                break
        if found:
            if len(found) < n_rotors:
                missing = [m for m in range(1, n_rotors + 1) if m not in found]
                raise self._fail(
                    f"the output functions (PWM_MAIN_FUNCn = 101..) name no output for "
                    f"motor(s) {', '.join(map(str, missing))} of {n_rotors}"
                )
            return [found[m] for m in range(1, n_rotors + 1)], "by PX4's output functions"
        return list(range(n_rotors)), "the first channels, in order (no output functions logged)"

    def _pwm_limits(self, channel: int) -> tuple[float, float, str]:
        """The PWM range (us) of an ``actuator_outputs`` channel, from the log's parameters."""
        p = self.parameters
        n = channel + 1
        for lo_key, hi_key in (
            (f"PWM_MAIN_MIN{n}", f"PWM_MAIN_MAX{n}"),
            ("PWM_MAIN_MIN", "PWM_MAIN_MAX"),
        ):
            lo, hi = p.get(lo_key), p.get(hi_key)
            if lo is not None and hi is not None and 0 < float(lo) < float(hi):
                return float(lo), float(hi), f"{lo_key}/{hi_key.rsplit('_', 1)[-1]}"
        return 1000.0, 2000.0, "PX4's default 1000/2000 us (no PWM limits in the log)"

    def motors(self, n_rotors: int) -> Motors:
        """Motor commands ``u``, 0..1, of motors 1..n: the signal after PX4's thrust model.

        pushsafe's command is the ``u`` of ``T/T_max = (1 - k) u + k u^2``: the signal a
        motor gets. PX4 logs two things (its output functions, docs/logs.md):

        * ``actuator_motors.control`` (PX4 >= 1.14) is the *thrust* set-point of each
          motor, 0..1, before the thrust model. The output functions turn it into the
          signal by inverting ``rel_thrust = f u^2 + (1 - f) u`` with ``f = THR_MDL_FAC``
          (:meth:`thrust_model_factor`); so does this reader. With ``f = 0`` the two are
          the same number.
        * ``actuator_outputs.output`` is the signal sent, in PWM us: ``u = (pwm - MIN) /
          (MAX - MIN)`` with the log's own limits (``PWM_MAIN_MINn``/``MAXn``, else
          ``PWM_MAIN_MIN``/``MAX``, else PX4's 1000/2000 us), each motor's channel found
          by the output functions (:meth:`motor_channels`). A disarmed output (below MIN)
          reads 0.

        ``actuator_motors`` is used where it is logged (it does not depend on the ESC
        protocol or the PWM limits), ``actuator_outputs`` otherwise; the returned
        :attr:`~.series.Motors.source` says which and how.
        """
        nm = self.names
        if self.has(nm.motors):
            t, d = self.dataset(nm.motors, [f"{nm.motors_field}[]"])
            share = d[f"{nm.motors_field}[]"]
            if share.shape[1] < n_rotors:
                raise self._fail(
                    f"{nm.motors}.{nm.motors_field}: {share.shape[1]} channels, "
                    f"{n_rotors} rotors expected"
                )
            f, where = self.thrust_model_factor()
            u = _thrust_model_signal(share[:, :n_rotors], f)
            src = (
                f"{self.path}:{nm.motors}.{nm.motors_field} (PX4's thrust set-points) through "
                f"its thrust model, {where}"
            )
        elif self.has(nm.outputs):
            t, d = self.dataset(nm.outputs, [f"{nm.outputs_field}[]"])
            pwm = d[f"{nm.outputs_field}[]"]
            chans, how = self.motor_channels(n_rotors)
            if max(chans) >= pwm.shape[1]:
                raise self._fail(
                    f"{nm.outputs}.{nm.outputs_field}: {pwm.shape[1]} channels, but motor "
                    f"{chans.index(max(chans)) + 1} is on output {max(chans) + 1}"
                )
            cols, limits = [], []
            for c in chans:
                lo, hi, lim = self._pwm_limits(c)
                cols.append(np.clip((pwm[:, c] - lo) / (hi - lo), 0.0, None))
                limits.append(lim)
            u = np.column_stack(cols)
            same = limits[0] if len(set(limits)) == 1 else "per-channel limits"
            src = (
                f"{self.path}:{nm.outputs}.{nm.outputs_field} (PWM signal; channels {how}; "
                f"limits {same})"
            )
        else:
            raise self._fail(
                f"neither {nm.motors!r} nor {nm.outputs!r} is in the log; "
                f"topics present: {', '.join(self.topics)}"
            )
        return Motors(t, u, src)

    def thrust_setpoint(self) -> tuple[np.ndarray, np.ndarray, str]:
        """Collective thrust set-point magnitude, normalised 0..1.

        Tries ``vehicle_thrust_setpoint.xyz[2]`` (negated: FRD z points
        down), then ``vehicle_rates_setpoint.thrust_body[2]`` or ``.thrust``
        (older firmware), then ``actuator_controls_0.control[3]``.

        Returns
        -------
        t, u, source
            Time, s; thrust, 0..1; where it came from.
        """
        nm = self.names
        if self.has(nm.thrust_setpoint):
            t, d = self.dataset(nm.thrust_setpoint, [nm.thrust_setpoint_field])
            return (
                t,
                -d[nm.thrust_setpoint_field],
                f"{nm.thrust_setpoint}.{nm.thrust_setpoint_field}",
            )
        if self.has(nm.rates_setpoint):
            data = self._data[nm.rates_setpoint].data
            for field, sign in (("thrust_body[2]", -1.0), ("thrust", 1.0)):
                if field in data:
                    t, d = self.dataset(nm.rates_setpoint, [field])
                    return t, sign * d[field], f"{nm.rates_setpoint}.{field}"
        if self.has(nm.controls):
            t, d = self.dataset(nm.controls, [nm.controls_thrust])
            return t, d[nm.controls_thrust], f"{nm.controls}.{nm.controls_thrust}"
        raise self._fail(
            f"no thrust set-point ({nm.thrust_setpoint}, {nm.rates_setpoint} or {nm.controls}) "
            f"in the log; topics present: {', '.join(self.topics)}"
        )

    def hover_estimate(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``hover_thrust_estimate``: time (s), hover thrust (0..1), its variance, valid flag."""
        nm = self.names
        t, d = self.dataset(nm.hover, [nm.hover_field, nm.hover_var, nm.hover_valid])
        return t, d[nm.hover_field], d[nm.hover_var], d[nm.hover_valid] != 0

    def velocity(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``vehicle_local_position`` velocity: time (s) and ``(N, 3)`` vx, vy, vz, m/s; or None."""
        nm = self.names
        if not self.has(nm.local_position):
            return None
        t, d = self.dataset(nm.local_position, ["vx", "vy", "vz"])
        return t, np.column_stack([d["vx"], d["vy"], d["vz"]])

    def vertical_acceleration(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``vehicle_local_position.az``: time (s) and m/s^2 (NED); or None."""
        nm = self.names
        if not self.has(nm.local_position) or "az" not in self._data[nm.local_position].data:
            return None
        t, d = self.dataset(nm.local_position, ["az"])
        return t, d["az"]

    def landed(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``vehicle_land_detected.landed``: time (s) and a bool array; or None."""
        nm = self.names
        if not self.has(nm.land_detected):
            return None
        data = self._data[nm.land_detected].data
        if "landed" not in data:
            return None
        t, d = self.dataset(nm.land_detected, ["landed"])
        return t, d["landed"] != 0

    def utc_offset(self) -> float | None:
        """Seconds to add to the log's time stamps to get UTC (Unix epoch), from GPS; or None."""
        for topic in (self.names.gps, "vehicle_gps_position"):
            if topic in self._data and "time_utc_usec" in self._data[topic].data:
                d = self._data[topic].data
                utc = np.asarray(d["time_utc_usec"], dtype=np.float64)
                ts = np.asarray(d["timestamp"], dtype=np.float64)
                ok = utc > 1e15  # after 2001: a real fix
                if np.any(ok):
                    return float(np.median(utc[ok] - ts[ok])) * 1e-6
        return None


def open_log(
    log: FlightLog | str | Path,
    names: list[str] | tuple[str, ...] = (),
    *,
    allow_damaged: bool = False,
) -> FlightLog:
    """The loaded log: ``log`` itself, or the ``.ulg`` file at that path.

    Parameters
    ----------
    log
        A :class:`FlightLog` (returned as is) or the path of a ``.ulg`` file.
    names
        ``KEY=NAME`` topic/field overrides for a path (see :meth:`ULogNames.with_overrides`).
    allow_damaged
        Use a truncated or corrupt-flagged log (for a path).
    """
    if isinstance(log, FlightLog):
        return log
    return FlightLog(log, ULogNames.with_overrides(names), allow_damaged=allow_damaged)


def _end_inside_message(path: Path) -> int | None:
    """Start of the last, incomplete message if the file ends inside one; else None.

    Every ULog message after the 16-byte file header is framed as
    ``uint16 size, uint8 type, payload[size]``; walking the frames of an
    intact file ends exactly at its end (appended sections included). A cut
    that happens to fall on a frame boundary is not detected here; the
    coverage checks still catch missing data.
    """
    b = path.read_bytes()
    pos, n = 16, len(b)
    last = pos
    while pos + 3 <= n:
        last = pos
        pos += 3 + (b[pos] | (b[pos + 1] << 8))
    return None if pos == n else last


def _thrust_model_signal(share: np.ndarray, f: float) -> np.ndarray:
    """The signal ``u >= 0`` with ``f u^2 + (1 - f) u = share`` (PX4's thrust model inverted).

    Written as ``2 s / ((1 - f) + sqrt((1 - f)^2 + 4 f s))``: exact at ``f = 0``. A
    negative set-point (a reversible motor) keeps its sign; NaN (unused) stays NaN; a zero
    set-point is a zero signal, also at ``f = 1`` (where the formula reads 0 / 0).

    >>> float(_thrust_model_signal(np.array(0.375), 0.5))
    0.5
    >>> _thrust_model_signal(np.array([0.0, 0.25, np.nan]), 1.0).tolist()
    [0.0, 0.5, nan]
    """
    s = np.asarray(share, dtype=float)
    a = np.abs(s)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = 2.0 * a / ((1.0 - f) + np.sqrt((1.0 - f) ** 2 + 4.0 * f * a))
    return np.sign(s) * np.where(a == 0.0, 0.0, u)


def _field_names(data: dict) -> list[str]:
    seen = []
    for k in data:
        if k == "timestamp":
            continue
        base = k.split("[")[0]
        if base not in seen:
            seen.append(base)
    return seen
