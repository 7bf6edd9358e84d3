"""PX4 ULog reading, hover and geometry identification, on the real sample logs.

The logs are pyulog's own test data in ../shared/data/ulog/; every test here
skips with a reason where that folder is absent.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyulog")

from pushsafe.cli import main  # noqa: E402
from pushsafe.errors import InputFileError, PushsafeError  # noqa: E402
from pushsafe.logs.identify import fill_placeholders, identify_geometry, identify_hover  # noqa: E402
from pushsafe.logs.ulog import FlightLog, ULogNames  # noqa: E402
from pushsafe.platform import load_platform  # noqa: E402
from pushsafe.statics import Allocator, contact_force  # noqa: E402

ULOG_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ulog"
pytestmark = [
    pytest.mark.shared,
    pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=f"sample logs not found in {ULOG_DIR}"),
]
EVENTS = ULOG_DIR / "sample_px4_events.ulg"  # SITL, hover_thrust_estimate, CA_ROTOR*
OLD = ULOG_DIR / "sample.ulg"  # old firmware: actuator_outputs, no CA_ROTOR*
ALL_LOGS = sorted(ULOG_DIR.glob("*.ulg")) if ULOG_DIR.is_dir() else []
FILL = {
    "vehicle.mass": 2.0,
    "manipulator.mass": 0.1,
    "manipulator.b1": 0.1,
    "manipulator.b2": 0.5,
    "thrust.hover_ratio": 0.5,
}


def same_rotors(a, b):
    """Equal to PX4's float32 precision (the TOML keeps 7 significant digits)."""
    return len(a) == len(b) and all(
        math.isclose(x, y, rel_tol=1e-6, abs_tol=1e-9)
        for ra, rb in zip(a, b, strict=True)
        for x, y in ((ra.px, rb.px), (ra.py, rb.py), (ra.km, rb.km))
    )


def run_cli(args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    return rc, out.getvalue(), err.getvalue()


def quiet_log(path, **kw):
    """A FlightLog, without the dropout warnings some sample logs raise."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return FlightLog(path, **kw)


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


def test_hover_cli_json():
    rc, out, err = run_cli(
        ["identify", "hover", EVENTS, "--mass", "1.5", "--g", "9.8", "--format", "json"]
    )
    assert rc == 0, err
    d = json.loads(out)
    for k in ("hover_ratio", "max_per_rotor", "source", "samples"):
        assert k in d
    assert d["max_per_rotor"] == pytest.approx(1.5 * 9.8 / d["hover_ratio"] / 4)
    rc, out, _ = run_cli(["identify", "hover", EVENTS, "--mass", "1.5"])
    assert rc == 0 and "hover_ratio C_h" in out


def test_hover_falls_back_to_the_thrust_setpoint():
    log = quiet_log(EVENTS, names=ULogNames(hover="no_such_topic"))
    r = identify_hover(log, 2.0)
    assert r.source == "thrust_setpoint" and r.samples > 0
    assert "vehicle_thrust_setpoint" in r.source_detail
    assert 0.3 < r.hover_ratio < 0.7 and r.hover_ratio_std < 0.05


def test_hover_last_resort_is_the_parameter_with_a_warning():
    rc, out, err = run_cli(["identify", "hover", OLD, "--mass", "2", "--format", "json"])
    assert rc == 0
    d = json.loads(out)
    assert d["source"] == "MPC_THR_HOVER" and d["samples"] == 0
    assert d["hover_ratio"] == pytest.approx(0.5) and d["hover_ratio_std"] is None
    assert "warning" in err and "MPC_THR_HOVER" in err and "Traceback" not in err


def test_hover_thrust_curve_and_argument_checks():
    log = quiet_log(EVENTS)
    base = identify_hover(log, 2.0)
    k = identify_hover(log, 2.0, thrust_curve=0.4)
    u = base.hover_throttle
    assert k.hover_throttle == pytest.approx(u)
    assert k.hover_ratio == pytest.approx(0.6 * u + 0.4 * u * u, rel=1e-3)
    with pytest.raises(PushsafeError, match="--mass"):
        identify_hover(log, -1.0)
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
    right = identify_geometry(log, "right")
    front = identify_geometry(log, "front")
    for a, b, c in zip(g.rotors, right.rotors, front.rotors, strict=True):
        assert (b.px, b.py, b.km) == pytest.approx((-a.px, -a.py, a.km))
        assert (c.px, c.py) == pytest.approx((-a.py, a.px))


def test_geometry_toml_loads_once_filled(tmp_path):
    out = tmp_path / "p.toml"
    rc, stdout, err = run_cli(["identify", "geometry", EVENTS, "--out", out])
    assert rc == 0, err
    assert "fill in" in err and "vehicle.mass" in err and "manipulator.b1" in err
    text = out.read_text()
    with pytest.raises(Exception, match="missing key"):
        load_platform(out)  # placeholders are not values
    filled = tmp_path / "filled.toml"
    filled.write_text(fill_placeholders(text, FILL))
    plat = load_platform(filled)
    g = identify_geometry(quiet_log(EVENTS))
    assert same_rotors(plat.rotors, g.rotors) and plat.mass == 2.0
    assert plat.hover_ratio == pytest.approx(0.5)
    a = Allocator(plat)
    assert a.kind == "inverse"  # four rotors, yaw information present
    # the filled platform works with the statics
    f, _ = contact_force(plat, math.radians(60), math.radians(10))
    assert np.isfinite(f)
    # refuses to overwrite, and --set fills values directly
    rc, _, err = run_cli(["identify", "geometry", EVENTS, "--out", out])
    assert rc == 2 and "already exists" in err
    sets = [x for k, v in FILL.items() for x in ("--set", f"{k}={v}")]
    rc, _, err = run_cli(["identify", "geometry", EVENTS, "--out", out, "--force", *sets])
    assert rc == 0 and "fill in" not in err
    assert same_rotors(load_platform(out).rotors, g.rotors)


def test_geometry_json_and_missing_parameters():
    rc, out, _ = run_cli(["identify", "geometry", EVENTS, "--format", "json"])
    d = json.loads(out)
    assert d["n_rotors"] == 4 and "vehicle.mass" in d["placeholders"]
    rc, _, err = run_cli(["identify", "geometry", OLD])
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert str(OLD) in err and "CA_ROTOR_COUNT" in err


# -- damaged copies ------------------------------------------------------------------------
def _damaged(tmp_path: Path, src: Path, kind: str) -> Path:
    data = src.read_bytes()
    rng = np.random.default_rng(11)
    new = {
        "empty": b"",
        "random": rng.bytes(50_000),
        "truncated": data[: int(0.6 * len(data))],
        "half": data[: len(data) // 2] + rng.bytes(len(data) - len(data) // 2),
        "header": data[:200],
    }[kind]
    p = tmp_path / f"{kind}_{src.name}"
    p.write_bytes(new)
    return p


@pytest.mark.parametrize("kind", ["empty", "random", "truncated", "half", "header"])
@pytest.mark.parametrize("src", [EVENTS, OLD], ids=["events", "old"])
@pytest.mark.parametrize("command", ["hover", "geometry", "validate"])
def test_damaged_ulog_one_line(tmp_path, kind, src, command):
    p = _damaged(tmp_path, src, kind)
    if command == "hover":
        args = ["identify", "hover", p, "--mass", "2"]
    elif command == "geometry":
        args = ["identify", "geometry", p]
    else:
        w = tmp_path / "w.csv"
        w.write_text("time_s,fx,fy,fz\n0,0,0,0\n1,0,0,0\n")
        args = ["validate", "--ulog", p, "--wrench", w, "--beta", "60"]
    rc, out, err = run_cli(args)
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert str(p) in lines[0] or (command == "validate" and str(tmp_path) in lines[0])
    assert out == ""


def test_truncated_log_allowed_is_still_checked_for_coverage(tmp_path):
    p = _damaged(tmp_path, EVENTS, "truncated")
    t = quiet_log(EVENTS).attitude().t
    win = f"{t[0]}:{t[-1]}"
    rc, _, err = run_cli(
        ["identify", "hover", p, "--mass", "2", "--allow-damaged", "--window", win]
    )
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "covers" in err and "truncated" in err and str(p) in err
    log = quiet_log(p, allow_damaged=True)
    assert log.health()["truncated"] is True


# -- validate with a real ULog --------------------------------------------------------------
def test_validate_with_a_ulog(tmp_path):
    """The sample log, its attitude overwritten with a 10 deg roll, and a matching wrench CSV."""
    from pyulog import ULog

    u = ULog(str(EVENTS))
    att = u.get_dataset("vehicle_attitude").data
    t = att["timestamp"].astype(float) * 1e-6
    t0 = t[0]
    on = (t > t0 + 8) & (t < t0 + 24)
    r = -math.radians(10)
    att["q[0]"][on], att["q[1]"][on] = math.cos(r / 2), math.sin(r / 2)
    att["q[2]"][on] = att["q[3]"][on] = 0.0
    log_path = tmp_path / "push.ulg"
    u.write_ulog(str(log_path))
    plat = load_platform("x500-paper")
    fe = float(contact_force(plat, math.radians(60), math.radians(10))[0])
    tw = np.arange(t0, t[-1], 0.01)
    f = np.where((tw > t0 + 10) & (tw < t0 + 20), fe, 0.0)
    w = tmp_path / "w.csv"
    w.write_text(
        "time_s,fx,fy,fz\n"
        + "".join(f"{float(a)!r},0,0,{float(b)!r}\n" for a, b in zip(tw, f, strict=True))
    )
    rc, out, err = run_cli(
        [
            "validate",
            "--ulog",
            log_path,
            "--wrench",
            w,
            "--beta",
            "60",
            "--format",
            "json",
            "--out",
            tmp_path / "rep",
        ]
    )
    assert rc == 0, err
    d = json.loads(out)
    assert d["stats"]["n_windows"] == 1
    win = d["windows"][0]
    assert win["roll_deg"] == pytest.approx(-10, abs=1e-3)
    assert abs(win["f_rel_error"]) < 1e-3
    assert len(win["u_logged"]) == 4 and all(0 <= x <= 1 for x in win["u_logged"])
    assert d["stats"]["u_error_rms"] is not None
    assert d["health"]["truncated"] is False and "actuator_motors" in d["sources"]["motors"]
    assert (tmp_path / "rep" / "validation.png").is_file()
    # cut the ULog before the push: the attitude no longer covers the window
    cut = tmp_path / "cut.ulg"
    shutil.copy(log_path, cut)
    data = cut.read_bytes()
    cut.write_bytes(data[: int(0.4 * len(data))])
    rc, _, err = run_cli(
        ["validate", "--ulog", cut, "--wrench", w, "--beta", "60", "--allow-damaged"]
    )
    assert rc == 2 and str(cut) in err and "covers" in err, err
