"""Zone boundaries near a double root are found, both of them, to machine precision.

``pushsafe.zones.roots`` states that every boundary is found (none missed) and polished by
Newton's method to machine precision. The hard case is a tangency: a rotor's thrust curve
``t_i(phi0)`` with a minimum just below a level, so that two boundaries lie close together and
the companion matrix's eigenvalues, off the unit circle by about the square root of the
rounding, are at their least accurate.

Such a case is built on the paper's platform at a wall: the inner rotors' thrust has a minimum
inside ``(0, beta0)``; weakening them (``rotor_scale``) puts their own ``eta T_max`` a relative
``rel`` above that minimum, which opens a safe band of width about ``2 sqrt(2 rel t / t'')``
inside the critical zone. The reference is independent of the root solver: the minimum and the
two crossings of ``statics.equilibrium``'s thrust (not the solver's trigonometric coefficients)
by scipy's ``minimize_scalar`` and ``brentq`` at the tightest tolerance, and a dense grid of
the same thrust for the band's place.

"Machine precision" for a root means what floats can tell: the thrust near the root is known
to a few ulps, so a root is known to ``eps t / |t'(root)|``, which grows as the two roots
merge. The boundaries must lie within 4 times that of the reference (and 2 ulps of the
angle), down to roots 1e-7 rad apart; every boundary must be there.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from pushsafe import equilibrium, paper_platform
from pushsafe.zones import Zone, ZoneSettings, zone_intervals

EPS = np.finfo(float).eps
BETA = math.radians(90.0)
ETA = 0.9  # high enough that the outer rotors stay below it at the band (both models)
INNER = 0  # rotor 1 (in); rotor 4 is its mirror image


def inner_thrust(p, model):
    """``t(phi)``: the inner rotor's thrust, N, at a float or an array of rolls (rad)."""

    def t(phi):
        th = equilibrium(p, BETA, phi, model).thrust[..., INNER]
        return float(th) if np.ndim(th) == 0 else th

    return t


def inner_minimum(model):
    """``(phi, t)`` of the inner rotor's minimum thrust at the wall (scipy, to 1e-12 rad)."""
    t = inner_thrust(paper_platform(), model)
    m = minimize_scalar(
        t, bounds=(math.radians(5), math.radians(60)), method="bounded", options={"xatol": 1e-12}
    )
    assert math.radians(5) + 1e-3 < m.x < math.radians(60) - 1e-3  # an interior minimum
    return float(m.x), float(m.fun)


def crossings(f, phi_m, half):
    """The two roots of ``f`` about its minimum at ``phi_m``: brentq at the tightest tolerance
    on the first and last sign changes of a fine grid (rounding makes ``f`` ragged there)."""
    grid = np.linspace(phi_m - 4 * half, phi_m + 4 * half, 4001)
    below = np.flatnonzero(f(grid) <= 0)
    assert below.size and below[0] > 0 and below[-1] < grid.size - 1
    a, b = below[0], below[-1]
    return [
        brentq(f, grid[a - 1], grid[a], xtol=1e-300, rtol=4 * EPS),
        brentq(f, grid[b], grid[b + 1], xtol=1e-300, rtol=4 * EPS),
    ]


@pytest.mark.parametrize("model", ["consistent", "paper"])
@pytest.mark.parametrize("rel", [1e-3, 1e-6, 1e-9, 1e-12, 1e-14, 3e-15])
def test_a_narrow_band_at_a_tangency_is_found_to_machine_precision(model, rel):
    p0 = paper_platform()
    phi_m, t_m = inner_minimum(model)
    level = t_m * (1 + rel)
    s = level / (ETA * p0.t_max)
    p = replace(p0, rotor_scale=(s, 1.0, 1.0, s))
    lev = ETA * float(p.rotor_t_max[INNER])
    assert lev == pytest.approx(level, rel=1e-15) and lev > t_m
    t = inner_thrust(p, model)  # the same thrust: rotor_scale moves only the ceilings
    assert t(phi_m) == t_m
    h = 1e-4
    curvature = (t(phi_m + h) - 2 * t(phi_m) + t(phi_m - h)) / h**2
    half = math.sqrt(2 * (lev - t_m) / curvature)  # half the band's width, about
    # the outer rotors stay below their eta T_max there: the band is the inner rotors' own
    outer = equilibrium(p, BETA, phi_m, model).thrust[1:3]
    assert np.all(outer < ETA * p.t_max)

    f = lambda phi: t(phi) - lev  # noqa: E731
    ref = crossings(f, phi_m, half)
    allowed = []
    for r in ref:
        # the slope by a central difference over half the band: exact for the parabola the
        # thrust is there, and far above the rounding even where the roots nearly merge
        slope = abs(t(r + half / 2) - t(r - half / 2)) / half
        allowed.append(4 * EPS * lev / slope + 2 * EPS * r)

    zi = zone_intervals(p, BETA, ZoneSettings(ETA, model, "all"))
    ends = np.array([e for _, e, _ in zi.pieces()[:-1]])
    near = np.sort(ends[np.abs(ends - phi_m) < 3 * half])
    assert near.size == 2, f"boundaries near the tangency: {near} (want 2, at {ref})"
    for got, r, tol in zip(near, ref, allowed, strict=True):
        assert abs(got - r) <= tol, (
            f"rel {rel:g}: boundary {got!r}, reference {r!r}: off by {abs(got - r):.3g} rad, "
            f"{abs(got - r) / tol:.1f} x what floats allow ({tol:.3g})"
        )

    # the band is where it is, by a dense grid of the same thrust (away from its two ends)
    grid = np.linspace(phi_m - 3 * half, phi_m + 3 * half, 601)
    safe = f(grid) <= 0
    for phi, inside in zip(grid, safe, strict=True):
        if min(abs(phi - r) - 4 * tol for r, tol in zip(ref, allowed, strict=True)) < 0:
            continue
        want = Zone.SAFE if inside else Zone.CRITICAL
        assert zi.zone_of(phi) is want, (phi, zi.zone_of(phi), want)
