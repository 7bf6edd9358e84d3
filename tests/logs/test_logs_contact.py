"""Quasi-static contact windows in a force record (:mod:`pushsafe.logs.contact`).

The thresholds are checked against their documented defaults (docs/logs.md:
``--min-force 0.5``, ``--max-rate 0.25``, ``--smooth 0.2``), written here, not read from
the code, so that a changed default or a limit applied wrongly fails.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from logsynth import push, ramp

from pushsafe.logs.contact import contact_onset, contact_windows, out_of_contact
from pushsafe.logs.options import WindowOptions

#: The documented defaults, N/s and N.
MAX_RATE = 0.25
MIN_FORCE = 0.5


def test_gap_splits_windows():
    t, w, q = push(pushes=((10.0, 3.0, 19.0),))
    keep = (t < 9.0) | (t > 11.0)  # 2 s without data inside the contact
    wins = contact_windows(t[keep], w[keep, 2], WindowOptions())
    assert len(wins) == 2
    assert wins[0][1] < 9.0 and wins[1][0] > 11.0


@settings(max_examples=25, deadline=None)
@given(
    level=st.floats(1.0, 60.0),
    start=st.floats(1.0, 5.0),
    length=st.floats(2.0, 8.0),
    seed=st.integers(0, 2**16),
)
def test_one_plateau_one_window(level, start, length, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, start + length + 3.0, 0.005)
    f = level * ramp(t, start, start + length) + rng.normal(0, 0.02, t.size)
    wins = contact_windows(t, f)
    assert len(wins) == 1
    a, b = wins[0]
    assert start <= a and b <= start + length
    assert b - a >= length - 1.0  # only the ramps and the smoothing span are lost
    sel = (t >= a) & (t <= b)
    assert np.mean(f[sel]) == pytest.approx(level, rel=0.005, abs=0.01)


def drifting_push(rate: float, *, dt: float = 0.002, noise: float = 0.01, seed: int = 0):
    """Contact from 1 to 14 s at 2 N that drifts at ``rate`` N/s from 5 to 9 s: t, f."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 15.0, dt)
    f = (2.0 + rate * np.clip(t - 5.0, 0.0, 4.0)) * ramp(t, 1.0, 14.0)
    return t, f + rng.normal(0, noise, t.size)


@pytest.mark.parametrize(
    "opts,limit", [(None, MAX_RATE), (WindowOptions(max_rate=1.0), 1.0)], ids=["default", "1 N/s"]
)
@pytest.mark.parametrize("side", [0.8, 1.25])
def test_a_drift_near_the_rate_limit(opts, limit, side):
    """A drift below the limit is quasi-static (one window over it); above, it splits the window."""
    t, f = drifting_push(side * limit)
    wins = contact_windows(t, f, opts)
    if side < 1:
        assert len(wins) == 1, wins
        a, b = wins[0]
        assert 1.0 < a < 2.0 and 13.0 < b < 14.0  # the ramps at 1 s and 14 s are fast
    else:
        assert len(wins) == 2, wins
        (a1, b1), (a2, b2) = wins
        assert 1.0 < a1 < 2.0 and 4.5 < b1 < 5.5  # up to the drift, within a smoothing span
        assert 8.5 < a2 < 9.5 and 13.0 < b2 < 14.0  # and from its end
        during = (t > 5.5) & (t < 8.5)
        assert not any(np.any((t[during] >= a) & (t[during] <= b)) for a, b in wins)


def test_window_edges_are_the_last_grid_points_inside():
    """On slow linear ramps (a moving average leaves a line as it is) the window starts at the
    first sample above min_force and ends at the last one: not a sample more or less."""
    dt = 0.01
    t = np.arange(0.0, 40.0, dt)
    slope, t_on = 0.1, 2.0037  # N/s, well below the rate limit; crossings between samples
    f = np.clip(slope * (t - t_on), 0.0, 1.5) * (t < 22.0037) + np.clip(
        1.5 - slope * (t - 22.0037), 0.0, 1.5
    ) * (t >= 22.0037)
    up, down = t_on + MIN_FORCE / slope, 22.0037 + (1.5 - MIN_FORCE) / slope
    wins = contact_windows(t, f)
    assert len(wins) == 1
    a, b = wins[0]
    assert up < a <= up + dt * (1 + 1e-6)
    assert down - dt * (1 + 1e-6) <= b < down


def test_min_duration_is_the_window_length():
    t = np.arange(0.0, 10.0, 0.002)
    # two clean plateaus, flat for 1.5 s and 1.0 s; smoothing takes about 0.13 s off each end
    f = 3.0 * (ramp(t, 1.0, 3.1) + ramp(t, 5.0, 6.6))
    long_only = contact_windows(t, f)
    both = contact_windows(t, f, WindowOptions(min_duration_s=0.5))
    assert len(long_only) == 1 and 1.0 < long_only[0][0] < long_only[0][1] < 3.1
    assert long_only[0][1] - long_only[0][0] >= 1.0
    assert len(both) == 2 and both[0] == long_only[0] and 5.0 < both[1][0] < both[1][1] < 6.6


def test_contact_onset_and_out_of_contact():
    t, w, _ = push(pushes=((10.0, 6.0, 16.0),), noise=0.01)
    f = w[:, 2]
    on = contact_onset(t, f)
    assert 6.0 < on < 6.3  # the force reaches min_force on its 0.3 s ramp
    q = np.array([-1.0, 2.0, 5.9, 8.0, 15.0, 18.0, 30.0])
    assert out_of_contact(q, t, f).tolist() == [False, True, True, False, False, True, False]
    assert contact_onset(t, 0 * f) is None
