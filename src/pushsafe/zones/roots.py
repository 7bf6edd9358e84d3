"""The exact root solver: where a checked rotor's thrust crosses a limit, for every ``beta0``.

The boundaries of the zones are the roots of ``t_i(phi0) = level`` for the
levels ``T_min``, ``eta T_max`` and ``T_max`` (:func:`breakpoints`).

For a linear allocation (every quadrotor) each ``t_i(phi0) sin(beta0 - phi0)``
is a trigonometric polynomial of degree two in ``phi0``, so every root is an
eigenvalue of a 4x4 companion matrix on the unit circle: all roots are found,
none missed, then polished by Newton's method to machine precision. The
min-max allocation of more rotors is piecewise linear in ``(T_sum, tau_x)``
(:class:`~pushsafe.statics.MinMaxTable`): on each piece, and on the
minimum-norm fallback where no allocation keeps every rotor above ``T_min``,
``t_i`` is again linear in ``(T_sum, tau_x)``, and the ends of the pieces
(``tau_x / T_sum`` = constant) are roots of the same kind. So the same
companion-matrix roots give every boundary, exactly, for any rotor count up to
:data:`~pushsafe.statics.MAX_EXACT_ROTORS`. Only beyond that (or for
``T_min > 0`` with ``sum(px)`` or ``sum(km)`` not zero, see
:func:`~pushsafe.statics.min_max_table`) a bracketing bisection (to 1e-13 rad)
on a 400-point scan of ``[0, beta0)`` with a linear programme per point is
used; there a zone narrower than ``beta0 / 400`` could be missed.
"""

from __future__ import annotations

import numpy as np

from ..platform import Platform
from ..statics import Allocator, equilibrium, forces, roll_factor
from .pointwise import ZoneSettings, classify_thrust

__all__ = ["breakpoints"]


def breakpoints(
    platform: Platform, alloc: Allocator, betas: np.ndarray, idx: np.ndarray, settings: ZoneSettings
) -> list[np.ndarray]:
    """The zone boundaries in ``(0, beta0)`` (rad, sorted) at each of ``betas`` (module docstring).

    ``idx`` are the checked rotors, ``alloc`` the platform's allocation, ``settings``
    give ``eta`` and the per-rotor model: exact roots for a linear or tabulated
    min-max allocation, a scan otherwise.
    """
    eta, model = settings.eta, settings.model
    if alloc.is_linear:
        return _breakpoints_linear(platform, alloc, betas, idx, eta, model)
    if alloc.table is not None:
        return _breakpoints_min_max(platform, alloc, betas, idx, eta, model)
    return _breakpoints_scan(platform, alloc, betas, idx, eta, model)


def _trig_coefficients(platform: Platform, alloc: Allocator, beta0, rotor, level, k_model):
    """Coefficients of ``H = t_i(phi) sin(beta0 - phi) - level sin(beta0 - phi)``.

    ``H = a0 + a1 cos(phi) + b1 sin(phi) + a2 cos(2 phi) + b2 sin(2 phi)``.
    """
    pinv = alloc.pinv
    return _linear_trig_coefficients(
        platform, beta0, pinv[rotor, 0], pinv[rotor, 1] * k_model, level
    )


def _linear_trig_coefficients(platform: Platform, beta0, p0, p1, level):
    """As :func:`_trig_coefficients` for ``t = p0 T_sum + p1 tau_x`` (``tau_x`` unscaled).

    A CoM offset ``c`` adds ``-c (T_sum - m_b g cos(phi))`` to ``tau_x``: its
    ``T_sum`` part moves into ``p0``, and ``d cos(phi) sin(beta0 - phi)`` with
    ``d = p1 c m_b g`` is ``d (sin(beta0) (1 + cos(2 phi)) - cos(beta0) sin(2 phi)) / 2``.
    """
    p = platform
    c = p.com_offset
    if np.any(c):
        p0 = p0 - p1 * c
    sb, cb = np.sin(beta0), np.cos(beta0)
    a0_ = p0 * p.total_weight * sb
    b_ = p1 * p.m_e * p.g * p.b2 * sb - level
    c_ = -p1 * p.mass * p.g * p.b1
    coef = (a0_ - c_ * cb / 2, b_ * sb, -b_ * cb, c_ * cb / 2, c_ * sb / 2)
    if np.any(c):
        d = p1 * (c * p.mass * p.g)
        coef = (coef[0] + d * sb / 2, coef[1], coef[2], coef[3] + d * sb / 2, coef[4] - d * cb / 2)
    return coef


def _trig_roots(coef: tuple[np.ndarray, ...]) -> np.ndarray:
    """Real roots in ``(-pi, pi]`` of trigonometric quadratics, vectorised.

    Returns an array of shape ``(M, 4)``, NaN where there is no real root.
    """
    a0, a1, b1, a2, b2 = (np.asarray(c, float)[:, None] for c in coef)
    # z^2 H(z) with z = exp(i phi), highest power first
    poly = np.concatenate(
        [(a2 - 1j * b2) / 2, (a1 - 1j * b1) / 2, a0 + 0j, (a1 + 1j * b1) / 2, (a2 + 1j * b2) / 2],
        axis=-1,
    )
    scale = np.max(np.abs(poly), axis=-1, keepdims=True)
    poly = poly / np.where(scale > 0, scale, 1.0)
    lead_ok = np.abs(poly[:, 0]) > 1e-12
    z = np.full((poly.shape[0], 4), np.nan + 0j)
    if np.any(lead_ok):
        p = poly[lead_ok]
        comp = np.zeros((p.shape[0], 4, 4), complex)
        comp[:, 0, :] = -p[:, 1:] / p[:, :1]
        comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
        z[lead_ok] = np.linalg.eigvals(comp)
    for j in np.flatnonzero(~lead_ok):  # (nearly) lower-degree rows: rare
        # a negligible leading coefficient only carries roots far off the unit circle
        row = np.where(np.abs(poly[j]) > 1e-12, poly[j], 0.0)
        r = np.roots(row) if np.any(row != 0) else np.empty(0)
        z[j, : r.size] = r
    with np.errstate(invalid="ignore"):
        on_circle = np.abs(np.abs(z) - 1) < 1e-5
    phi = np.where(on_circle, np.angle(z), np.nan)
    for _ in range(3):  # Newton polish on the real function
        c1, s1, c2, s2 = np.cos(phi), np.sin(phi), np.cos(2 * phi), np.sin(2 * phi)
        h = a0 + a1 * c1 + b1 * s1 + a2 * c2 + b2 * s2
        dh = -a1 * s1 + b1 * c1 - 2 * a2 * s2 + 2 * b2 * c2
        step = np.divide(h, dh, out=np.zeros_like(h), where=np.abs(dh) > 1e-300)
        phi = phi - step
    return phi


def _levels(platform: Platform, eta: float) -> tuple[float, float, float]:
    return (platform.t_min, eta * platform.t_max, platform.t_max)


def _breakpoints_linear(platform, alloc, betas, idx, eta, model) -> list[np.ndarray]:
    k_model = roll_factor(model)
    levels = _levels(platform, eta)
    nb = betas.size
    b_rep = np.repeat(betas, len(idx) * len(levels))
    r_rep = np.tile(np.repeat(idx, len(levels)), nb)
    # each rotor's own levels: its minimum, eta and 1 times its own ceiling
    scale = platform.rotor_t_max[np.asarray(idx)] / platform.t_max
    per_rotor = [(levels[0], levels[1] * f, levels[2] * f) for f in scale]
    l_rep = np.tile(np.array([v for lv in per_rotor for v in lv]), nb)
    coef = _trig_coefficients(platform, alloc, b_rep, r_rep, l_rep, k_model)
    roots = _trig_roots(coef).reshape(nb, -1)
    with np.errstate(invalid="ignore"):
        inside = (roots > 0) & (roots < betas[:, None])
    return [np.unique(r[m]) for r, m in zip(roots, inside, strict=True)]


def _breakpoints_min_max(platform, alloc, betas, idx, eta, model) -> list[np.ndarray]:
    """Exact zone end points for the tabulated min-max allocation (see module docstring)."""
    p = platform
    k_model = roll_factor(model)
    levels = np.array(_levels(p, eta))
    tb = alloc.table
    n, tmin, sum_py = p.n_rotors, p.t_min, float(p.py.sum())
    r_lo, r_hi = float(tb.r[0]), float(tb.r[-1])
    c, d = tb.pieces()
    ra = tb.r[:-1] if tb.r.size > 1 else tb.r[:1]
    rb = tb.r[1:] if tb.r.size > 1 else tb.r[:1]
    # one linear function  p0 T_sum + p1 tau_alloc + e  per (piece, checked rotor); the
    # shift t = T_min + u T' with T' = T - n T_min, tau' = tau - T_min sum(py) gives e
    cc, dd = c[:, idx], d[:, idx]
    e = tmin * (1 - n * cc - sum_py * dd)
    pa, pb = np.broadcast_to(ra[:, None], cc.shape), np.broadcast_to(rb[:, None], cc.shape)
    p0 = [cc.ravel(), alloc.pinv[idx, 0]]
    p1 = [dd.ravel(), alloc.pinv[idx, 1]]
    off = [e.ravel(), np.zeros(idx.size)]
    lo_r = [pa.ravel(), np.full(idx.size, np.nan)]  # NaN: the infeasible (min-norm) region
    hi_r = [pb.ravel(), np.full(idx.size, np.nan)]
    nf = sum(x.size for x in p0)
    p0 = np.repeat(np.concatenate(p0), levels.size)
    p1 = np.repeat(np.concatenate(p1), levels.size)
    lev = np.tile(levels, nf) - np.repeat(np.concatenate(off), levels.size)
    lo_r = np.repeat(np.concatenate(lo_r), levels.size)
    hi_r = np.repeat(np.concatenate(hi_r), levels.size)
    # region ends: tau' = r T' at r = r_lo, r_hi (and T' = 0 when T_min > 0), kept always
    ends = [(-rr, 1.0, tmin * (sum_py - n * rr)) for rr in (r_lo, r_hi)]
    if tmin > 0:
        ends.append((1.0, 0.0, n * tmin))
    p0 = np.concatenate([p0, [x[0] for x in ends]])
    p1 = np.concatenate([p1, [x[1] for x in ends]])
    lev = np.concatenate([lev, [x[2] for x in ends]])
    lo_r = np.concatenate([lo_r, np.full(len(ends), -np.inf)])
    hi_r = np.concatenate([hi_r, np.full(len(ends), np.inf)])

    nb, nfun = betas.size, p0.size
    b_rep = np.repeat(betas, nfun)
    coef = _linear_trig_coefficients(
        p, b_rep, np.tile(p0, nb), np.tile(p1, nb) * k_model, np.tile(lev, nb)
    )
    roots = _trig_roots(coef).reshape(nb, nfun, 4)
    # keep a root only where its linear function is the allocation's
    bb = betas[:, None, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        inside = (roots > 0) & (roots < bb * (1 - 1e-13))  # phi0 -> beta0: T_sum -> inf
        _, t_sum, tau = forces(p, bb, roots, 1.0, True, mask=False)
        tp, taup = alloc.shifted(t_sum, k_model * tau)
        r = taup / tp
        tol = 1e-9 * max(float(np.max(np.abs(np.concatenate([p.px, p.py])))), 1e-12)
        feasible = (tp > 0) & (r >= r_lo - tol) & (r <= r_hi + tol)
        lo_b, hi_b = lo_r[None, :, None], hi_r[None, :, None]
        on_piece = feasible & (r >= lo_b - tol) & (r <= hi_b + tol)
        infeasible = (tp <= tol) | (r <= r_lo + tol) | (r >= r_hi - tol)
        region = np.where(np.isnan(lo_b), infeasible, on_piece | np.isinf(lo_b))
    keep = inside & region
    return [np.unique(rt[k]) for rt, k in zip(roots, keep, strict=True)]


def _breakpoints_scan(platform, alloc, betas, idx, eta, model, n_scan=400) -> list[np.ndarray]:
    out = []
    for b in betas:
        grid = np.linspace(0.0, b, n_scan + 1)[:-1]

        def code(phi, b=b):
            eq = equilibrium(platform, np.full(np.shape(phi), b), phi, model, alloc)
            return classify_thrust(eq.thrust[..., idx], platform, eta, idx)

        c = code(grid)
        pts = []
        for j in np.flatnonzero(c[1:] != c[:-1]):
            lo, hi, clo = grid[j], grid[j + 1], c[j]
            while hi - lo > 1e-13:
                mid = 0.5 * (lo + hi)
                if code(np.array([mid]))[0] == clo:
                    lo = mid
                else:
                    hi = mid
            pts.append(0.5 * (lo + hi))
        out.append(np.array(pts))
    return out
