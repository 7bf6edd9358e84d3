"""Static equilibrium of the pushing vehicle and the rotor allocation.

Pure, vectorised functions of ``(platform, beta, phi)``; angles in radians.
The conventions are those of ``docs/model.md``:

* ``f_e = G_t sin(phi0) / sin(beta0 - phi0)`` (contact force along the surface normal),
* ``T_sum = G_t sin(beta0) / sin(beta0 - phi0)`` (total thrust),
* the roll torque the rotors must make about the vehicle CoM (body ``+x``)
  ``tau_x = m_e g l_Ge - f_e l_e`` with ``l_e = b1 sin(alpha0)``,
  ``l_Ge = b2 sin(beta0) + b1 sin(phi0)``; since ``f_e l_e = G_t b1 sin(phi0)``
  this is ``m_e g b2 sin(beta0) - m_b g b1 sin(phi0)``, smooth over the domain.
  (The paper's ``tau_x`` is the magnitude ``f_e l_e - m_e g l_Ge = -tau_x``.)
* with the vehicle CoM ``c = Platform.com_offset`` along body ``+y`` from the
  frame's centre (where the rotors and the joint are placed), the torque about
  the CoM gains ``-c (T_sum - m_b g cos(phi0))``: the joint, the link and the
  contact line move by ``-c`` relative to the CoM. The allocation then uses the
  rotor positions relative to the CoM (``Platform.py``). The term does not
  change sign with the push side: the offset is fixed in the body, so a
  mirrored push sees it on the other side of the surface.

Every rotor's thrust comes from the allocation ``A t = [T_sum, tau_x, 0, 0]``:
the exact inverse for a quadrotor, the minimum-norm solution when every
``km`` is zero and there are four rotors, and the allocation that minimises
the largest rotor thrust (a linear programme) for more rotors; the latter is
solved once per platform as a piecewise-linear function of ``tau_x / T_sum``
(see :class:`MinMaxTable`), not per operating point. Model
``"consistent"`` is that allocation; model ``"paper"`` reproduces the printed
eqs. (tout)/(tin), whose roll term has ``2 |r^B|`` where ``4 |r^B|`` follows
from the paper's own definitions: it allocates twice the roll torque, which
for the symmetric quadrotor is exactly the printed formula.

Signed angles (``beta``, ``phi`` of one sign) are mirror images: the same
``f_e`` and ``T_sum``, and the roll torque of opposite sign.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from itertools import combinations, product

import numpy as np

from .errors import DomainError, PushsafeError
from .platform import Platform, allocation_rows

__all__ = [
    "forces",
    "Allocator",
    "check_model",
    "contact_force",
    "domain",
    "domain_message",
    "Equilibrium",
    "equilibrium",
    "MAX_EXACT_ROTORS",
    "min_max_table",
    "MinMaxTable",
    "MODELS",
    "roll_factor",
    "roll_torque",
]


MODELS = ("consistent", "paper")

_BETA_MAX = np.pi / 2 * (1 + 1e-12)


def check_model(model: str) -> str:
    """Return ``model`` if it is one of :data:`MODELS`, else raise."""
    if model not in MODELS:
        raise PushsafeError(
            f"model = {model!r} is unknown; allowed: {', '.join(MODELS)}", param="model"
        )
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


def forces(platform: Platform, beta0, phi0, sign, valid, mask: bool = True):
    """``f_e``, ``T_sum`` and ``tau_x`` from the output of :func:`domain`; NaN outside it.

    The arguments are :func:`domain`'s four arrays; ``mask=False`` skips the
    NaN masking (for callers that already kept only valid points). ``tau_x``
    is about the vehicle CoM, the CoM offset included (module docstring).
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
        if np.any(p.com_offset):  # only then: a zero offset leaves every bit as it was
            tau = tau - p.com_offset * (t_sum - (p.mass * p.g) * np.cos(phi0))
    bad = ~valid
    if mask and np.any(bad):
        f_e, t_sum, tau = (np.where(bad, np.nan, a) for a in (f_e, t_sum, tau))
    return f_e, t_sum, tau


def contact_force(platform: Platform, beta, phi) -> tuple[np.ndarray, np.ndarray]:
    """``f_e`` and ``T_sum`` (N) at signed angles; NaN outside the domain."""
    f_e, t_sum, _ = forces(platform, *domain(beta, phi))
    return f_e, t_sum


def roll_torque(platform: Platform, beta, phi) -> np.ndarray:
    """Roll torque the rotors must make about the vehicle CoM, N*m (body ``+x``).

    ``tau_x = m_e g l_Ge - f_e l_e``, signed by the push side, minus
    ``c (T_sum - m_b g cos(phi0))`` for a CoM offset ``c``; NaN outside the domain.
    """
    return forces(platform, *domain(beta, phi))[2]


#: Largest rotor count for which the min-max allocation is tabulated exactly
#: (candidate bases grow like ``C(n, m-1) 2^(n-m+1)``; more rotors use the LP per point).
MAX_EXACT_ROTORS = 12


@dataclass(frozen=True)
class MinMaxTable:
    """The min-max allocation of one platform as a function of one ratio.

    Write each thrust as ``t = T_min + u (T_sum - n T_min)`` and the roll
    torque as ``tau' = tau_x - T_min sum(py)``. When the pitch and yaw rows of
    ``A 1`` vanish (always when ``T_min = 0``), ``A t = [T_sum, tau_x, 0, 0]``
    with ``t >= T_min`` becomes ``A u = [1, r, 0, 0]``, ``u >= 0`` with
    ``r = tau' / (T_sum - n T_min)``: the problem is positively homogeneous and
    the smallest largest share ``g(r) = min max u`` is convex and piecewise
    linear on the feasible interval ``[r[0], r[-1]]``.

    ``g`` is found exactly, without a solver: every vertex of ``{u >= 0,
    u <= s, A u = [1, r, 0, 0]}`` is a basis with ``m - 1`` free rotors and
    every other rotor at ``0`` or at ``s``, so it is linear in ``r`` over an
    interval of ``r``. ``g`` is the lower envelope of those segments; it is
    traced from ``r[0]`` by always following the optimal basis of smallest
    slope, and its kinks are kept.

    **Tie-break** (the optimum is often a whole face, e.g. for symmetric
    layouts): at every kink and at both ends the allocation is the barycentre
    of the vertices of the optimal face there; between two kinks it is the
    linear interpolation of the two. This is optimal (``g`` is linear between
    kinks and the constraints are convex), unique, continuous in ``r``,
    depends only on the feasible set (so mirrored angles give mirrored
    thrusts) and is unchanged by renumbering the rotors.

    Attributes
    ----------
    r : ndarray, shape ``(K + 1,)``
        Kinks of ``g`` and the two ends of the feasible interval, m (N*m/N).
    u : ndarray, shape ``(K + 1, n)``
        The allocation shares at ``r`` (each row sums to 1).
    g : ndarray, shape ``(K + 1,)``
        ``max(u)`` at ``r``.
    """

    r: np.ndarray
    u: np.ndarray
    g: np.ndarray

    def pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """``(C, D)`` with ``u = C[j] + D[j] r`` on ``[r[j], r[j+1]]``, shapes ``(K, n)``."""
        if self.r.size < 2:
            return self.u[:1], np.zeros_like(self.u[:1])
        d = (self.u[1:] - self.u[:-1]) / (self.r[1:] - self.r[:-1])[:, None]
        return self.u[:-1] - d * self.r[:-1, None], d

    def shares(self, r: np.ndarray) -> np.ndarray:
        """Allocation shares at ``r`` (clamped to the feasible interval), shape ``(..., n)``."""
        r = np.clip(r, self.r[0], self.r[-1])
        if self.r.size < 2:
            return np.broadcast_to(self.u[0], r.shape + self.u.shape[1:]).copy()
        j = np.clip(np.searchsorted(self.r, r, side="right") - 1, 0, self.r.size - 2)
        lam = (r - self.r[j]) / (self.r[j + 1] - self.r[j])
        u0 = np.take(self.u, j, axis=0)  # a copy, also for 0-d j
        u0 += lam[..., None] * (np.take(self.u, j + 1, axis=0) - u0)
        return u0


_TOL_U = 1e-12  # shares are fractions of T_sum: absolute tolerance
_TOL_R = 1e-12  # ratio r in units of the largest rotor offset


def _vertex_candidates(a: np.ndarray):
    """Every basis of the scaled min-max LP.

    Returns ``s0, s1, u0, u1, lo, hi, dual``: the basis's largest share
    ``s = s0 + r s1`` and shares ``u = u0 + r u1``, primal feasible for ``r`` in
    ``[lo, hi]`` (empty where ``lo > hi`` beyond rounding), and whether it is dual feasible.
    A dual-feasible basis is optimal wherever it is primal feasible and its
    line ``s0 + r s1`` is a lower bound of ``g`` everywhere (weak duality).
    """
    m, n = a.shape
    mats, tops, frees = [], [], []
    for free in combinations(range(n), m - 1):
        rest = [i for i in range(n) if i not in free]
        for bits in product((0, 1), repeat=len(rest)):
            top = [i for i, bit in zip(rest, bits, strict=True) if bit]
            if top:  # else s would not appear: singular
                mats.append(np.column_stack([a[:, top].sum(axis=1), a[:, list(free)]]))
                tops.append(top)
                frees.append(list(free))
    mats = np.array(mats)
    ok = np.linalg.cond(mats) < 1e10
    mats = mats[ok]
    tops = [t for t, k in zip(tops, ok, strict=True) if k]
    frees = [f for f, k in zip(frees, ok, strict=True) if k]
    nk = mats.shape[0]
    rhs = np.zeros((nk, m, 2))
    rhs[:, 0, 0] = rhs[:, 1, 1] = 1.0
    x = np.linalg.solve(mats, rhs)
    # dual: a_i . y = 0 on the free rotors and sum over the top rotors = 1
    e0 = np.zeros((nk, m, 1))
    e0[:, 0, 0] = 1.0
    ay = np.einsum("mn,km->kn", a, np.linalg.solve(np.swapaxes(mats, 1, 2), e0)[..., 0])
    u0 = np.zeros((nk, n))
    u1 = np.zeros((nk, n))
    at_top = np.zeros((nk, n), bool)
    at_zero = np.ones((nk, n), bool)
    for k, (top, free) in enumerate(zip(tops, frees, strict=True)):
        u0[k, top], u1[k, top] = x[k, 0, 0], x[k, 0, 1]
        u0[k, free], u1[k, free] = x[k, 1:, 0], x[k, 1:, 1]
        at_top[k, top] = True
        at_zero[k, top] = at_zero[k, free] = False
    dual = np.all(np.where(at_top, ay >= -1e-10, True) & np.where(at_zero, ay <= 1e-10, True), 1)
    s0, s1 = x[:, 0, 0], x[:, 0, 1]
    # primal feasibility: u >= 0 and s - u >= 0, each  c0 + r c1 >= 0
    c0 = np.hstack([u0, s0[:, None] - u0])
    c1 = np.hstack([u1, s1[:, None] - u1])
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = -c0 / c1
    flat = np.abs(c1) <= 1e-14
    lo = np.max(np.where(c1 > 1e-14, bound, -np.inf), axis=1)
    hi = np.min(np.where(c1 < -1e-14, bound, np.inf), axis=1)
    lo[np.any(flat & (c0 < -_TOL_U), axis=1)] = np.inf
    return s0, s1, u0, u1, lo, hi, dual


def _face_barycentre(u: np.ndarray) -> np.ndarray:
    """Mean of the distinct rows of ``u`` (rows closer than 1e-9 are one vertex)."""
    d = np.max(np.abs(u[:, None, :] - u[None, :, :]), axis=-1)
    first = ~np.any(np.tril(d < 1e-9, k=-1), axis=1)
    return u[first].mean(axis=0)


@lru_cache(maxsize=128)
def _min_max_table_cached(px: tuple, py: tuple, km: tuple) -> MinMaxTable | None:
    pxa, pya, kma = np.array(px), np.array(py), np.array(km)
    scale = max(float(np.max(np.abs(np.concatenate([pxa, pya])))), 1e-12)
    a = allocation_rows(pxa / scale, pya / scale, kma / scale)
    s0, s1, u0, u1, lo, hi, dual = _vertex_candidates(a)
    some = lo <= hi + _TOL_R
    if not np.any(some & dual):  # pragma: no cover - a valid layout always has one
        return None
    r_lo, r_hi = float(lo[some].min()), float(hi[some].max())
    opt = some & dual  # each is optimal on its own [lo, hi]; together they cover g
    pts = np.clip(np.concatenate([[r_lo, r_hi], lo[opt], hi[opt]]), r_lo, r_hi)
    pts = np.sort(pts)
    pts = pts[np.concatenate([[True], np.diff(pts) > 1e-10])]
    if r_hi - pts[-1] > 0:
        pts[-1] = r_hi

    def g(r):  # max over the dual lines: exact on the feasible interval
        return np.max(s0[dual][None, :] + np.asarray(r)[:, None] * s1[dual][None, :], axis=1)

    # keep the kinks: drop a point where g (convex) lies on the chord of its neighbours
    gp = g(pts)
    keep = [0]
    for i in range(1, pts.size - 1):
        k = keep[-1]
        lam = (pts[i] - pts[k]) / (pts[i + 1] - pts[k])
        if gp[k] + lam * (gp[i + 1] - gp[k]) - gp[i] > _TOL_U:
            keep.append(i)
    keep.append(pts.size - 1)
    pts, gs = pts[keep], gp[keep]
    shares = []
    for rk, gk in zip(pts, gs, strict=True):
        face = (lo <= rk + _TOL_R) & (hi >= rk - _TOL_R) & (s0 + s1 * rk <= gk + _TOL_U)
        u = np.clip(_face_barycentre(u0[face] + rk * u1[face]), 0.0, None)
        # undo the rounding of the clip and of near-degenerate vertices: the least
        # correction of the positive shares that restores A u = [1, r, 0, 0]
        b = np.zeros(a.shape[0])
        b[0], b[1] = 1.0, rk
        pos = u > 1e-9
        u[pos] += np.linalg.lstsq(a[:, pos], b - a @ u, rcond=None)[0]
        shares.append(u)
    us = np.array(shares)
    return MinMaxTable(r=pts * scale, u=us, g=us.max(axis=1))


def min_max_table(platform: Platform) -> MinMaxTable | None:
    """The exact min-max allocation table of a platform (cached), or ``None``.

    ``None`` when the platform has four rotors or fewer, more than
    :data:`MAX_EXACT_ROTORS`, or ``T_min > 0`` with a layout whose ``sum(px)``
    or ``sum(km)`` is not zero (then the thrust floor adds a pitch / yaw
    offset, the problem is not homogeneous in one ratio and the allocation
    falls back to a linear programme per point).
    """
    p = platform
    if not 4 < p.n_rotors <= MAX_EXACT_ROTORS:
        return None
    if p.t_min > 0:
        scale = max(float(np.max(np.abs(np.concatenate([p.px, p.py])))), 1e-12)
        if abs(p.px.sum()) > 1e-12 * p.n_rotors * scale or abs(p.km.sum()) > 1e-12 * p.n_rotors:
            return None
    return _min_max_table_cached(tuple(p.px), tuple(p.py), tuple(p.km))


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
        if self.table is not None:
            return self._table_thrust(t_sum, tau_x)
        return self.lp_thrust(t_sum, tau_x)

    @cached_property
    def table(self) -> MinMaxTable | None:
        """The exact min-max table (:func:`min_max_table`); ``None`` for a linear allocation."""
        return None if self.is_linear else min_max_table(self.platform)

    def shifted(self, t_sum, tau_x) -> tuple[np.ndarray, np.ndarray]:
        """``T' = T_sum - n T_min`` and ``tau' = tau_x - T_min sum(py)`` (:class:`MinMaxTable`)."""
        p = self.platform
        return t_sum - p.n_rotors * p.t_min, tau_x - p.t_min * float(p.py.sum())

    def feasible_ratio(self) -> tuple[float, float]:
        """The interval of ``r = tau' / T'`` (m) where every rotor can stay above ``T_min``."""
        tb = self.table
        return float(tb.r[0]), float(tb.r[-1])

    def _table_thrust(self, t_sum: np.ndarray, tau_x: np.ndarray) -> np.ndarray:
        tb = self.table
        p = self.platform
        tp, taup = self.shifted(t_sum, tau_x)
        scale = max(float(np.max(np.abs(np.concatenate([p.px, p.py])))), 1e-12)
        with np.errstate(invalid="ignore", divide="ignore"):
            r = taup / tp
            feasible = (tp > 0) & (r >= tb.r[0] - _TOL_R * scale) & (r <= tb.r[-1] + _TOL_R * scale)
        out = tb.shares(np.where(feasible, r, tb.r[0]))
        out *= tp[..., None]
        out += p.t_min
        if not np.all(feasible):
            # No allocation keeps every rotor above T_min (or an input is NaN):
            # the minimum-norm one, as the linear programme reports.
            pinv = self.pinv
            lin = t_sum[..., None] * pinv[:, 0] + tau_x[..., None] * pinv[:, 1]
            out = np.where(feasible[..., None], out, lin)
        return out

    def lp_thrust(self, t_sum, tau_x) -> np.ndarray:
        """Min-max thrusts by a linear programme per point (reference; slow).

        Ties between optimal allocations are broken by the solver, not as in
        :class:`MinMaxTable`; only the largest thrust is comparable.
        """
        t_sum, tau_x = np.broadcast_arrays(np.asarray(t_sum, float), np.asarray(tau_x, float))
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
    f_e, t_sum, tau = forces(platform, *dom)
    alloc = allocator or Allocator(platform)
    thrust = alloc.thrust(t_sum, roll_factor(model) * tau)
    b, f = np.broadcast_arrays(beta_a, phi_a)
    return Equilibrium(
        beta=b, phi=f, f_e=f_e, t_sum=t_sum, tau_x=tau, thrust=thrust, valid=valid, model=model
    )
