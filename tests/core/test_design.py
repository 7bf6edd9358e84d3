"""Force-first design: the roll for a force, its limits per surface, P(failure) at a point."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import platforms

from pushsafe.design import (
    design,
    design_at_roll,
    design_for,
    design_table,
    force_envelope,
    force_limits,
    roll_for_force,
)
from pushsafe.errors import PushsafeError
from pushsafe.sampling import Task, load_uncertainty
from pushsafe.statics import contact_force, equilibrium
from pushsafe.sweep.backends.static import StaticBackend
from pushsafe.sweep.estimate import design_failures, estimate_failures
from pushsafe.zones import Zone, ZoneSettings, zone_at, zone_intervals


@settings(max_examples=60, deadline=None)
@given(
    platforms(n_rotors=4),
    st.floats(1.0, 90.0),
    st.floats(0.01, 200.0),
)
def test_the_roll_for_a_force_gives_that_force_back(p, beta_deg, force):
    phi = float(roll_for_force(p, math.radians(beta_deg), force))
    assert 0 < phi < math.radians(beta_deg)
    f_e, t_sum = contact_force(p, math.radians(beta_deg), phi)
    assert f_e == pytest.approx(force, rel=1e-9)
    d = design(p, beta_deg, force)
    assert d.alpha_deg + d.phi_deg == pytest.approx(beta_deg, abs=1e-12)
    assert d.t_sum_n == pytest.approx(float(t_sum), rel=1e-12)
    # the thrusts balance the equilibrium they came from
    assert sum(d.rotor_thrust_n) == pytest.approx(d.t_sum_n, rel=1e-9)
    assert d.zone is zone_at(p, math.radians(beta_deg), math.radians(d.phi_deg))


def test_mirrored_surface_mirrors_the_roll(paper):
    a, b = design(paper, 60, 5), design(paper, -60, 5)
    assert b.phi_deg == pytest.approx(-a.phi_deg) and b.alpha_deg == pytest.approx(-a.alpha_deg)
    assert b.t_sum_n == pytest.approx(a.t_sum_n) and b.zone is a.zone
    assert sorted(b.rotor_thrust_n) == pytest.approx(sorted(a.rotor_thrust_n))


@pytest.mark.parametrize("model", ["consistent", "paper"])
@pytest.mark.parametrize("beta", [10.0, 30.0, 60.0, 80.0, 90.0])
def test_force_limits_are_the_zone_edges(paper, model, beta):
    zs = ZoneSettings(model=model)
    lim = force_limits(paper, beta, zs)
    zi = zone_intervals(paper, math.radians(beta), zs)
    eps = 1e-6
    assert lim.max_force_critical_n is not None
    assert design(paper, beta, lim.max_force_critical_n * (1 - eps), zs).zone in (
        Zone.SAFE,
        Zone.CRITICAL,
    )
    above = design(paper, beta, lim.max_force_critical_n * (1 + eps), zs)
    assert above.zone is Zone.FAILURE
    if lim.max_force_safe_n is not None:
        assert design(paper, beta, lim.max_force_safe_n * (1 - eps), zs).zone is Zone.SAFE
        assert design(paper, beta, lim.max_force_safe_n * (1 + eps), zs).zone is not (Zone.SAFE)
        assert lim.max_force_safe_n < lim.max_force_critical_n
    else:
        assert zi.zone_of(0.0) is not Zone.SAFE
    # every zone interval maps to a force interval, in order and without gaps
    pieces = sorted(lim.safe_forces_n + lim.critical_forces_n + lim.failure_forces_n)
    assert pieces[0][0] == 0.0 and math.isinf(pieces[-1][1])
    for (_, hi), (lo, _) in zip(pieces[:-1], pieces[1:], strict=True):
        assert hi == lo


def test_a_safe_band_after_a_critical_start_is_reported(paper):
    # paper model at a wall: the inner rotors make phi0 = 0 critical, a safe band follows
    zs = ZoneSettings(model="paper")
    lim = force_limits(paper, 90.0, zs)
    assert lim.max_force_safe_n is None
    assert lim.safe_forces_n and lim.safe_forces_n[0][0] > 0
    d = design(paper, 90.0, sum(lim.safe_forces_n[0]) / 2, zs)
    assert d.zone is Zone.SAFE
    assert "no force is safe from zero up" in d.to_table()
    assert "safe again in" in d.to_table()


def test_force_beyond_the_critical_zone_is_answered(paper):
    d = design(paper, 30, 1000.0)
    assert d.zone is Zone.FAILURE and d.risk is None
    assert max(d.rotor_share) > 1
    doc = d.to_dict()
    for key in (
        "phi_deg",
        "alpha_deg",
        "zone",
        "risk",
        "t_sum_n",
        "rotor_thrust_n",
        "max_force_safe_n",
        "max_force_critical_n",
    ):
        assert key in doc
    assert doc["zone"] == "failure" and doc["max_force_critical_n"] > 0


def test_critical_point_has_lambda_matching_the_intervals(paper):
    lim = force_limits(paper, 60)
    f = 0.5 * (lim.max_force_safe_n + lim.max_force_critical_n)
    d = design(paper, 60, f)
    assert d.zone is Zone.CRITICAL
    assert d.risk == pytest.approx(d.phi_deg / d.phi_u_deg)
    assert 0 < d.risk < 1
    assert d.phi_u_deg == pytest.approx(lim.phi_critical_deg)


@pytest.mark.parametrize("force", [0.0, -2.0, math.nan, math.inf, "4", True])
def test_bad_force_is_refused(paper, force):
    with pytest.raises(PushsafeError, match="force"):
        design(paper, 30, force)


@pytest.mark.parametrize("beta", [0.0, 91.0, -120.0, math.nan])
def test_bad_beta_is_refused(paper, beta):
    with pytest.raises(PushsafeError, match="beta"):
        design(paper, beta, 3.0)


def test_table_is_the_single_designs(paper):
    t = design_table(paper, [30, 60, 90], [2, 4, 6])
    for i, b in enumerate(t.betas_deg):
        for j, f in enumerate(t.forces_n):
            one = design(paper, b, f)
            assert t.point(i, j).to_dict() == one.to_dict()
        assert t.limits[i] == force_limits(paper, b)
    text = t.to_table()
    assert "alpha0" in text and len(text.splitlines()) == 2 + 2 + 3
    assert len(t.to_dict()["points"]) == 9


def test_design_at_roll_agrees_with_statics(paper):
    d = design_at_roll(paper, 60, 10)
    eq = equilibrium(paper, math.radians(60), math.radians(10))
    assert d.force_n == pytest.approx(float(eq.f_e))
    assert d.rotor_thrust_n == pytest.approx(eq.thrust.tolist())
    again = design(paper, 60, d.force_n)
    assert again.phi_deg == pytest.approx(10.0, abs=1e-9)
    with pytest.raises(PushsafeError):
        design_at_roll(paper, 30, 30)


def test_envelope_safe_below_critical_and_grows_with_eta(paper):
    env = force_envelope(paper, np.arange(5, 91, 5))
    ok = np.isfinite(env.max_force_safe_n)
    assert ok.all()
    assert np.all(env.max_force_safe_n < env.max_force_critical_n)
    wider = force_envelope(paper, np.arange(5, 91, 5), ZoneSettings(eta=0.85))
    assert np.all(wider.max_force_safe_n > env.max_force_safe_n)
    assert np.allclose(wider.max_force_critical_n, env.max_force_critical_n)
    doc = env.to_dict()
    assert len(doc["beta_deg"]) == len(doc["max_force_safe_n"]) == 18


# -- P(failure) at a point ----------------------------------------------------------
def failure_probability(platform, beta, phi, uncertainty=None, **kw):
    """The one estimator at one point."""
    return estimate_failures(platform, [(beta, phi)], uncertainty, **kw)[0]


def test_failure_probability_is_reproducible_and_states_its_model(paper):
    a = failure_probability(paper, 60, 20, samples=30, seed=3)
    b = failure_probability(paper, 60, 20, samples=30, seed=3)
    assert a == b
    # k counts the sweep's own episodes at that point: every outcome but success
    rows = StaticBackend().run(
        paper, load_uncertainty(), [Task(60.0, 20.0, i) for i in range(30)], 3
    )
    assert a.samples == 30 and a.failures == sum(r["outcome"] != "success" for r in rows)
    assert [r["mass_scale"] for r in a.episodes] == [r["mass_scale"] for r in rows]
    assert a.low <= a.p_failure <= a.high
    assert sum(n for _, n in a.outcomes) == 30
    assert a.failures == sum(n for w, n in a.outcomes if w != "success")
    text = a.describe()
    for word in ("static backend", "uncertainty default", "30 samples", "seed 3", "Jeffreys"):
        assert word in text
    assert a.to_dict()["ci95"] == [a.low, a.high] and "Jeffreys" in a.to_dict()["interval"]


def test_design_failures_is_the_estimator_at_each_point(paper):
    table = design_for(paper, [30, 60], [2, 4])
    got = design_failures(table, paper, "default", samples=20, seed=1)
    for p in got.points:
        one = failure_probability(paper, p.beta_deg, p.phi_deg, samples=20, seed=1)
        assert p.pfail == one
    assert "Jeffreys" in got.to_table() and "Wilson" not in got.to_table()


def test_failure_probability_tracks_the_zones(paper):
    lim = force_limits(paper, 60)
    deep = failure_probability(paper, 60, 55, samples=20)
    assert deep.failures == deep.samples
    low = failure_probability(paper, 60, 0.2 * lim.phi_safe_deg, samples=20)
    assert low.failures == 0


def test_failure_probability_reads_an_uncertainty_file(paper, tmp_path):
    f = tmp_path / "u.toml"
    f.write_text('[thrust_scale]\ndist = "fixed"\nvalue = 0.5\n')
    # half the thrust limit: even the hover point fails
    est = failure_probability(paper, 30, 1, f, samples=5)
    assert est.failures == 5 and str(f) in est.uncertainty
    f.write_text('[thrust_scale]\ndist = "fixed"\nvalue = 9\n')
    with pytest.raises(PushsafeError, match="thrust_scale"):
        failure_probability(paper, 30, 1, f)


@pytest.mark.parametrize(
    "kwargs",
    [{"samples": 0}, {"samples": 2.5}, {"seed": -1}, {"backend": "nope"}],
)
def test_failure_probability_refuses_bad_settings(paper, kwargs):
    with pytest.raises(PushsafeError):
        failure_probability(paper, 30, 5, **kwargs)
