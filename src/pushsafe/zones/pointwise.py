"""What a zone is and how one operating point is judged: :class:`ZoneSettings`, :func:`classify`.

For a surface orientation ``beta0`` a roll ``phi0`` in ``[0, beta0)`` is

* **safe** if every checked rotor's thrust lies in ``[T_min, eta T_max]``,
* **critical** if every checked rotor lies in ``[T_min, T_max]`` and one is
  above ``eta T_max``,
* **failure** otherwise (a rotor would have to exceed ``T_max`` or pull).

The checked rotors are every rotor (``rotors = "all"``, the default) or the
rotors on the far side of the push plane (``"outer"``, the paper's ``T_out``
criterion). The safety factor, the per-rotor model and the checked rotors
travel together as one :class:`ZoneSettings`. :func:`classify` judges arrays
of points (integer codes), :func:`zone_at` one point (a :class:`Zone`); the
exact intervals are :mod:`pushsafe.zones.intervals`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import DomainError, PushsafeError
from ..platform import Platform
from ..statics import (
    Allocator,
    check_model,
    domain,
    domain_message,
    equilibrium,
    forces,
    roll_factor,
)

if TYPE_CHECKING:  # pragma: no cover
    from .sources import ModelZones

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
    "ROTORS",
    "Zone",
    "zone_at",
    "ZoneSettings",
    "zone_settings",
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
        # the one import up the package: ModelZones is judged by these very settings
        from .sources import ModelZones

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


def classify_thrust(
    thrust: np.ndarray, platform: Platform, eta: float, idx: np.ndarray | None = None
) -> np.ndarray:
    """Integer zone codes from rotor thrusts of the checked rotors.

    Parameters
    ----------
    thrust : ndarray, shape ``(..., k)``
        Thrusts of the checked rotors, N; NaN marks out-of-domain points.
    idx : ndarray of int, optional
        Which rotors they are (:func:`checked_rotors`): each is judged by its own
        ceiling (:attr:`~pushsafe.platform.Platform.rotor_t_max`); without it, every
        rotor by ``t_max``.

    Returns
    -------
    ndarray of int8
        :data:`CODE_SAFE`, :data:`CODE_CRITICAL`, :data:`CODE_FAILURE` or
        :data:`CODE_OUT_OF_DOMAIN`.
    """
    with np.errstate(invalid="ignore"):
        lo = np.min(thrust, axis=-1)
        if idx is not None and platform.rotor_scale is not None:
            # each rotor's thrust as the same share of t_max as it is of its own ceiling
            thrust = thrust * (platform.t_max / platform.rotor_t_max[np.asarray(idx)])
        hi = np.max(thrust, axis=-1)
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
        idx = checked_rotors(platform, rotors)
        code = classify_thrust(eq.thrust[..., idx], platform, eta, idx)
        if rotors == "outer":
            idx_m = checked_rotors(platform, rotors, -1)
            mirrored = classify_thrust(eq.thrust[..., idx_m], platform, eta, idx_m)
            code = np.where(sign < 0, mirrored, code)
        return code[0] if scalar else code
    # Linear allocation: t_i = P_i0 T_sum + P_i1 tau_x, one pass per distinct
    # checked rotor row (a symmetric quadrotor has two), no (..., n) temporaries.
    _, t_sum, tau = forces(platform, *dom, mask=False)
    tau *= roll_factor(model)
    p = platform
    code = None
    for side in sides:
        idx = checked_rotors(platform, rotors, side)
        share = p.t_max / p.rotor_t_max[idx]  # 1 unless the rotors have their own ceilings
        rows = np.unique(np.column_stack([alloc.pinv[idx, :2], share]), axis=0)
        hi = lo = None
        with np.errstate(invalid="ignore"):
            for p0, p1, f in rows:
                t = p0 * t_sum
                t += p1 * tau
                lo = t.copy() if lo is None else np.minimum(lo, t, out=lo)
                if f != 1.0:
                    t = t * f  # judged by its own ceiling (classify_thrust)
                hi = t if hi is None else np.maximum(hi, t, out=hi)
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
