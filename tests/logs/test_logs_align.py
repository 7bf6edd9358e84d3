"""One flight on one clock (:mod:`pushsafe.logs.align`): offsets, coverage, the aligned series."""

from __future__ import annotations

import math

import numpy as np
import pytest
from logsynth import PLATFORM, push, ramp, series

from pushsafe.errors import InputFileError, PushsafeError
from pushsafe.geometry import roll_to_quat
from pushsafe.logs.align import align_flight, check_cover, find_offset
from pushsafe.logs.options import SensorMapping
from pushsafe.logs.series import Attitude, Motors, WrenchSeries
from pushsafe.logs.validate import validate
from pushsafe.statics import contact_force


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


def test_gps_utc_offset_aligns_boot_time_with_unix_time():
    t, w, q = push()
    boot_to_utc = 1.7e9 + 123.456
    ws = WrenchSeries(t + boot_to_utc, w[:, :3], w[:, 3:], "w")
    v = validate(ws, Attitude(t, q, "a"), PLATFORM, 60.0, utc_offset=boot_to_utc)
    assert v.offset_s == boot_to_utc and "GPS" in v.offset_method
    assert abs(v.windows[0].f_rel_error) < 0.005


@pytest.mark.parametrize("offset", [-42.5, 0.0, 7.25])
def test_aligned_series_are_on_the_wrench_clock(offset):
    """t_wrench = t_attitude + offset, for the attitude and the motor commands alike."""
    t, w, q = push(dt=0.005)
    ws, _ = series(t, w, q)
    u = np.full((t.size, 4), 0.5)
    f = align_flight(
        ws, Attitude(t - offset, q, "a"), 4, motors=Motors(t - offset, u, "m"), offset=offset
    )
    assert f.offset_s == offset and f.offset_method == "given"
    assert np.allclose(f.attitude.t, t) and np.allclose(f.motors.t, t)
    assert f.motor_order == (0, 1, 2, 3) and len(f.windows) == 1
    # the aligned roll is the attitude's roll, in degrees, at the aligned times
    assert np.allclose(f.roll_deg, np.degrees(Attitude(t, q, "a").roll))


def test_text_offset_is_a_number_of_seconds():
    t, w, q = push()
    ws, at = series(t, w, q)
    f_n = SensorMapping().normal(ws.force)
    assert find_offset(ws, f_n, at, "2.5") == (2.5, "given")
    with pytest.raises(PushsafeError, match="must be finite") as info:
        find_offset(ws, f_n, at, float("inf"))
    assert info.value.param == "offset"


def test_a_record_without_contact_has_no_windows_unless_required():
    t, w, q = push(pushes=())
    ws, at = series(t, w, q)
    with pytest.raises(InputFileError, match="no quasi-static contact window"):
        align_flight(ws, at, 4)
    assert align_flight(ws, at, 4, require_contact=False).windows == ()


def test_check_cover_names_the_gap():
    t = np.concatenate([np.arange(0, 5, 0.1), np.arange(6.5, 10, 0.1)])
    with pytest.raises(InputFileError, match="^att: the attitude has a gap of more than 1 s"):
        check_cover("att", t, 1.0, 9.0, "the attitude")
    check_cover("att", t, 1.0, 4.5, "the attitude")  # no gap inside: fine
