"""Statics and allocation, checked by invariants: balance, closed form, mirror, domain."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import platforms

from pushsafe import DomainError, equilibrium
from pushsafe.statics import Allocator

angles = st.tuples(st.floats(0.02, math.pi / 2), st.floats(0.0, 0.98)).map(
    lambda bf: (bf[0], bf[0] * bf[1])
)


def world_residual(p, beta, phi, eq, tip=0.9):
    """Net force and moment on the whole vehicle + link, from 3-D geometry alone.

    World frame: x along the contact line, y horizontal towards the surface,
    z up, origin at the vehicle CoM. The body is rolled so that z_B = (0, sin
    phi, cos phi); the frame's centre, from which the file places the hubs and
    the joint, is ``com_offset`` behind the CoM along y_B. Forces: each
    rotor's thrust along z_B at its hub and its yaw moment km t z_B, both
    weights at their CoMs, and the surface's push -f_e n at the link tip.
    """
    zb = np.array([0.0, math.sin(phi), math.cos(phi)])
    yb = np.array([0.0, math.cos(phi), -math.sin(phi)])
    xb = np.array([1.0, 0.0, 0.0])
    n = np.array([0.0, math.sin(beta), math.cos(beta)])
    centre = -p.com_offset * yb
    joint = centre + p.b1 * zb
    force = np.zeros(3)
    moment = np.zeros(3)

    def add(f, at):
        nonlocal force, moment
        force = force + f
        moment = moment + np.cross(at, f)

    for r, t in zip(p.rotors, eq.thrust, strict=True):
        add(t * zb, centre + r.px * xb + r.py * yb)
        moment = moment + r.km * t * zb
    add(np.array([0, 0, -p.mass * p.g]), np.zeros(3))
    add(np.array([0, 0, -p.m_e * p.g]), joint + p.b2 * n)
    add(-eq.f_e * n, joint + tip * n)
    return force, moment


@settings(max_examples=150, deadline=None)
@given(platforms(), angles, st.booleans())
def test_thrusts_balance_every_force_and_torque(p, bf, mirrored):
    beta, phi = bf
    if mirrored:
        beta, phi = -beta, -phi
    eq = equilibrium(p, beta, phi)
    force, moment = world_residual(p, beta, phi, eq)
    scale = p.total_weight + abs(eq.f_e) + eq.t_sum
    assert np.max(np.abs(force)) < 1e-10 * scale
    assert np.max(np.abs(moment)) < 1e-10 * scale


@settings(max_examples=150, deadline=None)
@given(platforms(), angles, st.booleans(), st.floats(-0.25, 0.25), st.floats(0.3, 1.5))
def test_thrusts_balance_with_a_com_offset(p, bf, mirrored, share, tip):
    """The CoM off the frame's centre (up to a quarter of the frame radius, either side)."""
    p = replace(p, com_offset=share * p.frame_radius)
    beta, phi = bf
    if mirrored:
        beta, phi = -beta, -phi
    eq = equilibrium(p, beta, phi)
    force, moment = world_residual(p, beta, phi, eq, tip=tip)
    scale = p.total_weight + abs(eq.f_e) + eq.t_sum
    assert np.max(np.abs(force)) < 1e-10 * scale
    assert np.max(np.abs(moment)) < 1e-10 * scale * max(1.0, p.frame_radius)


def test_a_com_offset_moves_thrust_to_the_rotors_beside_it(paper):
    """Hovering (phi = 0 at a wall has no contact force): the rotors nearer the CoM carry more.

    With the link's weight removed the only torque about the CoM is the rotors',
    so thrust shares are in inverse proportion to the hubs' distances from the CoM.
    """
    p = replace(paper, m_e=0.0, com_offset=0.02)
    eq = equilibrium(p, math.radians(90), 0.0)
    near = eq.thrust[p.frame_py > 0]
    far = eq.thrust[p.frame_py < 0]
    a = p.lever_arm
    np.testing.assert_allclose(near / far, (a + 0.02) / (a - 0.02), rtol=1e-12)
    assert float(eq.f_e) == 0.0


@settings(max_examples=60, deadline=None)
@given(platforms(), angles, st.floats(-0.25, 0.25))
def test_a_mirrored_push_is_the_push_of_the_mirrored_platform(p, bf, share):
    """The offset is fixed in the body: pushing on the other side puts it away from the surface."""
    p = replace(p, com_offset=share * p.frame_radius)
    beta, phi = bf
    a = equilibrium(p, -beta, -phi)
    b = equilibrium(p.mirrored(), beta, phi)
    assert p.mirrored().com_offset == -p.com_offset
    np.testing.assert_allclose(a.thrust, b.thrust, rtol=1e-9, atol=1e-9 * p.t_max)
    assert a.tau_x == pytest.approx(-b.tau_x, rel=1e-12, abs=1e-12 * p.t_max)


def test_paper_variant_does_not_balance_the_torque(paper):
    """The printed per-rotor formula leaves a roll torque unbalanced (docs/model.md)."""
    beta, phi = math.radians(60), math.radians(10)
    eq = equilibrium(paper, beta, phi, model="paper")
    force, moment = world_residual(paper, beta, phi, eq)
    assert np.max(np.abs(force)) < 1e-9
    assert abs(moment[0]) > 1e-3


def closed_form(p, beta, phi):
    """docs/model.md's closed forms for the symmetric quadrotor: (T_in, T_out) both variants."""
    gt, r = p.total_weight, p.lever_arm
    alpha = beta - phi
    l_e = p.b1 * math.sin(alpha)
    l_ge = p.b2 * math.sin(beta) + p.b1 * math.sin(phi)
    t_sum = gt * math.sin(beta) / math.sin(alpha)
    f_e = gt * math.sin(phi) / math.sin(alpha)
    tau = f_e * l_e - p.m_e * p.g * l_ge  # the paper's tau_x (magnitude sense)
    consistent = (t_sum / 4 - tau / (4 * r), t_sum / 4 + tau / (4 * r))
    # printed eqs. (tout)/(tin), typed as printed
    printed_out = gt * math.sin(beta) / (4 * math.sin(alpha)) + (
        gt * l_e * math.sin(phi) / (2 * r * math.sin(alpha)) - p.m_e * p.g * l_ge / (2 * r)
    )
    printed_in = gt * math.sin(beta) / (4 * math.sin(alpha)) - (
        gt * l_e * math.sin(phi) / (2 * r * math.sin(alpha)) - p.m_e * p.g * l_ge / (2 * r)
    )
    return consistent, (printed_in, printed_out)


@settings(max_examples=100, deadline=None)
@given(platforms(n_rotors=4), angles)
def test_allocation_equals_closed_form_for_symmetric_quad(p, bf):
    if p.lever_arm is None:
        from dataclasses import replace

        from pushsafe.platform import symmetric_quad

        p = replace(p, rotors=symmetric_quad(0.3, p.rotors[0].km), lever_arm=0.3)
    beta, phi = bf
    (c_in, c_out), (p_in, p_out) = closed_form(p, beta, phi)
    for model, (t_in, t_out) in (("consistent", (c_in, c_out)), ("paper", (p_in, p_out))):
        eq = equilibrium(p, beta, phi, model=model)
        inner = eq.thrust[p.py > 0]
        outer = eq.thrust[p.py < 0]
        np.testing.assert_allclose(inner, t_in, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(outer, t_out, rtol=1e-12, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(platforms(n_rotors=4), angles)
def test_mirrored_angles_mirror_the_rotors(p, bf):
    beta, phi = bf
    a = equilibrium(p, -beta, -phi)
    b = equilibrium(p.mirrored(), beta, phi)
    np.testing.assert_allclose(a.thrust, b.thrust, rtol=1e-12, atol=1e-12)
    assert a.f_e == pytest.approx(b.f_e) and a.t_sum == pytest.approx(b.t_sum)
    assert a.tau_x == pytest.approx(-b.tau_x)


def test_symmetric_quad_mirror_swaps_in_and_out(paper):
    a = equilibrium(paper, math.radians(-60), math.radians(-15))
    b = equilibrium(paper, math.radians(60), math.radians(15))
    # rotor i at py mirrors onto the rotor at -py with the same px
    for i, r in enumerate(paper.rotors):
        j = next(k for k, s in enumerate(paper.rotors) if s.px == r.px and s.py == -r.py)
        assert a.thrust[i] == pytest.approx(b.thrust[j], rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(platforms(n_rotors=6), angles)
def test_min_max_allocation_is_no_worse_than_min_norm(p, bf):
    beta, phi = bf
    eq = equilibrium(p, beta, phi)
    alloc = Allocator(p)
    assert alloc.kind == "min-max"
    w = np.zeros(alloc.matrix.shape[0])
    w[0], w[1] = eq.t_sum, eq.tau_x
    t_norm = np.linalg.pinv(alloc.matrix) @ w
    np.testing.assert_allclose(alloc.matrix @ eq.thrust, w, atol=1e-7 * eq.t_sum)
    if np.all(eq.thrust >= p.t_min - 1e-9) and np.all(t_norm >= p.t_min):
        assert eq.thrust.max() <= t_norm.max() + 1e-7


def test_force_equations(paper):
    beta = np.radians(np.linspace(5, 90, 30))
    phi = beta * 0.6
    eq = equilibrium(paper, beta, phi)
    gt = paper.total_weight
    np.testing.assert_allclose(eq.t_sum * np.cos(phi), gt + eq.f_e * np.cos(beta), rtol=1e-12)
    np.testing.assert_allclose(eq.t_sum * np.sin(phi), eq.f_e * np.sin(beta), rtol=1e-12)
    np.testing.assert_allclose(eq.thrust.sum(axis=1), eq.t_sum, rtol=1e-12)


@pytest.mark.parametrize(
    ("beta", "phi", "words"),
    [
        (0.0, 0.0, "singular"),
        (60.0, 60.0, "below beta0"),
        (60.0, 70.0, "below beta0"),
        (100.0, 10.0, "90 deg"),
        (60.0, -10.0, "same sign"),
        (float("nan"), 1.0, "finite"),
    ],
)
def test_scalar_out_of_domain_raises(paper, beta, phi, words):
    with pytest.raises(DomainError, match=words):
        equilibrium(paper, math.radians(beta), math.radians(phi))


def test_arrays_out_of_domain_are_nan_and_masked(paper):
    beta = np.radians([60, 60, 0, 100, -30, 30])
    phi = np.radians([10, 60, 0, 5, -10, -10])
    eq = equilibrium(paper, beta, phi)
    assert eq.valid.tolist() == [True, False, False, False, True, False]
    assert np.all(np.isfinite(eq.thrust[eq.valid]))
    assert np.all(np.isnan(eq.thrust[~eq.valid]))
    assert np.all(np.isnan(eq.f_e[~eq.valid])) and np.all(np.isnan(eq.t_sum[~eq.valid]))


def test_unknown_model(paper):
    with pytest.raises(ValueError, match="model = 'fancy'"):
        equilibrium(paper, 1.0, 0.1, model="fancy")
