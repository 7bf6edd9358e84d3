"""Zones: tiling, end points are roots, agreement with point-wise classification."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from strategies import platforms

from pushsafe import DomainError, equilibrium
from pushsafe.zones import (
    CODE_CRITICAL,
    Zone,
    ZoneSettings,
    checked_rotors,
    classify,
    integer_degree_zones,
    read_zone_table,
    zone_at,
    zone_intervals,
)

settings_kw = dict(deadline=None)
etas = st.floats(0.3, 0.9)
models = st.sampled_from(["consistent", "paper"])
rotor_choices = st.sampled_from(["all", "outer"])
betas = st.floats(0.02, math.pi / 2)


def check_tiling(zi):
    pieces = zi.pieces()
    assert pieces[0][0] == 0.0
    assert pieces[-1][1] == pytest.approx(zi.beta0, abs=0)
    for (_, hi, z), (lo2, _, z2) in zip(pieces, pieces[1:], strict=False):
        assert hi == lo2  # no gap, no overlap
        assert z != z2  # adjacent intervals of one zone are merged
    for lo, hi, _ in pieces:
        assert lo < hi


def rotor_fn(p, beta0, model, i, level):
    return lambda phi: float(equilibrium(p, beta0, phi, model).thrust[i]) - level


def check_endpoints_are_roots(p, zi, eta, model, rotors):
    idx = checked_rotors(p, rotors)
    levels = (p.t_min, eta * p.t_max, p.t_max)
    for _, hi, _ in zi.pieces()[:-1]:
        # some checked rotor crosses some level there, and a bracketing root
        # finder started around the end point lands on it within 1e-9 rad
        eq = equilibrium(p, zi.beta0, hi, model)
        gaps = [(abs(eq.thrust[i] - lv), i, lv) for i in idx for lv in levels]
        gap, i, lv = min(gaps)
        assert gap < 1e-9 * p.t_max
        f = rotor_fn(p, zi.beta0, model, i, lv)
        d = 1e-6
        lo_, hi_ = max(hi - d, 0.0), min(hi + d, zi.beta0 * (1 - 1e-12))
        if f(lo_) * f(hi_) < 0:
            root = brentq(f, lo_, hi_, xtol=1e-15)
            assert abs(root - hi) <= 1e-9


@settings(max_examples=60, **settings_kw)
@given(platforms(n_rotors=4), betas, etas, models, rotor_choices)
def test_quadrotor_zones_tile_and_end_at_roots(p, beta0, eta, model, rotors):
    if rotors == "outer" and p.outer_rotors.size == 0:
        return
    zi = zone_intervals(p, beta0, ZoneSettings(eta, model, rotors))
    check_tiling(zi)
    check_endpoints_are_roots(p, zi, eta, model, rotors)
    # point-wise classification agrees away from the end points
    phi = np.linspace(0, beta0, 97, endpoint=False)
    codes = classify(p, np.full_like(phi, beta0), phi, ZoneSettings(eta, model, rotors))
    ends = np.array([hi for _, hi, _ in zi.pieces()])
    for f, c in zip(phi, codes, strict=True):
        if np.min(np.abs(ends - f)) > 1e-9:
            assert zi.zone_of(f) is Zone.from_code(c)


@settings(max_examples=8, **settings_kw)
@given(platforms(n_rotors=6), st.floats(0.2, math.pi / 2), etas)
def test_min_max_zones_for_hexarotors(p, beta0, eta):
    zi = zone_intervals(p, beta0, ZoneSettings(eta))
    check_tiling(zi)
    phi = np.linspace(0, beta0, 23, endpoint=False)
    codes = classify(p, np.full_like(phi, beta0), phi, ZoneSettings(eta))
    ends = np.array([hi for _, hi, _ in zi.pieces()])
    for f, c in zip(phi, codes, strict=True):
        if np.min(np.abs(ends - f)) > 1e-6:
            assert zi.zone_of(f) is Zone.from_code(c)


@settings(max_examples=60, **settings_kw)
@given(platforms(n_rotors=4), betas, st.floats(0.0, 0.98), etas, models, rotor_choices)
def test_mirrored_angles_have_the_same_zone(p, beta0, frac, eta, model, rotors):
    if rotors == "outer" and (p.outer_rotors.size == 0 or not np.any(p.py > 0)):
        return
    phi0 = beta0 * frac
    zs = ZoneSettings(eta, model, rotors)
    # a mirrored push on the platform is the push on the mirrored platform
    a = classify(p.mirrored(), beta0, phi0, zs)
    b = classify(p, -beta0, -phi0, zs)
    assert a == b
    if p.lever_arm is not None:  # a symmetric layout is its own mirror image
        assert classify(p, beta0, phi0, zs) == a
    both = classify(p, np.array([-beta0, -beta0]), np.array([-phi0, -phi0]), zs)
    assert both.tolist() == [a, a]


def test_vector_and_scalar_agree(paper):
    bs = np.radians([10, 30, 60, 80, 90])
    many = zone_intervals(paper, bs)
    for b, zi in zip(bs, many, strict=True):
        assert zi == zone_intervals(paper, b)


#: The paper's printed inputs (Sec. III-B, V-A): masses kg, lengths m, g m/s^2, T_max N.
PAPER_INPUTS = {"mass": 2.1, "m_e": 0.1, "b1": 0.113, "b2": 0.593, "lever_arm": 0.266, "g": 9.8}
PAPER_T_MAX = 8.8


def _printed_t_out(beta: float, phi: float) -> float:
    """T_out of the paper's printed eqs., written here from the paper, not from pushsafe.

    Equilibrium (eqs. z, y, torque): f_e = G_t sin(phi0)/sin(beta0 - phi0),
    T_sum = G_t sin(beta0)/sin(beta0 - phi0), tau_x = f_e l_e - m_e g l_Ge with
    l_e = b1 sin(alpha0), alpha0 = beta0 - phi0, l_Ge = b2 sin(beta0) + b1 sin(phi0);
    printed eq. (tout): T_out = T_sum/4 + tau_x / (2 |r^B|).
    """
    k = PAPER_INPUTS
    g_t = (k["mass"] + k["m_e"]) * k["g"]
    f_e = g_t * math.sin(phi) / math.sin(beta - phi)
    t_sum = g_t * math.sin(beta) / math.sin(beta - phi)
    l_e = k["b1"] * math.sin(beta - phi)
    l_ge = k["b2"] * math.sin(beta) + k["b1"] * math.sin(phi)
    tau = f_e * l_e - k["m_e"] * k["g"] * l_ge
    return t_sum / 4 + tau / (2 * k["lever_arm"])


def _first_crossing(f, lo: float, hi: float, n: int = 20_000) -> float:
    """The first root of ``f`` in ``[lo, hi)``: a dense scan for the sign change, then brentq."""
    xs = np.linspace(lo, hi, n, endpoint=False)
    ys = np.array([f(x) for x in xs])
    k = int(np.flatnonzero(np.sign(ys[1:]) != np.sign(ys[:-1]))[0])
    return brentq(f, xs[k], xs[k + 1], xtol=1e-14)


def test_papers_formula_with_t_out_reproduces_modelmd_boundaries(paper):
    """docs/model.md records the printed formula + T_out criterion boundaries: 1.4 ... 20.2 deg.

    Each is solved here independently: T_out(phi0) = 0.7 T_max on the printed formula.
    """
    for key, value in PAPER_INPUTS.items():
        assert getattr(paper, key) == value, key  # the preset holds the paper's numbers
    assert paper.t_max == PAPER_T_MAX
    betas = [10, 30, 60, 80, 90]
    zis = zone_intervals(paper, np.radians(betas), ZoneSettings(0.7, "paper", "outer"))
    got = [math.degrees(zi.safe[0][1]) for zi in zis]
    want = []
    for b in map(math.radians, betas):
        assert _printed_t_out(b, 0.0) < 0.7 * PAPER_T_MAX  # phi0 = 0 is safe for T_out
        want.append(
            math.degrees(
                _first_crossing(lambda f, b=b: _printed_t_out(b, f) - 0.7 * PAPER_T_MAX, 0, b)
            )
        )
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)
    np.testing.assert_allclose(want, [1.4, 4.8, 11.5, 17.0, 20.2], atol=0.05)  # model.md's


def test_t_in_breaks_the_t_out_only_criterion(paper):
    """With the printed formula, T_in at phi0 = 0 is above 0.7 T_max from beta0 = 60 deg."""
    for b in (60, 80, 90):
        zi = zone_intervals(paper, math.radians(b), ZoneSettings(0.7, "paper", "all"))
        assert zi.zone_of(0.0) is Zone.CRITICAL
        zo = zone_intervals(paper, math.radians(b), ZoneSettings(0.7, "paper", "outer"))
        assert zo.zone_of(0.0) is Zone.SAFE


def test_risk_is_phi_over_upper_critical_bound(paper):
    zi = zone_intervals(paper, math.radians(60))
    lo, hi = zi.critical[0]
    phi = 0.5 * (lo + hi)
    assert zi.risk(phi) == pytest.approx(phi / hi)
    assert zi.risk(hi * 0.999) <= 1
    assert zi.risk(0.0) is None  # safe: no risk


def test_integer_degrees_follow_the_intervals(paper):
    zi = zone_intervals(paper, math.radians(60))
    runs = integer_degree_zones(zi)
    covered = sorted(d for z in runs for a, b in runs[z] for d in range(a, b + 1))
    assert covered == list(range(60))
    for z, rr in runs.items():
        for a, b in rr:
            for d in range(a, b + 1):
                assert zone_at(paper, math.radians(60), math.radians(d)) is z


def test_classify_map_codes(paper):
    b, f = np.meshgrid(np.radians(np.linspace(1, 90, 50)), np.radians(np.linspace(0, 90, 50)))
    codes = classify(paper, b, f)
    assert codes.shape == b.shape
    assert set(np.unique(codes)) == {-1, 0, 1, 2}
    assert np.all(codes[f >= b] == -1)
    assert np.any(codes == CODE_CRITICAL)


def test_bad_inputs(paper):
    with pytest.raises(DomainError):
        zone_intervals(paper, 0.0)
    with pytest.raises(DomainError):
        zone_intervals(paper, [1.0, 2.0])
    with pytest.raises(ValueError, match="eta"):
        zone_intervals(paper, 1.0, ZoneSettings(eta=0.95))
    with pytest.raises(ValueError, match="rotors"):
        zone_intervals(paper, 1.0, ZoneSettings(rotors="inner"))
    with pytest.raises(ValueError, match="model"):
        ZoneSettings(model="printed")
    # the loose values earlier versions took are refused, not read as something else
    with pytest.raises(TypeError, match="ZoneSettings"):
        zone_intervals(paper, 1.0, 0.7)
    with pytest.raises(TypeError, match="ZoneSettings"):
        classify(paper, 1.0, 0.1, {"eta": 0.7})
    with pytest.raises(DomainError):
        zone_at(paper, math.radians(30), math.radians(30))


def test_shipped_table_equals_shared_table(shared):
    ours = read_zone_table("paper")
    theirs = read_zone_table(shared / "data" / "paper" / "table1.csv")
    assert ours.rows == theirs.rows


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("beta_deg,safe_from_deg\n10,0\n", "needs the columns"),
        (
            "beta_deg,safe_from_deg,safe_to_deg,critical_from_deg,critical_to_deg\n10,0,x,2,4\n",
            "non-numeric",
        ),
        (
            "beta_deg,safe_from_deg,safe_to_deg,critical_from_deg,critical_to_deg\n10,0,5,2,4\n",
            "inconsistent",
        ),
        ("beta_deg,safe_from_deg,safe_to_deg,critical_from_deg,critical_to_deg\n", "no data rows"),
    ],
)
def test_bad_zone_tables(tmp_path, text, words):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=words) as info:
        read_zone_table(path)
    assert str(path) in str(info.value)
