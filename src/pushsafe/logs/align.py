"""One flight on one clock: the time offset, the coverage checks, the aligned series.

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

:func:`align_flight` does it for one flight and finds its contact windows
(:mod:`.contact`); the attitude and the motor commands must cover them. The
validator (:mod:`.validate`) and the window finder (:mod:`.windows`) start from it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputFileError, PushsafeError
from .contact import contact_onset, contact_windows
from .options import SensorMapping, WindowOptions, parse_motor_order
from .series import Attitude, Motors, WrenchSeries
from .sources import LogSource

__all__ = [
    "OFFSET_METHODS",
    "AlignedFlight",
    "CoverageCheck",
    "align_flight",
    "check_cover",
    "check_motor_range",
    "find_offset",
    "parse_offset",
    "roll_onset",
]

OFFSET_METHODS = ("auto", "onset")


def parse_offset(method: float | str) -> float | str:
    """An offset as given: seconds (a number or its text), ``"auto"`` or ``"onset"``.

    Raises
    ------
    PushsafeError
        Anything else, or a number that is not finite (``param="offset"``).

    >>> parse_offset("-5"), parse_offset(" Onset ")
    (-5.0, 'onset')
    """
    if isinstance(method, str) and method.strip().lower() in OFFSET_METHODS:
        return method.strip().lower()
    try:
        v = float(method)
    except (TypeError, ValueError):
        v = math.nan
        if isinstance(method, str):
            raise PushsafeError(
                f"offset {method!r}: expected a number of seconds, 'auto' or 'onset'",
                param="offset",
            ) from None
    if not math.isfinite(v):
        raise PushsafeError(f"offset {method!r}: must be finite", param="offset")
    return v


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


def check_cover(name: str, t: np.ndarray, t0: float, t1: float, what: str) -> None:
    """Refuse a series ``t`` that does not cover ``[t0, t1]`` (0.5 s slack) or has a gap > 1 s.

    Parameters
    ----------
    name
        The file (and topic), for the message.
    t
        Time stamps on the wrench clock, s.
    t0, t1
        The span the contact windows need, s.
    what
        The series in words (``"the attitude"``).

    Raises
    ------
    InputFileError
        One line with the times covered and the times needed.
    """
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


def check_motor_range(
    mot: Motors, order: tuple[int, ...], windows: list[tuple[float, float]]
) -> None:
    """Refuse normalised commands outside [0, 1] inside the windows.

    Parameters
    ----------
    mot
        The commands, on the windows' clock.
    order
        Log channel of each platform rotor.
    windows
        ``(t_start, t_end)`` pairs, s.

    Raises
    ------
    InputFileError
        Naming the channel, the rotor, the value and the time.
    """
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
    method = parse_offset(method)
    if not isinstance(method, str):
        return method, "given"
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


#: ``f(source, t, t0, t1)``: raises for a log that does not cover ``[t0, t1]`` (its own clock).
CoverageCheck = Callable[[str, np.ndarray, float, float], None]


@dataclass(frozen=True, eq=False)
class AlignedFlight:
    """One flight on the wrench clock, with its quasi-static contact windows.

    Attributes
    ----------
    wrench : WrenchSeries
        The sensor record (its own clock is the common one).
    f_normal : ndarray, shape ``(N,)``
        Normal force at ``wrench.t``, N.
    attitude : Attitude
        The attitude, shifted onto the wrench clock.
    roll_deg : ndarray
        Roll at ``attitude.t``, deg, unwrapped.
    motors : Motors or None
        Logged commands shifted onto the wrench clock (channels as logged), or None.
    motor_order : tuple of int
        Log channel of each platform rotor.
    windows : tuple of (float, float)
        Contact windows ``(t_start, t_end)``, s.
    offset_s : float
        Seconds added to the attitude / motor times.
    offset_method : str
        How the offset was found.
    """

    wrench: WrenchSeries
    f_normal: np.ndarray
    attitude: Attitude
    roll_deg: np.ndarray
    motors: Motors | None
    motor_order: tuple[int, ...]
    windows: tuple[tuple[float, float], ...]
    offset_s: float
    offset_method: str

    def force_in(self, a: float, b: float) -> np.ndarray:
        """The raw normal-force samples in ``[a, b]``, N."""
        return self.f_normal[(self.wrench.t >= a) & (self.wrench.t <= b)]

    def roll_in(self, a: float, b: float) -> np.ndarray:
        """The roll samples in ``[a, b]``, deg; the roll at ``a`` and ``b`` where fewer than two."""
        t = self.attitude.t
        rs = (t >= a) & (t <= b)
        if np.count_nonzero(rs) >= 2:
            return self.roll_deg[rs]
        return np.interp([a, b], t, self.roll_deg)

    def commands_in(self, a: float, b: float) -> np.ndarray | None:
        """Commands in ``[a, b]``, shape ``(k, n_rotors)``, platform rotor order; None without."""
        if self.motors is None:
            return None
        ms = (self.motors.t >= a) & (self.motors.t <= b)
        return self.motors.u[ms][:, list(self.motor_order)]


def align_flight(
    wrench: WrenchSeries,
    attitude: Attitude,
    n_rotors: int,
    *,
    motors: Motors | None = None,
    mapping: SensorMapping | None = None,
    window_options: WindowOptions | None = None,
    offset: float | str = "auto",
    utc_offset: float | None = None,
    motor_order: tuple[int, ...] | str | None = None,
    coverage_check: LogSource | CoverageCheck | None = None,
    require_contact: bool = True,
) -> AlignedFlight:
    """Put one flight on the wrench clock and find its quasi-static contact windows.

    Parameters
    ----------
    wrench, attitude
        Sensor record and vehicle attitude, each on its own clock.
    n_rotors
        Rotor count of the platform.
    motors
        Logged normalised commands (same clock as ``attitude``).
    mapping, window_options
        Sensor-to-surface mapping and window thresholds.
    offset, utc_offset
        See :func:`find_offset`.
    motor_order
        Log channel of each platform rotor (see :func:`~.options.parse_motor_order`).
    coverage_check
        A :class:`~.sources.LogSource` (its ``check_coverage``) or a function
        ``f(source, t, t0, t1)`` that raises for a log that does not cover the
        windows, on the log's own clock.
    require_contact
        Refuse a record without a contact window (else return no windows).

    Raises
    ------
    InputFileError
        No contact window (with ``require_contact``), or an input that does not
        cover the windows; :class:`PushsafeError` for a bad ``motor_order``.
    """
    mapping = mapping or SensorMapping()
    opts = window_options or WindowOptions()
    n = n_rotors
    given_order = parse_motor_order(motor_order, n)
    order = tuple(range(n)) if given_order is None else given_order
    f_n = mapping.normal(wrench.force)
    windows = contact_windows(wrench.t, f_n, opts)
    if not windows and require_contact:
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
    if windows:
        t0, t1 = windows[0][0], windows[-1][1]
        if isinstance(coverage_check, LogSource):
            coverage_check.check_coverage(attitude.t, t0 - off, t1 - off)
        elif coverage_check is not None:
            coverage_check(attitude.source, attitude.t, t0 - off, t1 - off)
        check_cover(attitude.source, att.t, t0, t1, "the attitude")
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
        if windows:
            check_cover(motors.source, mot.t, t0, t1, "the motor commands")
            check_motor_range(mot, order, windows)
    return AlignedFlight(
        wrench=wrench,
        f_normal=f_n,
        attitude=att,
        roll_deg=np.degrees(np.unwrap(att.roll)),
        motors=mot,
        motor_order=order,
        windows=tuple(windows),
        offset_s=float(off),
        offset_method=how,
    )
