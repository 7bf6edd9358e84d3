"""The measured windows of one flight (:mod:`pushsafe.logs.windows`): what a fit starts from."""

from __future__ import annotations

import json

import numpy as np
import pytest
from logsynth import PLATFORM, push, ramp, strict_json

from pushsafe.errors import InputFileError
from pushsafe.logs.options import HoverWindowOptions
from pushsafe.logs.reader_template import NpzSource
from pushsafe.logs.sources import open_source
from pushsafe.logs.validate import validate
from pushsafe.logs.windows import find_flight_windows, steady_runs
from pushsafe.logs.wrench import read_wrench
from pushsafe.logs.writers import write_attitude_csv, write_motors_csv, write_wrench_csv

U_HOVER = np.array([0.40, 0.42, 0.44, 0.46])
U_PUSH = np.array([0.30, 0.50, 0.60, 0.70])


def flight(tmp_path, *, pushes=((10.0, 6.0, 16.0),), commands=None, channels=(0, 1, 2, 3)):
    """A push (contact 6..16 s, roll -10 deg from 5 to 17 s) with motor commands logged at
    100 Hz: ``commands(t)``, by default U_HOVER and U_PUSH from 5.5 to 16.5 s, with noise
    +-0.01; the wrench, the source and the commands' times."""
    tmp_path.mkdir(exist_ok=True)
    t, w, q = push(dt=0.005, pushes=pushes)
    tm = np.arange(0.0, t[-1], 0.01)
    if commands is None:
        u = np.where(((tm > 5.5) & (tm < 16.5))[:, None], U_PUSH, U_HOVER)
    else:
        u = commands(tm) * np.ones((tm.size, 4))
    u = u + np.random.default_rng(3).uniform(-0.01, 0.01, u.shape)
    wr = write_wrench_csv(tmp_path / "w.csv", t, w)
    at = write_attitude_csv(tmp_path / "a.csv", t, q)
    mo = write_motors_csv(tmp_path / "m.csv", tm, u[:, list(channels)])
    return read_wrench(wr), open_source(at, motors=mo), tm


def test_windows_of_a_push_flight(tmp_path):
    wrench, src, tm = flight(tmp_path)
    fw = find_flight_windows(wrench, src, PLATFORM)
    # the contact window and its measurements are the validator's, number for number
    v = validate(wrench, src.attitude(), PLATFORM, 60.0, motors=src.motors(4))
    assert len(fw.quasi_static) == len(v.windows) == 1
    q, c = fw.quasi_static[0], v.windows[0]
    for k in ("index", "t_start", "t_end", "f_meas", "f_meas_std", "roll_deg", "roll_std_deg"):
        assert getattr(q, k) == getattr(c, k), k
    assert q.n_motor_samples == np.count_nonzero((tm >= q.t_start) & (tm <= q.t_end))
    assert np.allclose(q.u_median, U_PUSH, atol=0.003)
    # hover before the roll step and after it, level, with the hover commands
    assert len(fw.hover) == 2
    h1, h2 = fw.hover
    assert h1.t_start < 1.0 and 4.5 < h1.t_end < 5.5
    assert 16.5 < h2.t_start < 17.5 and h2.t_end > 20.0
    for h in fw.hover:
        assert abs(h.roll_deg) < 1.0 and np.allclose(h.u_median, U_HOVER, atol=0.003)
        assert not (h.t_start < q.t_end and q.t_start < h.t_end)  # never inside the contact
    assert fw.offset_s == 0.0 and fw.motor_order == (0, 1, 2, 3)
    assert set(fw.sources) == {"wrench", "attitude", "motors"}
    strict_json(json.dumps(fw.to_dict(), allow_nan=False))


def test_commands_follow_the_motor_order(tmp_path):
    wrench, src, _ = flight(tmp_path, channels=(3, 2, 1, 0))  # channel i is rotor 4 - i
    fw = find_flight_windows(wrench, src, PLATFORM, motor_order="3,2,1,0")
    assert np.allclose(fw.quasi_static[0].u_median, U_PUSH, atol=0.003)
    assert np.allclose(fw.hover[0].u_median, U_HOVER, atol=0.003)
    plain = find_flight_windows(wrench, src, PLATFORM)
    assert np.allclose(plain.quasi_static[0].u_median, U_PUSH[::-1], atol=0.003)


def test_unsteady_or_idle_commands_are_no_hover(tmp_path):
    flicker = lambda tm: np.where((tm // 0.5) % 2 == 0, 0.2, 0.8)[:, None]  # noqa: E731
    wrench, src, _ = flight(tmp_path, commands=flicker)
    fw = find_flight_windows(wrench, src, PLATFORM)
    assert fw.hover == () and len(fw.quasi_static) == 1
    # no contact and idle motors: nothing to measure, said so
    wrench, src, _ = flight(tmp_path / "idle", pushes=(), commands=lambda tm: 0.02)
    with pytest.raises(InputFileError, match="neither a quasi-static contact window nor a hover"):
        find_flight_windows(wrench, src, PLATFORM)


def test_a_level_push_is_no_hover(tmp_path):
    """Contact at a level attitude with hover-like commands: the contact splits the hover."""
    t = np.arange(0.0, 22.0, 0.005)
    w = np.zeros((t.size, 6))
    w[:, 2] = 3.0 * ramp(t, 6.0, 16.0) + np.random.default_rng(1).normal(0, 0.02, t.size)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    np.savez(tmp_path / "f.npz", t=t, quat=q, u=np.tile(U_HOVER, (t.size, 1)))
    wrench = read_wrench(write_wrench_csv(tmp_path / "w.csv", t, w))
    fw = find_flight_windows(wrench, NpzSource(tmp_path / "f.npz"), PLATFORM)
    assert len(fw.quasi_static) == 1 and len(fw.hover) == 2
    (h1, h2), q1 = fw.hover, fw.quasi_static[0]
    assert h1.t_end < 6.3 and h2.t_start > 15.7  # the force is above min_force in between
    assert h1.t_end < q1.t_start and q1.t_end < h2.t_start


def test_a_hover_only_flight(tmp_path):
    wrench, src, _ = flight(tmp_path, pushes=(), commands=lambda tm: U_HOVER)
    fw = find_flight_windows(wrench, src, PLATFORM, hover_options=HoverWindowOptions())
    assert fw.quasi_static == () and len(fw.hover) == 1
    assert fw.hover[0].duration > 20.0 and np.allclose(fw.hover[0].u_median, U_HOVER, atol=0.003)


def test_no_commands_or_commands_out_of_range_are_refused(tmp_path):
    t, w, q = push(dt=0.005)
    wrench = read_wrench(write_wrench_csv(tmp_path / "w.csv", t, w))
    src = open_source(write_attitude_csv(tmp_path / "a.csv", t, q))
    with pytest.raises(InputFileError, match="a.csv: no rotor commands"):
        find_flight_windows(wrench, src, PLATFORM)
    # a hover reading above full command (a source that does not check its range itself)
    tm = np.arange(0.0, t[-1], 0.01)
    u = np.where(((tm > 5.5) & (tm < 16.5))[:, None], U_PUSH, 1.2 * np.ones(4))
    quat = np.column_stack([np.interp(tm, t, q[:, k]) for k in range(4)])  # the roll steps at 5 s
    np.savez(tmp_path / "f.npz", t=tm, quat=quat, u=u)
    with pytest.raises(InputFileError, match=r"f.npz:u: channel 0 \(rotor 1\) reads 1.2 at "):
        find_flight_windows(wrench, NpzSource(tmp_path / "f.npz"), PLATFORM)


def test_steady_runs_keeps_long_steady_runs_only():
    t = np.arange(0.0, 10.0, 0.1)
    u = np.where(t < 5, 0.5, 0.5 + 0.3 * np.sin(8 * t))  # steady, then wildly varying
    mask = np.ones(t.size, bool)
    mask[20] = False  # a 2.0 s run and a 7.9 s run
    kept = steady_runs(mask, t, 2.5, u, 0.1)
    assert not kept[:21].any()  # steady but too short
    assert not kept[21:].any()  # long but not steady (it holds the varying part)
    kept = steady_runs(mask, t, 1.5, u, 0.1)
    assert kept[:20].all() and not kept[20:].any()
