"""Static equilibrium of the pushing vehicle and the rotor allocation.

Pure, vectorised functions of ``(platform, beta, phi)``; angles in radians.
The conventions are those of ``MODEL.md``:

* ``f_e = G_t sin(phi0) / sin(beta0 - phi0)`` (contact force along the surface normal),
* ``T_sum = G_t sin(beta0) / sin(beta0 - phi0)`` (total thrust),
* the roll torque the rotors must make about the vehicle CoM (body ``+x``)
  ``tau_x = m_e g l_Ge - f_e l_e`` with ``l_e = b1 sin(alpha0)``,
  ``l_Ge = b2 sin(beta0) + b1 sin(phi0)``; since ``f_e l_e = G_t b1 sin(phi0)``
  this is ``m_e g b2 sin(beta0) - m_b g b1 sin(phi0)``, smooth over the domain.
  (The paper's ``tau_x`` is the magnitude ``f_e l_e - m_e g l_Ge = -tau_x``.)

Every rotor's thrust comes from the allocation ``A t = [T_sum, tau_x, 0, 0]``:
the exact inverse for a quadrotor, the minimum-norm solution when every
``km`` is zero and there are four rotors, and the allocation that minimises
the largest rotor thrust (a linear programme) for more rotors. Model
``"consistent"`` is that allocation; model ``"paper"`` reproduces the printed
eqs. (tout)/(tin), whose roll term has ``2 |r^B|`` where ``4 |r^B|`` follows
from the paper's own definitions: it allocates twice the roll torque, which
for the symmetric quadrotor is exactly the printed formula.

Signed angles (``beta``, ``phi`` of one sign) are mirror images: the same
``f_e`` and ``T_sum``, and the roll torque of opposite sign.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import DomainError, PushsafeError
from .platform import Platform, allocation_rows

MODELS = ("consistent", "paper")

_BETA_MAX = np.pi / 2 * (1 + 1e-12)


def check_model(model: str) -> str:
    """Return ``model`` if it is one of :data:`MODELS`, else raise."""
    if model not in MODELS:
        raise PushsafeError(f"model {model!r} is unknown; allowed: {', '.join(MODELS)}")
    return model


def domain(beta, phi) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split signed angles into magnitudes, sign and a validity mask.

    Returns
    -------
    beta0, phi0 : ndarray
        Magnitudes, rad (broadcast to a common shape).
    sign : ndarray
        ``+1`` or ``-1``: the side of the push.
    valid : ndarray of bool
        ``0 < beta0 <= pi/2``, ``0 <= phi0 < beta0`` and one sign.
    """
    beta = np.asarray(beta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if beta.shape != phi.shape:
        beta, phi = np.broadcast_arrays(beta, phi)
    sign = np.copysign(1.0, beta)
    beta0 = np.abs(beta)
    phi0 = phi * sign
    with np.errstate(invalid="ignore"):
        valid = (beta0 > 0) & (beta0 <= _BETA_MAX) & (phi0 >= 0) & (phi0 < beta0)
    return beta0, phi0, sign, valid


def domain_message(beta: float, phi: float) -> str:
    """One line saying why ``(beta, phi)`` (rad) lies outside the domain."""
    b, f = np.degrees(beta), np.degrees(phi)
    at = f"beta = {b:g} deg, phi = {f:g} deg"
    if not (np.isfinite(beta) and np.isfinite(phi)):
        return f"{at}: angles must be finite numbers"
    if beta == 0:
        return f"{at}: beta0 = 0 (a ceiling) is singular; allowed 0 < |beta| <= 90 deg"
    if abs(beta) > _BETA_MAX:
        return f"{at}: |beta| must be <= 90 deg"
    if phi != 0 and np.sign(phi) != np.sign(beta):
        return f"{at}: beta and phi must have the same sign (the vehicle tilts towards the surface)"
    return (
        f"{at}: phi0 must be below beta0 (alpha0 = beta0 - phi0 = "
        f"{abs(b) - abs(f):g} deg; alpha0 <= 0 is singular or unreachable)"
    )


def roll_factor(model: str) -> float:
    """Factor on the roll torque that a model variant allocates (``paper``: 2, see above)."""
    return 2.0 if check_model(model) == "paper" else 1.0


def _forces(platform: Platform, beta0, phi0, sign, valid, mask: bool = True):
    """``f_e``, ``T_sum`` and ``tau_x`` from magnitudes; NaN outside the domain.

    ``mask=False`` skips the NaN masking (callers that mask themselves).
    """
    gt = platform.total_weight
    p = platform
    # in-place arithmetic: this runs over million-point maps
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = gt / np.sin(beta0 - phi0)
        sb, sf = np.sin(beta0), np.sin(phi0)
        f_e = sf * inv
        t_sum = sb * inv
        tau = sign * (sb * (p.m_e * p.g * p.b2) - (p.mass * p.g * p.b1) * sf)
    bad = ~valid
    if mask and np.any(bad):
        f_e, t_sum, tau = (np.where(bad, np.nan, a) for a in (f_e, t_sum, tau))
    return f_e, t_sum, tau


def contact_force(platform: Platform, beta, phi) -> tuple[np.ndarray, np.ndarray]:
    """``f_e`` and ``T_sum`` (N) at signed angles; NaN outside the domain."""
    f_e, t_sum, _ = _forces(platform, *domain(beta, phi))
    return f_e, t_sum


def roll_torque(platform: Platform, beta, phi) -> np.ndarray:
    """Roll torque the rotors must make about the vehicle CoM, N*m (body ``+x``).

    ``tau_x = m_e g l_Ge - f_e l_e``, signed by the push side; NaN outside the domain.
    """
    return _forces(platform, *domain(beta, phi))[2]


@dataclass(frozen=True, eq=False)
class Allocator:
    """Maps a body wrench ``[T, tau_x, tau_y, (tau_z)]`` to rotor thrusts.

    Attributes
    ----------
    platform : Platform
        The vehicle.
    """

    platform: Platform

    @cached_property
    def matrix(self) -> np.ndarray:
        """Allocation matrix ``A``, shape ``(m, n)``; ``m`` is 3 without yaw information."""
        p = self.platform
        return allocation_rows(p.px, p.py, p.km)

    @property
    def kind(self) -> str:
        """``"inverse"``, ``"min-norm"`` or ``"min-max"`` (linear programme)."""
        m, n = self.matrix.shape
        if n == m:
            return "inverse"
        if n == 4:
            return "min-norm"
        return "min-max"

    @property
    def is_linear(self) -> bool:
        """Whether thrusts are a fixed linear map of the wrench."""
        return self.kind != "min-max"

    @cached_property
    def pinv(self) -> np.ndarray:
        """``P`` with ``t = P w`` for a linear allocation, shape ``(n, m)``."""
        a = self.matrix
        return np.linalg.inv(a) if a.shape[0] == a.shape[1] else np.linalg.pinv(a)

    def thrust(self, t_sum, tau_x) -> np.ndarray:
        """Rotor thrusts (N) for total thrust and roll torque, zero pitch and yaw.

        Parameters
        ----------
        t_sum, tau_x : array_like
            Total thrust, N, and body roll torque, N*m (broadcast together).

        Returns
        -------
        ndarray, shape ``(..., n)``
            NaN where an input is NaN.
        """
        t_sum, tau_x = np.broadcast_arrays(np.asarray(t_sum, float), np.asarray(tau_x, float))
        if self.is_linear:
            p = self.pinv
            return t_sum[..., None] * p[:, 0] + tau_x[..., None] * p[:, 1]
        out = np.full(t_sum.shape + (self.platform.n_rotors,), np.nan)
        flat_t, flat_tau, flat_out = t_sum.ravel(), tau_x.ravel(), out.reshape(-1, out.shape[-1])
        for k in range(flat_t.size):
            if np.isfinite(flat_t[k]) and np.isfinite(flat_tau[k]):
                flat_out[k] = self._min_max(flat_t[k], flat_tau[k])
        return out

    def _min_max(self, t_sum: float, tau_x: float) -> np.ndarray:
        from scipy.optimize import linprog

        a = self.matrix
        m, n = a.shape
        w = np.zeros(m)
        w[0], w[1] = t_sum, tau_x
        # variables: t_1..t_n, s; minimise s subject to A t = w, t_i <= s, t_i >= T_min
        c = np.zeros(n + 1)
        c[-1] = 1.0
        a_ub = np.hstack([np.eye(n), -np.ones((n, 1))])
        a_eq = np.hstack([a, np.zeros((m, 1))])
        bounds = [(self.platform.t_min, None)] * n + [(None, None)]
        res = linprog(c, A_ub=a_ub, b_ub=np.zeros(n), A_eq=a_eq, b_eq=w, bounds=bounds)
        if res.status == 0:
            return res.x[:n]
        # No allocation keeps every rotor above T_min: report the minimum-norm
        # one, which (like every allocation) has a rotor below T_min.
        return np.linalg.pinv(a) @ w


@dataclass(frozen=True)
class Equilibrium:
    """The quasi-static equilibrium at one or many operating points.

    All arrays share the broadcast shape of the inputs; ``thrust`` has one more
    trailing axis (rotors, in the platform's order). Points outside the domain
    are NaN and ``valid`` is False there.

    Attributes
    ----------
    beta, phi : ndarray
        Signed surface and roll angles, rad.
    f_e : ndarray
        Contact force along the surface normal, N.
    t_sum : ndarray
        Total thrust, N.
    tau_x : ndarray
        Roll torque the rotors make about the vehicle CoM, N*m (body ``+x``).
    thrust : ndarray
        Each rotor's thrust, N, shape ``(..., n_rotors)``.
    valid : ndarray of bool
        Inside the model's domain.
    model : str
        ``"consistent"`` or ``"paper"``.
    """

    beta: np.ndarray
    phi: np.ndarray
    f_e: np.ndarray
    t_sum: np.ndarray
    tau_x: np.ndarray
    thrust: np.ndarray
    valid: np.ndarray
    model: str

    def to_dict(self) -> dict:
        """JSON-ready values (lists; NaN as ``None``)."""

        def clean(a):
            a = np.asarray(a, dtype=float)
            return None if a.ndim == 0 and not np.isfinite(a) else _tolist(a)

        return {
            "model": self.model,
            "beta_deg": _tolist(np.degrees(self.beta)),
            "phi_deg": _tolist(np.degrees(self.phi)),
            "f_e_N": clean(self.f_e),
            "t_sum_N": clean(self.t_sum),
            "tau_x_Nm": clean(self.tau_x),
            "thrust_N": clean(self.thrust),
            "valid": np.asarray(self.valid).tolist(),
        }


def _tolist(a):
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return float(a) if np.isfinite(a) else None
    return [_tolist(x) for x in a]


def equilibrium(
    platform: Platform, beta, phi, model: str = "consistent", allocator: Allocator | None = None
) -> Equilibrium:
    """Contact force, total thrust, roll torque and every rotor's thrust.

    Parameters
    ----------
    platform
        The vehicle.
    beta, phi : float or array_like
        Signed surface orientation and roll, rad (broadcast together).
    model
        ``"consistent"`` (default) or ``"paper"`` (see module docstring).
    allocator
        Reuse an allocator (saves rebuilding it in loops).

    Raises
    ------
    DomainError
        For scalar inputs outside the domain. Array inputs come back NaN there.
    """
    check_model(model)
    beta_a = np.asarray(beta, dtype=float)
    phi_a = np.asarray(phi, dtype=float)
    dom = domain(beta_a, phi_a)
    valid = dom[3]
    if beta_a.ndim == 0 and phi_a.ndim == 0 and not bool(valid):
        raise DomainError(domain_message(float(beta_a), float(phi_a)))
    f_e, t_sum, tau = _forces(platform, *dom)
    alloc = allocator or Allocator(platform)
    thrust = alloc.thrust(t_sum, roll_factor(model) * tau)
    b, f = np.broadcast_arrays(beta_a, phi_a)
    return Equilibrium(
        beta=b, phi=f, f_e=f_e, t_sum=t_sum, tau_x=tau, thrust=thrust, valid=valid, model=model
    )
