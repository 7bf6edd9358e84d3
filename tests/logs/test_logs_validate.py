"""Validation of the statics model against synthetic pushes (bags and CSVs written here)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("rosbags")

from logsynth import PLATFORM, push, ramp, strict_json  # noqa: E402

from pushsafe.errors import InputFileError, PushsafeError  # noqa: E402
from pushsafe.geometry import roll_to_quat  # noqa: E402
from pushsafe.logs.series import Attitude, Motors, WrenchSeries  # noqa: E402
from pushsafe.logs.validate import (  # noqa: E402
    SensorMapping,
    WindowOptions,
    _rot,
    contact_windows,
    validate,
)
from pushsafe.statics import contact_force, equilibrium  # noqa: E402


def series(t, w, q, src="synthetic"):
    return WrenchSeries(t, w[:, :3], w[:, 3:], src), Attitude(t, q, src)


# -- the library ----------------------------------------------------------------------
def test_recovers_the_force_of_a_clean_push():
    t, w, q = push()
    ws, at = series(t, w, q)
    v = validate(ws, at, PLATFORM, 60.0)
    assert len(v.windows) == 1
    win = v.windows[0]
    assert 6.0 < win.t_start < 7.0 and 15.0 < win.t_end < 16.0
    assert win.roll_deg == pytest.approx(-10.0, abs=0.05)
    fe = float(contact_force(PLATFORM, math.radians(60), math.radians(10))[0])
    assert win.f_pred == pytest.approx(fe, rel=2e-3)
    assert abs(win.f_rel_error) < 0.005
    eq = equilibrium(PLATFORM, math.radians(60), math.radians(win.phi0_deg))
    assert np.allclose(win.thrust_pred, np.asarray(eq.thrust))
    assert np.allclose(win.u_pred, np.asarray(eq.thrust) / PLATFORM.t_max)
    s = v.stats()
    assert s["n_windows"] == 1 and s["f_error_rms_N"] < 0.02 * fe
    strict_json(json.dumps(v.to_dict(), allow_nan=False))


def test_two_pushes_two_windows():
    t, w, q = push(beta_deg=80, pushes=((5.0, 4.0, 9.0), (12.0, 13.0, 19.0)), t_end=22.0)
    v = validate(*series(t, w, q), PLATFORM, -80.0)  # a signed beta works through its magnitude
    assert [round(x.phi0_deg) for x in v.windows] == [5, 12]
    for x in v.windows:
        assert abs(x.f_rel_error) < 0.01


@pytest.mark.parametrize(
    "rpy,axis",
    [((0, 0, 0), "-z"), ((30.0, 0, 0), "z"), ((0, 90.0, 0), "z"), ((10.0, -20.0, 45.0), "z")],
)
def test_sensor_mapping(rpy, axis):
    t, w, q = push()
    f_surface = w[:, :3].copy()
    if axis.startswith("-"):
        f_surface[:, 2] *= -1
    # the sensor sees the surface-frame force through R^T (f_surface = R f_sensor)
    f_sensor = f_surface @ _rot(rpy)
    ws = WrenchSeries(t, f_sensor, np.zeros_like(f_sensor), "s")
    v = validate(ws, Attitude(t, q, "a"), PLATFORM, 60.0, mapping=SensorMapping(rpy, axis))
    assert len(v.windows) == 1 and abs(v.windows[0].f_rel_error) < 0.005


def test_no_window_says_why():
    t, w, q = push()
    w[:, 2] *= -1  # this sensor reads a push as negative
    with pytest.raises(InputFileError, match=r"no quasi-static contact window.*normal axis to -z"):
        validate(*series(t, w, q), PLATFORM, 60.0)


def test_outside_the_domain_is_reported_not_predicted():
    t, w, q = push(beta_deg=60, pushes=((10.0, 6.0, 16.0),))
    v = validate(*series(t, w, q), PLATFORM, 8.0)  # roll 10 deg >= beta 8 deg
    win = v.windows[0]
    assert win.f_pred is None and win.u_pred is None and "domain" in win.note
    d = v.to_dict()
    assert d["stats"]["n_predicted"] == 0 and d["stats"]["f_error_rms_N"] is None
    strict_json(json.dumps(d, allow_nan=False))


def test_clock_offsets():
    t, w, q = push()
    ws = WrenchSeries(t + 5000.0, w[:, :3], w[:, 3:], "w")
    at = Attitude(t, q, "a")
    with pytest.raises(InputFileError, match="^offset: .*different clocks") as info:
        validate(ws, at, PLATFORM, 60.0)
    assert info.value.param == "offset"
    v = validate(ws, at, PLATFORM, 60.0, offset=5000.0)
    assert v.offset_s == 5000.0 and abs(v.windows[0].f_rel_error) < 0.005
    with pytest.raises(PushsafeError, match="^offset 'soon'"):
        validate(ws, at, PLATFORM, 60.0, offset="soon")


def test_onset_alignment():
    # roll step at contact: onset alignment recovers the clock offset
    t = np.arange(0, 20, 0.002)
    fe = float(contact_force(PLATFORM, math.radians(60), math.radians(10))[0])
    f = fe * ramp(t, 6.0, 15.0, tau=0.2)
    roll = -math.radians(10) * ramp(t, 6.0, 15.0, tau=0.2)
    ws = WrenchSeries(t + 300.0, np.column_stack([0 * t, 0 * t, f]), np.zeros((t.size, 3)), "w")
    v = validate(ws, Attitude(t, roll_to_quat(roll), "a"), PLATFORM, 60.0, offset="onset")
    assert v.offset_s == pytest.approx(300.0, abs=0.1)
    assert abs(v.windows[0].f_rel_error) < 0.005


def test_attitude_must_cover_the_windows():
    t, w, q = push()
    keep = t < 10.0
    with pytest.raises(InputFileError, match="covers .* contact windows need"):
        validate(
            WrenchSeries(t, w[:, :3], w[:, 3:], "w"),
            Attitude(t[keep], q[keep], "att"),
            PLATFORM,
            60.0,
        )


def test_motor_commands_compared():
    t, w, q = push()
    ws, at = series(t, w, q)
    eq = equilibrium(PLATFORM, math.radians(60), math.radians(10))
    u = np.tile(np.asarray(eq.thrust) / PLATFORM.t_max, (t.size, 1))
    rev = (3, 2, 1, 0)
    v = validate(ws, at, PLATFORM, 60.0, motors=Motors(t, u[:, rev], "m"), motor_order=rev)
    win = v.windows[0]
    assert np.allclose(win.u_logged, u[0], atol=1e-12)
    assert v.stats()["u_error_rms"] < 0.005
    for order, why in [((0, 1), "lists 2 channels"), ((0, 0, 1, 2), "channel 0 is given for more")]:
        with pytest.raises(PushsafeError, match=f"^motor_order = .*: {why}") as info:
            validate(ws, at, PLATFORM, 60.0, motors=Motors(t, u, "m"), motor_order=order)
        assert info.value.param == "motor_order"
    # too few channels, no order given: the file is named, no order blamed
    with pytest.raises(InputFileError, match="^m: 3 motor channel") as info:
        validate(ws, at, PLATFORM, 60.0, motors=Motors(t, u[:, :3], "m"))
    assert "motor_order" not in str(info.value)
    # commands outside [0, 1] in a window are refused
    with pytest.raises(InputFileError, match="reads 5 at .* outside \\[0, 1\\]"):
        validate(ws, at, PLATFORM, 60.0, motors=Motors(t, 5 + 0 * u, "m"))
    # a thrust curve maps thrust ratio r to u with (1-k) u + k u^2 = r
    v2 = validate(ws, at, PLATFORM, 60.0, thrust_curve=0.3)
    r = np.asarray(v2.windows[0].thrust_pred) / PLATFORM.t_max
    uk = np.asarray(v2.windows[0].u_pred)
    assert np.allclose(0.7 * uk + 0.3 * uk**2, r)


def test_gap_splits_windows():
    t, w, q = push(pushes=((10.0, 3.0, 19.0),))
    keep = (t < 9.0) | (t > 11.0)  # 2 s without data inside the contact
    wins = contact_windows(t[keep], w[keep, 2], WindowOptions())
    assert len(wins) == 2
    assert wins[0][1] < 9.0 and wins[1][0] > 11.0


def test_window_options_checked():
    with pytest.raises(PushsafeError, match="^min_force = -1 N") as info:
        WindowOptions(min_force=-1)
    assert info.value.param == "min_force"
    with pytest.raises(PushsafeError, match="^normal_axis 'w'") as info:
        SensorMapping((0, 0, 0), "w")
    assert info.value.param == "normal_axis"


# -- the command ----------------------------------------------------------------------
def test_gps_utc_offset_aligns_boot_time_with_unix_time():
    t, w, q = push()
    boot_to_utc = 1.7e9 + 123.456
    ws = WrenchSeries(t + boot_to_utc, w[:, :3], w[:, 3:], "w")
    v = validate(ws, Attitude(t, q, "a"), PLATFORM, 60.0, utc_offset=boot_to_utc)
    assert v.offset_s == boot_to_utc and "GPS" in v.offset_method
    assert abs(v.windows[0].f_rel_error) < 0.005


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
