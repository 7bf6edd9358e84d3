"""PX4 ULog reading, hover and geometry identification, on the real sample logs.

The logs are pyulog's own test data in ../shared/data/ulog/; every test here
skips with a reason where that folder is absent.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pyulog")

from logsynth import (  # noqa: E402
    ALL_LOGS,
    EVENTS,
    FILL,
    NO_LOGS,
    OLD,
    ULOG_DIR,
    damaged,
    quiet_log,
    ulog_with_push,
)

from pushsafe.errors import InputFileError, PushsafeError  # noqa: E402
from pushsafe.logs.identify import identify_geometry, identify_hover  # noqa: E402
from pushsafe.logs.ulog import ULogNames  # noqa: E402
from pushsafe.platform import load_platform  # noqa: E402

pytestmark = [pytest.mark.shared, pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)]


def same_rotors(a, b):
    """Equal to PX4's float32 precision (the TOML keeps 7 significant digits)."""
    return len(a) == len(b) and all(
        math.isclose(x, y, rel_tol=1e-6, abs_tol=1e-9)
        for ra, rb in zip(a, b, strict=True)
        for x, y in ((ra.px, rb.px), (ra.py, rb.py), (ra.km, rb.km))
    )


# -- reading ----------------------------------------------------------------------------
@pytest.mark.parametrize("path", ALL_LOGS, ids=lambda p: p.name)
def test_every_sample_log_reads(path):
    log = quiet_log(path)
    att = log.attitude()
    assert att.t.size > 100 and np.all(np.diff(att.t) >= 0)
    roll = att.roll
    assert np.all(np.isfinite(roll)) and np.all(np.abs(roll) <= math.pi)
    h = log.health()
    assert h["truncated"] is False and h["file_corruption"] is False


def test_motor_commands_new_and_old():
    m = quiet_log(EVENTS).motors(4)
    assert m.u.shape[1] == 4 and "actuator_motors" in m.source
    flying = m.u[np.all(np.isfinite(m.u), axis=1)]
    assert flying.size and np.all((flying >= -1e-6) & (flying <= 1 + 1e-6))
    old = quiet_log(OLD).motors(4)
    assert "actuator_outputs" in old.source and "PWM" in old.source


def test_missing_topic_and_field_name_the_alternatives():
    log = quiet_log(EVENTS)
    with pytest.raises(
        InputFileError, match=r"topic 'nope' is not in the log; topics present: .*vehicle_attitude"
    ):
        log.dataset("nope", ["x"])
    with pytest.raises(InputFileError, match=r"no field 'qq'; fields: .*\bq\b"):
        log.dataset("vehicle_attitude", ["qq"])
    with pytest.raises(PushsafeError, match="unknown key 'atitude'"):
        ULogNames.with_overrides(["atitude=x"])


# -- hover --------------------------------------------------------------------------------
def test_hover_from_the_estimate_obeys_its_invariants():
    log = quiet_log(EVENTS)
    t, ht, _, valid = log.hover_estimate()
    lo, hi = float(np.min(ht[valid])), float(np.max(ht[valid]))
    r = identify_hover(log, 2.0)
    assert r.source == "hover_thrust_estimate"
    assert 0 < r.samples <= int(valid.sum())
    assert lo <= r.hover_ratio_min <= r.hover_ratio <= r.hover_ratio_max <= hi
    assert 0 < r.hover_ratio_std < hi - lo
    assert r.max_per_rotor == pytest.approx(2.0 * 9.81 / r.hover_ratio / 4)
    assert r.n_rotors == 4 and r.rotors_from == "CA_ROTOR_COUNT"
    assert r.thr_mdl_fac == 0.0 and "proportional" in r.thrust_model
    # stricter steadiness uses no more samples
    assert identify_hover(log, 2.0, max_vz=0.5).samples <= r.samples


def test_hover_falls_back_to_the_thrust_setpoint():
    log = quiet_log(EVENTS, names=ULogNames(hover="no_such_topic"))
    r = identify_hover(log, 2.0)
    assert r.source == "thrust_setpoint" and r.samples > 0
    assert "vehicle_thrust_setpoint" in r.source_detail
    assert 0.3 < r.hover_ratio < 0.7 and r.hover_ratio_std < 0.05


def test_hover_thrust_curve_and_argument_checks():
    log = quiet_log(EVENTS)
    base = identify_hover(log, 2.0)
    k = identify_hover(log, 2.0, thrust_curve=0.4)
    u = base.hover_throttle
    assert k.hover_throttle == pytest.approx(u)
    assert k.hover_ratio == pytest.approx(0.6 * u + 0.4 * u * u, rel=1e-3)
    with pytest.raises(PushsafeError, match="^mass = -1 kg") as info:
        identify_hover(log, -1.0)
    assert info.value.param == "mass"
    with pytest.raises(PushsafeError, match="CA_ROTOR_COUNT"):
        identify_hover(log, 2.0, rotors=6)


# -- geometry -------------------------------------------------------------------------------
def test_geometry_conversion_from_frd():
    log = quiet_log(EVENTS)
    g = identify_geometry(log)
    p = log.parameters
    assert len(g.rotors) == int(p["CA_ROTOR_COUNT"]) == 4
    for i, r in enumerate(g.rotors):
        assert r.px == pytest.approx(p[f"CA_ROTOR{i}_PX"])
        assert r.py == pytest.approx(-p[f"CA_ROTOR{i}_PY"])
        assert r.km == pytest.approx(-p[f"CA_ROTOR{i}_KM"])
    # 'right' turns the layout by 180 deg about z; 'front' by -90 deg
    right = identify_geometry(log, link_side="right")
    front = identify_geometry(log, link_side="front")
    for a, b, c in zip(g.rotors, right.rotors, front.rotors, strict=True):
        assert (b.px, b.py, b.km) == pytest.approx((-a.px, -a.py, a.km))
        assert (c.px, c.py) == pytest.approx((-a.py, a.px))


def test_truncated_log_allowed_is_still_checked_for_coverage(tmp_path):
    p = damaged(tmp_path, EVENTS, "truncated")
    t = quiet_log(EVENTS).attitude().t
    win = f"{t[0]}:{t[-1]}"
    log = quiet_log(p, allow_damaged=True)
    with pytest.raises(InputFileError) as info:
        identify_hover(log, 2.0, window=win)
    err = str(info.value)
    assert "\n" not in err and "covers" in err and "truncated" in err and str(p) in err
    assert log.health()["truncated"] is True


def test_window_outside_the_log_is_not_blamed_on_the_file():
    log = quiet_log(EVENTS)
    with pytest.raises(InputFileError) as info:
        identify_hover(log, 2.0, window="0:10")  # the log clock is Unix time here
    err = str(info.value)
    assert "outside the log" in err and "truncated" not in err and "damaged" not in err
    assert "s from the log start" in err
    with pytest.raises(PushsafeError, match="^window") as info:
        identify_hover(log, 2.0, window="10:5")
    assert info.value.param == "window"


def test_hover_window_is_reported_from_the_log_start():
    log = quiet_log(EVENTS)
    r = identify_hover(log, 2.0)
    assert r.log_start_s == pytest.approx(log.t_start)
    assert log.t_start <= r.window_s[0] <= r.window_s[1] <= log.t_end
    text = r.to_table()
    start = r.window_s[0] - r.log_start_s
    assert f"{start:.3f} .." in text and "from the log start" in text


def test_hover_fallback_from_an_overridden_topic_warns():
    with pytest.warns(UserWarning, match="names hover=nosuchtopic: no such topic"):
        r = identify_hover(EVENTS, 2.0, names=("hover=nosuchtopic",))
    assert r.source == "thrust_setpoint"


def test_mpc_thr_hover_fallback_is_one_warning_not_a_note():
    with pytest.warns(UserWarning, match="MPC_THR_HOVER") as rec:
        r = identify_hover(OLD, 2.0)
    assert r.source == "MPC_THR_HOVER"
    assert sum("MPC_THR_HOVER" in str(w.message) for w in rec) == 1
    assert not any("MPC_THR_HOVER" in n for n in r.notes)
    assert "note: " + "using the MPC_THR_HOVER" not in r.to_table()


def test_geometry_values_are_checked_by_the_platform_loader():
    with pytest.raises(PushsafeError, match=r"^values vehicle.mass: .*vehicle.mass = -2") as info:
        identify_geometry(quiet_log(EVENTS), values=("vehicle.mass=-2",))
    assert info.value.param == "values"
    with pytest.raises(PushsafeError, match="unknown key"):
        identify_geometry(quiet_log(EVENTS), values={"vehicle.colour": 1.0})
    # a partial, valid set is accepted; a full one loads
    g = identify_geometry(quiet_log(EVENTS), values={"vehicle.mass": 2.0})
    assert g.missing() == [k for k in FILL if k != "vehicle.mass"]
    g = identify_geometry(quiet_log(EVENTS), values=FILL)
    assert g.missing() == []


def test_geometry_numbers_rotors_from_one():
    g = identify_geometry(quiet_log(EVENTS))
    rows = [ln.split()[0] for ln in g.to_table().splitlines()[4:]]
    assert rows == ["1", "2", "3", "4"]
    assert "# rotor 1 = CA_ROTOR0" in g.to_toml()


def test_geometry_out_is_checked_before_the_log_is_read(tmp_path):
    out = tmp_path / "p.toml"
    out.write_text("old")
    with pytest.raises(PushsafeError, match="already exists") as info:
        identify_geometry(tmp_path / "no-such.ulg", out=out)  # the log is never opened
    assert info.value.param == "out" and out.read_text() == "old"
    g = identify_geometry(EVENTS, out=out, force=True, values=FILL)
    assert g.files == (str(out),) and load_platform(out).mass == 2.0


def test_validate_with_a_ulog_library(tmp_path):
    from pushsafe.logs.validate import validate_logs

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


# -- validate with a real ULog --------------------------------------------------------------
