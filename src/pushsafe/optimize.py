"""What should we build? The platform values that give the largest safe push.

:mod:`pushsafe.design` answers "what roll and lock angle give this force on this
surface" for a vehicle that exists. :func:`optimize` answers the question before
it: which values of one or more numeric keys of the platform file (the link's
``manipulator.b1`` and ``manipulator.b2``, its mass, the arm length, ...) give the
largest safe contact force on the surfaces a team must serve.

Objective
---------
For one candidate platform and one surface ``beta0`` the force is the ramp limit
of :func:`pushsafe.design.force_limits`: ``max_force_safe_n`` (``limit="safe"``,
every force from 0 up to it safe) or ``max_force_critical_n`` (``"critical"``,
every force up to it within the rotor limits); 0 N where the ramp does not start
in that zone. Over the surfaces, ``objective="worst"`` takes the smallest (a
max-min: the platform must serve every surface) and ``"mean"`` the mean.

It is exact: the force comes from the exact zone intervals of
:mod:`pushsafe.zones`, never from a sampling of ``phi0``. For a linear allocation
(every quadrotor) the zone ends of all candidates and surfaces are found in one
vectorised pass: the companion-matrix roots of :mod:`pushsafe.zones` with each
candidate's numbers, the pieces between them classified at their midpoints, as
:func:`~pushsafe.zones.zone_intervals` does; the first use in a run is checked
against :func:`~pushsafe.design.force_limits` (the loop below takes over if they
ever differ). The min-max allocation of more rotors is evaluated with one exact
:func:`~pushsafe.design.force_limits` per candidate. The numbers reported for the
optimum and the baseline always come from :func:`~pushsafe.design.force_limits`.

Candidates
----------
A candidate is the platform file's parsed TOML with the varied keys set, checked
by :func:`pushsafe.platform.platform_from_dict`, so every platform check applies.
One that fails a check (cannot hover, a layout without roll authority, ...) is
skipped, and its reason counted. Where the file gives both
``thrust.max_per_rotor`` and ``thrust.hover_ratio`` (the paper's preset does), the
derived one is left out of the candidates: a heavier vehicle has another hover
ratio, and the two must agree within 1 %.

Method
------
The objective has kinks (the worst surface changes) and can jump (a zone
interval appears), so a global method runs first:
:func:`scipy.optimize.differential_evolution` (vectorised over its population,
seeded, the baseline in the first population), then a local polish from its best
point (:func:`scipy.optimize.minimize_scalar`, bounded, for one key; Nelder-Mead
within the bounds for more). A dense grid of the same objective is evaluated
beside it as a cross-check (its points, best value and the gap).

Where the optimum is not one point the result says so and gives the extent of the
equally good points (within 1e-6 relative): a plateau (flat grid points around
the optimum; for one key its ends are bisected) or, for two or more keys, a ridge
(local searches from the grid's best points, spread apart, that reach the same
value elsewhere: with ``b1`` and ``b2`` free, every link with zero roll torque at
the worst surface's limit gives the same force). The point reported is then the
one nearest the middle of that extent.

Statics only: a longer or heavier link also changes the inertia and the dynamics
of the push, which this objective does not see; rehearse the optimised platform
with ``pushsafe campaign`` before building it.
"""

from __future__ import annotations

import copy
import json
import math
import re
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from ._util import json_ready, prepare_out_dir, read_toml, staged_dir
from .design import ForceLimits, check_beta, force_limits
from .errors import PlatformError, PushsafeError
from .platform import PRESETS, Platform, load_platform, platform_from_dict
from .statics import Allocator, forces, roll_factor
from .zones import (
    CODE_FAILURE,
    CODE_SAFE,
    ZoneSettings,
    _linear_trig_coefficients,
    _trig_roots,
    checked_rotors,
    classify_thrust,
    zone_settings,
)

__all__ = [
    "GridCheck",
    "LIMITS",
    "MAX_KEYS",
    "OBJECTIVES",
    "OptimizeResult",
    "Plateau",
    "SurfaceForce",
    "Vary",
    "optimize",
    "parse_vary",
    "ramp_force",
]

OBJECTIVES = ("worst", "mean")
LIMITS = ("safe", "critical")
#: At most this many keys are varied at once (the grid grows as points ** keys).
MAX_KEYS = 4
#: Points per key of the cross-check grid, by how the candidates are evaluated (together
#: with a linear allocation, together per min-max layout, one by one) and how many keys vary.
#: A min-max candidate's check (can it hover: a linear programme) costs a few ms.
_GRID_POINTS = {
    "linear": {1: 401, 2: 41, 3: 13, 4: 7},
    "min-max": {1: 201, 2: 25, 3: 9, 4: 5},
    None: {1: 101, 2: 15, 3: 7, 4: 5},
}
#: Values within this relative distance of the optimum are equally good (1 uN per N).
_PLATEAU_RTOL = 1e-6
#: Candidates per vectorised pass (bounds the temporaries: about 50 MB).
_CHUNK = 1500

_KEY_RE = re.compile(r"[A-Za-z_]\w*(\[\d+\])?(\.[A-Za-z_]\w*(\[\d+\])?)*")
_NUMBER_RE = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


# -- the varied keys -----------------------------------------------------------
@dataclass(frozen=True)
class Vary:
    """One varied key of the platform file and its bounds.

    Attributes
    ----------
    key : str
        Dotted path in the platform file, e.g. ``manipulator.b1`` or
        ``vehicle.rotors[0].px``.
    low, high : float
        Bounds, in the key's unit (``low < high``).
    """

    key: str
    low: float
    high: float

    @property
    def path(self) -> tuple[str | int, ...]:
        """The key as dictionary keys and list indices."""
        out: list[str | int] = []
        for part in self.key.split("."):
            m = re.fullmatch(r"(\w+)\[(\d+)\]", part)
            out += [m.group(1), int(m.group(2))] if m else [part]
        return tuple(out)

    def text(self) -> str:
        """``KEY=LOW:HIGH`` as given on the command line."""
        return f"{self.key}={self.low:g}:{self.high:g}"


def parse_vary(text: str) -> Vary:
    """``"manipulator.b1=0.05:0.3"`` -> :class:`Vary`; one line naming it if malformed.

    Examples
    --------
    >>> parse_vary("manipulator.b1=0.05:0.3")
    Vary(key='manipulator.b1', low=0.05, high=0.3)
    """
    key, sep, rng = str(text).partition("=")
    key = key.strip()
    lo_s, sep2, hi_s = rng.partition(":")
    if not sep or not sep2 or not _KEY_RE.fullmatch(key):
        raise PushsafeError(
            f"vary {text!r}: expected SECTION.KEY=LOW:HIGH, e.g. manipulator.b1=0.05:0.3",
            param="vary",
        )
    vals = []
    for part in (lo_s.strip(), hi_s.strip()):
        try:
            v = float(part)
        except ValueError:
            raise PushsafeError(f"vary {text!r}: {part!r} is not a number", param="vary") from None
        if not math.isfinite(v):
            raise PushsafeError(f"vary {text!r}: {part!r} is not a finite number", param="vary")
        vals.append(v)
    if not vals[0] < vals[1]:
        raise PushsafeError(
            f"vary {key}={lo_s.strip()}:{hi_s.strip()}: LOW = {vals[0]:g} must be below "
            f"HIGH = {vals[1]:g}",
            param="vary",
        )
    return Vary(key, vals[0], vals[1])


_MISSING = object()


def _get(data: Any, path: Sequence[str | int]) -> Any:
    node = data
    for part in path:
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                return _MISSING
        elif not isinstance(node, dict) or part not in node:
            return _MISSING
        node = node[part]
    return node


def _with_values(base: dict, paths: Sequence[tuple], values: Sequence[float]) -> dict:
    """A copy of ``base`` with each path set (only the containers on the paths are copied)."""
    out = dict(base)
    for path, value in zip(paths, values, strict=True):
        node: Any = out
        for part in path[:-1]:
            child = node[part] if isinstance(node, list) or part in node else {}
            child = list(child) if isinstance(child, list) else dict(child)
            node[part] = child
            node = child
        node[path[-1]] = float(value)
    return out


def _reason_kind(message: str) -> str:
    """A check's message without its numbers: candidates skipped for one reason count as one."""
    return _NUMBER_RE.sub("#", message)


def _is_range_error(message: str, key: str) -> bool:
    """Whether a platform error is about ``key``'s own value (outside its allowed range).

    The platform's checks word a value outside a key's range as ``KEY = V UNIT is out of
    range; allowed ...`` and a non-number as ``KEY = V is not a number``; other errors
    (cannot hover, a layout check) depend on the combination and only skip a candidate.
    """
    return message.startswith(f"{key} ") and (
        "out of range" in message or "not a number" in message
    )


def _check_vary(data: dict, source: str, vary: Sequence[Vary]) -> None:
    """Refuse an unknown key, a non-numeric key, a duplicate, or a bound outside a key's range."""
    if not vary:
        raise PushsafeError("vary: give at least one SECTION.KEY=LOW:HIGH", param="vary")
    if len(vary) > MAX_KEYS:
        raise PushsafeError(
            f"vary: {len(vary)} keys given; at most {MAX_KEYS} can be varied at once", param="vary"
        )
    seen = set()
    for v in vary:
        if v.key in seen:
            raise PushsafeError(f"vary {v.text()}: {v.key} is varied twice", param="vary")
        seen.add(v.key)
        have = _get(data, v.path)
        if have is not _MISSING and (isinstance(have, bool) or not isinstance(have, (int, float))):
            kind = {dict: "a table", list: "an array", str: "a string", bool: "a boolean"}.get(
                type(have), type(have).__name__
            )
            raise PushsafeError(
                f"vary {v.text()}: {v.key} is not a numeric key (it holds {kind})", param="vary"
            )
        if have is _MISSING and _get(data, v.path[:-1]) is not _MISSING:
            parent = _get(data, v.path[:-1])
            if not isinstance(parent, dict) and not isinstance(v.path[-1], int):
                raise PushsafeError(f"vary {v.text()}: unknown key {v.key}", param="vary")
        for name, bound in (("LOW", v.low), ("HIGH", v.high)):
            try:
                platform_from_dict(_with_values(data, [v.path], [bound]), source)
            except PlatformError as exc:
                msg = str(exc)
                if msg.startswith("unknown key"):
                    raise PushsafeError(f"vary {v.text()}: {msg}", param="vary") from None
                if _is_range_error(msg, v.key):
                    raise PushsafeError(
                        f"vary {v.text()}: {name} = {bound:g} is outside what {v.key} allows "
                        f"({msg})",
                        param="vary",
                    ) from None
            except (TypeError, IndexError, KeyError):
                raise PushsafeError(f"vary {v.text()}: unknown key {v.key}", param="vary") from None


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

    :func:`pushsafe.zones._trig_roots` for the rows of degree two; the rows whose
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


# -- results -------------------------------------------------------------------
@dataclass(frozen=True)
class SurfaceForce:
    """Largest ramp force on one surface before and after (N)."""

    beta_deg: float
    baseline_n: float
    best_n: float

    def to_dict(self) -> dict[str, Any]:
        return {"beta_deg": self.beta_deg, "baseline_n": self.baseline_n, "best_n": self.best_n}


@dataclass(frozen=True, eq=False)
class GridCheck:
    """The dense grid of the same objective, beside the optimiser.

    Attributes
    ----------
    axes : tuple of ndarray
        The grid's values of each varied key.
    values : ndarray
        Objective at every grid point, N, shape ``(len(axes[0]), ...)``; NaN where skipped.
    forces : ndarray
        Per-surface ramp limits, N, shape ``values.shape + (surfaces,)``.
    best : dict
        The grid point with the largest objective (key -> value).
    best_value_n : float
        Its objective, N.
    gap : float
        Optimiser's value minus the grid's best, N (>= 0: the optimiser found at least as much).
    """

    axes: tuple[np.ndarray, ...]
    values: np.ndarray
    forces: np.ndarray
    best: dict[str, float]
    best_value_n: float
    gap: float

    @property
    def points(self) -> int:
        return int(self.values.size)

    def to_dict(self) -> dict[str, Any]:
        return {"points": self.points, "best_value_n": self.best_value_n, "gap": self.gap}


@dataclass(frozen=True)
class Plateau:
    """Where the optimum is not one point: the equally good points found and their extent.

    Attributes
    ----------
    extent : dict
        Key -> ``(low, high)`` of the equally good points (within 1e-6 relative).
    samples : tuple of tuple of float
        The distinct equally good points found (flat grid points, local optima), in the
        order of the varied keys.
    """

    extent: dict[str, tuple[float, float]]
    samples: tuple[tuple[float, ...], ...]

    @property
    def points(self) -> int:
        """How many equally good points were found."""
        return len(self.samples)

    def to_dict(self) -> dict[str, Any]:
        return {"extent": {k: list(v) for k, v in self.extent.items()}, "points": self.points}

    def describe(self) -> str:
        """One sentence: where the equally good points lie."""
        ext = ", ".join(f"{k} in [{a:.6g}, {b:.6g}]" for k, (a, b) in self.extent.items())
        return (
            f"equally good values (within 1e-6) span {ext} "
            f"({self.points} points found; the set may reach further)"
        )


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """The platform values that give the largest safe push, with the evidence beside them.

    Attributes
    ----------
    platform, source : str
        The platform's name and where it came from.
    settings : ZoneSettings
        How zones were judged.
    objective, limit : str
        ``worst`` or ``mean`` over the surfaces, of the ``safe`` or ``critical`` ramp limit.
    betas_deg : tuple of float
        The surfaces served, deg.
    vary : tuple of Vary
        The varied keys and their bounds.
    best : dict
        Key -> value at the optimum (the plateau's middle where there is one).
    value_n : float
        The objective there, N.
    baseline : dict
        Key -> the file's value (None where the file leaves it to its default).
    baseline_value_n : float
        The objective of the file's platform, N.
    per_surface : tuple of SurfaceForce
        Each surface's ramp limit before and after.
    grid : GridCheck
        The dense-grid cross-check.
    plateau : Plateau or None
        The optimum's flat extent, where it is flat.
    evaluated : int
        Distinct candidates evaluated (optimiser and grid).
    skipped : tuple of (str, int)
        Why candidates were skipped (one message of each kind) and how many.
    method : str
        The optimisation method, in words.
    notes : tuple of str
        What the run changed or found that a reader must know.
    toml_text : str
        ``optimized.toml``: the platform file with the optimum applied.
    optimizer_s, grid_s : float
        Wall time of the optimiser and of the grid, s (not in :meth:`to_dict`).
    """

    platform: str
    source: str
    settings: ZoneSettings
    objective: str
    limit: str
    betas_deg: tuple[float, ...]
    vary: tuple[Vary, ...]
    best: dict[str, float]
    value_n: float
    baseline: dict[str, float | None]
    baseline_value_n: float
    per_surface: tuple[SurfaceForce, ...]
    grid: GridCheck
    plateau: Plateau | None
    evaluated: int
    skipped: tuple[tuple[str, int], ...]
    method: str
    notes: tuple[str, ...] = ()
    toml_text: str = ""
    optimizer_s: float = field(default=0.0, compare=False)
    grid_s: float = field(default=0.0, compare=False)

    @property
    def objective_text(self) -> str:
        """The objective in words."""
        return _objective_text(self.objective, self.limit, self.betas_deg)

    def to_dict(self) -> dict[str, Any]:
        """The ``optimize --format json`` document (forces in N, angles in deg)."""
        return json_ready(
            {
                "objective": self.objective,
                "limit": self.limit,
                "surfaces": list(self.betas_deg),
                "vary": {v.key: [v.low, v.high] for v in self.vary},
                "best": dict(self.best),
                "value_n": self.value_n,
                "baseline": {**self.baseline, "value_n": self.baseline_value_n},
                "per_surface": [s.to_dict() for s in self.per_surface],
                "grid_check": self.grid.to_dict(),
                "method": self.method,
                "plateau": None if self.plateau is None else self.plateau.to_dict(),
                "skipped": {
                    "count": sum(n for _, n in self.skipped),
                    "of": self.evaluated,
                    "reasons": [{"reason": r, "count": n} for r, n in self.skipped],
                },
                "platform": self.platform,
                **self.settings.to_dict(),
                "notes": list(self.notes),
            }
        )

    def to_table(self) -> str:
        """The text ``optimize`` prints."""

        def pct(new, old):
            return f" ({100 * (new / old - 1):+.1f} %)" if old and math.isfinite(old) else ""

        keys = [v.key for v in self.vary]
        lines = [
            f"{self.platform} ({self.source}); {self.settings.describe()}",
            f"Objective: {self.objective_text}.",
            "Varied: " + ", ".join(f"{v.key} in [{v.low:g}, {v.high:g}]" for v in self.vary),
            "",
        ]
        rows = [["", *keys, "objective"]]
        rows.append(
            ["baseline (the file)"]
            + ["default" if self.baseline[k] is None else f"{self.baseline[k]:.6g}" for k in keys]
            + [f"{self.baseline_value_n:.3f} N"]
        )
        rows.append(
            ["best"]
            + [f"{self.best[k]:.6g}" for k in keys]
            + [f"{self.value_n:.3f} N{pct(self.value_n, self.baseline_value_n)}"]
        )
        lines.append(_text_table(rows))
        lines.append("")
        surf = [["beta0 (deg)", "baseline (N)", "best (N)"]]
        surf += [
            [
                f"{s.beta_deg:g}",
                f"{s.baseline_n:.3f}",
                f"{s.best_n:.3f}{pct(s.best_n, s.baseline_n)}",
            ]
            for s in self.per_surface
        ]
        what = "safe" if self.limit == "safe" else "critical"
        lines.append(f"Largest ramp-{what} force per surface:")
        lines.append(_text_table(surf))
        lines.append("")
        g = self.grid
        lines.append(
            f"Grid check: {g.points} points, best {g.best_value_n:.4f} N; the optimiser's "
            f"{self.value_n:.4f} N is {g.gap:+.2g} N from it."
        )
        lines.append(
            f"Plateau: the optimum is not one point: {self.plateau.describe()}."
            if self.plateau is not None
            else "Plateau: none (the optimum is one point at the grid's resolution)."
        )
        n_skip = sum(n for _, n in self.skipped)
        lines.append(f"Skipped candidates: {n_skip} of {self.evaluated}")
        lines += [f"  {n} x {r}" for r, n in self.skipped]
        lines.append(f"Method: {self.method}")
        lines += [f"Note: {n}" for n in self.notes]
        lines.append(
            "Statics only: a longer or heavier link also changes the inertia and the dynamics; "
            "rehearse the optimised platform with `pushsafe campaign` before building it."
        )
        return "\n".join(lines)

    def write(self, out: str | Path, *, figures: bool = True) -> list[Path]:
        """Write ``optimized.toml``, ``optimize.json``, the figures and ``report.html``.

        All or nothing (a staging folder inside ``out``); returns the files written.
        """
        from .report_html import write_optimize_report

        out = prepare_out_dir(out)
        with staged_dir(out) as tmp:
            (tmp / "optimized.toml").write_text(self.toml_text, encoding="utf-8")
            (tmp / "optimize.json").write_text(json.dumps(self.to_dict(), indent=2) + "\n")
            figs: list[Path] = []
            if figures:
                if len(self.vary) <= 2:
                    figs += self.plot(tmp / "fig_objective.png", kind="objective")
                figs += self.plot(tmp / "fig_surfaces.png", kind="surfaces")
            write_optimize_report(
                self, tmp / "report.html", [f for f in figs if f.suffix == ".png"]
            )
            names = sorted(f.name for f in tmp.iterdir())
        return [out / n for n in names]

    def plot(self, path: str | Path, *, kind: str = "objective", formats=("png", "svg")):
        """Draw the objective over the varied keys (``kind="objective"``: a line for one key,
        a map for two) or each surface's force before and after (``"surfaces"``); the files
        written (:mod:`pushsafe.viz.optimize`)."""
        from .viz.optimize import objective_figure, surfaces_figure

        if kind == "objective":
            return objective_figure(self, path, formats=formats)
        if kind == "surfaces":
            return surfaces_figure(self, path, formats=formats)
        raise PushsafeError(f"kind = {kind!r}: allowed objective, surfaces", param="kind")


def _objective_text(objective: str, limit: str, betas_deg: Sequence[float]) -> str:
    how = "the smallest" if objective == "worst" else "the mean"
    what = "ramp-safe force" if limit == "safe" else "ramp-critical force"
    surfaces = ", ".join(f"{b:g}" for b in betas_deg)
    return f"{how} over beta0 = {surfaces} deg of the largest {what}"


def _text_table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [
        "  " + "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows
    ]
    lines.insert(1, "  " + "  ".join("-" * w for w in widths))
    return "\n".join(lines)


# -- the search ----------------------------------------------------------------
def _platform_data(platform: str | Path | Mapping) -> tuple[Platform, dict, str, str | None]:
    """The baseline platform, its parsed file, its source and the file's text (for TOML)."""
    if isinstance(platform, Mapping):
        data = copy.deepcopy(dict(platform))
        return platform_from_dict(data, "<dict>"), data, "<dict>", None
    base = load_platform(platform)  # the same errors as every command
    data, source = read_toml(platform, {p: f"{p}.toml" for p in PRESETS}, "platform", PlatformError)
    if str(platform) in PRESETS:
        text = resources.files("pushsafe.presets").joinpath(f"{platform}.toml").read_text()
    else:
        text = Path(platform).read_text(encoding="utf-8-sig")
    return base, data, source, text


def _derived_thrust_key(data: dict, vary: Sequence[Vary]) -> tuple[dict, str | None]:
    """Leave out the derived one of ``thrust.max_per_rotor`` / ``thrust.hover_ratio``."""
    thr = data.get("thrust")
    if not (isinstance(thr, dict) and "max_per_rotor" in thr and "hover_ratio" in thr):
        return data, None
    varied = {v.key for v in vary}
    if "thrust.max_per_rotor" in varied and "thrust.hover_ratio" in varied:
        return data, None
    drop = "max_per_rotor" if "thrust.hover_ratio" in varied else "hover_ratio"
    out = dict(data)
    out["thrust"] = {k: v for k, v in thr.items() if k != drop}
    keep = "hover_ratio" if drop == "max_per_rotor" else "max_per_rotor"
    return out, (
        f"thrust.{drop} is left out of the candidates (the file gives both; they must agree "
        f"within 1 %, and thrust.{keep} is the one kept)"
    )


def _global(cands: _Candidates, d: int, x0: np.ndarray | None, seed: int) -> np.ndarray:
    """The global stage in the unit cube (its evaluations land in ``cands.seen``); returns
    how far the last population still spreads per key (the polish's bracket)."""
    from scipy.optimize import differential_evolution

    res = differential_evolution(
        lambda u: cands.loss(np.asarray(u).T),
        bounds=[(0.0, 1.0)] * d,
        popsize=12 if d == 1 else 10,
        maxiter=50 if d == 1 else 80,
        tol=1e-8,
        seed=seed,
        polish=False,
        vectorized=True,
        updating="deferred",
        x0=x0,
    )
    return np.ptp(res.population, axis=0)  # how far the population still spreads, per key


def _polish(
    cands: _Candidates, u0: np.ndarray, spread: np.ndarray, maxfev: int = 150
) -> tuple[np.ndarray, float] | None:
    """Local polish from ``u0`` (unit cube); the best point it evaluated (key values, N)."""
    from scipy.optimize import minimize, minimize_scalar

    best: list = [None, -math.inf]

    def loss(u: np.ndarray) -> float:
        val = float(cands.loss(u)[0])
        if val < 1.0 and -val > best[1]:  # +1 marks a skipped candidate
            best[0], best[1] = cands.x_of(u)[0], -val
        return val

    d = u0.size
    w = np.clip(2 * spread, 1e-6, 0.25)
    if d == 1:
        lo, hi = max(0.0, u0[0] - w[0]), min(1.0, u0[0] + w[0])
        loss(np.array([[u0[0]]]))
        minimize_scalar(
            lambda t: loss(np.array([[t]])),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-10, "maxiter": 200},
        )
    else:
        step = np.where(u0 + w <= 1.0, w, -w)
        simplex = np.vstack([u0] + [u0 + np.eye(d)[i] * step[i] for i in range(d)])
        minimize(
            lambda u: loss(np.asarray(u)[None, :]),
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * d,
            options={
                "xatol": 1e-9,
                "fatol": 1e-12,
                "maxfev": maxfev * d,
                "initial_simplex": simplex,
            },
        )
    if best[0] is not None:  # an optimum on a bound: neither polish evaluates the bound itself
        u_best = cands.u_of(best[0])
        near = np.minimum(u_best, 1 - u_best) < 1e-3
        for i in np.flatnonzero(near):
            for snap in (np.where(np.arange(d) == i, np.round(u_best), u_best),
                         np.where(near, np.round(u_best), u_best)):  # fmt: skip
                loss(snap[None, :])
    return None if best[0] is None else (np.asarray(best[0], float), float(best[1]))


def _grid(cands: _Candidates, vary: Sequence[Vary], points: int):
    axes = tuple(np.linspace(v.low, v.high, points) for v in vary)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    vals, per = cands.evaluate(mesh.reshape(-1, len(vary)))
    shape = mesh.shape[:-1]
    return axes, vals.reshape(shape), per.reshape(shape + (per.shape[-1],))


def _plateau(
    cands: _Candidates, vary: Sequence[Vary], axes, values: np.ndarray, x_best, v_best: float
) -> tuple[Plateau | None, np.ndarray | None]:
    """Where the optimum is flat or not unique, and the point in its middle.

    Flat grid points next to the optimum (one key: their run's ends bisected), and for two
    or more keys the optima of local searches from the grid's best points spread apart:
    a ridge of equal optima (a curve of ``(b1, b2)``, say) has no grid point on it.
    """
    from scipy import ndimage

    d = len(vary)
    tol = _PLATEAU_RTOL * max(abs(v_best), 1e-12)
    span = np.array([v.high - v.low for v in vary])
    step = span / (np.array([ax.size for ax in axes]) - 1)
    with np.errstate(invalid="ignore"):
        flat = values >= v_best - tol
    near = tuple(int(np.argmin(np.abs(ax - x))) for ax, x in zip(axes, x_best, strict=True))
    optimal = [np.asarray(x_best, float)]
    if flat[near]:
        labels, _ = ndimage.label(flat)
        idx = np.argwhere(labels == labels[near])
        optimal += [np.array([axes[j][i[j]] for j in range(d)]) for i in idx]
    if d >= 2:
        for u0 in _spread_starts(values, axes, cands, n=4):
            got = _polish(cands, u0, np.full(d, 2.0 / max(ax.size for ax in axes)), maxfev=30)
            if got is not None and got[1] >= v_best - tol:
                optimal.append(got[0])
    pts = np.array(optimal)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if not np.any(hi - lo > 1.5 * step):
        return None, None
    extent = {v.key: (float(lo[j]), float(hi[j])) for j, v in enumerate(vary)}
    if d == 1 and flat[near]:
        run = np.flatnonzero(ndimage.label(flat)[0] == ndimage.label(flat)[0][near])
        extent = {vary[0].key: _refine_1d(cands, axes[0], run, v_best, tol)}
        lo = np.array([extent[vary[0].key][0]])
        hi = np.array([extent[vary[0].key][1]])
        mid = 0.5 * (lo + hi)
        if not cands.evaluate(mid[None, :])[0][0] >= v_best - tol:
            mid = pts[np.argmin(np.abs(pts[:, 0] - mid[0]))]
    else:
        centre = 0.5 * (lo + hi)
        mid = pts[np.argmin(np.sum(((pts - centre) / span) ** 2, axis=1))]
    samples = tuple(dict.fromkeys(tuple(float(v) for v in p) for p in pts))
    return Plateau(extent, samples), mid


def _spread_starts(values: np.ndarray, axes, cands: _Candidates, n: int) -> list[np.ndarray]:
    """The ``n`` best grid points at least three grid steps apart (unit-cube coordinates)."""
    order = np.argsort(np.where(np.isnan(values), -np.inf, values), axis=None)[::-1]
    picked: list[np.ndarray] = []
    for flat_i in order:
        if not np.isfinite(values.flat[flat_i]) or len(picked) >= n:
            break
        i = np.array(np.unravel_index(flat_i, values.shape))
        if all(np.max(np.abs(i - j)) >= 3 for j in picked):
            picked.append(i)
    return [cands.u_of([axes[k][i[k]] for k in range(len(axes))]) for i in picked]


def _refine_1d(cands: _Candidates, axis: np.ndarray, idx: np.ndarray, v_best: float, tol: float):
    """The ends of a flat run of grid points, bisected to 1e-9 of the key's range."""

    def flat(x):
        v = cands.evaluate(np.array([[x]]))[0][0]
        return bool(v >= v_best - tol)

    ends = []
    for inner, outer in ((idx.min(), idx.min() - 1), (idx.max(), idx.max() + 1)):
        if outer < 0 or outer >= axis.size:
            ends.append(float(axis[inner]))
            continue
        a, b = float(axis[inner]), float(axis[outer])
        while abs(b - a) > 1e-9 * (axis[-1] - axis[0]):
            m = 0.5 * (a + b)
            a, b = (m, b) if flat(m) else (a, m)
        ends.append(a)
    return (ends[0], ends[1])


def _toml_text(
    text: str | None, data: dict, result_bits: dict[str, Any], notes_drop: str | None
) -> str:
    """``optimized.toml``: the file (comments kept) with the optimum applied, provenance on top."""
    import tomlkit

    best, vary = result_bits["best"], result_bits["vary"]
    doc = tomlkit.parse(text) if text is not None else tomlkit.document()
    if text is None:
        for k, v in data.items():
            doc[k] = v
    for v in vary:
        *parents, last = v.path
        node: Any = doc
        for part in parents:
            if not isinstance(part, int) and part not in node:
                node[part] = tomlkit.table()
            node = node[part]
        old = node.get(last) if isinstance(last, str) else node[last]
        item = tomlkit.item(float(best[v.key]))
        if isinstance(last, str):
            was = "default" if old is None else f"{float(old):g}"
            unit = old.trivia.comment.lstrip("# ") if hasattr(old, "trivia") else ""
            item.comment(f"{unit + '; ' if unit else ''}optimised by pushsafe optimize (was {was})")
        node[last] = item
    if notes_drop:
        thr = doc["thrust"]
        for k in ("hover_ratio", "max_per_rotor"):
            if k in thr and k not in data.get("thrust", {}):
                del thr[k]
    name = str(doc.get("name", data.get("name", "platform")))
    doc["name"] = f"{name} (optimised)"
    head = [
        f"# Optimised by pushsafe {__version__} optimize from {result_bits['source']}:",
        "#   varied " + ", ".join(f"{v.key} in [{v.low:g}, {v.high:g}]" for v in vary),
        "#   best   " + ", ".join(f"{v.key} = {best[v.key]!r}" for v in vary),
        f"#   objective: {result_bits['objective_text']}",
        f"#   ({result_bits['settings']}): {result_bits['value_n']:.4f} N, "
        f"the file's platform {result_bits['baseline_value_n']:.4f} N",
        f"#   method: {result_bits['method']}",
        "#   Statics only: rehearse it with `pushsafe campaign --platform THIS_FILE` first.",
    ]
    if notes_drop:
        head.append(f"#   {notes_drop}")
    return "\n".join(head) + "\n" + tomlkit.dumps(doc)


def optimize(
    platform: str | Path | Mapping = "x500-paper",
    betas_deg: Sequence[float] = (30.0, 60.0, 90.0),
    vary: Sequence[str | Vary] = ("manipulator.b1=0.02:0.4",),
    *,
    objective: str = "worst",
    limit: str = "safe",
    settings: ZoneSettings | None = None,
    grid_points: int | None = None,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> OptimizeResult:
    """The values of the varied keys that give the largest safe push (see the module docstring).

    Parameters
    ----------
    platform
        A preset name, a platform TOML path, or the parsed file as a dict.
    betas_deg
        The surfaces to serve, ``beta0`` in deg (``0 < |beta| <= 90``).
    vary
        ``"SECTION.KEY=LOW:HIGH"`` strings or :class:`Vary` objects (1 to :data:`MAX_KEYS`).
    objective
        ``"worst"`` (the smallest over the surfaces) or ``"mean"``.
    limit
        ``"safe"`` (``max_force_safe_n``) or ``"critical"`` (``max_force_critical_n``).
    settings
        Zone settings (``eta``, ``model``, ``rotors``); default :class:`ZoneSettings()`.
    grid_points
        Points per key of the cross-check grid (default 401 for one key, 41 for two; 101
        and 15 where the candidates are evaluated one by one).
    seed
        Seed of the global stage (the result is the same for the same seed).
    progress
        Called with the name of each stage.

    Raises
    ------
    PushsafeError
        One line naming the input: a bad ``vary`` (unknown or non-numeric key, ``LOW >=
        HIGH``, a bound outside the key's range), a bad surface, objective, limit or grid,
        or no valid candidate at all.
    """
    settings = zone_settings(settings)
    if objective not in OBJECTIVES:
        raise PushsafeError(
            f"objective = {objective!r} is unknown; allowed: {', '.join(OBJECTIVES)}",
            param="objective",
        )
    if limit not in LIMITS:
        raise PushsafeError(
            f"limit = {limit!r} is unknown; allowed: {', '.join(LIMITS)}", param="limit"
        )
    betas = [check_beta(float(b)) for b in betas_deg]
    if not betas:
        raise PushsafeError("beta: give at least one surface", param="beta")
    vs = tuple(v if isinstance(v, Vary) else parse_vary(v) for v in vary)
    if grid_points is not None and (
        isinstance(grid_points, bool) or not isinstance(grid_points, int) or grid_points < 3
    ):
        raise PushsafeError(
            f"grid_points = {grid_points!r}: must be an integer >= 3", param="grid_points"
        )
    say = progress or (lambda _s: None)
    base, data, source, text = _platform_data(platform)
    cand_data, drop_note = _derived_thrust_key(data, vs)
    _check_vary(cand_data, source, vs)
    cands = _Candidates(cand_data, source, vs, betas, settings, objective, limit)
    d = len(vs)
    baseline = {v.key: _get(data, v.path) for v in vs}
    baseline = {k: (None if x is _MISSING else float(x)) for k, x in baseline.items()}

    say("optimiser")
    t0 = time.perf_counter()
    x0 = None
    if all(baseline[v.key] is not None and v.low <= baseline[v.key] <= v.high for v in vs):
        x0 = cands.u_of([baseline[v.key] for v in vs])
    spread = _global(cands, d, x0, seed)
    found = cands.best_seen()
    if found is not None:
        _polish(cands, cands.u_of(found[0]), spread)
    optimizer_s = time.perf_counter() - t0
    n_opt = len(cands.seen)
    found = cands.best_seen()

    say("grid")
    t0 = time.perf_counter()
    points = grid_points or _GRID_POINTS[cands.batch_kind()][d]
    axes, gvals, gforces = _grid(cands, vs, points)
    grid_s = time.perf_counter() - t0
    if found is None and not np.isfinite(gvals).any():
        reasons = cands.skipped()
        raise PushsafeError(
            f"vary {' '.join(v.text() for v in vs)}: no candidate is a valid platform "
            f"({reasons[0][0] if reasons else 'no reason recorded'})",
            param="vary",
        )
    notes = [drop_note] if drop_note else []
    method = (
        f"scipy.optimize.differential_evolution (seed {seed}, vectorised, {n_opt} candidates) + "
        + (
            "scipy.optimize.minimize_scalar (bounded) polish"
            if d == 1
            else "scipy.optimize.minimize (Nelder-Mead, bounded) polish"
        )
    )
    gi = int(np.nanargmax(gvals)) if np.isfinite(gvals).any() else None
    g_best_x = None
    if gi is not None:
        at = np.unravel_index(gi, gvals.shape)
        g_best_x = np.array([ax[i] for ax, i in zip(axes, at, strict=True)])
    g_best_v = float(gvals.flat[gi]) if gi is not None else math.nan
    if found is None or (gi is not None and g_best_v > found[1] + 1e-9 * abs(found[1])):
        # The global stage missed what the grid found: polish from the grid's best too.
        _polish(cands, cands.u_of(g_best_x), np.full(d, 1.0 / (points - 1)))
        found = cands.best_seen()
        method += "; polished again from the grid's best point, which the global stage missed"
        notes.append("the grid found a better point than the global stage; polished from it")
    x_best, v_best = np.array(found[0]), found[1]

    plateau, mid = _plateau(cands, vs, axes, gvals, x_best, v_best)
    if plateau is not None and mid is not None:
        x_best = mid
        v_best = float(cands.evaluate(mid[None, :])[0][0])

    # the reported numbers: force_limits, the same as `design` prints
    best_p = cands.platform(x_best)
    f_best = cands.exact_forces(best_p)
    f_base = cands.exact_forces(base)
    value = float(cands.aggregate(f_best))
    base_value = float(cands.aggregate(f_base))
    best = {v.key: float(x) for v, x in zip(vs, x_best, strict=True)}
    grid = GridCheck(
        axes=axes,
        values=gvals,
        forces=gforces,
        best={}
        if g_best_x is None
        else {v.key: float(x) for v, x in zip(vs, g_best_x, strict=True)},
        best_value_n=g_best_v,
        gap=value - g_best_v,
    )
    per_surface = tuple(
        SurfaceForce(b, float(fb), float(fa))
        for b, fb, fa in zip(betas, f_base, f_best, strict=True)
    )
    bits = {
        "best": best,
        "vary": vs,
        "source": source,
        "objective_text": _objective_text(objective, limit, betas),
        "settings": settings.describe(),
        "value_n": value,
        "baseline_value_n": base_value,
        "method": method,
    }
    return OptimizeResult(
        platform=base.name,
        source=source,
        settings=settings,
        objective=objective,
        limit=limit,
        betas_deg=tuple(betas),
        vary=vs,
        best=best,
        value_n=value,
        baseline=baseline,
        baseline_value_n=base_value,
        per_surface=per_surface,
        grid=grid,
        plateau=plateau,
        evaluated=len(cands.seen),
        skipped=tuple(cands.skipped()),
        method=method,
        notes=tuple(notes),
        toml_text=_toml_text(text, cand_data, bits, drop_note),
        optimizer_s=optimizer_s,
        grid_s=grid_s,
    )
