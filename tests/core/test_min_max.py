"""The exact min-max allocation of more than four rotors, checked against a linear programme.

Invariants: the largest thrust equals the LP optimum, ``A t = w``, the thrust
floor holds, mirrored angles mirror, renumbering the rotors renumbers the
thrusts, and the exact zone ends are roots and agree with the scan + bisection
on the LP-free thrusts.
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
from pushsafe.platform import Platform, Rotor
from pushsafe.statics import Allocator, min_max_table
from pushsafe.zones import (
    ZoneSettings,
    checked_rotors,
    classify,
    zone_intervals,
)
from pushsafe.zones.roots import _breakpoints_scan

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hexarotor.toml"
many = st.sampled_from([5, 6, 7, 8])
angles = st.tuples(st.floats(0.02, math.pi / 2), st.floats(0.0, 0.98)).map(
    lambda bf: (bf[0], bf[0] * bf[1])
)


def regular(n: int, km: float = 0.016, t_min: float = 0.0) -> Platform:
    rotors = tuple(
        Rotor(
            0.3 * math.cos(2 * math.pi * (i + 0.5) / n),
            0.3 * math.sin(2 * math.pi * (i + 0.5) / n),
            km * (-1) ** i,
        )
        for i in range(n)
    )
    return Platform(
        name="regular", g=9.81, mass=2.0, rotors=rotors, m_e=0.2, b1=0.1, b2=0.5,
        t_max=12.0, t_min=t_min,
    )  # fmt: skip


def wrench(alloc, t_sum, tau):
    w = np.zeros(np.shape(t_sum) + (alloc.matrix.shape[0],))
    w[..., 0], w[..., 1] = t_sum, tau
    return w


def check_against_lp(p: Platform, t_sum: np.ndarray, tau: np.ndarray) -> None:
    alloc = Allocator(p)
    assert alloc.table is not None
    t = alloc.thrust(t_sum, tau)
    ref = alloc.lp_thrust(t_sum, tau)
    lo, hi = alloc.feasible_ratio()
    r = (tau - p.t_min * p.py.sum()) / (t_sum - p.n_rotors * p.t_min)
    inside = (r > lo + 1e-9) & (r < hi - 1e-9)
    # the same largest thrust as the LP, to the LP's own tolerance: scipy's HiGHS stops at a
    # primal and dual feasibility of 1e-7 (its defaults); 1e-9 failed at 1.1e-9 on a
    # hypothesis-drawn platform, the exact table the one within rounding
    np.testing.assert_allclose(t.max(-1)[inside], ref.max(-1)[inside], rtol=1e-7, atol=0)
    # balance and the floor, to rounding
    res = np.abs(np.einsum("mn,...n->...m", alloc.matrix, t) - wrench(alloc, t_sum, tau))
    assert np.all(res[inside] <= 1e-12 * np.max(t_sum))
    assert np.all(t[inside] >= p.t_min - 1e-12 * np.max(t_sum))
    # outside the feasible ratios both report the minimum-norm allocation
    out = (r < lo - 1e-9) | (r > hi + 1e-9)
    np.testing.assert_allclose(t[out], ref[out], rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(platforms(n_rotors=None).filter(lambda p: p.n_rotors > 4), st.floats(0.5, 3.0))
def test_largest_thrust_is_the_lp_optimum(p, spread):
    alloc = Allocator(p)
    lo, hi = alloc.feasible_ratio()
    t_sum = np.full(25, p.total_weight * spread)
    r = np.linspace(lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo), 25)
    check_against_lp(p, t_sum, r * t_sum)


@settings(max_examples=25, deadline=None)
@given(many.flatmap(lambda n: platforms(n_rotors=n)), angles)
def test_operating_points_agree_with_the_lp(p, bf):
    beta = np.array([bf[0]])
    phi = np.array([bf[1]])
    eq = equilibrium(p, beta, phi)
    check_against_lp(p, eq.t_sum, eq.tau_x)


@settings(max_examples=40, deadline=None)
@given(many.flatmap(lambda n: platforms(n_rotors=n)), angles)
def test_mirrored_angles_mirror_the_thrusts(p, bf):
    beta, phi = bf
    a = equilibrium(p, -beta, -phi)
    b = equilibrium(p.mirrored(), beta, phi)
    np.testing.assert_allclose(a.thrust, b.thrust, rtol=0, atol=1e-11 * b.t_sum)


@settings(max_examples=30, deadline=None)
@given(many.flatmap(lambda n: platforms(n_rotors=n)), angles, st.randoms())
def test_renumbering_the_rotors_renumbers_the_thrusts(p, bf, rnd):
    """The tie-break depends on the feasible set only, not on the rotor order."""
    perm = list(range(p.n_rotors))
    rnd.shuffle(perm)
    q = replace(p, rotors=tuple(p.rotors[i] for i in perm))
    a = equilibrium(p, *bf)
    b = equilibrium(q, *bf)
    np.testing.assert_allclose(b.thrust, a.thrust[perm], rtol=0, atol=1e-11 * a.t_sum)


@pytest.mark.parametrize("n", [6, 8])
def test_symmetric_layout_is_its_own_mirror(n):
    """A regular layout maps onto itself: the mirrored push gives the mirrored rotors' thrusts."""
    p = regular(n)
    q = p.mirrored()
    # rotor i of the mirror image sits where rotor j of p is, spinning the same way
    match = [
        next(
            j for j, s in enumerate(p.rotors) if np.allclose((r.px, r.py, r.km), (s.px, s.py, s.km))
        )
        for r in q.rotors
    ]
    beta = np.radians(np.linspace(5, 90, 18))
    for frac in (0.0, 0.3, 0.7):
        a = equilibrium(p, beta, frac * beta).thrust
        b = equilibrium(p, -beta, -frac * beta).thrust
        np.testing.assert_allclose(b[:, match], a, rtol=0, atol=1e-11 * a.max())


def test_thrust_floor_with_a_homogeneous_shift():
    """T_min > 0 on a layout with sum(px) = sum(km) = 0: exact, floor respected, LP optimum."""
    p = regular(6, t_min=0.5)
    alloc = Allocator(p)
    assert alloc.table is not None
    t_sum = np.linspace(3.5, 40.0, 30)
    tau = np.linspace(-3.0, 3.0, 30)
    tt, rr = np.meshgrid(t_sum, tau)
    check_against_lp(p, tt.ravel(), rr.ravel())


def test_thrust_floor_without_homogeneity_falls_back_to_the_lp():
    p = regular(6)
    rotors = p.rotors[:-1] + (Rotor(p.rotors[-1].px + 0.05, p.rotors[-1].py, p.rotors[-1].km),)
    q = replace(p, rotors=rotors, t_min=0.5)
    alloc = Allocator(q)
    assert min_max_table(q) is None and alloc.table is None
    eq = equilibrium(q, math.radians(60), math.radians(10))
    np.testing.assert_allclose(eq.thrust, alloc.lp_thrust(eq.t_sum, eq.tau_x))
    zi = zone_intervals(q, math.radians(60))  # the scan path still answers
    assert zi.pieces()[0][0] == 0.0


def test_vectorised_equals_one_point_at_a_time():
    p = regular(6)
    beta = np.radians(np.linspace(3, 90, 40))
    phi = beta * np.linspace(0, 0.97, 40)
    many_ = equilibrium(p, beta, phi).thrust
    ones = np.array([equilibrium(p, b, f).thrust for b, f in zip(beta, phi, strict=True)])
    np.testing.assert_array_equal(many_, ones)


def check_ends_are_roots(p, zi, eta, rotors):
    """Every interior end: the largest checked thrust is at a level, or a rotor at T_min."""
    idx = checked_rotors(p, rotors)
    levels = np.array([p.t_min, eta * p.t_max, p.t_max])
    for _, hi, _ in zi.pieces()[:-1]:
        t = equilibrium(p, zi.beta0, hi).thrust
        gap = min(np.min(np.abs(t[idx].max() - levels)), abs(t.min() - p.t_min))
        assert gap < 1e-9 * p.t_max


@settings(max_examples=25, deadline=None)
@given(
    st.sampled_from([6, 8]).flatmap(lambda n: platforms(n_rotors=n)),
    st.floats(0.05, math.pi / 2),
    st.floats(0.3, 0.9),
    st.sampled_from(["all", "outer"]),
    st.sampled_from(["consistent", "paper"]),
)
def test_exact_zones_tile_end_at_roots_and_match_the_scan(p, beta0, eta, rotors, model):
    if rotors == "outer" and p.outer_rotors.size == 0:
        return
    zs = ZoneSettings(eta, model, rotors)
    zi = zone_intervals(p, beta0, zs)
    pieces = zi.pieces()
    assert pieces[0][0] == 0.0 and pieces[-1][1] == beta0
    for (_, hi, z), (lo2, _, z2) in zip(pieces, pieces[1:], strict=False):
        assert hi == lo2 and z != z2
    if model == "consistent":
        check_ends_are_roots(p, zi, eta, rotors)
    # the old scan + bisection on the same thrusts finds the same ends (when it sees them)
    alloc = Allocator(p)
    scan = _breakpoints_scan(p, alloc, np.array([beta0]), checked_rotors(p, rotors), eta, model)
    ends = np.array([hi for _, hi, _ in pieces[:-1]])
    for x in scan[0]:
        assert np.min(np.abs(ends - x)) < 1e-9
    # and the vectorised map agrees point by point away from the ends
    phi = np.linspace(0, beta0, 61, endpoint=False)
    codes = classify(p, np.full_like(phi, beta0), phi, zs)
    for f, c in zip(phi, codes, strict=True):
        if ends.size == 0 or np.min(np.abs(ends - f)) > 1e-9:
            assert zi.zone_of(f).name == {0: "SAFE", 1: "CRITICAL", 2: "FAILURE"}[int(c)]


def test_example_hexarotor_file():
    p = load_platform(EXAMPLE)
    assert p.n_rotors == 6 and Allocator(p).kind == "min-max" and Allocator(p).table is not None
    assert np.all(np.sign(p.km[1:]) == -np.sign(p.km[:-1]))  # spin directions alternate
    zi = zone_intervals(p, math.radians(60))
    assert zi.safe and zi.critical and zi.failure
