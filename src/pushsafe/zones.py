"""Safe, critical and failure zones over the roll angle, and the risk indicator.

For a surface orientation ``beta0`` a roll ``phi0`` in ``[0, beta0)`` is

* **safe** if every checked rotor's thrust lies in ``[T_min, eta T_max]``,
* **critical** if every checked rotor lies in ``[T_min, T_max]`` and one is
  above ``eta T_max``,
* **failure** otherwise (a rotor would have to exceed ``T_max`` or pull).

The checked rotors are every rotor (``rotors = "all"``, the default) or the
rotors on the far side of the push plane (``"outer"``, the paper's ``T_out``
criterion). The safety factor, the per-rotor model and the checked rotors
travel together as one :class:`ZoneSettings`. A zone is a union of intervals of ``phi0``, not always
``[0, phi_s]``: the boundaries are the roots of ``t_i(phi0) = level`` for the
levels ``T_min``, ``eta T_max`` and ``T_max``.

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

Risk in the critical zone (paper Sec. V-B): ``lambda = phi0 / phi_u`` with
``phi_u`` the upper end of the critical interval that holds ``phi0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ._util import csv_records
from .errors import DomainError, InputFileError, PushsafeError
from .platform import Platform
from .statics import (
    Allocator,
    check_model,
    domain,
    domain_message,
    equilibrium,
    forces,
    roll_factor,
)

__all__ = [
    "check_eta",
    "check_rotors",
    "checked_rotors",
    "classify",
    "classify_thrust",
    "CODE_CRITICAL",
    "CODE_FAILURE",
    "CODE_OUT_OF_DOMAIN",
    "CODE_SAFE",
    "format_runs",
    "integer_degree_zones",
    "integer_ranges",
    "Interval",
    "ModelZones",
    "PAPER_TABLE",
    "read_zone_table",
    "ROTORS",
    "TABLE_COLUMNS",
    "TableRow",
    "TableZones",
    "Zone",
    "zone_at",
    "zone_intervals",
    "ZoneIntervals",
    "ZoneSettings",
    "zone_settings",
    "ZoneSource",
]


#: The choices of checked rotors: every rotor, or the paper's outer ones (``T_out``).
ROTORS = ("all", "outer")

#: Integer codes used by :func:`classify` maps.
CODE_OUT_OF_DOMAIN, CODE_SAFE, CODE_CRITICAL, CODE_FAILURE = -1, 0, 1, 2


class Zone(StrEnum):
    """Classification of an operating point."""

    SAFE = "safe"
    CRITICAL = "critical"
    FAILURE = "failure"
    OUT_OF_DOMAIN = "out_of_domain"

    @property
    def message(self) -> str:
        """A sentence for the user."""
        return _ZONE_MESSAGES[self]

    @classmethod
    def from_code(cls, code: int) -> Zone:
        """The zone of an integer code from :func:`classify`."""
        return _FROM_CODE[int(code)]


_ZONE_MESSAGES = {
    Zone.SAFE: "every checked rotor stays within eta * T_max",
    Zone.CRITICAL: "a rotor works above eta * T_max but within T_max",
    Zone.FAILURE: "a rotor would have to exceed T_max (or pull below T_min)",
    Zone.OUT_OF_DOMAIN: "outside the model's domain (0 <= phi0 < beta0 <= 90 deg)",
}
_FROM_CODE = {
    CODE_OUT_OF_DOMAIN: Zone.OUT_OF_DOMAIN,
    CODE_SAFE: Zone.SAFE,
    CODE_CRITICAL: Zone.CRITICAL,
    CODE_FAILURE: Zone.FAILURE,
}


def check_eta(eta: float) -> float:
    """Return ``eta`` if it lies in ``(0, 0.9]``, else raise."""
    if not (isinstance(eta, (int, float)) and 0 < eta <= 0.9):
        raise PushsafeError(f"eta = {eta!r} is out of range; allowed (0, 0.9]", param="eta")
    return float(eta)


def check_rotors(rotors: str) -> str:
    """Return ``rotors`` if it is one of :data:`ROTORS`, else raise."""
    if rotors not in ROTORS:
        raise PushsafeError(
            f"rotors = {rotors!r} is unknown; allowed: {', '.join(ROTORS)}", param="rotors"
        )
    return rotors


@dataclass(frozen=True)
class ZoneSettings:
    """How zones are judged: safety factor ``eta``, per-rotor ``model``, checked ``rotors``.

    The one value in which these three travel through the library, from the
    command line's ``--eta``, ``--model`` and ``--rotors`` to every output that
    states them. Checks itself: ``eta`` in ``(0, 0.9]``, ``model`` in
    :data:`pushsafe.statics.MODELS`, ``rotors`` in :data:`ROTORS`.

    >>> ZoneSettings(eta=0.8, rotors="outer").describe()
    'model = consistent, rotors checked = outer, eta = 0.8'
    """

    eta: float = 0.7
    model: str = "consistent"
    rotors: str = "all"

    def __post_init__(self) -> None:
        check_eta(self.eta)
        check_model(self.model)
        check_rotors(self.rotors)

    def to_dict(self) -> dict[str, Any]:
        """``{"eta", "model", "rotors"}``."""
        return {"eta": self.eta, "model": self.model, "rotors": self.rotors}

    def describe(self) -> str:
        """One line, as every output states it."""
        return f"model = {self.model}, rotors checked = {self.rotors}, eta = {self.eta:g}"

    def zone_source(self, platform: Platform) -> ModelZones:
        """The model's zones for planning."""
        return ModelZones(platform, self)


def zone_settings(settings: ZoneSettings | None) -> ZoneSettings:
    """``settings``, or the defaults for ``None``; a loose value is refused.

    Raises
    ------
    TypeError
        For anything else, such as the ``eta, model, criterion`` that earlier
        versions took in its place.
    """
    if settings is None:
        return ZoneSettings()
    if not isinstance(settings, ZoneSettings):
        raise TypeError(
            f"settings: expected a ZoneSettings, got {type(settings).__name__} {settings!r} "
            "(eta, model and rotors travel together as ZoneSettings(eta, model, rotors))"
        )
    return settings


def checked_rotors(platform: Platform, rotors: str, side: float = 1.0) -> np.ndarray:
    """Indices of the rotors checked for ``rotors`` (``"all"`` or ``"outer"``).

    ``side`` is the sign of the push (``-1`` for mirrored angles): the outer
    rotors are those on the far side from the surface, ``py < 0`` for a push
    towards ``+y`` and ``py > 0`` for a mirrored one (positions in the frame,
    :attr:`~pushsafe.platform.Platform.frame_py`).
    """
    check_rotors(rotors)
    if rotors == "all":
        return np.arange(platform.n_rotors)
    idx = platform.outer_rotors if side >= 0 else np.flatnonzero(platform.frame_py > 0)
    if idx.size == 0:
        raise PushsafeError("rotors 'outer': this layout has no rotor on the far side")
    return idx


def classify_thrust(thrust: np.ndarray, platform: Platform, eta: float) -> np.ndarray:
    """Integer zone codes from rotor thrusts of the checked rotors.

    Parameters
    ----------
    thrust : ndarray, shape ``(..., k)``
        Thrusts of the checked rotors, N; NaN marks out-of-domain points.

    Returns
    -------
    ndarray of int8
        :data:`CODE_SAFE`, :data:`CODE_CRITICAL`, :data:`CODE_FAILURE` or
        :data:`CODE_OUT_OF_DOMAIN`.
    """
    with np.errstate(invalid="ignore"):
        hi = np.max(thrust, axis=-1)
        lo = np.min(thrust, axis=-1)
        code = np.where(
            (lo < platform.t_min) | (hi > platform.t_max),
            CODE_FAILURE,
            np.where(hi > eta * platform.t_max, CODE_CRITICAL, CODE_SAFE),
        )
    return np.where(np.isnan(hi), CODE_OUT_OF_DOMAIN, code).astype(np.int8)


def classify(platform: Platform, beta, phi, settings: ZoneSettings | None = None) -> np.ndarray:
    """Zone codes over arrays of (signed) ``beta`` and ``phi``, rad, judged by ``settings``
    (default :class:`ZoneSettings`).

    Out-of-domain points get :data:`CODE_OUT_OF_DOMAIN`; use
    :meth:`Zone.from_code` to turn a code into a :class:`Zone`.
    """
    s = zone_settings(settings)
    eta, model, rotors = s.eta, s.model, s.rotors
    alloc = Allocator(platform)
    scalar = np.ndim(beta) == 0 and np.ndim(phi) == 0
    dom = domain(np.atleast_1d(beta), np.atleast_1d(phi))
    sign = dom[2]
    sides = (1.0, -1.0) if rotors == "outer" else (1.0,)
    if not alloc.is_linear:
        eq = equilibrium(platform, np.atleast_1d(beta), np.atleast_1d(phi), model, alloc)
        code = classify_thrust(eq.thrust[..., checked_rotors(platform, rotors)], platform, eta)
        if rotors == "outer":
            mirrored = classify_thrust(
                eq.thrust[..., checked_rotors(platform, rotors, -1)], platform, eta
            )
            code = np.where(sign < 0, mirrored, code)
        return code[0] if scalar else code
    # Linear allocation: t_i = P_i0 T_sum + P_i1 tau_x, one pass per distinct
    # checked rotor row (a symmetric quadrotor has two), no (..., n) temporaries.
    _, t_sum, tau = forces(platform, *dom, mask=False)
    tau *= roll_factor(model)
    p = platform
    code = None
    for side in sides:
        rows = np.unique(alloc.pinv[checked_rotors(platform, rotors, side), :2], axis=0)
        hi = lo = None
        with np.errstate(invalid="ignore"):
            for p0, p1 in rows:
                t = p0 * t_sum
                t += p1 * tau
                hi = t if hi is None else np.maximum(hi, t, out=hi)
                lo = t.copy() if lo is None else np.minimum(lo, t, out=lo)
            c = (hi > eta * p.t_max).view(np.int8)
            np.copyto(c, CODE_FAILURE, where=(hi > p.t_max) | (lo < p.t_min))
        code = c if code is None else np.where(sign < 0, c, code)
    np.copyto(code, CODE_OUT_OF_DOMAIN, where=~dom[3])
    return code[0] if scalar else code


def zone_at(
    platform: Platform, beta: float, phi: float, settings: ZoneSettings | None = None
) -> Zone:
    """The zone of one operating point (signed angles, rad) by ``settings`` (default
    :class:`ZoneSettings`); raises outside the domain."""
    settings = zone_settings(settings)
    _, _, _, valid = domain(beta, phi)
    if not bool(valid):
        raise DomainError(domain_message(beta, phi))
    return Zone.from_code(classify(platform, beta, phi, settings))


# -- exact intervals ----------------------------------------------------------
Interval = tuple[float, float]


@dataclass(frozen=True)
class ZoneIntervals:
    """Exact zones of ``phi0`` in ``[0, beta0)`` at one ``beta0``.

    Intervals are in radians, sorted, and together tile ``[0, beta0)`` with
    no gaps or overlaps; each end point other than 0 and ``beta0`` is a root of
    some checked rotor's ``t_i(phi0) = level``.

    Attributes
    ----------
    beta0 : float
        Surface orientation, rad.
    safe, critical, failure : tuple of (lo, hi)
        Intervals of ``phi0``, rad.
    settings : ZoneSettings
        How the zones were judged.
    """

    beta0: float
    safe: tuple[Interval, ...]
    critical: tuple[Interval, ...]
    failure: tuple[Interval, ...]
    settings: ZoneSettings = ZoneSettings()

    def pieces(self) -> list[tuple[float, float, Zone]]:
        """All intervals with their zone, sorted by ``lo``."""
        out = [(lo, hi, Zone.SAFE) for lo, hi in self.safe]
        out += [(lo, hi, Zone.CRITICAL) for lo, hi in self.critical]
        out += [(lo, hi, Zone.FAILURE) for lo, hi in self.failure]
        return sorted(out)

    def zone_of(self, phi0: float) -> Zone:
        """Zone of ``phi0`` (rad, magnitude), by the intervals."""
        if not 0 <= phi0 < self.beta0:
            return Zone.OUT_OF_DOMAIN
        for lo, hi, z in self.pieces():
            if lo <= phi0 < hi:
                return z
        return self.pieces()[-1][2]  # pragma: no cover - phi0 == last hi by rounding

    def phi_upper(self, phi0: float) -> float | None:
        """Upper end ``phi_u`` of the critical interval holding ``phi0``, rad."""
        for lo, hi in self.critical:
            if lo <= phi0 <= hi:
                return hi
        return None

    def risk(self, phi0: float) -> float | None:
        """``lambda = phi0 / phi_u`` in the critical zone; ``None`` elsewhere."""
        if self.zone_of(phi0) is not Zone.CRITICAL:
            return None
        return phi0 / self.phi_upper(phi0)

    def to_dict(self) -> dict:
        """The JSON form: degrees of ``phi0``."""

        def deg(ivs):
            return [[_deg(lo), _deg(hi)] for lo, hi in ivs]

        return {
            "beta_deg": _deg(self.beta0),
            "safe": deg(self.safe),
            "critical": deg(self.critical),
            "failure": deg(self.failure),
        }


def _deg(rad: float) -> float:
    """Degrees rounded to 1e-10 deg (2e-12 rad), so 30 deg prints as 30, not 29.999999999999996."""
    return round(math.degrees(rad), 10)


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
    l_rep = np.tile(np.array(levels * len(idx)), nb)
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
            return classify_thrust(eq.thrust[..., idx], platform, eta)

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


def zone_intervals(
    platform: Platform, beta0, settings: ZoneSettings | None = None
) -> ZoneIntervals | list[ZoneIntervals]:
    """Exact safe / critical / failure intervals of ``phi0`` at ``beta0`` (rad).

    Parameters
    ----------
    beta0 : float or array_like
        Surface orientation(s), rad, ``0 < |beta0| <= pi/2``. A negative one is
        the mirrored push (the surface on the body's ``-y`` side): its
        intervals are those of the mirrored platform
        (:meth:`~pushsafe.platform.Platform.mirrored`), in ``phi0 = |phi|``,
        and ``ZoneIntervals.beta0`` is the magnitude. The two sides differ for
        a CoM offset or a layout that is not mirror-symmetric.
    settings
        Safety factor, per-rotor model and checked rotors (default
        :class:`ZoneSettings`).

    Returns
    -------
    ZoneIntervals, or a list of them for array input.

    Raises
    ------
    DomainError
        If a ``|beta0|`` lies outside ``(0, 90 deg]``.
    """
    settings = zone_settings(settings)
    checked_rotors(platform, settings.rotors)
    scalar = np.ndim(beta0) == 0
    betas = np.atleast_1d(np.asarray(beta0, float)).ravel()
    mags = np.abs(betas)
    bad = ~((mags > 0) & (mags <= np.pi / 2 * (1 + 1e-12)))
    if np.any(bad):
        b = betas[bad][0]
        raise DomainError(f"beta0 = {np.degrees(b):g} deg is out of range; allowed (0, 90] deg")
    neg = betas < 0
    if not np.any(neg) or _mirror_symmetric(platform):
        results = _intervals(platform, mags, settings)
    else:
        results = [None] * betas.size
        for side, keep in ((platform, ~neg), (platform.mirrored(), neg)):
            if np.any(keep):
                got = _intervals(side, mags[keep], settings)
                for k, zi in zip(np.flatnonzero(keep), got, strict=True):
                    results[k] = zi
    return results[0] if scalar else results


def _mirror_symmetric(platform: Platform) -> bool:
    """Whether the mirrored platform is the same vehicle (rotors renumbered, no CoM offset).

    Then a negative ``beta0`` has the positive one's intervals, computed on the
    platform itself (the mirrored one's rounding differs in the last bits).
    """
    if platform.com_offset:
        return False
    rotors = sorted((r.px, r.py, r.km) for r in platform.rotors)
    return rotors == sorted((r.px, -r.py, -r.km) for r in platform.rotors)


def _intervals(platform: Platform, betas: np.ndarray, settings: ZoneSettings) -> list:
    """:func:`zone_intervals` for positive ``betas`` (checked)."""
    eta, model = settings.eta, settings.model
    idx = checked_rotors(platform, settings.rotors)
    alloc = Allocator(platform)
    if alloc.is_linear:
        bps = _breakpoints_linear(platform, alloc, betas, idx, eta, model)
    elif alloc.table is not None:
        bps = _breakpoints_min_max(platform, alloc, betas, idx, eta, model)
    else:
        bps = _breakpoints_scan(platform, alloc, betas, idx, eta, model)

    edges = [np.concatenate([[0.0], bp, [b]]) for bp, b in zip(bps, betas, strict=True)]
    mids = np.concatenate([0.5 * (e[1:] + e[:-1]) for e in edges])
    bmid = np.concatenate([np.full(e.size - 1, b) for e, b in zip(edges, betas, strict=True)])
    eq = equilibrium(platform, bmid, mids, model, alloc)
    codes = classify_thrust(eq.thrust[..., idx], platform, eta)

    results = []
    pos = 0
    for b, e in zip(betas, edges, strict=True):
        c = codes[pos : pos + e.size - 1]
        pos += e.size - 1
        groups: dict[int, list[Interval]] = {CODE_SAFE: [], CODE_CRITICAL: [], CODE_FAILURE: []}
        start = 0
        for j in range(1, c.size + 1):
            if j == c.size or c[j] != c[start]:
                groups[int(c[start])].append((float(e[start]), float(e[j])))
                start = j
        results.append(
            ZoneIntervals(
                beta0=float(b),
                safe=tuple(groups[CODE_SAFE]),
                critical=tuple(groups[CODE_CRITICAL]),
                failure=tuple(groups[CODE_FAILURE]),
                settings=settings,
            )
        )
    return results


def integer_ranges(values: list[int]) -> list[tuple[int, int]]:
    """Group sorted integers into ``(first, last)`` runs of consecutive values."""
    runs: list[tuple[int, int]] = []
    for v in values:
        if runs and v == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], v)
        else:
            runs.append((v, v))
    return runs


def integer_degree_zones(zi: ZoneIntervals) -> dict[Zone, list[tuple[int, int]]]:
    """The integer ``phi0`` (deg) in each zone, as runs like the paper's Table 1."""
    beta_deg = math.degrees(zi.beta0)
    ints = [d for d in range(0, math.ceil(beta_deg)) if d < beta_deg - 1e-9]
    by_zone: dict[Zone, list[int]] = {Zone.SAFE: [], Zone.CRITICAL: [], Zone.FAILURE: []}
    for d in ints:
        by_zone[zi.zone_of(math.radians(d))].append(d)
    return {z: integer_ranges(v) for z, v in by_zone.items()}


def format_runs(runs: list[tuple[int, int]]) -> str:
    """``"0 -> 7, 12 -> 14"``; ``"-"`` when empty."""
    if not runs:
        return "-"
    return ", ".join(f"{a} -> {b}" if a != b else f"{a}" for a, b in runs)


# -- zone sources for planning -----------------------------------------------
class ZoneSource(Protocol):
    """Anything that classifies a case and gives the critical upper bound."""

    description: str

    def zone_of(self, beta_deg: float, phi_deg: float) -> Zone:
        """Zone of the case (magnitudes, degrees)."""

    def phi_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        """``phi_u`` (deg) of the critical interval holding the case, or None."""

    def safe_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        """Upper end (deg) of the safe interval holding the case, or None."""

    def note(self, beta_deg: float, phi_deg: float) -> str:
        """An extra remark on the case ('' if none)."""


@dataclass
class ModelZones:
    """Zones computed from the model (exact intervals) by ``settings`` (``None``: the
    defaults), cached per ``beta0``."""

    platform: Platform
    settings: ZoneSettings = ZoneSettings()
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.settings = zone_settings(self.settings)

    @property
    def description(self) -> str:
        s = self.settings
        return (
            f"model zones ({self.platform.name}; eta = {s.eta:g}, "
            f"model = {s.model}, rotors = {s.rotors})"
        )

    def intervals(self, beta_deg: float) -> ZoneIntervals:
        if beta_deg not in self._cache:
            self._cache[beta_deg] = zone_intervals(
                self.platform, math.radians(beta_deg), self.settings
            )
        return self._cache[beta_deg]

    def zone_of(self, beta_deg: float, phi_deg: float) -> Zone:
        if not (0 < beta_deg <= 90 and 0 <= phi_deg < beta_deg):
            return Zone.OUT_OF_DOMAIN
        return self.intervals(beta_deg).zone_of(math.radians(phi_deg))

    def phi_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.CRITICAL:
            return None
        return math.degrees(self.intervals(beta_deg).phi_upper(math.radians(phi_deg)))

    def safe_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.SAFE:
            return None
        phi = math.radians(phi_deg)
        return next(math.degrees(hi) for lo, hi in self.intervals(beta_deg).safe if lo <= phi < hi)

    def note(self, beta_deg: float, phi_deg: float) -> str:
        return ""


@dataclass(frozen=True)
class TableRow:
    """One row of a zone table, integer degrees of ``phi0`` (inclusive)."""

    beta_deg: float
    safe_from_deg: float
    safe_to_deg: float
    critical_from_deg: float
    critical_to_deg: float


TABLE_COLUMNS = ("beta_deg", "safe_from_deg", "safe_to_deg", "critical_from_deg", "critical_to_deg")


@dataclass(frozen=True)
class TableZones:
    """Zones read from a table such as the paper's Table 1.

    ``phi0`` in ``[safe_from, safe_to]`` is safe, in ``(safe_to, critical_to]``
    critical and above ``critical_to`` failure. A case with ``phi0 >= beta0``
    is classified by the table too, with a note that it lies outside the model's
    domain.
    """

    rows: tuple[TableRow, ...]
    source: str = "<table>"

    @property
    def description(self) -> str:
        return f"zone table {self.source}"

    def row(self, beta_deg: float) -> TableRow:
        for r in self.rows:
            if abs(r.beta_deg - beta_deg) < 1e-9:
                return r
        have = ", ".join(f"{r.beta_deg:g}" for r in self.rows)
        raise InputFileError(
            f"zone table {self.source} has no row for beta = {beta_deg:g} deg (rows: {have})"
        )

    def zone_of(self, beta_deg: float, phi_deg: float) -> Zone:
        r = self.row(beta_deg)
        if r.safe_from_deg <= phi_deg <= r.safe_to_deg:
            return Zone.SAFE
        if r.safe_to_deg < phi_deg <= r.critical_to_deg:
            return Zone.CRITICAL
        if phi_deg > r.critical_to_deg:
            return Zone.FAILURE
        return Zone.OUT_OF_DOMAIN

    def phi_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.CRITICAL:
            return None
        return self.row(beta_deg).critical_to_deg

    def safe_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.SAFE:
            return None
        return self.row(beta_deg).safe_to_deg

    def note(self, beta_deg: float, phi_deg: float) -> str:
        if phi_deg >= beta_deg:
            return "phi0 >= beta0 is also outside the model's domain"
        return ""


#: Name that selects the paper's Table 1 (shipped with the package) for ``--zones``.
PAPER_TABLE = "paper"


def read_zone_table(path: str | Path) -> TableZones:
    """Read a zone table CSV (``#`` comment lines allowed), columns :data:`TABLE_COLUMNS`.

    ``path == "paper"`` reads the paper's Table 1 shipped with pushsafe.
    """
    if str(path) == PAPER_TABLE:
        from importlib import resources

        text = resources.files("pushsafe.data").joinpath("paper_table1.csv").read_text()
        return _parse_zone_table(text, "paper Table 1")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a BOM from spreadsheets is fine
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"zone table {path}: cannot be read ({exc})") from None
    return _parse_zone_table(text, str(path))


def _parse_zone_table(text: str, source: str) -> TableZones:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    header, records = csv_records(lines, f"zone table {source}")
    if not header or set(TABLE_COLUMNS) - set(header):
        raise InputFileError(
            f"zone table {source}: needs the columns {','.join(TABLE_COLUMNS)}; "
            f"found {','.join(header or []) or 'none'}"
        )
    rows = []
    for n, rec in enumerate(records, start=1):
        try:
            vals = [float(rec[c]) for c in TABLE_COLUMNS]
        except (TypeError, ValueError):
            raise InputFileError(
                f"zone table {source}: data row {n} has a non-numeric value"
            ) from None
        row = TableRow(*vals)
        if not (
            0 < row.beta_deg <= 90
            and row.safe_from_deg <= row.safe_to_deg < row.critical_from_deg <= row.critical_to_deg
        ):
            raise InputFileError(
                f"zone table {source}: row for beta = {row.beta_deg:g} deg is inconsistent "
                "(need 0 < beta <= 90 and safe_from <= safe_to < critical_from <= critical_to)"
            )
        rows.append(row)
    if not rows:
        raise InputFileError(f"zone table {source}: has no data rows")
    return TableZones(rows=tuple(rows), source=source)
