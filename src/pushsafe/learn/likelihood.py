"""The likelihood of :mod:`.model`: flown windows and outcomes against the forward model.

* Windows: in each window the logged median commands are off the model's by
  ``e = a 1 + b delta + eps + m``: a window's common offset ``a ~ N(0,
  window_thrust^2)``, its roll-torque offset ``b ~ N(0, window_torque^2)``
  along ``delta`` (:func:`roll_direction`), each rotor's own ``eps ~ N(0,
  command_noise^2)``, and ``m ~ N(0, model_error^2 I)`` shared by every window
  of a kind (hover, contact: the statics of free flight and of a push miss
  different things, the approach's dynamics and the tip's friction): what more
  windows cannot average away. The Gaussian is exact and
  evaluated per mode of an orthonormal rotor basis (each mode's ``W`` values
  are equicorrelated).
* Ceilings: rotor ``i``'s is ``T_max0`` times :func:`ceilings` (the common
  ``thrust_scale`` and the rotor's factor), and every share is of its own rotor's.
* Outcomes: a push saturates when a rotor's static share plus its headroom
  ``o_i`` (:mod:`.headroom`) reaches full thrust. For the critical rotor
  (least margin ``1 - t_i / T_max - o_i``) with command ``u`` and limit
  ``u_lim = g_k^-1(1 - o)``, a saturation adds ``log Phi((u - u_lim) /
  sigma_f)`` and a success ``log Phi(-(u - u_lim) / sigma_f)`` (a probit;
  ``sigma_f`` is the noise of a logged command and the headroom's spread). A
  failure for another reason (tip slip, contact lost) says nothing of the
  ceiling and adds nothing; a failure with no reason is taken as a
  saturation (the paper's failure), and the output says so. The contact
  windows of a failed flight are not used (not the steady push the statics
  describe); its hover windows are.
* Aborts: a guarded push the guard stopped (:mod:`pushsafe.guard`) is a censored
  observation: at the roll it had reached, ``phi_a``, the critical rotor's command
  with its headroom reached the abort level ``L``. It adds ``log Phi((u - u_lim) /
  sigma_f)`` at ``(beta0, phi_a)`` with ``u_lim = g_k^-1(g_k(L) - o)``: the failure
  term with full thrust replaced by the level's share ``g_k(L)``. Its windows up to
  the abort (the hover before the push) are used as any flight's.

* Counts: outcomes at one point (the case or the roll an abort reached, its headroom,
  level and battery charge) are one term, ``hits log Phi(z) + misses log Phi(-z)``: the
  binomial's probit, exactly the sum of its rows, at the cost of one.
* Battery: where a flight carries its charge ``c`` (:func:`.flights.flight_charges`),
  every rotor's ceiling in its windows and outcome is :func:`battery_factor`,
  ``1 - sag (1 - c)``, of the full battery's (``sag`` of :mod:`.prior`).

Windows and outcome points are evaluated in chunks of at most
:data:`.forward.CHUNK_VALUES` values per array: memory is flat in their number.

The parameters live in an unconstrained space (:class:`_Space`, logistic in each bounded
range, of the logarithm for the scales), where the sampler works.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import special

from .forward import _curve_slope, _Design, chunks, curve_command
from .prior import PARAMETERS, SCALES, Prior

# the likelihood and the parameter space are internal to .model
__all__ = ["battery_factor", "ceilings"]


def ceilings(x: np.ndarray, n: int) -> np.ndarray:
    """Each rotor's ceiling as a share of the platform file's ``T_max``, ``(N, n)``.

    ``thrust_scale exp(rotor_spread (rotor_i - mean_j rotor_j))`` (:mod:`.prior`): the
    common ceiling, each rotor's factor about it (their geometric mean is 1).
    """
    x = np.asarray(x, float)
    i0 = PARAMETERS.index("rotor_1")
    if x.shape[0] < i0 + n:  # a vector without rotor factors: one ceiling for all
        return np.repeat(np.atleast_1d(x[0])[:, None], n, axis=1)
    s, tau = x[0], x[PARAMETERS.index("rotor_spread")]
    eta = x[i0 : i0 + n]
    eta = eta - eta.mean(axis=0)
    return (s * np.exp(tau * eta)).T


# -- parameter transforms -------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Space:
    """Free parameters <-> an unconstrained space (logistic; log for the noise)."""

    prior: Prior

    @property
    def free(self) -> tuple[str, ...]:
        return self.prior.free

    def _bounds(self, name: str) -> tuple[float, float, bool]:
        lo, hi = self.prior.term(name).support
        log = name in SCALES
        return (math.log(lo), math.log(hi), True) if log else (lo, hi, False)

    @cached_property
    def _rows(self) -> list[tuple[int, float, float, float, bool]]:
        """``(row, value or low, high, log, fixed)`` of each parameter (every call needs them)."""
        out = []
        for i, name in enumerate(PARAMETERS):
            term = self.prior.term(name)
            if term.fixed:
                out.append((i, term.p("value"), math.nan, False, True))
            else:
                lo, hi, log = self._bounds(name)
                out.append((i, lo, hi, log, False))
        return out

    @cached_property
    def _arrays(self) -> tuple:
        """:attr:`_rows` as arrays: the free rows' indices, lows, spans and log flags, the
        fixed rows' indices and values, and the Jacobian's constant ``sum log(span)``."""
        free = [r for r in self._rows if not r[4]]
        fixed = [r for r in self._rows if r[4]]
        lo = np.array([r[1] for r in free], float).reshape(-1, 1)
        span = np.array([r[2] - r[1] for r in free], float).reshape(-1, 1)
        return (
            np.array([r[0] for r in free], int),
            lo,
            span,
            np.array([r[3] for r in free], bool),
            np.array([r[0] for r in fixed], int),
            np.array([r[1] for r in fixed], float).reshape(-1, 1),
            float(np.sum(np.log(span))),
        )

    def to_x(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Natural parameters ``(P, N)`` (:data:`PARAMETERS` order) and ``log |dx/dz|`` (N,).

        Each free row ``lo + span * expit(z)`` (then ``exp`` for a log-scaled one), all rows
        at once: the sampler's every step calls it for every particle.
        """
        z = np.atleast_2d(np.asarray(z, float))
        idx, lo, span, log, fixed_idx, fixed_val, const = self._arrays
        x = np.empty((len(PARAMETERS), z.shape[1]))
        x[fixed_idx] = fixed_val
        v = lo + span * special.expit(z)
        # log(e (1 - e)) = -softplus(-z) - softplus(z) = -|z| - 2 log1p(exp(-|z|)), stably
        a = np.abs(z)
        logj = const - np.sum(a + 2.0 * np.log1p(np.exp(-a)), axis=0)
        if log.any():
            logj = logj + np.sum(v[log], axis=0)
            v[log] = np.exp(v[log])
        x[idx] = v
        return x, logj

    def to_z(self, x: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`to_x` (free rows only), ``x`` of shape ``(P, N)``."""
        rows = []
        for i, name in enumerate(PARAMETERS):
            if self.prior.term(name).fixed:
                continue
            lo, hi, log = self._bounds(name)
            v = np.log(x[i]) if log else x[i]
            p = np.clip((v - lo) / (hi - lo), 1e-12, 1 - 1e-12)
            rows.append(special.logit(p))
        return np.array(rows)

    @cached_property
    def _free_terms(self) -> tuple:
        """``(row, term)`` of each free parameter (a fixed one's log density is 0)."""
        terms = ((i, self.prior.term(n)) for i, n in enumerate(PARAMETERS))
        return tuple((i, t) for i, t in terms if not t.fixed)

    def log_prior(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros(np.asarray(x[0]).shape)
        for i, term in self._free_terms:
            out = out + term.logpdf(x[i])
        return out

    def prior_draws(self, size: int, rng: np.random.Generator) -> np.ndarray:
        return np.array([self.prior.term(n).rvs(size, rng) for n in PARAMETERS])


@dataclass(frozen=True, eq=False)
class _Likelihood:
    """The log-likelihood of the flights at each particle (module docstring).

    Outcomes at one point (case or abort roll, headroom, level and charge alike) are one
    term with their counts, ``hits`` saturations or aborts and ``misses`` successes (a
    binomial's probit, not one row each); windows and outcome points are evaluated in
    chunks (:func:`.forward.chunks`), so that memory stays flat in their number.
    """

    t_max0: float
    delta: np.ndarray  # (n,) roll_direction
    windows: _Design  # one point per used window
    u_meas: np.ndarray  # (W, n)
    groups: tuple[np.ndarray, ...]  # window indices of each kind (one shared offset each)
    cases: _Design  # one point per distinct outcome term
    room: np.ndarray  # (C, n) the headroom, shares of t_max0
    hits: np.ndarray  # (C,) saturations or aborts at the point
    misses: np.ndarray  # (C,) successes at the point
    room_std: float
    level: np.ndarray | None = None  # (C,) an abort's level (command), NaN: full thrust
    w_charge: np.ndarray | None = None  # (W,) each window's battery charge, NaN: full
    c_charge: np.ndarray | None = None  # (C,) each outcome point's charge, NaN: full

    @cached_property
    def basis(self) -> np.ndarray:
        """Orthonormal rotor-space basis: common mode, roll-torque mode, then the rest."""
        n = self.delta.size
        q, _ = np.linalg.qr(np.column_stack([np.ones(n), self.delta, np.eye(n)]))
        return q[:, :n] * np.sign(q[0, 0])

    @cached_property
    def _group_of(self) -> np.ndarray:
        """Each window's group (its kind's index in :attr:`groups`)."""
        out = np.full(self.u_meas.shape[0], -1)
        for g, idx in enumerate(self.groups):
            out[np.asarray(idx, int)] = g
        return out

    def __call__(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros(np.asarray(x[0]).shape)
        if self.u_meas.size:
            out += self._windows(x)
        if self.cases.size:
            out += self._outcomes(x)
        return out

    def _windows(self, x: np.ndarray) -> np.ndarray:
        s, k, c, sig, ta, td, te = x[:7]
        n = self.delta.size
        cap = ceilings(x, n) * self.t_max0  # (N, n)
        nw, g_of = self.u_meas.shape[0], self._group_of
        s1 = np.zeros((len(self.groups), s.size, n))
        s2 = np.zeros_like(s1)
        for sl in chunks(nw, s.size, n):
            f = battery_factor(x, None if self.w_charge is None else self.w_charge[sl])
            capw = cap[:, None, :] if f is None else cap[:, None, :] * f[:, :, None]
            u = curve_command(self.windows.at(c, sl) / capw, k[:, None, None])
            y = (self.u_meas[None, sl] - u) @ self.basis  # (N, w, n): residual per mode
            gs = g_of[sl]
            for g in range(len(self.groups)):
                m = gs == g
                if m.any():
                    yg = y[:, m]
                    s1[g] += yg.sum(axis=1)
                    s2[g] += np.sum(yg * yg, axis=1)
        v = np.repeat((sig**2)[:, None], n, axis=1)  # (N, n) per-window variance per mode
        v[:, 0] += n * ta**2
        v[:, 1] += float(self.delta @ self.delta) * td**2
        g2 = (te**2)[:, None]  # the shared offset of a kind of window, every mode
        out = np.zeros(s.shape)
        for g, idx in enumerate(self.groups):
            w = len(idx)
            if not w:
                continue
            big = v + w * g2
            # W equicorrelated Gaussians per mode: variance v + g, covariance g
            out += -0.5 * np.sum(
                (w - 1) * np.log(v) + np.log(big) + (s2[g] - g2 / big * s1[g] * s1[g]) / v,
                axis=1,
            )
        return out - 0.5 * nw * n * math.log(2 * np.pi)

    def _outcomes(self, x: np.ndarray) -> np.ndarray:
        n = self.delta.size
        out = np.zeros(np.asarray(x[0]).shape)
        for sl in chunks(self.cases.size, out.size, n):
            umax, ulim, sf, *_ = _limit_terms(
                self.cases,
                self.t_max0,
                self.delta,
                x,
                self.room,
                self.room_std,
                self.level,
                rows=sl,
                charge=self.c_charge,
            )
            z = (umax - ulim) / sf
            hit, miss = self.hits[sl], self.misses[sl]
            if np.any(hit):
                out += special.log_ndtr(z) @ hit
            if np.any(miss):
                out += special.log_ndtr(-z) @ miss
        return out


def battery_factor(x: np.ndarray, charge: np.ndarray | None) -> np.ndarray | None:
    """Each point's ceiling on its battery over the full battery's, ``1 - sag (1 - c)``,
    ``(N, P)``; None where no point carries a charge (NaN: a full battery)."""
    if charge is None:
        return None
    charge = np.asarray(charge, float)
    i = PARAMETERS.index("sag")
    if not np.any(np.isfinite(charge)) or x.shape[0] <= i:
        return None
    lost = np.where(np.isfinite(charge), 1.0 - charge, 0.0)
    return 1.0 - x[i][:, None] * lost[None, :]


def _limit_terms(
    design: _Design,
    t_max0: float,
    delta: np.ndarray,
    x: np.ndarray,
    room: np.ndarray,
    room_std: float,
    level: np.ndarray | None = None,
    *,
    rows: slice = slice(None),
    charge: np.ndarray | None = None,
):
    """At the cases ``rows`` of ``design``, for the critical rotor (the least margin
    ``1 - r_i - o_i``): its static command ``u``, its limit ``u_lim = g_k^-1(1 - o)``, the
    probit's ``sigma_f``, the predictive sd of its logged command and the rotor's index,
    each ``(N, C)``.

    ``room`` is ``(C, n)``, shares of ``t_max0``; shares of each rotor's ceiling are
    ``room / ceiling_i`` (:func:`ceilings`). ``level`` (``(C,)``, NaN for none): a case
    whose event is a guard's abort at that command, where ``u_lim = g_k^-1(g_k(L) - o)``.
    ``charge`` (``(C,)``, NaN for none): the battery's charge at each case, whose ceilings
    are :func:`battery_factor` of the full battery's.
    """
    s, k, c, sig, ta, td, te = x[:7]
    cap = ceilings(x, delta.size)[:, None, :]  # (N, 1, n) each rotor's ceiling
    f = battery_factor(x, None if charge is None else np.asarray(charge, float)[rows])
    if f is not None:
        cap = cap * f[:, :, None]  # (N, C, n)
    r = design.at(c, rows) / (cap * t_max0)  # (N, C, n) static shares of each rotor's ceiling
    o = room[rows][None] / cap
    j = np.argmin(1.0 - r - o, axis=2)
    rj = np.take_along_axis(r, j[..., None], axis=2)[..., 0]
    oj = np.take_along_axis(o, j[..., None], axis=2)[..., 0]
    capj = np.take_along_axis(np.broadcast_to(cap, r.shape), j[..., None], axis=2)[..., 0]
    kk = k[:, None]
    u = curve_command(rj, kk)
    top = 1.0
    if level is not None:
        lv = np.asarray(level, float)[rows][None, :]
        if np.any(np.isfinite(lv)):
            top = np.where(np.isfinite(lv), (1.0 - kk) * lv + kk * lv * lv, 1.0)
    ulim = curve_command(np.maximum(top - oj, 0.0), kk)
    sd = np.sqrt(
        sig[:, None] ** 2 + ta[:, None] ** 2 + (td[:, None] * delta[j]) ** 2 + te[:, None] ** 2
    )
    sf = np.sqrt(sd**2 + (room_std / capj / _curve_slope(ulim, kk)) ** 2)
    return u, ulim, sf, sd, j, oj
