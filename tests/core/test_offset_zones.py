"""Zones and design of a vehicle whose CoM is off the frame's centre (issue 15, item 1).

The zones' closed-form roots must stay roots with the offset's extra torque,
the point-wise classification must agree with the intervals, and a mirrored
push must be the push of the mirrored platform (the offset changes side).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import platforms

from pushsafe import equilibrium, load_platform
from pushsafe.design import design
from pushsafe.zones import Zone, ZoneSettings, checked_rotors, classify, zone_intervals

shares = st.floats(-0.25, 0.25)  # of the frame radius: the platform check's range
betas = st.floats(0.05, math.pi / 2)
HEXAROTOR = Path(__file__).resolve().parents[2] / "examples" / "hexarotor.toml"


def offset(p, share):
    return replace(p, com_offset=share * p.frame_radius)


def check(p, zi, eta, model, rotors, beta_signed):
    pieces = zi.pieces()
    assert pieces[0][0] == 0.0 and pieces[-1][1] == zi.beta0
    idx = checked_rotors(p, rotors, math.copysign(1.0, beta_signed))
    levels = (p.t_min, eta * p.t_max, p.t_max)
    sign = math.copysign(1.0, beta_signed)
    for (_, hi, z), (lo2, _, z2) in zip(pieces, pieces[1:], strict=False):
        assert hi == lo2 and z != z2
        # an end is where a checked rotor's thrust meets a level, to machine precision
        t = equilibrium(p, beta_signed, sign * hi, model).thrust
        assert min(abs(t[i] - lv) for i in idx for lv in levels) < 1e-9 * p.t_max
    phi = np.linspace(0, zi.beta0, 61, endpoint=False)
    codes = classify(
        p, np.full_like(phi, beta_signed), sign * phi, ZoneSettings(eta, model, rotors)
    )
    ends = np.array([hi for _, hi, _ in pieces])
    for f, c in zip(phi, codes, strict=True):
        if np.min(np.abs(ends - f)) > 1e-9:
            assert zi.zone_of(f) is Zone.from_code(c)


@settings(max_examples=60, deadline=None)
@given(
    platforms(n_rotors=4),
    shares,
    betas,
    st.floats(0.3, 0.9),
    st.sampled_from(["consistent", "paper"]),
    st.sampled_from(["all", "outer"]),
    st.booleans(),
)
def test_quadrotor_zones_with_an_offset_end_at_roots(p, share, beta0, eta, model, rotors, neg):
    p = offset(p, share)
    if rotors == "outer" and (p.outer_rotors.size == 0 or not np.any(p.frame_py > 0)):
        return
    b = -beta0 if neg else beta0
    check(p, zone_intervals(p, b, ZoneSettings(eta, model, rotors)), eta, model, rotors, b)


@settings(max_examples=15, deadline=None)
@given(
    st.sampled_from([6, 8]).flatmap(lambda n: platforms(n_rotors=n)), shares, betas, st.booleans()
)
def test_min_max_zones_with_an_offset_end_at_roots(p, share, beta0, neg):
    p = offset(p, share)
    b = -beta0 if neg else beta0
    check(p, zone_intervals(p, b, ZoneSettings(0.7)), 0.7, "consistent", "all", b)


def test_negative_beta_is_the_mirrored_platforms_zone(paper):
    p = replace(paper, com_offset=0.012)
    b = math.radians(60)
    assert zone_intervals(p, -b) == zone_intervals(p.mirrored(), b)
    # the sides differ: towards the surface the offset loads the inner rotors
    assert zone_intervals(p, -b) != zone_intervals(p, b)
    # a mirror-symmetric vehicle without offset has one answer for both sides
    assert zone_intervals(paper, -b) == zone_intervals(paper, b)
    hexa = load_platform(HEXAROTOR)
    assert zone_intervals(hexa, [-b, b])[0] == zone_intervals(hexa, b)


def test_design_honours_the_offset_through_the_statics(paper):
    """The roll for a force is the force balance's (no offset in it); the rotors are not."""
    p = replace(paper, com_offset=0.015)
    a, b = design(paper, 60, 5.0), design(p, 60, 5.0)
    assert b.phi_deg == a.phi_deg
    pred = equilibrium(p, math.radians(60), math.radians(b.phi_deg))
    np.testing.assert_allclose(b.rotor_thrust_n, pred.thrust, rtol=1e-12)
    assert not np.allclose(a.rotor_thrust_n, b.rotor_thrust_n, rtol=0.01)


def test_zones_in_newtons_do_not_depend_on_the_thrust_curve(paper):
    """T_max is the thrust at full command whatever the curve: the curve only maps to commands."""
    curved = replace(paper, thrust_curve=0.5)
    b = math.radians(80)
    assert zone_intervals(curved, b) == zone_intervals(paper, b)
    eq = equilibrium(curved, b, math.radians(10))
    u = curved.command(eq.thrust)
    np.testing.assert_allclose(curved.thrust_at(u), eq.thrust, rtol=1e-12)
    assert np.all(u > eq.thrust / curved.t_max)  # convex: more command than the share
    assert curved.command(curved.t_max) == pytest.approx(1.0, abs=1e-15)
