"""``pushsafe learn`` on PX4 ULogs: PX4's own command semantics, and logs that cannot have flown.

The sample logs are pyulog's test data in ../shared/data/ulog/ (skipped where absent); the
simulated ones are written by :mod:`pushsafe.logs.ulog_writer`.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyulog")

from logsynth import NO_LOGS, ULOG_DIR, ulog_with_push  # noqa: E402


@pytest.mark.shared
@pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)
def test_a_ulog_whose_commands_cannot_have_flown_is_refused_not_fitted(
    tmp_path, one_line_error
):
    """The shipped events log with a push drawn into its attitude: its motors are off
    (0.000-0.002) through the contact window, where carrying the vehicle needs > 0.4."""
    ulg, w = ulog_with_push(tmp_path)
    wrench = w.rename(tmp_path / "wrench.csv")
    (tmp_path / "m.csv").write_text(
        f"beta_deg,phi_deg,outcome,logs\n60,10,success,{ulg.name};{wrench.name}\n"
    )
    line = one_line_error(
        ["learn", tmp_path / "m.csv", "--headroom", "0.06"],
        "push.ulg:actuator_motors.control",
        "not fitted",
    )
    assert "mean rotor command of 0.00" in line and "at least 0.408" in line


@pytest.mark.slow
def test_learn_gives_the_same_posterior_from_the_ulog_as_from_the_csv(tmp_path, cli):
    """The simulator's flights exported both ways: PX4's format (float32, thrust set-points
    through THR_MDL_FAC) carries the same windows, and so the same posterior up to the
    sampler's Monte Carlo error."""
    pytest.importorskip("mujoco")
    import json

    rows_csv, rows_ulg = [], []
    for b, f in ((90, 5), (60, 10), (80, 15)):
        out = tmp_path / f"b{b}f{f}"
        rc, _, err = cli("simulate", "--beta", b, "--phi", f, "--export", "csv,ulog",
                         "--no-render", "--out", out)  # fmt: skip
        assert rc == 0, err
        rows_csv.append(f"{b},{f},success,{out}/wrench.csv,{out}/attitude.csv,{out}/motors.csv")
        rows_ulg.append(f"{b},{f},success,{out}/flight.ulg;{out}/wrench.csv")
    a, u = tmp_path / "a.csv", tmp_path / "u.csv"
    a.write_text("beta_deg,phi_deg,outcome,wrench,attitude,motors\n" + "\n".join(rows_csv) + "\n")
    u.write_text("beta_deg,phi_deg,outcome,logs\n" + "\n".join(rows_ulg) + "\n")
    got = []
    for m in (a, u):
        rc, out, err = cli("learn", m, "--headroom", "0.05", "--format", "json")
        assert rc == 0, err
        got.append(json.loads(out))
    ca, cu = got
    for fa, fu in zip(ca["flights"], cu["flights"], strict=True):
        assert len(fa["windows"]) == len(fu["windows"]) > 0
        for wa, wu in zip(fa["windows"], fu["windows"], strict=True):
            np.testing.assert_allclose(wa["u"], wu["u"], atol=1e-4)
    for q in ("max_per_rotor", "thrust_curve", "com_offset_y", "max_rotor_2"):
        qa, qu = ca["learned"][q], cu["learned"][q]
        assert abs(qa["mean"] - qu["mean"]) < 0.35 * max(qa["std"], qu["std"]), (q, qa, qu)
        assert qa["low"] < qu["high"] and qu["low"] < qa["high"]


def _contact_only(vehicle, cases, px4):
    from dataclasses import replace

    import learnsynth as ls

    fl = ls.flights(vehicle, cases, seed=4, hover=False)
    return [replace(f, px4=px4) for f in fl]


def test_px4_s_thrust_model_is_the_curve_as_configured_and_zero_says_nothing():
    import learnsynth as ls

    from pushsafe.learn import learn

    t = ls.truth(0.9, 0.3, 0.0)
    cases = [(90, 5), (60, 10)]
    lv = learn(_contact_only(t, cases, {"thr_mdl_fac": 0.3, "hover_thrust": None}), ls.BELIEF,
               headroom=0.05)  # fmt: skip
    term = lv.prior.term("thrust_curve")
    assert term.dist == "truncnorm" and term.p("mean") == 0.3 and "THR_MDL_FAC" in term.reason
    assert any("THR_MDL_FAC = 0.3" in n for n in lv.notes)
    lv0 = learn(_contact_only(t, cases, {"thr_mdl_fac": 0.0, "hover_thrust": None}), ls.BELIEF,
                headroom=0.05)  # fmt: skip
    assert lv0.prior.term("thrust_curve").dist == "uniform"
    assert any("PX4's default" in n for n in lv0.notes)


def test_px4_s_hover_estimate_tells_the_ceiling_where_no_hover_window_does():
    """Contact windows alone leave the ceiling and the curve on a ridge; PX4's hover thrust
    estimate (the collective set-point in hover, in its own thrust units) cuts it."""
    import math

    import learnsynth as ls

    from pushsafe.learn import learn
    from pushsafe.statics import equilibrium

    t = ls.truth(0.85, 0.3, 0.0)
    cases = [(90, 5), (80, 10)]
    f = 0.3
    shares = []
    for b, p in cases:  # the truth's hover at each flight's link angle, through PX4's model
        th = equilibrium(t, math.radians(b - p), 0.0).thrust
        u = t.command(th)
        shares.append(float(np.mean(f * u**2 + (1 - f) * u)))
    without = learn(_contact_only(t, cases, None), ls.BELIEF, headroom=0.05)
    from dataclasses import replace

    fl = [
        replace(x, px4={"thr_mdl_fac": f, "hover_thrust": h})
        for x, h in zip(_contact_only(t, cases, None), shares, strict=True)
    ]
    with_h = learn(fl, ls.BELIEF, headroom=0.05)
    q0, q1 = without.quantities()["max_per_rotor"], with_h.quantities()["max_per_rotor"]
    assert q1.low <= 0.85 * ls.BELIEF.t_max <= q1.high
    assert (q1.high - q1.low) < 0.8 * (q0.high - q0.low)
    assert any("hover thrust estimate" in n and "(used)" in n for n in with_h.notes)
