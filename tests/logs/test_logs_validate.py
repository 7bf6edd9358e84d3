"""Validation of the statics model (:mod:`pushsafe.logs.validate`) against synthetic pushes,
and its report files."""

from __future__ import annotations

import errno
import json
import math
import os

import numpy as np
import pytest

pytest.importorskip("rosbags")

from logsynth import NO_LOGS, PLATFORM, ULOG_DIR, push, series, strict_json, ulog_with_push  # noqa: E402

from pushsafe.errors import InputFileError, OutputError, PushsafeError  # noqa: E402
from pushsafe.logs.series import Motors  # noqa: E402
from pushsafe.logs.validate import validate, validate_logs  # noqa: E402
from pushsafe.logs.writers import write_attitude_csv, write_wrench_csv  # noqa: E402
from pushsafe.statics import contact_force, equilibrium  # noqa: E402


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


# -- from the files, and the report -----------------------------------------------------
@pytest.mark.shared
@pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)
def test_validate_with_a_ulog_library(tmp_path):
    log_path, w = ulog_with_push(tmp_path)
    v = validate_logs(w, log_path, "x500-paper", 60.0)
    assert len(v.windows) == 1 and abs(v.windows[0].f_rel_error) < 1e-3
    assert v.windows[0].roll_deg == pytest.approx(-10, abs=1e-3)
    assert len(v.windows[0].u_logged) == 4
    assert v.health_text.startswith("intact")
    with pytest.raises(PushsafeError, match="^motors") as info:
        validate_logs(w, log_path, "x500-paper", 60.0, motors=w)
    assert info.value.param == "motors"
    # a wrong offset puts the windows outside the log: said so, not blamed on the file
    with pytest.raises(InputFileError) as info:
        validate_logs(w, log_path, "x500-paper", 60.0, offset=1000.0)
    assert "outside the log" in str(info.value) and "damaged" not in str(info.value)


def _report_args(tmp_path):
    t, w, q = push(dt=0.005)
    return write_wrench_csv(tmp_path / "w.csv", t, w), write_attitude_csv(tmp_path / "a.csv", t, q)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
def test_report_write_error_leaves_the_previous_report(tmp_path, monkeypatch, code):
    wr, at = _report_args(tmp_path)
    out = tmp_path / "rep"
    v = validate_logs(wr, at, "x500-paper", 60.0, out=out)
    assert set(v.files) == {"figure", "json", "report"}
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real = os.fsync

    def failing(fd):  # the last of the three files fails to reach the disk
        if failing.calls == 2:
            raise OSError(code, os.strerror(code))
        failing.calls += 1
        return real(fd)

    failing.calls = 0
    monkeypatch.setattr(os, "fsync", failing)
    with pytest.raises(OutputError, match=os.strerror(code)) as info:
        validate_logs(wr, at, "x500-paper", 60.0, model="paper", out=out)
    assert "\n" not in str(info.value) and str(out) in str(info.value)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # all three as they were, no temporary file left


def test_out_is_checked_before_any_file_is_read(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="is not a folder") as info:
        validate_logs(
            tmp_path / "missing.csv", tmp_path / "missing.csv", "x500-paper", 60.0, out=blocker
        )
    assert info.value.param == "out"
