"""Force-first design: from the contact force wanted to the roll and lock angle to set.

A technician at the rig starts from the force to apply to a surface tilted by
``beta0``. The quasi-static equilibrium (``docs/model.md``, eqs. z and y)

    T_sum sin(phi0) = f_e sin(beta0),   T_sum cos(phi0) = G_t + f_e cos(beta0)

gives the roll at which the vehicle pushes with ``f_e = F``:

    phi0 = atan2(F sin(beta0), G_t + F cos(beta0)),   alpha0 = beta0 - phi0,

the joint lock angle to set. Everything else (``T_sum``, each rotor's thrust,
the zone, ``lambda``) comes from :mod:`pushsafe.statics` and :mod:`pushsafe.zones`
at that roll.

Force limits of a surface
-------------------------
``f_e(phi0)`` rises strictly with ``phi0`` on ``[0, beta0)`` (from 0 to
infinity), so each zone interval of ``phi0`` maps to one interval of force.
A zone can be a union of intervals (with the ``paper`` model at
``beta0 = 90 deg`` the inner rotors make ``phi0 = 0`` critical, a safe band
follows, then critical again). A push builds its force from zero, so the
limits reported are those of the *ramp*:

* ``max_force_safe_n``: the largest force such that every force from 0 up to
  it is safe (the upper end of the safe interval that starts at ``phi0 = 0``);
  ``None`` when ``phi0 = 0`` is not safe.
* ``max_force_critical_n``: the largest force such that every force from 0 up
  to it is safe or critical (the start of the first failure interval):
  beyond it a rotor saturates on the way up.

Every zone's intervals in force are given too (``safe_forces_n``, ...), so a
safe band that does not start at zero is not hidden.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import DomainError, PushsafeError
from .estimates import FailureEstimate
from .platform import Platform
from .statics import contact_force, equilibrium
from .zones import Zone, ZoneIntervals, ZoneSettings, zone_intervals, zone_settings

__all__ = [
    "DesignPoint",
    "DesignTable",
    "ForceEnvelope",
    "ForceLimits",
    "check_beta",
    "check_force",
    "design",
    "design_at_roll",
    "design_for",
    "design_table",
    "force_envelope",
    "force_limits",
    "limits_text",
    "roll_for_force",
]

ForceInterval = tuple[float, float]


def roll_for_force(platform: Platform, beta, force) -> np.ndarray:
    """Roll magnitude ``phi0`` (rad) at which the vehicle pushes with ``f_e = force``.

    Parameters
    ----------
    platform
        The vehicle (``G_t`` is its total weight).
    beta : float or array_like
        Surface orientation magnitude ``beta0``, rad, in ``(0, pi/2]``.
    force : float or array_like
        Contact force along the surface normal, N, positive (broadcast with ``beta``).

    Returns
    -------
    ndarray
        ``phi0`` in ``(0, beta0)``, rad.
    """
    beta = np.asarray(beta, dtype=float)
    force = np.asarray(force, dtype=float)
    return np.arctan2(force * np.sin(beta), platform.total_weight + force * np.cos(beta))


def check_force(force: float) -> float:
    """Return ``force`` (N) if it is a finite positive number, else raise one line."""
    if isinstance(force, bool) or not isinstance(force, (int, float)):
        raise PushsafeError(f"force = {force!r}: must be a number of newtons", param="force")
    if not math.isfinite(force) or force <= 0:
        raise PushsafeError(
            f"force = {force:g} N: the contact force must be a positive number", param="force"
        )
    return float(force)


def check_beta(beta_deg: float) -> float:
    """Return ``beta_deg`` if ``0 < |beta| <= 90`` deg, else raise one line."""
    if not (math.isfinite(beta_deg) and 0 < abs(beta_deg) <= 90):
        raise DomainError(
            f"beta = {beta_deg:g} deg: the surface orientation must satisfy 0 < |beta| <= 90 deg",
            param="beta",
        )
    return float(beta_deg)


@dataclass(frozen=True)
class ForceLimits:
    """The forces a surface allows, from the exact zones (see the module docstring).

    Attributes
    ----------
    beta_deg : float
        Surface orientation magnitude, deg.
    max_force_safe_n, max_force_critical_n : float or None
        Ramp limits, N; ``None`` when the ramp starts outside that zone.
    phi_safe_deg, phi_critical_deg : float or None
        The rolls, deg, at those forces.
    safe_forces_n, critical_forces_n, failure_forces_n : tuple of (lo, hi)
        Each zone's intervals of force, N (``inf`` for the open upper end).
    """

    beta_deg: float
    max_force_safe_n: float | None
    max_force_critical_n: float | None
    phi_safe_deg: float | None
    phi_critical_deg: float | None
    safe_forces_n: tuple[ForceInterval, ...]
    critical_forces_n: tuple[ForceInterval, ...]
    failure_forces_n: tuple[ForceInterval, ...]

    def to_dict(self) -> dict[str, Any]:
        def ivs(v):
            return [[_num(lo), _num(hi)] for lo, hi in v]

        return {
            "beta_deg": self.beta_deg,
            "max_force_safe_n": self.max_force_safe_n,
            "max_force_critical_n": self.max_force_critical_n,
            "phi_safe_deg": self.phi_safe_deg,
            "phi_critical_deg": self.phi_critical_deg,
            "safe_forces_n": ivs(self.safe_forces_n),
            "critical_forces_n": ivs(self.critical_forces_n),
            "failure_forces_n": ivs(self.failure_forces_n),
        }


def _num(v: float) -> float | None:
    """JSON-safe number: ``inf`` (an open end) as ``None``."""
    return float(v) if math.isfinite(v) else None


def _limits_from_intervals(platform: Platform, zi: ZoneIntervals) -> ForceLimits:
    ends = sorted({lo for lo, _, _ in zi.pieces()} | {hi for _, hi, _ in zi.pieces()})
    inner = np.array([e for e in ends if e < zi.beta0])
    forces = dict(zip(inner.tolist(), contact_force(platform, zi.beta0, inner)[0], strict=True))

    def f(phi: float) -> float:
        return float(forces[phi]) if phi < zi.beta0 else math.inf

    def ivs(intervals):
        return tuple((f(lo), f(hi)) for lo, hi in intervals)

    pieces = zi.pieces()
    safe_hi = pieces[0][1] if pieces[0][2] is Zone.SAFE else None
    crit_hi = None
    for _lo, hi, z in pieces:
        if z is Zone.FAILURE:
            break
        crit_hi = hi

    def finite_or_none(phi):
        if phi is None:
            return None, None
        v = f(phi)
        return (v, math.degrees(phi)) if math.isfinite(v) else (None, None)

    fs, ps = finite_or_none(safe_hi)
    fc, pc = finite_or_none(crit_hi)
    return ForceLimits(
        beta_deg=round(math.degrees(zi.beta0), 10),
        max_force_safe_n=fs,
        max_force_critical_n=fc,
        phi_safe_deg=ps,
        phi_critical_deg=pc,
        safe_forces_n=ivs(zi.safe),
        critical_forces_n=ivs(zi.critical),
        failure_forces_n=ivs(zi.failure),
    )


def force_limits(
    platform: Platform, beta_deg, settings: ZoneSettings | None = None
) -> ForceLimits | list[ForceLimits]:
    """Largest safe and critical force (ramp limits) for one or many surfaces.

    Parameters
    ----------
    beta_deg : float or sequence of float
        Surface orientation magnitude(s) ``beta0``, deg, in ``(0, 90]``.
    settings : ZoneSettings, optional
        How zones are judged (default :class:`~pushsafe.zones.ZoneSettings`).

    Returns
    -------
    ForceLimits, or a list of them for sequence input.
    """
    scalar = np.ndim(beta_deg) == 0
    betas = [check_beta(float(b)) for b in np.atleast_1d(beta_deg)]
    zis = zone_intervals(platform, np.radians(betas), zone_settings(settings))
    out = [_limits_from_intervals(platform, zi) for zi in zis]
    return out[0] if scalar else out


@dataclass(frozen=True)
class DesignPoint:
    """Set-points and checks for one surface and one contact force (or roll).

    Attributes
    ----------
    platform : str
        Platform name.
    beta_deg, phi_deg, alpha_deg : float
        Surface orientation, roll reference and joint lock angle, deg (signed;
        ``phi`` and ``alpha`` share the sign of ``beta``).
    force_n : float
        Contact force along the surface normal, N.
    t_sum_n, tau_x_nm : float
        Total thrust, N; roll torque about the vehicle CoM, N*m.
    rotor_thrust_n, rotor_share : tuple of float
        Each rotor's thrust, N, and its share of ``T_max`` (1 = saturated).
    rotor_labels : tuple of str
        Rotor names with their side (``in``/``out``).
    t_max_n : float
        Rotor thrust limit, N.
    zone : Zone
        Zone of the point.
    risk : float or None
        ``lambda`` in the critical zone.
    phi_u_deg : float or None
        Upper end of the critical interval holding the point, deg.
    limits : ForceLimits
        The forces this surface allows.
    settings : ZoneSettings
        How the zone was judged.
    pfail : FailureEstimate or None
        P(failure) under uncertainty, when asked for.
    """

    platform: str
    beta_deg: float
    phi_deg: float
    alpha_deg: float
    force_n: float
    t_sum_n: float
    tau_x_nm: float
    rotor_thrust_n: tuple[float, ...]
    rotor_share: tuple[float, ...]
    rotor_labels: tuple[str, ...]
    t_max_n: float
    zone: Zone
    risk: float | None
    phi_u_deg: float | None
    limits: ForceLimits
    settings: ZoneSettings
    pfail: FailureEstimate | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values; units in the key names."""
        return {
            "platform": self.platform,
            "model": self.settings.model,
            "rotors": self.settings.rotors,
            "eta": self.settings.eta,
            "beta_deg": self.beta_deg,
            "force_n": self.force_n,
            "phi_deg": self.phi_deg,
            "alpha_deg": self.alpha_deg,
            "t_sum_n": self.t_sum_n,
            "tau_x_nm": self.tau_x_nm,
            "rotor_thrust_n": list(self.rotor_thrust_n),
            "rotor_share_of_t_max": list(self.rotor_share),
            "rotor_labels": list(self.rotor_labels),
            "t_max_n": self.t_max_n,
            "zone": self.zone.value,
            "risk": self.risk,
            "phi_u_deg": self.phi_u_deg,
            "max_force_safe_n": self.limits.max_force_safe_n,
            "max_force_critical_n": self.limits.max_force_critical_n,
            "limits": self.limits.to_dict(),
            "p_failure": None if self.pfail is None else self.pfail.to_dict(),
        }

    def to_table(self) -> str:
        """A few lines for the person setting up the rig."""
        lim = self.limits
        lines = [
            f"{self.platform}: push with f_e = {self.force_n:g} N on beta = {self.beta_deg:g} deg",
            f"  {self.settings.describe()}",
            f"  roll reference phi0 = {self.phi_deg:.3f} deg",
            f"  joint lock angle alpha0 = beta0 - phi0 = {self.alpha_deg:.3f} deg",
            f"  T_sum = {self.t_sum_n:.4f} N, tau_x = {self.tau_x_nm:.4f} N*m",
        ]
        for lab, t, s in zip(self.rotor_labels, self.rotor_thrust_n, self.rotor_share, strict=True):
            lines.append(f"  rotor {lab:8s} {t:8.4f} N  {100 * s:6.1f} % of T_max")
        lines.append(f"  zone: {self.zone.value} ({self.zone.message})")
        if self.risk is not None:
            lines.append(f"  risk lambda = {self.risk:.3f} (phi_u = {self.phi_u_deg:.3f} deg)")
        lines.append(f"  on this surface: {limits_text(lim)}")
        extra = _band_text(lim)
        if extra:
            lines.append(f"  {extra}")
        if self.pfail is not None:
            lines.append(f"  {self.pfail.describe()}")
        return "\n".join(lines)


def limits_text(lim: ForceLimits) -> str:
    """``largest safe force 3.1 N, largest critical force 9.9 N`` in words."""
    safe = (
        f"largest safe force {lim.max_force_safe_n:.3f} N (phi0 = {lim.phi_safe_deg:.3f} deg)"
        if lim.max_force_safe_n is not None
        else "no force is safe from zero up (phi0 = 0 is already outside the safe zone)"
    )
    crit = (
        f"largest critical force {lim.max_force_critical_n:.3f} N "
        f"(phi0 = {lim.phi_critical_deg:.3f} deg)"
        if lim.max_force_critical_n is not None
        else "no force stays within the rotor limits"
    )
    return f"{safe}; {crit}"


def _band_text(lim: ForceLimits) -> str:
    """Safe bands that do not start at zero, said (they are not reachable by a safe ramp)."""
    bands = [(lo, hi) for lo, hi in lim.safe_forces_n if lo > 0]
    if not bands:
        return ""
    txt = ", ".join(f"{lo:.3f} -> {hi:.3f} N" for lo, hi in bands)
    return f"safe again in {txt} (the ramp up to it passes through the critical zone)"


def _points(
    platform: Platform,
    betas_deg: np.ndarray,
    phis_rad: np.ndarray,
    forces: np.ndarray | None,
    settings: ZoneSettings,
) -> list[DesignPoint]:
    """Design points at signed ``beta`` (deg) and roll magnitudes (rad), vectorised."""
    sign = np.copysign(1.0, betas_deg)
    beta = np.radians(betas_deg)
    phi = sign * phis_rad
    eq = equilibrium(platform, beta, phi, settings.model)
    uniq = sorted({float(b) for b in betas_deg})
    zis = dict(zip(uniq, zone_intervals(platform, np.radians(uniq), settings), strict=True))
    lims = {b: _limits_from_intervals(platform, zi) for b, zi in zis.items()}
    out = []
    for k in range(betas_deg.size):
        b = float(betas_deg[k])
        zi = zis[b]
        f0 = float(phis_rad[k])
        risk = zi.risk(f0)
        thrust = tuple(float(t) for t in eq.thrust[k])
        out.append(
            DesignPoint(
                platform=platform.name,
                beta_deg=b,
                phi_deg=float(np.degrees(phi[k])),
                alpha_deg=float(np.degrees(beta[k] - phi[k])),
                force_n=float(eq.f_e[k]) if forces is None else float(forces[k]),
                t_sum_n=float(eq.t_sum[k]),
                tau_x_nm=float(eq.tau_x[k]),
                rotor_thrust_n=thrust,
                rotor_share=tuple(t / c for t, c in zip(thrust, platform.rotor_t_max, strict=True)),
                rotor_labels=tuple(platform.rotor_labels(float(sign[k]))),
                t_max_n=platform.t_max,
                zone=zi.zone_of(f0),
                risk=risk,
                phi_u_deg=None if risk is None else math.degrees(zi.phi_upper(f0)),
                limits=lims[b],
                settings=settings,
            )
        )
    return out


def design(
    platform: Platform,
    beta_deg: float,
    force_n: float,
    settings: ZoneSettings | None = None,
) -> DesignPoint:
    """Roll reference, lock angle, thrusts and zone for pushing with ``force_n`` on ``beta_deg``.

    Parameters
    ----------
    platform
        The vehicle.
    beta_deg
        Surface orientation, deg, ``0 < |beta| <= 90`` (a negative one is the mirrored push).
    force_n
        Contact force wanted along the surface normal, N, positive.
    settings
        How zones are judged (default :class:`~pushsafe.zones.ZoneSettings`).

    Raises
    ------
    PushsafeError
        For a non-positive or non-finite force, or a ``beta`` out of range.
    """
    settings = zone_settings(settings)
    b = check_beta(float(beta_deg))
    f = check_force(force_n)
    phi0 = roll_for_force(platform, math.radians(abs(b)), f)
    return _points(platform, np.array([b]), np.atleast_1d(phi0), np.array([f]), settings)[0]


def design_at_roll(
    platform: Platform,
    beta_deg: float,
    phi_deg: float,
    settings: ZoneSettings | None = None,
) -> DesignPoint:
    """The same set-points for a planned case given by its roll (``beta``, ``phi`` in deg),
    judged by ``settings`` (default :class:`~pushsafe.zones.ZoneSettings`).

    Raises
    ------
    DomainError
        Outside ``0 < |beta| <= 90``, ``0 <= phi0 < beta0``.
    """
    settings = zone_settings(settings)
    b = check_beta(float(beta_deg))
    f0 = abs(float(phi_deg))
    if not f0 < abs(b) or (phi_deg != 0 and math.copysign(1, phi_deg) != math.copysign(1, b)):
        raise DomainError(
            f"beta = {b:g} deg, phi = {phi_deg:g} deg: need 0 <= phi0 < beta0, one sign"
        )
    return _points(platform, np.array([b]), np.array([math.radians(f0)]), None, settings)[0]


@dataclass(frozen=True)
class DesignTable:
    """Set-points for every surface x force pair: the lock-angle table for the rig.

    Attributes
    ----------
    betas_deg, forces_n : tuple of float
        The surfaces (deg) and forces (N), in the order given.
    points : tuple of DesignPoint
        Row-major: ``points[i * len(forces_n) + j]`` is surface ``i``, force ``j``.
    limits : tuple of ForceLimits
        One per surface.
    settings : ZoneSettings
        How the zones were judged.
    """

    platform: str
    betas_deg: tuple[float, ...]
    forces_n: tuple[float, ...]
    points: tuple[DesignPoint, ...]
    limits: tuple[ForceLimits, ...]
    settings: ZoneSettings

    def point(self, i: int, j: int) -> DesignPoint:
        return self.points[i * len(self.forces_n) + j]

    def to_dict(self) -> dict[str, Any]:
        return {
            "platform": self.platform,
            "model": self.settings.model,
            "rotors": self.settings.rotors,
            "eta": self.settings.eta,
            "beta_deg": list(self.betas_deg),
            "force_n": list(self.forces_n),
            "points": [p.to_dict() for p in self.points],
            "limits": [lim.to_dict() for lim in self.limits],
        }

    def to_table(self) -> str:
        head = ["beta0"] + [f"F = {f:g} N" for f in self.forces_n]
        head += ["max safe F", "max critical F"]
        rows = [head]
        for i, b in enumerate(self.betas_deg):
            row = [f"{b:g}"]
            for j in range(len(self.forces_n)):
                p = self.point(i, j)
                row.append(f"{p.alpha_deg:.2f} / {p.phi_deg:.2f} {p.zone.value}")
            lim = self.limits[i]
            row += [
                "-" if lim.max_force_safe_n is None else f"{lim.max_force_safe_n:.3f} N",
                "-" if lim.max_force_critical_n is None else f"{lim.max_force_critical_n:.3f} N",
            ]
            rows.append(row)
        widths = [max(len(r[k]) for r in rows) for k in range(len(head))]
        s = self.settings
        lines = [
            f"{self.platform}; model = {s.model}, rotors = {s.rotors}, eta = {s.eta:g}",
            "Joint lock angle alpha0 / roll reference phi0 (deg) and zone, per surface and force:",
        ]
        body = [
            "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows
        ]
        body.insert(1, "  ".join("-" * w for w in widths))
        est = [p for p in self.points if p.pfail is not None]
        if est:
            body.append("P(failure) at each point (simulated, " + est[0].pfail.model_text() + "):")
            body += [
                f"  beta0 = {p.beta_deg:g}, F = {p.force_n:g} N: {p.pfail.short()}" for p in est
            ]
        return "\n".join(lines + body)


def design_table(
    platform: Platform,
    betas_deg: Sequence[float],
    forces_n: Sequence[float],
    settings: ZoneSettings | None = None,
) -> DesignTable:
    """:func:`design` for every surface x force pair, in one vectorised pass (``settings`` as
    :func:`design`)."""
    settings = zone_settings(settings)
    bs = [check_beta(float(b)) for b in betas_deg]
    fs = [check_force(f) for f in forces_n]
    if not bs or not fs:
        raise PushsafeError("beta and force need at least one value each", param="beta")
    bb, ff = np.meshgrid(np.array(bs), np.array(fs), indexing="ij")
    phi0 = roll_for_force(platform, np.radians(np.abs(bb)), ff)
    pts = _points(platform, bb.ravel(), phi0.ravel(), ff.ravel(), settings)
    lims = tuple(pts[i * len(fs)].limits for i in range(len(bs)))
    return DesignTable(
        platform=platform.name,
        betas_deg=tuple(bs),
        forces_n=tuple(fs),
        points=tuple(pts),
        limits=lims,
        settings=settings,
    )


def design_for(
    platform: Platform,
    betas_deg: Sequence[float],
    forces_n: Sequence[float],
    settings: ZoneSettings | None = None,
) -> DesignPoint | DesignTable:
    """:func:`design` for one surface and one force, else :func:`design_table` (``settings``
    as :func:`design`).

    P(failure) under uncertainty at each point is added by
    :func:`pushsafe.sweep.estimate.design_failures` (the simulation lives above
    the model).
    """
    if len(betas_deg) == 1 and len(forces_n) == 1:
        return design(platform, betas_deg[0], forces_n[0], settings)
    return design_table(platform, betas_deg, forces_n, settings)


@dataclass(frozen=True)
class ForceEnvelope:
    """Largest safe and critical force against ``beta0`` (the figure the paper lacks).

    Attributes
    ----------
    beta_deg : ndarray
        Surface orientations, deg.
    max_force_safe_n, max_force_critical_n : ndarray
        Ramp limits, N (NaN where the ramp starts outside that zone).
    platform : str
        Platform name.
    settings : ZoneSettings
        How the zones were judged.
    """

    beta_deg: np.ndarray
    max_force_safe_n: np.ndarray
    max_force_critical_n: np.ndarray
    limits: tuple[ForceLimits, ...]
    platform: str
    settings: ZoneSettings

    def to_dict(self) -> dict[str, Any]:
        from ._util import json_ready

        return json_ready(
            {
                "platform": self.platform,
                **self.settings.to_dict(),
                "beta_deg": self.beta_deg.tolist(),
                "max_force_safe_n": self.max_force_safe_n.tolist(),
                "max_force_critical_n": self.max_force_critical_n.tolist(),
            }
        )

    def plot(self, path, *, marks=(), formats=("png", "svg")):
        """Draw it (:func:`pushsafe.viz.design.force_envelope_figure`); the files written."""
        from .viz.design import force_envelope_figure

        return force_envelope_figure(self, path, marks=marks, formats=formats)


def force_envelope(
    platform: Platform,
    betas_deg=None,
    settings: ZoneSettings | None = None,
) -> ForceEnvelope:
    """Largest safe and critical force (ramp limits) against ``beta0``.

    Parameters
    ----------
    betas_deg : array_like, optional
        Surfaces, deg; default 0.5 to 90 deg in steps of 0.5 deg.
    settings : ZoneSettings, optional
        How zones are judged (default :class:`~pushsafe.zones.ZoneSettings`).
    """
    settings = zone_settings(settings)
    b = np.arange(0.5, 90.0 + 1e-9, 0.5) if betas_deg is None else np.asarray(betas_deg, float)
    lims = force_limits(platform, list(b), settings)

    def arr(key):
        return np.array([np.nan if getattr(x, key) is None else getattr(x, key) for x in lims])

    return ForceEnvelope(
        b,
        arr("max_force_safe_n"),
        arr("max_force_critical_n"),
        tuple(lims),
        platform.name,
        settings,
    )
