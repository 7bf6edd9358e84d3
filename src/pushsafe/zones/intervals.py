"""Exact zones: the safe, critical and failure intervals of ``phi0`` at each ``beta0``.

A zone is a union of intervals of ``phi0``, not always ``[0, phi_s]``: the
boundaries are the roots of ``t_i(phi0) = level`` for the levels ``T_min``,
``eta T_max`` and ``T_max``, found by :mod:`pushsafe.zones.roots`;
:func:`zone_intervals` judges one point between each two of them
(:func:`~pushsafe.zones.pointwise.classify_thrust`) and returns the
:class:`ZoneIntervals`.

Risk in the critical zone (paper Sec. V-B): ``lambda = phi0 / phi_u`` with
``phi_u`` the upper end of the critical interval that holds ``phi0``
(:meth:`ZoneIntervals.risk`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DomainError
from ..platform import Platform
from ..statics import Allocator, equilibrium
from .pointwise import (
    CODE_CRITICAL,
    CODE_FAILURE,
    CODE_SAFE,
    Zone,
    ZoneSettings,
    checked_rotors,
    classify_thrust,
    zone_settings,
)
from .roots import breakpoints

__all__ = ["Interval", "ZoneIntervals", "zone_intervals"]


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
    bps = breakpoints(platform, alloc, betas, idx, settings)

    edges = [np.concatenate([[0.0], bp, [b]]) for bp, b in zip(bps, betas, strict=True)]
    mids = np.concatenate([0.5 * (e[1:] + e[:-1]) for e in edges])
    bmid = np.concatenate([np.full(e.size - 1, b) for e, b in zip(edges, betas, strict=True)])
    eq = equilibrium(platform, bmid, mids, model, alloc)
    codes = classify_thrust(eq.thrust[..., idx], platform, eta, idx)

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
