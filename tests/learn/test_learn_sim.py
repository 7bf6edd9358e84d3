"""Learning against the simulator: a truth unlike the belief, flown, logged, learned.

The truth's logs are written the way ``pushsafe simulate --export csv`` writes
them; the learner never sees the truth, only the belief (the paper's
platform) and the logs. Slow: each test flies episodes.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import learnsynth as ls
import numpy as np
import pytest

from pushsafe.learn import learn, measure_headroom, read_flights
from pushsafe.learn.report import platform_toml
from pushsafe.platform import ThrustCurve
from pushsafe.sim.episode import run_episode
from pushsafe.statics import equilibrium

pytest.importorskip("mujoco")
pytestmark = pytest.mark.slow

BELIEF = ls.BELIEF
CASES = [(80, 15), (60, 10), (90, 10), (30, 5)]


@pytest.fixture(scope="module")
def flown(tmp_path_factory, cli):
    """A truth (85 % ceiling, curve 0.2, CoM 10 mm towards the surface) flown at CASES."""
    root = tmp_path_factory.mktemp("truth")
    truth = replace(
        BELIEF, t_max=0.85 * BELIEF.t_max, thrust_curve=ThrustCurve(0.2), com_offset=0.01
    )
    spec = root / "truth.toml"
    spec.write_text(platform_toml(truth))
    rows = []
    for b, f in CASES:
        out = root / f"b{b}_f{f}"
        rc, _, err = cli(*["simulate", "--beta", b, "--phi", f, "--platform", spec, "--out", out,
             "--export", "csv", "--no-render", "--format", "json"]
        )  # fmt: skip
        assert rc == 0, err
        rows.append((b, f, out))
    manifest = root / "flights.csv"
    with manifest.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["beta_deg", "phi_deg", "outcome", "wrench", "attitude", "motors"])
        for b, f, out in rows:
            w.writerow([b, f, "success", out / "wrench.csv", out / "attitude.csv",
                        out / "motors.csv"])  # fmt: skip
    headroom = measure_headroom(BELIEF, CASES + [(60, 15)], cache=root / "cache")
    return truth, read_flights(manifest), headroom


def test_the_truth_lies_in_the_intervals_and_more_flights_narrow_them(flown):
    truth, flights, headroom = flown
    one = learn(flights[:1], BELIEF, headroom=headroom).quantities()
    four = learn(flights, BELIEF, headroom=headroom).quantities()
    for name, value in (
        ("max_per_rotor", truth.t_max),
        ("thrust_curve", truth.thrust_curve.k),
        ("com_offset_y", truth.com_offset),
    ):
        q = four[name]
        assert q.low <= value <= q.high, (name, value, q)
        assert q.high - q.low < one[name].high - one[name].low, name
    # and the belief's ceiling is ruled out
    assert not four["max_per_rotor"].low <= BELIEF.t_max <= four["max_per_rotor"].high


def test_the_cases_left_are_predicted_as_the_truth_flies_them(flown):
    """Unflown cases, one the truth holds and ones it cannot: the learned vehicle says which,
    before they fly (P(failure) against the truth's simulated outcome)."""
    truth, flights, headroom = flown
    lv = learn(flights, BELIEF, headroom=headroom)
    cases = [(60, 15), (60, 5), (30, 10)]
    pred = lv.predict(cases)
    seen = set()
    for (b, f), p in zip(cases, pred, strict=True):
        ep = run_episode(truth, b, f)
        seen.add(ep.outcome.ok)
        if ep.outcome.ok:
            assert p.p_failure < 0.5, (b, f, p)
        else:
            assert ep.outcome.value == "rotor saturation" and p.p_failure > 0.5, (b, f, p)
        # the predicted command is the one the truth logs (its largest, median of the hold)
        if ep.outcome.ok:
            u = np.max(truth.command(np.asarray(ep.rotor_thrust_measured)))
            assert p.command_low - 0.01 <= u <= p.command_high + 0.01
    assert seen == {True, False}


def test_the_headroom_predicts_where_a_vehicle_with_another_com_saturates(tmp_path):
    """The per-rotor room measured on the belief puts the saturating ceiling of a vehicle whose
    CoM sits 15 mm off within 2 %: 2 % above it holds, 2 % below saturates."""
    case = (60, 15)
    hr = measure_headroom(BELIEF, [case], cache=tmp_path)
    room = np.array(hr.cases[0][2]) * BELIEF.t_max
    for c in (-0.015, 0.015):
        tr = replace(BELIEF, com_offset=c)
        t = equilibrium(tr, math.radians(case[0]), math.radians(case[1])).thrust
        ceiling = float(np.max(t + room))
        assert run_episode(replace(tr, t_max=1.02 * ceiling), *case).outcome.ok
        low = run_episode(replace(tr, t_max=0.98 * ceiling), *case)
        assert low.outcome.value == "rotor saturation"
    # measured once: the second call reads the cache
    seen = []
    measure_headroom(BELIEF, [case], cache=tmp_path, on_case=lambda b, f, hit: seen.append(hit))
    assert seen == [True]


def test_learn_simulate_uses_the_one_estimator(flown, tmp_path, cli):
    """``learn --simulate``: the simulator's P(failure) under the learned platform and uncertainty,
    k/n with the estimator's Jeffreys interval, beside the statics' prediction."""
    truth, flights, _ = flown
    manifest = tmp_path / "one.csv"
    f = flights[0]
    manifest.write_text(
        "beta_deg,phi_deg,outcome,wrench,attitude,motors\n"
        f"{f.beta_deg:g},{f.phi_deg:g},success,{f.logs.wrench},{f.logs.attitude},{f.logs.motors}\n"
    )
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n90,10\n")
    rc, out, err = cli(*["learn", manifest, "--headroom", "0.05", "--cases", cases, "--simulate", "--samples",
         "2", "--format", "json"]
    )  # fmt: skip
    assert rc == 0, err
    import json

    sim = json.loads(out)["p_failure_simulated"]
    assert [(s["beta_deg"], s["phi_deg"], s["samples"]) for s in sim] == [(90.0, 10.0, 2)]
    assert sim[0]["backend"] == "sim" and sim[0]["interval"] == "95 % Jeffreys"
    assert sim[0]["uncertainty"] == "learned"


def test_learn_measures_the_headroom_once(flown, tmp_path, monkeypatch, cli):
    """``--headroom auto`` (the default): measured in the simulator for the cases, stated in the
    output, cached: the second run measures nothing."""
    import json

    _, flights, _ = flown
    monkeypatch.setenv("PUSHSAFE_CACHE_DIR", str(tmp_path / "cache"))
    f = flights[0]
    manifest = tmp_path / "one.csv"
    manifest.write_text(
        "beta_deg,phi_deg,outcome,wrench,attitude,motors\n"
        f"{f.beta_deg:g},{f.phi_deg:g},success,{f.logs.wrench},{f.logs.attitude},{f.logs.motors}\n"
    )
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n60,15\n")
    rc, out, err = cli(*["learn", manifest, "--cases", cases, "--format", "json"])
    assert rc == 0, err
    hr = json.loads(out)["headroom"]
    assert sorted((c["beta_deg"], c["phi_deg"]) for c in hr["cases"]) == [(60, 15), (80, 15)]
    assert "cached in" in hr["method"] and all(len(c["room"]) == 4 for c in hr["cases"])
    cached = list((tmp_path / "cache").glob("headroom-*.json"))
    assert len(cached) == 1
    stamp = cached[0].stat().st_mtime_ns
    rc, out2, _ = cli(*["learn", manifest, "--cases", cases, "--format", "json"])
    assert rc == 0 and json.loads(out2)["headroom"] == hr
    assert cached[0].stat().st_mtime_ns == stamp
