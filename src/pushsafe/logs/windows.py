"""The measured windows of one flight: quasi-static contact and hover, with rotor commands.

:func:`find_flight_windows` puts a flight on the wrench clock
(:func:`.align.align_flight`, the validator's steps and checks) and returns, per
quasi-static contact window (:mod:`.contact`), the measured normal force and
roll and the median command of each rotor; per hover window, the mean roll and
the median command of each rotor. No model enters: these are the measurements a
fit of rotor commands starts from.

Hover windows
-------------
A hover window is a run, on the motor commands' time stamps, of at least
``min_duration_s`` seconds where the wrench record reads no contact (the
smoothed normal force below ``min_force``), the vehicle is level
(``|roll| < max_roll_deg``), every rotor's command is finite, their mean is
above ``min_command`` and steady (``std / mean <= max_spread`` over the run,
:func:`steady_runs`) (:class:`~.options.HoverWindowOptions`). Without a
velocity these sources cannot tell a steady climb from a hover: for the hover
ratio of a PX4 flight, ``identify hover`` (which checks the velocity) is the
measurement.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._util import json_ready, true_runs
from ..errors import InputFileError
from ..platform import Platform
from .align import AlignedFlight, align_flight, check_motor_range
from .contact import out_of_contact
from .options import HoverWindowOptions, SensorMapping, WindowOptions
from .series import Motors, WrenchSeries
from .sources import LogSource

__all__ = [
    "FlightWindows",
    "HoverWindow",
    "QuasiStaticWindow",
    "TimedWindow",
    "find_flight_windows",
    "steady_runs",
]


def steady_runs(
    mask: np.ndarray, t: np.ndarray, min_duration: float, u: np.ndarray, max_spread: float
) -> np.ndarray:
    """Keep the runs of ``mask`` lasting ``min_duration`` s or more whose ``u`` is steady.

    A run is steady when ``std(u) / mean(u) <= max_spread``: a vehicle on the
    ground with a flickering land detector, or one taking off, has a widely
    varying thrust; a hovering one does not.

    Parameters
    ----------
    mask
        Candidate samples, shape ``(N,)``.
    t
        Their times, s.
    min_duration
        Shortest run kept, s (first to last sample).
    u
        The thrust (a set-point or a mean command), shape ``(N,)``.
    max_spread
        Largest relative spread within a run.

    Examples
    --------
    The first run is long and steady enough, the second too short:

    >>> mask = np.array([1, 1, 1, 0, 1, 1], bool)
    >>> u = np.array([0.5, 0.5, 0.5, 0.0, 0.4, 0.9])
    >>> steady_runs(mask, np.arange(6.0), 1.5, u, 0.1).tolist()
    [True, True, True, False, False, False]
    """
    out = np.zeros_like(mask)
    for k, stop in zip(*true_runs(mask), strict=True):
        seg = u[k:stop]
        if t[stop - 1] - t[k] >= min_duration and np.std(seg) <= max_spread * np.mean(seg):
            out[k:stop] = True
    return out


class TimedWindow:
    """What every window of a log has: ``t_start`` and ``t_end`` (s), its length and its
    JSON form (every field, plus ``duration_s``). Mixed into the window dataclasses."""

    t_start: float
    t_end: float

    @property
    def duration(self) -> float:
        """Window length, s."""
        return self.t_end - self.t_start

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (None for missing values)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["duration_s"] = self.duration
        return json_ready(d)


@dataclass(frozen=True)
class QuasiStaticWindow(TimedWindow):
    """One quasi-static contact window of a flight, measured (no model in it).

    Attributes
    ----------
    index : int
        1-based window number.
    t_start, t_end : float
        Window on the wrench clock, s.
    f_meas, f_meas_std : float
        Mean and standard deviation of the measured normal force, N.
    roll_deg, roll_std_deg : float
        Mean and standard deviation of the measured roll, deg (signed, the log's sign).
    u_median : tuple of float
        Median normalised command of each rotor over the window, platform rotor order.
    n_motor_samples : int
        Command samples in the window.
    """

    index: int
    t_start: float
    t_end: float
    f_meas: float
    f_meas_std: float
    roll_deg: float
    roll_std_deg: float
    u_median: tuple[float, ...]
    n_motor_samples: int


@dataclass(frozen=True)
class HoverWindow(TimedWindow):
    """One hover window of a flight (no contact, level, steady commands).

    Attributes
    ----------
    index : int
        1-based window number.
    t_start, t_end : float
        Window on the wrench clock, s (first and last command sample).
    roll_deg : float
        Mean roll, deg.
    u_median : tuple of float
        Median normalised command of each rotor, platform rotor order.
    n_motor_samples : int
        Command samples in the window.
    """

    index: int
    t_start: float
    t_end: float
    roll_deg: float
    u_median: tuple[float, ...]
    n_motor_samples: int


@dataclass(frozen=True)
class FlightWindows:
    """The quasi-static contact windows and the hover windows of one flight.

    Attributes
    ----------
    quasi_static : tuple of QuasiStaticWindow
    hover : tuple of HoverWindow
    offset_s : float
        Seconds added to the attitude / motor times to reach the wrench clock.
    offset_method : str
        How the offset was found.
    motor_order : tuple of int
        Log channel of each platform rotor.
    sources : dict
        ``wrench``, ``attitude`` and ``motors``: what was read.
    window_options, hover_options
        The thresholds used.
    """

    quasi_static: tuple[QuasiStaticWindow, ...]
    hover: tuple[HoverWindow, ...]
    offset_s: float
    offset_method: str
    motor_order: tuple[int, ...]
    sources: dict[str, str]
    window_options: WindowOptions
    hover_options: HoverWindowOptions

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready(
            {
                "offset_s": self.offset_s,
                "offset_method": self.offset_method,
                "motor_order": list(self.motor_order),
                "sources": dict(self.sources),
                "window_options": self.window_options.to_dict(),
                "hover_options": self.hover_options.to_dict(),
                "quasi_static": [w.to_dict() for w in self.quasi_static],
                "hover": [w.to_dict() for w in self.hover],
            }
        )


def _hover_windows(
    flight: AlignedFlight, mot: Motors, opts: WindowOptions, hover: HoverWindowOptions
) -> tuple[HoverWindow, ...]:
    """The hover windows of a flight, on its commands' (shifted) time stamps ``mot.t``."""
    att = flight.attitude
    u = mot.u[:, list(flight.motor_order)]
    t = mot.t
    roll = np.interp(t, att.t, flight.roll_deg)
    with np.errstate(invalid="ignore"):
        u_mean = np.mean(u, axis=1)
        m = (
            out_of_contact(t, flight.wrench.t, flight.f_normal, opts)
            & (t >= att.t[0])
            & (t <= att.t[-1])
            & (np.abs(roll) < hover.max_roll_deg)
            & np.all(np.isfinite(u), axis=1)
            & (u_mean > hover.min_command)
        )
    m = steady_runs(m, t, hover.min_duration_s, u_mean, hover.max_spread)
    runs = list(zip(*true_runs(m), strict=True))
    check_motor_range(mot, flight.motor_order, [(t[k], t[s - 1]) for k, s in runs])
    return tuple(
        HoverWindow(
            index=i,
            t_start=float(t[k]),
            t_end=float(t[stop - 1]),
            roll_deg=float(np.mean(roll[k:stop])),
            u_median=tuple(float(x) for x in np.median(u[k:stop], axis=0)),
            n_motor_samples=int(stop - k),
        )
        for i, (k, stop) in enumerate(runs, start=1)
    )


def find_flight_windows(
    wrench: WrenchSeries,
    source: LogSource,
    platform: Platform,
    *,
    mapping: SensorMapping | None = None,
    window_options: WindowOptions | None = None,
    hover_options: HoverWindowOptions | None = None,
    offset: float | str = "auto",
    motor_order: tuple[int, ...] | str | None = None,
) -> FlightWindows:
    """The quasi-static contact windows and the hover windows of one flight, measured.

    Puts the flight on the wrench clock (:func:`.align.align_flight`, the same steps and
    checks as the validator), then, per contact window: the measured normal force
    and roll (mean and standard deviation, as ``pushsafe validate`` reports them)
    and the median command of each rotor; per hover window (see the module
    docstring): the mean roll and the median command of each rotor. No model
    enters: these are the measurements a fit of rotor commands starts from.

    Parameters
    ----------
    wrench
        The force/torque record (:func:`~.wrench.read_wrench`).
    source
        The flight's attitude and rotor commands (:func:`~.sources.open_source`,
        or any :class:`~.sources.LogSource`); it must log the commands.
    platform
        The vehicle (its rotor count numbers the commands).
    mapping, window_options
        Sensor-to-surface mapping and contact-window thresholds.
    hover_options
        Hover-window thresholds.
    offset
        Seconds, ``"auto"`` or ``"onset"`` (see :func:`.align.find_offset`; the source's
        UTC offset helps ``"auto"``).
    motor_order
        Log channel of each platform rotor (see :func:`~.options.parse_motor_order`).

    Returns
    -------
    FlightWindows
        ``quasi_static`` and ``hover`` windows (either may be empty, not both),
        the offset used and what was read; times on the wrench clock, commands
        in platform rotor order.

    Examples
    --------
    >>> from pushsafe.logs.sources import open_source
    >>> from pushsafe.logs.wrench import read_wrench
    >>> fw = find_flight_windows(
    ...     read_wrench("ft.csv"), open_source("att.csv", motors="motors.csv"), platform
    ... )  # doctest: +SKIP
    >>> [(w.t_start, w.t_end, w.f_meas, w.roll_deg, w.u_median) for w in fw.quasi_static]
    ... # doctest: +SKIP

    Raises
    ------
    InputFileError
        The source logs no rotor commands, the record has neither kind of window,
        or an input does not cover the contact windows or reads outside [0, 1].
    PushsafeError
        A bad option (``param`` names it).
    """
    opts = window_options or WindowOptions()
    hover = hover_options or HoverWindowOptions()
    motors = source.motors(platform.n_rotors)
    if motors is None:
        raise InputFileError(
            f"{source.name}: no rotor commands in the log; the windows' commands need them "
            "(a ULog's actuator_motors, or a motors CSV beside a bag or CSV attitude)"
        )
    flight = align_flight(
        wrench,
        source.attitude(),
        platform.n_rotors,
        motors=motors,
        mapping=mapping,
        window_options=opts,
        offset=offset,
        utc_offset=source.utc_offset(),
        motor_order=motor_order,
        coverage_check=source,
        require_contact=False,
    )
    mot = flight.motors
    assert mot is not None  # given above
    quasi = []
    for i, (a, b) in enumerate(flight.windows, start=1):
        fm = flight.force_in(a, b)
        roll = flight.roll_in(a, b)
        u = mot.u[(mot.t >= a) & (mot.t <= b)][:, list(flight.motor_order)]
        if not u.shape[0]:
            raise InputFileError(
                f"{motors.source}: no command sample in contact window {i} "
                f"({a:.3f} .. {b:.3f} s on the wrench clock)"
            )
        quasi.append(
            QuasiStaticWindow(
                index=i,
                t_start=a,
                t_end=b,
                f_meas=float(np.mean(fm)),
                f_meas_std=float(np.std(fm)),
                roll_deg=float(np.mean(roll)),
                roll_std_deg=float(np.std(roll)),
                u_median=tuple(float(x) for x in np.nanmedian(u, axis=0)),
                n_motor_samples=int(u.shape[0]),
            )
        )
    hovers = _hover_windows(flight, mot, opts, hover)
    if not quasi and not hovers:
        raise InputFileError(
            f"{wrench.source}: neither a quasi-static contact window nor a hover window "
            f"(contact needs > {opts.min_force:g} N, |rate| < {opts.max_rate:g} N/s for "
            f"{opts.min_duration_s:g} s; hover needs no contact, |roll| < "
            f"{hover.max_roll_deg:g} deg and steady commands for {hover.min_duration_s:g} s)"
        )
    return FlightWindows(
        quasi_static=tuple(quasi),
        hover=hovers,
        offset_s=flight.offset_s,
        offset_method=flight.offset_method,
        motor_order=flight.motor_order,
        sources={"wrench": wrench.source, "attitude": source.name, "motors": motors.source},
        window_options=opts,
        hover_options=hover,
    )
