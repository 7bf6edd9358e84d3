"""The options of the log commands as checked values, and their text forms.

Each option value is a frozen dataclass that checks itself (:class:`SensorMapping`,
:class:`WindowOptions`, :class:`HoverWindowOptions`); each text form a command line
gives (``"R,P,Y"``, ``"2,0,3,1"``, ``"T0:T1"``) has one parser here. Errors are one
:class:`~pushsafe.errors.PushsafeError` line whose ``param`` names the option.

Sensor frame to surface frame
-----------------------------
The force is turned into the surface frame with a fixed rotation
``f_surface = R f_sensor``, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (degrees,
``SensorMapping.rpy_deg``, default identity), and the normal force is its
component along ``normal_axis`` (default ``"z"``: the sensor's z axis is the
surface normal and a push reads positive; ``"-z"`` for a sensor that reads a
push as negative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import PushsafeError

__all__ = [
    "AXES",
    "HoverWindowOptions",
    "SensorMapping",
    "WindowOptions",
    "parse_motor_order",
    "parse_rpy",
    "parse_window",
    "sensor_rotation",
]

AXES = ("x", "y", "z", "-x", "-y", "-z")


def sensor_rotation(rpy_deg: tuple[float, float, float]) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)``, shape ``(3, 3)``, from ``(roll, pitch, yaw)`` in deg.

    Examples
    --------
    >>> bool(np.allclose(sensor_rotation((0.0, 0.0, 90.0)) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]))
    True
    """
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
        f = np.asarray(force, float) @ sensor_rotation(self.rpy_deg).T
        sign = -1.0 if self.normal_axis.startswith("-") else 1.0
        return sign * f[:, "xyz".index(self.normal_axis[-1])]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"rpy_deg": list(self.rpy_deg), "normal_axis": self.normal_axis}


def _positive(obj: Any, units: dict[str, str]) -> None:
    for name, unit in units.items():
        v = getattr(obj, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            u = f" {unit}" if unit else ""
            raise PushsafeError(f"{name} = {v!r}{u}: must be > 0{u}", param=name)


@dataclass(frozen=True)
class WindowOptions:
    """Thresholds that define a quasi-static contact window (see :mod:`.windows`).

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
        _positive(
            self, {"min_force": "N", "max_rate": "N/s", "min_duration_s": "s", "smooth_s": "s"}
        )

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict."""
        return {
            "min_force_N": self.min_force,
            "max_rate_N_per_s": self.max_rate,
            "min_duration_s": self.min_duration_s,
            "smooth_s": self.smooth_s,
        }


@dataclass(frozen=True)
class HoverWindowOptions:
    """What makes a stretch of a flight's record a hover window (see :mod:`.windows`).

    Attributes
    ----------
    max_roll_deg : float
        ``|roll|`` below this, deg: level flight.
    min_command : float
        Mean normalised command above this: the motors are spinning, not idle.
    min_duration_s : float
        Shortest window, s.
    max_spread : float
        Largest ``std / mean`` of the mean command within a window: steady thrust.
    """

    max_roll_deg: float = 5.0
    min_command: float = 0.05
    min_duration_s: float = 1.0
    max_spread: float = 0.1

    def __post_init__(self) -> None:
        _positive(
            self,
            {"max_roll_deg": "deg", "min_command": "", "min_duration_s": "s", "max_spread": ""},
        )
        if self.min_command >= 1:
            raise PushsafeError(
                f"min_command = {self.min_command!r}: must be below 1 (full command)",
                param="min_command",
            )

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict."""
        return {
            "max_roll_deg": self.max_roll_deg,
            "min_command": self.min_command,
            "min_duration_s": self.min_duration_s,
            "max_spread": self.max_spread,
        }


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


def parse_window(value: str | tuple[float, float] | None) -> tuple[float, float] | None:
    """A time window ``"T0:T1"`` (s) or a pair as ``(t0, t1)`` with ``t0 < t1``; None stays None.

    Raises
    ------
    PushsafeError
        Malformed, not finite, or ``t0 >= t1`` (``param="window"``).

    Examples
    --------
    >>> parse_window("10:25.5")
    (10.0, 25.5)
    """
    if value is None:
        return None
    if isinstance(value, str):
        a, sep, b = value.partition(":")
        parts = (a, b) if sep else (a,)
    else:
        parts = tuple(value)
    try:
        t = tuple(float(x) for x in parts)
    except (TypeError, ValueError):
        t = ()
    if len(t) != 2 or not all(math.isfinite(x) for x in t) or not t[0] < t[1]:
        raise PushsafeError(
            f"window {value!r}: expected T0:T1 in seconds with T0 < T1", param="window"
        )
    return t  # type: ignore[return-value]
