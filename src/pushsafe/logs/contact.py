"""Quasi-static contact windows in a force record.

The normal force is resampled on a uniform grid, smoothed with a moving
average of ``smooth_s`` seconds, and its rate is the difference of that average
across one smoothing span. A window is a run of at least ``min_duration_s``
seconds with the smoothed force above ``min_force`` N and ``|rate|`` below
``max_rate`` N/s (:class:`~.options.WindowOptions`), or below three standard
deviations of the rate the sensor's own noise makes where that is more
(:func:`rate_noise`); where the record has a gap longer than 5 sample periods no
window spans it. Each window's statistics use the raw samples inside it
(:mod:`.validate`, :mod:`.windows`).
"""

from __future__ import annotations

import math

import numpy as np

from .._util import true_runs
from .options import WindowOptions

__all__ = ["NOISE_RATE_SIGMAS", "contact_onset", "contact_windows", "out_of_contact", "rate_noise"]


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


#: A window's rate limit is at least this many standard deviations of the rate that the
#: sensor's own noise makes (:func:`rate_noise`): a noisy record still shows its steady pushes.
NOISE_RATE_SIGMAS = 3.0


def rate_noise(t, f, tg, ma, smooth_s: float) -> float:
    """The standard deviation of the smoothed rate that white sensor noise alone makes, N/s.

    The noise is the median absolute deviation (times 1.4826) of the samples about their
    moving average; the rate differences two averages of ``2 h + 1`` grid points ``2 h``
    points apart, so its noise is ``sigma sqrt(2 / m) / (2 h dt)`` with ``m`` the real
    samples in one average.
    """
    if t.size < 3 or not np.any(np.isfinite(ma)):
        return 0.0
    dt = float(tg[1] - tg[0]) if tg.size > 1 else 1e-3
    resid = f - np.interp(t, tg[np.isfinite(ma)], ma[np.isfinite(ma)])
    sigma = 1.4826 * float(np.median(np.abs(resid - np.median(resid))))
    h = max(1, int(round(smooth_s / dt / 2)))
    dts = np.diff(t)
    per = float(np.median(dts[dts > 0])) if np.any(dts > 0) else dt
    m = max(1.0, (2 * h + 1) * dt / per)
    return sigma * math.sqrt(2.0 / m) / (2 * h * dt)


def contact_windows(
    t: np.ndarray, f_n: np.ndarray, opts: WindowOptions | None = None
) -> list[tuple[float, float]]:
    """Quasi-static contact windows ``(t_start, t_end)``, s (see the module docstring).

    Parameters
    ----------
    t, f_n
        Time, s, and normal force, N.
    opts
        Window thresholds (defaults of :class:`~.options.WindowOptions`).
    """
    o = opts or WindowOptions()
    if t.size < 3:
        return []
    tg, ma, rate, ok = _grid(t, f_n, o.smooth_s)
    limit = max(o.max_rate, NOISE_RATE_SIGMAS * rate_noise(t, f_n, tg, ma, o.smooth_s))
    with np.errstate(invalid="ignore"):
        m = ok & (ma > o.min_force) & (np.abs(rate) < limit)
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


def out_of_contact(
    t: np.ndarray, tw: np.ndarray, f_n: np.ndarray, opts: WindowOptions | None = None
) -> np.ndarray:
    """Mask of the times ``t`` at which the force record reads no contact.

    True where ``t`` lies within the record, away from its gaps, and the smoothed
    normal force (as for :func:`contact_windows`) is below ``min_force``.

    Parameters
    ----------
    t
        Query times, s, on the record's clock.
    tw, f_n
        The record's time, s, and normal force, N.
    opts
        Window thresholds (``min_force`` and ``smooth_s`` are used).
    """
    opts = opts or WindowOptions()
    if tw.size < 3:
        return np.zeros(t.shape, bool)
    tg, ma, _, ok = _grid(tw, f_n, opts.smooth_s)
    k = np.clip(np.searchsorted(tg, t), 0, tg.size - 1)
    with np.errstate(invalid="ignore"):
        return (t >= tg[0]) & (t <= tg[-1]) & ok[k] & (ma[k] < opts.min_force)
