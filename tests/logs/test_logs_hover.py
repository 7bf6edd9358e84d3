"""Hover identification (:mod:`pushsafe.logs.hover`) on the real sample logs.

The logs are pyulog's own test data in ../shared/data/ulog/; every test here
skips with a reason where that folder is absent.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyulog")

from logsynth import EVENTS, NO_LOGS, OLD, ULOG_DIR, damaged, quiet_log  # noqa: E402

from pushsafe.errors import InputFileError, PushsafeError  # noqa: E402
from pushsafe.logs.hover import identify_hover  # noqa: E402
from pushsafe.logs.ulog import ULogNames  # noqa: E402

pytestmark = [pytest.mark.shared, pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)]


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
