"""The exact objective: each candidate's largest ramp force on every surface, vectorised over
candidates for a linear allocation (see :mod:`pushsafe.optimize`, *Objective*).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..design import ForceLimits, force_limits
from ..errors import PlatformError
from ..platform import Platform, platform_from_dict
from ..statics import Allocator, forces, roll_factor
from ..zones import (
    CODE_FAILURE,
    CODE_SAFE,
    ZoneSettings,
    checked_rotors,
    classify_thrust,
)
from ..zones.roots import _linear_trig_coefficients, _trig_roots
from .keys import Vary, _reason_kind, _with_values

__all__ = ["ramp_force"]

#: Candidates per vectorised pass (bounds the temporaries: about 50 MB).
_CHUNK = 1500


# -- the exact force of a surface ----------------------------------------------
def ramp_force(lim: ForceLimits, limit: str = "safe") -> float:
    """The ramp limit of one surface as a number, N: 0 where the ramp starts outside the zone.

    ``inf`` where the zone reaches ``beta0`` (no rotor limit is met on the way up).
    """
    if limit == "safe":
        v, started = lim.max_force_safe_n, bool(lim.safe_forces_n) and lim.safe_forces_n[0][0] == 0
    else:
        v = lim.max_force_critical_n
        started = not (lim.failure_forces_n and lim.failure_forces_n[0][0] == 0)
    if v is not None:
        return float(v)
    return math.inf if started else 0.0


@dataclass(frozen=True)
class _Numbers:
    """The numbers of many candidate platforms that the statics use (arrays that broadcast).

    Duck-types the :class:`~pushsafe.platform.Platform` attributes read by
    :func:`pushsafe.statics.forces`, :func:`pushsafe.zones.classify_thrust` and the zone
    roots, so those formulas run once for every candidate.
    """

    mass: np.ndarray
    m_e: np.ndarray
    g: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    t_min: np.ndarray
    t_max: np.ndarray
    com_offset: np.ndarray

    @property
    def total_weight(self) -> np.ndarray:
        return (self.mass + self.m_e) * self.g

    @classmethod
    def of(cls, platforms: Sequence[Platform]) -> _Numbers:
        return cls(*(np.array([getattr(p, k) for p in platforms], float) for k in cls._KEYS))

    def shaped(self, *shape: int) -> _Numbers:
        return _Numbers(*(getattr(self, k).reshape(shape) for k in self._KEYS))

    _KEYS = ("mass", "m_e", "g", "b1", "b2", "t_min", "t_max", "com_offset")


def _roots(coef: tuple[np.ndarray, ...]) -> np.ndarray:
    """Roots in ``(-pi, pi]`` of ``a0 + a1 cos + b1 sin + a2 cos 2x + b2 sin 2x``, ``(M, 4)``.

    :func:`pushsafe.zones.roots._trig_roots` for the rows of degree two; the rows whose
    second-degree terms vanish (a rotor share that does not change with the roll
    torque on a piece of the min-max allocation) in closed form, vectorised, where
    ``_trig_roots`` would call ``numpy.roots`` once per row.
    """
    a0, a1, b1, a2, b2 = (np.asarray(c, float) for c in coef)
    scale = np.maximum.reduce([np.abs(a0), np.abs(a1), np.abs(b1), np.abs(a2), np.abs(b2)])
    low = np.hypot(a2, b2) <= 2e-12 * np.where(scale > 0, scale, 1.0)
    out = np.full((a0.size, 4), np.nan)
    hi = ~low
    if np.any(hi):
        out[hi] = _trig_roots(tuple(c[hi] for c in (a0, a1, b1, a2, b2)))
    if np.any(low):
        r = np.hypot(a1[low], b1[low])
        with np.errstate(invalid="ignore", divide="ignore"):
            half = np.arccos(-a0[low] / r)  # NaN where |a0| > r: no root
        mid = np.arctan2(b1[low], a1[low])
        both = np.stack([mid - half, mid + half], axis=-1)
        out[low, :2] = np.angle(np.exp(1j * both))  # wrapped to (-pi, pi]
    return out


def _ramp_forces(
    nums: _Numbers,
    funs: np.ndarray,
    ends: np.ndarray,
    thrust_of: Callable[[np.ndarray, np.ndarray], np.ndarray],
    betas: np.ndarray,
    eta: float,
    model: str,
    limit: str,
) -> np.ndarray:
    """Ramp limits (N), shape ``(K, B)``, of ``K`` candidates, from their exact zone ends.

    Parameters
    ----------
    nums
        The candidates' numbers, arrays of shape ``(K,)``.
    funs : ndarray, shape ``(K or 1, F, 3)``
        Linear functions ``t = p0 T_sum + p1 tau_alloc + e`` that are some checked rotor's
        thrust somewhere (every rotor of a linear allocation; every piece of the min-max
        allocation and its fallback); their crossings of ``T_min`` and of ``eta T_max``
        (``T_max`` for the critical limit) are the candidate zone ends.
    ends : ndarray, shape ``(E, 3)``
        Further ends ``p0 T_sum + p1 tau_alloc = level`` (where the min-max allocation
        becomes infeasible), the same for every candidate.
    thrust_of
        ``(T_sum, tau_alloc) -> thrust of the checked rotors``, shape ``(..., R)``.
    betas : ndarray, shape ``(B,)``
        Surfaces, rad.

    The ends are a superset of those :func:`pushsafe.zones.zone_intervals` finds (the
    same trigonometric roots, with each candidate's numbers), and the pieces between them
    are classified at their midpoints by the allocation's own thrust, as it does: so the
    zones, and the ramp limits, are the same.
    """
    k_model = roll_factor(model)
    n_k, n_b = nums.mass.size, betas.size
    # Only the levels that can end this ramp: thrust is continuous in phi0 where the
    # allocation is, so a rotor reaches T_max only after eta * T_max, and the start of the
    # first failure piece is a crossing of T_min or T_max (or an end of feasibility).
    top = eta * nums.t_max if limit == "safe" else nums.t_max
    levels = np.stack([nums.t_min, top], axis=-1).reshape(n_k, 1, 1, 2)
    n_f = funs.shape[1]
    p0 = funs[:, None, :, 0:1]
    p1 = funs[:, None, :, 1:2] * k_model
    lev = levels - funs[:, None, :, 2:3]
    bet4 = betas.reshape(1, n_b, 1, 1)
    coef = _linear_trig_coefficients(nums.shaped(n_k, 1, 1, 1), bet4, p0, p1, lev)
    full = (n_k, n_b, n_f, 2)
    rows = [np.broadcast_to(c, full).reshape(n_k, n_b, -1) for c in coef]
    if ends.size:
        e = ends.reshape(1, 1, -1, 3)
        c2 = _linear_trig_coefficients(
            nums.shaped(n_k, 1, 1), betas.reshape(1, n_b, 1), e[..., 0], e[..., 1] * k_model,
            e[..., 2],
        )  # fmt: skip
        rows = [
            np.concatenate([r, np.broadcast_to(c, (n_k, n_b, ends.shape[0]))], axis=-1)
            for r, c in zip(rows, c2, strict=True)
        ]
    roots = _roots(tuple(r.ravel() for r in rows)).reshape(n_k, n_b, -1)
    bb = np.broadcast_to(betas.reshape(1, n_b, 1), (n_k, n_b, 1))
    with np.errstate(invalid="ignore"):
        inside = (roots > 0) & (roots < bb * (1 - 1e-13))  # phi0 -> beta0: T_sum -> inf
    inner = np.sort(np.where(inside, roots, bb), axis=-1)
    edges = np.concatenate([np.zeros_like(bb), inner, bb], axis=-1)
    lo, hi = edges[..., :-1], edges[..., 1:]
    n3 = nums.shaped(n_k, 1, 1)
    _, t_sum, tau = forces(n3, bb, 0.5 * (lo + hi), 1.0, True, mask=False)
    codes = classify_thrust(thrust_of(t_sum, k_model * tau), n3, eta)
    real = hi > lo  # equal roots make empty pieces; zone_intervals has none
    if limit == "safe":
        started = codes[..., 0] == CODE_SAFE
        stop = real & (codes != CODE_SAFE)
    else:
        started = codes[..., 0] != CODE_FAILURE
        stop = real & (codes == CODE_FAILURE)
    ended = stop.any(axis=-1)
    phi = np.take_along_axis(lo, np.argmax(stop, axis=-1)[..., None], axis=-1)[..., 0]
    b2d = bb[..., 0]
    phi = np.where(ended, phi, 0.5 * b2d)
    f_e = forces(nums.shaped(n_k, 1), b2d, phi, 1.0, True, mask=False)[0]
    return np.where(started, np.where(ended, f_e, np.inf), 0.0)


def _linear_funs(rows: np.ndarray) -> np.ndarray:
    """``(K, R, 2)`` rows ``(P[i, 0], P[i, 1])`` -> functions ``(K, R', 3)``, duplicates out."""
    keep = [i for i in range(rows.shape[1]) if not any(
        np.array_equal(rows[:, i], rows[:, j]) for j in range(i))]  # fmt: skip
    r = rows[:, keep]
    return np.concatenate([r, np.zeros(r.shape[:2] + (1,))], axis=-1)


def _min_max_funs(p: Platform, alloc: Allocator, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pieces of the min-max allocation of ``p``'s layout (and ``T_min``) as functions.

    On piece ``j`` of :class:`~pushsafe.statics.MinMaxTable` a rotor's thrust is
    ``T_min + (C + D r) T'`` with ``r = tau' / T'`` (see there), i.e. ``C T_sum + D tau +
    T_min (1 - n C - sum(py) D)``; outside the feasible interval the minimum-norm
    allocation ``P w`` applies. The ends of the feasible interval are ``tau' = r T'`` at
    its two ends and ``T' = 0``.
    """
    tb = alloc.table
    n, tmin, sum_py = p.n_rotors, p.t_min, float(p.py.sum())
    c, d = tb.pieces()
    cc, dd = c[:, idx].ravel(), d[:, idx].ravel()
    pieces = np.stack([cc, dd, tmin * (1 - n * cc - sum_py * dd)], axis=-1)
    fallback = np.stack([alloc.pinv[idx, 0], alloc.pinv[idx, 1], np.zeros(idx.size)], axis=-1)
    funs = np.unique(np.concatenate([pieces, fallback]), axis=0)[None]
    r_lo, r_hi = float(tb.r[0]), float(tb.r[-1])
    ends = [(-rr, 1.0, tmin * (sum_py - n * rr)) for rr in (r_lo, r_hi)]
    if tmin > 0:
        ends.append((1.0, 0.0, n * tmin))
    return funs, np.array(ends)


@dataclass
class _Evaluation:
    forces: np.ndarray | None  # (B,), N; None when skipped
    reason: str | None


class _Candidates:
    """Builds, checks and evaluates candidate platforms; remembers every one it saw."""

    def __init__(
        self,
        data: dict,
        source: str,
        vary: Sequence[Vary],
        betas_deg: Sequence[float],
        settings: ZoneSettings,
        objective: str,
        limit: str,
    ) -> None:
        self.data, self.source = data, source
        self.paths = [v.path for v in vary]
        self.low = np.array([v.low for v in vary])
        self.span = np.array([v.high - v.low for v in vary])
        self.betas_deg = list(betas_deg)
        self.betas = np.radians(np.abs(self.betas_deg))
        self.settings, self.objective, self.limit = settings, objective, limit
        self.seen: dict[tuple[float, ...], _Evaluation] = {}
        self.vectorised: bool | None = None  # None: not yet checked against force_limits
        self._rows: dict[tuple, np.ndarray] = {}

    # -- values --------------------------------------------------------------
    def platform(self, x: Sequence[float]) -> Platform:
        """The candidate at ``x`` (key values), checked; raises its PlatformError."""
        return platform_from_dict(_with_values(self.data, self.paths, x), self.source)

    def exact_forces(self, p: Platform) -> np.ndarray:
        """Per-surface ramp limits from :func:`~pushsafe.design.force_limits`, N."""
        s = self.settings
        lims = force_limits(p, self.betas_deg, s)
        return np.array([ramp_force(lim, self.limit) for lim in lims])

    def aggregate(self, f: np.ndarray) -> np.ndarray:
        """The objective over the last axis (surfaces); NaN stays NaN."""
        return np.min(f, axis=-1) if self.objective == "worst" else np.mean(f, axis=-1)

    def evaluate(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Objective (N, NaN where skipped), shape ``(S,)``, and per-surface forces ``(S, B)``."""
        xs = np.atleast_2d(np.asarray(xs, float))
        keys = [tuple(float(v) for v in x) for x in xs]
        new = [k for k in dict.fromkeys(keys) if k not in self.seen]
        valid: list[tuple[tuple, Platform]] = []
        for k in new:
            try:
                valid.append((k, self.platform(k)))
            except PlatformError as exc:
                self.seen[k] = _Evaluation(None, str(exc))
        for start in range(0, len(valid), _CHUNK):
            part = valid[start : start + _CHUNK]
            for (k, _), f in zip(part, self._forces([p for _, p in part]), strict=True):
                self.seen[k] = _Evaluation(f, None)
        nb = self.betas.size
        per = np.array([self.seen[k].forces if self.seen[k].forces is not None else [np.nan] * nb
                        for k in keys])  # fmt: skip
        return self.aggregate(per), per

    def _forces(self, platforms: list[Platform]) -> list[np.ndarray]:
        out: list[np.ndarray | None] = [None] * len(platforms)
        groups: dict[tuple, list[int]] = {}
        for i, p in enumerate(platforms):
            key = self._group(p) if self.vectorised is not False else None
            if key is None:
                out[i] = self.exact_forces(p)
            else:
                groups.setdefault(key, []).append(i)
        for idx in groups.values():
            ps = [platforms[i] for i in idx]
            f = self._vectorised(ps)
            if f is None:  # disagreed with force_limits: exact loop from now on
                f = [self.exact_forces(p) for p in ps]
            for i, fi in zip(idx, f, strict=True):
                out[i] = np.asarray(fi, float)
        return out  # type: ignore[return-value]

    def batch_kind(self) -> str | None:
        """``"linear"`` or ``"min-max"`` when the candidates are evaluated together (the
        platforms at both corners of the box share a group), else ``None``."""
        keys = []
        for corner in (self.low, self.low + self.span):
            try:
                keys.append(self._group(self.platform(corner)))
            except PlatformError:
                keys.append(None)
        if self.vectorised is False or keys[0] is None or keys[0] != keys[1]:
            return None
        return keys[0][0]

    def _group(self, p: Platform) -> tuple | None:
        """Candidates evaluated together: linear allocations with as many checked rotors,
        or one min-max layout (and ``T_min``); ``None``: one by one."""
        alloc = Allocator(p)
        rotors = self.settings.rotors
        if alloc.is_linear:
            return ("linear", checked_rotors(p, rotors).size)
        if alloc.table is None:
            return None
        return ("min-max", tuple(p.px), tuple(p.py), tuple(p.km), p.t_min)

    def _vectorised(self, ps: list[Platform]) -> list[np.ndarray] | None:
        s = self.settings
        alloc = Allocator(ps[0])
        try:
            nums = _Numbers.of(ps)
            if alloc.is_linear:
                rows = np.array([self._checked_rows(p) for p in ps])
                funs, ends = _linear_funs(rows), np.empty((0, 3))

                def thrust_of(t_sum, tau):
                    r = rows[:, None, None, :, :]
                    return t_sum[..., None] * r[..., 0] + tau[..., None] * r[..., 1]
            else:
                idx = checked_rotors(ps[0], s.rotors)
                funs, ends = _min_max_funs(ps[0], alloc, idx)

                def thrust_of(t_sum, tau):
                    return alloc.thrust(t_sum, tau)[..., idx]

            f = _ramp_forces(nums, funs, ends, thrust_of, self.betas, s.eta, s.model, self.limit)
        except AttributeError:  # the statics read a platform number _Numbers lacks
            self.vectorised = False
            return None
        if self.vectorised is None:
            ref = self.exact_forces(ps[0])
            same = np.allclose(f[0], ref, rtol=1e-9, atol=1e-12) or np.array_equal(f[0], ref)
            self.vectorised = bool(same)
            if not same:
                return None
        return list(f)

    def _checked_rows(self, p: Platform) -> np.ndarray:
        key = (tuple(p.px), tuple(p.py), tuple(p.km), self.settings.rotors)
        if key not in self._rows:
            pinv = Allocator(p).pinv
            self._rows[key] = pinv[checked_rotors(p, self.settings.rotors), :2]
        return self._rows[key]

    # -- in the unit cube ----------------------------------------------------
    def x_of(self, u: np.ndarray) -> np.ndarray:
        """Key values of unit-cube points ``u``, shape ``(S, d)``."""
        return self.low + np.clip(u, 0.0, 1.0) * self.span

    def u_of(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, float) - self.low) / self.span

    def loss(self, u: np.ndarray) -> np.ndarray:
        """What the optimisers minimise: minus the objective; +1 N for a skipped candidate."""
        vals, _ = self.evaluate(self.x_of(np.atleast_2d(u)))
        return np.where(np.isnan(vals), 1.0, -vals)

    def best_seen(self) -> tuple[tuple[float, ...], float] | None:
        best = None
        for k, ev in self.seen.items():
            if ev.forces is not None:
                v = float(self.aggregate(ev.forces))
                if best is None or v > best[1]:
                    best = (k, v)
        return best

    def skipped(self) -> list[tuple[str, int]]:
        """``(reason, count)`` of the skipped candidates, most common first (numbers of the
        first one of each kind)."""
        kinds: Counter[str] = Counter()
        first: dict[str, str] = {}
        for ev in self.seen.values():
            if ev.reason is not None:
                kind = _reason_kind(ev.reason)
                kinds[kind] += 1
                first.setdefault(kind, ev.reason)
        return [(first[k], n) for k, n in kinds.most_common()]
