"""pushsafe.learn on synthetic windows of known vehicles (no simulator, no files)."""

from __future__ import annotations

import math
from dataclasses import replace

import learnsynth as ls
import numpy as np
import pytest
from scipy import stats

from pushsafe.errors import PushsafeError
from pushsafe.learn import Flight, Headroom, Window, default_prior, learn, load_prior
from pushsafe.learn.forward import _design
from pushsafe.learn.likelihood import _Space
from pushsafe.learn.model import (
    _Design,
    _Likelihood,
    curve_command,
    roll_direction,
    shortest_interval,
)
from pushsafe.learn.prior import PARAMETERS, PriorError
from pushsafe.outcomes import Outcome
from pushsafe.platform import ThrustCurve
from pushsafe.statics import equilibrium

CASES = [(80, 15), (60, 10), (90, 10), (30, 5)]


def _inside(q, value):
    return q.low <= value <= q.high


@pytest.fixture(scope="module")
def learned():
    """A truth unlike the belief, learned from four flights (a hover and a push each)."""
    tr = ls.truth(0.85, 0.3, 0.008)
    return tr, learn(ls.flights(tr, CASES, seed=1), ls.BELIEF, headroom=0.05)


def test_curve_command_inverts_the_thrust_curve():
    rng = np.random.default_rng(0)
    k = rng.uniform(0, 1, 200)
    u = rng.uniform(0, 1.3, 200)
    r = (1 - k) * u + k * u * u
    assert np.allclose(curve_command(r, k), u, atol=1e-12)
    assert np.allclose(curve_command(r, 0.0), r)  # proportional: the share itself
    assert float(curve_command(0.4, 0.3)) == pytest.approx(float(ThrustCurve(0.3).command(0.4)))


def test_prior_densities_are_scipys():
    prior = default_prior(ls.BELIEF)
    for t in prior.terms:
        if t.fixed:
            continue
        lo, hi = t.support
        x = np.linspace(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), 301)
        ours, theirs = t.logpdf(x), t._frozen.logpdf(x)
        assert np.array_equal(np.isfinite(ours), np.isfinite(theirs)), t.name
        fin = np.isfinite(ours)
        assert np.allclose(ours[fin], theirs[fin], atol=1e-12), t.name


def test_designs_are_the_statics_of_each_offset_and_the_log_prior_the_terms_sum():
    """The design tables (their platforms built once per grid and kept) are the statics of
    the platform at each CoM offset, built anew; the log prior is every term's density
    summed, a fixed term's 0 included, and -inf outside a support."""
    p = ls.BELIEF
    grid = np.linspace(-0.01, 0.02, 7)
    pts = [(math.radians(80), math.radians(15)), (math.radians(-60), math.radians(-10))]
    b, f = np.array([q[0] for q in pts]), np.array([q[1] for q in pts])
    for _ in range(2):  # the second call is served by the kept platforms
        d = _design(p, pts, grid, "consistent")
        for j, c in enumerate(grid):
            anew = equilibrium(replace(p, com_offset=float(c)), b, f, "consistent").thrust
            assert np.array_equal(d.thrust[:, j, :], anew)
    other = replace(p, mass=p.mass * 1.1)  # another platform is another table
    assert not np.array_equal(_design(other, pts, grid, "consistent").thrust, d.thrust)

    prior = default_prior(p)
    space = _Space(prior)
    assert any(t.fixed for t in prior.terms) and any(not t.fixed for t in prior.terms)
    x = np.array(
        [prior.term(n).rvs(50, np.random.default_rng(i)) for i, n in enumerate(PARAMETERS)]
    )
    whole = sum(prior.term(n).logpdf(x[i]) for i, n in enumerate(PARAMETERS))
    assert np.array_equal(space.log_prior(x), whole)
    free = PARAMETERS.index(prior.free[0])
    x[free, 0] = prior.term(prior.free[0]).support[1] + 1.0
    assert space.log_prior(x)[0] == -np.inf and np.all(np.isfinite(space.log_prior(x)[1:]))


def test_likelihood_is_the_full_gaussian():
    """The per-mode evaluation equals the multivariate normal with the full covariance
    (windows of two kinds, each kind with its own shared offset)."""
    rng = np.random.default_rng(3)
    p = ls.BELIEF
    n, w = p.n_rotors, 5
    thrust = rng.uniform(4, 7, (w, 1, n))
    u_meas = thrust[:, 0] / p.t_max + rng.normal(0, 0.01, (w, n))
    kind = np.array([0, 1, 0, 0, 1])
    lik = _Likelihood(
        p.t_max,
        roll_direction(p),
        _Design(np.array([0.0]), thrust),
        u_meas,
        (np.flatnonzero(kind == 0), np.flatnonzero(kind == 1)),
        _Design(np.array([0.0]), np.zeros((0, 1, n))),
        np.zeros((0, n)),
        np.zeros(0),
        np.zeros(0),
        0.01,
    )
    s, k, c, sig, ta, td, te = 1.0, 0.0, 0.0, 0.004, 0.006, 0.003, 0.002
    x = np.array([[s], [k], [c], [sig], [ta], [td], [te]])
    ours = float(lik(x)[0])
    d = roll_direction(p)
    block = sig**2 * np.eye(n) + ta**2 * np.ones((n, n)) + td**2 * np.outer(d, d)
    same = (kind[:, None] == kind[None, :]).astype(float)
    cov = np.kron(np.eye(w), block) + te**2 * np.kron(same, np.eye(n))
    r = (u_meas - thrust[:, 0] / p.t_max).ravel()
    full = stats.multivariate_normal(np.zeros(w * n), cov).logpdf(r)
    assert ours == pytest.approx(full, rel=1e-10)
    # and the groups matter: one shared offset for all five is another likelihood
    one = replace(lik, groups=(np.arange(w),))
    assert float(one(x)[0]) != pytest.approx(full, rel=1e-6)


def test_a_vehicle_unlike_its_file_is_learned(learned):
    tr, lv = learned
    q = lv.quantities()
    assert _inside(q["max_per_rotor"], tr.t_max)
    assert _inside(q["thrust_curve"], tr.thrust_curve.k)
    assert _inside(q["com_offset_y"], tr.com_offset)
    # and the belief is excluded: the data moved it
    assert not _inside(q["max_per_rotor"], ls.BELIEF.t_max)
    assert not _inside(q["com_offset_y"], 0.0)
    for name in ("max_per_rotor", "thrust_curve", "com_offset_y"):
        assert q[name].told == "learned", name


def test_more_flights_narrow_the_ceiling(learned):
    tr, lv4 = learned
    lv1 = learn(ls.flights(tr, CASES[:1], seed=1), ls.BELIEF, headroom=0.05)
    w1 = lv1.quantities()["max_per_rotor"]
    w4 = lv4.quantities()["max_per_rotor"]
    assert w4.high - w4.low < 0.7 * (w1.high - w1.low)
    assert _inside(w1, tr.t_max)


def test_hover_alone_cannot_separate_ceiling_and_curve(learned):
    """All rotors at one load (no link mass, hovers only): only the thrust at that command is fixed."""
    belief = replace(ls.BELIEF, m_e=0.0)
    tr = replace(belief, t_max=0.9 * belief.t_max, thrust_curve=ThrustCurve(0.3))
    rng = np.random.default_rng(0)
    fl = []
    for b, f in CASES:  # without a link mass every hover is one load
        hov = tuple(w for w in ls.windows(tr, b, f, rng) if w.kind == "hover")
        fl.append(Flight(b, f, Outcome.SUCCESS, "", None, "hover only", hov))
    lv = learn(fl, belief, headroom=0.05)
    q = lv.quantities()
    assert q["thrust_curve"].told != "learned"
    with_pushes = learned[1].quantities()["max_per_rotor"]
    width = q["max_per_rotor"].high - q["max_per_rotor"].low
    assert width > 5 * (with_pushes.high - with_pushes.low)
    assert _inside(q["max_per_rotor"], tr.t_max) and _inside(q["thrust_curve"], 0.3)
    assert any("told only together" in n for n in lv.notes)
    # what the hover did fix: the thrust at the hover command is the weight share
    u_h = np.mean([fl[i].windows[0].u for i in range(len(fl))])
    t_at_u = lv.draws[0] * belief.t_max * ((1 - lv.draws[1]) * u_h + lv.draws[1] * u_h**2)
    assert np.std(t_at_u) < 0.01 * np.mean(t_at_u)
    assert np.mean(t_at_u) == pytest.approx(belief.total_weight / 4, rel=0.01)


def test_a_saturation_lowers_the_ceiling_and_a_tip_slip_says_nothing():
    prior_mean = default_prior(ls.BELIEF).term("thrust_scale").mean()
    sat = learn([Flight(60, 15, Outcome.FAILED, "rotor saturation")], ls.BELIEF, headroom=0.05)
    slip = learn([Flight(60, 15, Outcome.FAILED, "tip slip")], ls.BELIEF, headroom=0.05)
    ok = learn([Flight(60, 15, Outcome.SUCCESS)], ls.BELIEF, headroom=0.05)
    share = float(np.max(equilibrium(ls.BELIEF, math.radians(60), math.radians(15)).thrust))
    share /= ls.BELIEF.t_max
    s_sat, s_slip, s_ok = (lv.mean()["thrust_scale"] for lv in (sat, slip, ok))
    assert s_sat < prior_mean - 0.05 and s_ok > prior_mean
    # a saturation puts most of the ceiling below the demand plus the headroom (a soft edge:
    # without logs the noise of a command is the prior's)
    edge = share / 0.95 + 0.05
    prior_below = default_prior(ls.BELIEF).term("thrust_scale")._frozen.cdf(edge)
    assert np.mean(sat.draws[0] < edge) > max(0.6, 3 * prior_below)
    assert np.mean(ok.draws[0] < edge) < prior_below
    se = 3 * np.std(slip.draws[0]) / math.sqrt(200)  # a generous Monte Carlo bound
    assert abs(s_slip - prior_mean) < se + 0.01
    assert any("says nothing" in n for n in slip.notes)


def test_predictions_grow_with_the_load(learned):
    _, lv = learned
    preds = lv.predict([(60, 5), (60, 10), (60, 15), (30, 10)])
    cmd = [p.command for p in preds]
    pf = [p.p_failure for p in preds]
    assert cmd[0] < cmd[1] < cmd[2]
    assert pf[0] <= pf[1] <= pf[2] and pf[0] < 0.01
    assert pf[3] > 0.99  # (30, 10): the truth's demand beyond its ceiling
    for p in preds:
        assert p.command_low < p.command < p.command_high
    out = lv.predict([(10, 15)])[0]
    assert out.p_failure is None and "domain" in out.note


def test_per_rotor_headroom_decides_which_rotor_is_critical():
    """A rotor with room to spare is not critical even where its static share is the largest."""
    tr = ls.truth(0.9, 0.0, 0.0)
    lv = learn(ls.flights(tr, CASES[:2], seed=2), ls.BELIEF, headroom=0.05)
    t = equilibrium(ls.BELIEF, math.radians(60), math.radians(10)).thrust
    top = np.flatnonzero(t >= t.max() - 1e-9)  # the loaded rotors (a symmetric pair)
    room = np.full(4, 0.02)
    room[top] = 0.0
    p0 = replace(lv, headroom=Headroom(((60.0, 10.0, tuple(room)),), 0.05)).predict([(60, 10)])[0]
    room[[i for i in range(4) if i not in top]] = 0.3
    p1 = replace(lv, headroom=Headroom(((60.0, 10.0, tuple(room)),), 0.05)).predict([(60, 10)])[0]
    assert p0.rotor - 1 in top and p0.headroom < 0.01
    assert p1.rotor - 1 not in top and p1.p_failure > p0.p_failure
    assert p1.command_limit < p0.command_limit


def test_same_seed_same_posterior_and_the_seed_matters(learned):
    tr, lv = learned
    fl = ls.flights(tr, CASES, seed=1)
    again = learn(fl, ls.BELIEF, headroom=0.05)
    assert np.array_equal(again.draws, lv.draws)
    other = learn(fl, ls.BELIEF, headroom=0.05, seed=1)
    assert not np.array_equal(other.draws, lv.draws)


def test_a_cases_prediction_is_its_own_whatever_is_predicted_with_it(learned):
    """The same case, alone, among others or in another order: the same prediction (the
    rig predicts the cases to run, which change as the plan does)."""
    _, lv = learned
    alone = lv.predict([(60, 10)])[0]
    for others in ([(60, 10), (80, 15)], [(30, 5), (90, 10), (60, 10)], [(10, 10), (60, 10)]):
        got = {(p.beta_deg, p.phi_deg): p for p in lv.predict(others)}[(60, 10)]
        for name, want in vars(alone).items():  # to rounding (means over other shapes)
            have = vars(got)[name]
            if isinstance(want, float):
                assert have == pytest.approx(want, rel=1e-12, abs=1e-15), (others, name)
            else:
                assert have == want, (others, name)


def test_shortest_interval_reaches_a_bound():
    x = np.abs(np.random.default_rng(0).normal(0, 1, 20000))
    lo, hi = shortest_interval(x)
    assert lo < 0.01 and np.mean((x >= lo) & (x <= hi)) == pytest.approx(0.95, abs=0.002)
    assert hi < np.quantile(x, 0.975)


def test_learned_platform_and_uncertainty(learned, tmp_path):
    from pushsafe.learn.report import platform_toml
    from pushsafe.platform import load_platform
    from pushsafe.sampling import load_uncertainty, to_toml

    _, lv = learned
    p = lv.to_platform()
    m = lv.mean()
    assert p.t_max == pytest.approx(m["thrust_scale"] * ls.BELIEF.t_max)
    assert p.thrust_curve.k == pytest.approx(m["thrust_curve"])
    assert p.com_offset == pytest.approx(m["com_offset_y"])
    f = tmp_path / "learned.toml"
    f.write_text(platform_toml(p))
    back = load_platform(f)
    assert back.t_max == p.t_max and back.thrust_curve == p.thrust_curve
    assert back.com_offset == p.com_offset and back.rotors == p.rotors
    u = lv.to_uncertainty()
    g = tmp_path / "u.toml"
    g.write_text(to_toml(u))
    loaded = load_uncertainty(g)
    ts = loaded.get("thrust_scale")
    assert ts.p("mean") == pytest.approx(1.0, abs=1e-9)
    assert ts.p("std") == pytest.approx(np.std(lv.draws[0]) / m["thrust_scale"], rel=1e-9)
    assert loaded.get("friction") is not None  # the base's other quantities stay


def test_write_and_load_give_the_same_predictions(learned, tmp_path):
    from pushsafe.learn import LearnedVehicle

    _, lv = learned
    preds = lv.predict([(60, 15), (30, 5)])
    files = lv.write(tmp_path / "out", preds, figure=False)
    assert {p.name for p in files.values()} >= {"learned.toml", "learned-uncertainty.toml"}
    back = LearnedVehicle.load(tmp_path / "out")
    assert np.allclose(back.draws, lv.draws, rtol=0, atol=0)
    assert back.predict([(60, 15), (30, 5)]) == preds


def test_prior_file(tmp_path):
    f = tmp_path / "prior.toml"
    f.write_text('[thrust_curve]\ndist = "fixed"\nvalue = 0.3\n')
    prior = load_prior(f, ls.BELIEF)
    default = default_prior(ls.BELIEF)
    assert "thrust_curve" not in prior.free and len(prior.free) == len(default.free) - 1
    tr = ls.truth(0.85, 0.3, 0.0)
    lv = learn(ls.flights(tr, CASES[:2]), ls.BELIEF, prior, headroom=0.05)
    assert np.all(lv.draws[1] == 0.3)
    bad = {
        '[thrust_scale]\ndist = "uniform"\nlow = 0.3\nhigh = 1.2\n': "cannot carry the weight",
        '[wind]\ndist = "fixed"\nvalue = 1\n': "unknown quantity",
        '[thrust_curve]\ndist = "uniform"\nlow = 0.5\nhigh = 0.2\n': "must be below",
        '[command_noise]\ndist = "loguniform"\nlow = 0\nhigh = 0.2\n': "needs low > 0",
    }
    for text, words in bad.items():
        f.write_text(text)
        with pytest.raises(PriorError, match=words):
            load_prior(f, ls.BELIEF)


def test_no_flights_is_an_error():
    with pytest.raises(PushsafeError, match="at least one"):
        learn([], ls.BELIEF)


def test_saturation_reason_words():
    assert Flight(60, 15, Outcome.FAILED, "rotor saturation (rotors 2 (out))").saturation is True
    assert Flight(
        60, 15, Outcome.FAILED, "a rotor command stayed beyond its thrust limit"
    ).saturation
    assert Flight(60, 15, Outcome.FAILED, "tip slip (3 mm)").saturation is False
    assert Flight(60, 15, Outcome.FAILED, "").saturation is None
    assert Flight(60, 15, Outcome.SUCCESS, "rotor saturation").saturation is False


def test_a_failed_flights_contact_window_is_not_used():
    tr = ls.truth(0.85, 0.3, 0.0)
    rng = np.random.default_rng(0)
    good = ls.windows(tr, 60, 10, rng)
    wrong = tuple(
        Window(w.kind, w.t_start, w.t_end, w.phi0_deg, w.force_n, tuple(x + 0.1 for x in w.u), 9)
        if w.kind == "contact"
        else w
        for w in good
    )
    a = learn(
        [Flight(60, 10, Outcome.FAILED, "rotor saturation", None, "", wrong)],
        ls.BELIEF,
        headroom=0.05,
    )
    fits = a.window_fits()
    assert {f.used for f in fits if f.kind == "contact"} == {False}
    assert {f.used for f in fits if f.kind == "hover"} == {True}
