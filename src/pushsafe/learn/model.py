"""Learn the vehicle from its flights: the forward model, the posterior, the predictions.

Forward model
-------------
For a ceiling ``T_max = s T_max0`` (``T_max0`` the platform file's), a thrust
curve ``k`` and a CoM offset ``c`` along body ``y`` towards the surface, a
window of a flight at surface angle ``beta`` predicts rotor ``i``'s command

    u_i = g_k^-1(t_i(beta, phi; c) / T_max),   g_k(u) = (1 - k) u + k u^2,

with ``t_i`` the statics' rotor thrusts (:func:`pushsafe.statics.equilibrium`
of the platform with ``com_offset = c``). A contact window is taken at the
planned roll, the controller's reference whose feed-forward sets the total
thrust, when its measured roll is within :data:`ROLL_TOLERANCE_DEG` of it
(else at its measured roll); a hover window is the statics with no contact
force: roll 0 with the link locked at ``alpha0 = beta0 - phi0``, i.e. the
point ``(alpha0, 0)``.

Likelihood
----------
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

Posterior
---------
The parameters (:data:`~.prior.PARAMETERS`) are mapped to an unconstrained
space (logistic in each bounded range; of the logarithm for the scales). The
mode is found with ``scipy.optimize.minimize`` (BFGS from the best of a few
prior draws) and its Laplace covariance with ``scipy.differentiate.hessian``.
Then, in the usual case (pushes at more than one load, every quantity
told), importance sampling from a defensive mixture (80 % a multivariate t
with 4 degrees of freedom on the Laplace fit, refitted to the weighted draws
while the effective sample size is short; 20 % the prior, which keeps the
weights bounded: Hesterberg 1995; ``scipy.stats``) reaches an effective
sample size of 1000 in well under a second. Where it does not (the early
flights, whose posterior is a curved ridge of ceiling against curve that no
ellipse covers), ``emcee``'s ensemble sampler (differential-evolution moves,
64 walkers started from the importance draws) runs until the chain's
effective sample size is 1000 and it is 20 autocorrelation times long (4000
steps at most): a few seconds. The draws are reduced to 4000 equal-weight
draws, the stored posterior; the output names the sampler and the
effective sample size.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from scipy import optimize, special, stats

from .._util import json_ready
from ..errors import PushsafeError
from ..outcomes import Outcome
from ..planning import Case
from ..platform import Platform
from ..statics import check_model, domain, equilibrium
from .flights import Flight, Window, WindowSettings, read_windows
from .headroom import Headroom
from .prior import PARAMETERS, SCALES, Prior, default_prior

__all__ = [
    "CasePrediction",
    "LearnedVehicle",
    "Quantity",
    "WindowFit",
    "curve_command",
    "learn",
    "roll_direction",
    "shortest_interval",
]

#: A contact window whose measured roll is this close to the planned one (deg) is the planned
#: push held: the statics are taken at the planned roll, the controller's reference, whose
#: feed-forward sets the total thrust (the tip's friction carries what a small roll error
#: leaves); a window farther from it is taken at its measured roll.
ROLL_TOLERANCE_DEG = 1.0
#: Points of the CoM-offset grid on which the statics are tabulated (linear in between).
COM_GRID = 81
#: Draws of the stored (equal-weight) posterior.
POSTERIOR_DRAWS = 4000
#: Effective sample size the sampler aims at.
TARGET_ESS = 1000
#: Importance sampling: first round's draws and the defensive (prior) share of the mixture.
IS_DRAWS = 8000
DEFENSIVE = 0.2
T_DOF = 4.0
#: The ensemble sampler (where importance sampling falls short): walkers, burn-in, steps
#: per round and the longest chain.
WALKERS = 64
BURN_STEPS = 300
CHAIN_STEPS = 500
MAX_STEPS = 4000


def curve_command(ratio: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Command ``u`` with ``(1 - k) u + k u^2 = ratio`` (the root ``u >= 0``), broadcast.

    Written as ``2 r / ((1 - k) + sqrt((1 - k)^2 + 4 k r))``, which is exact at ``k = 0``.

    >>> float(curve_command(0.375, 0.5))
    0.5
    """
    r = np.asarray(ratio, float)
    k = np.asarray(k, float)
    a = 1.0 - k
    return 2.0 * r / (a + np.sqrt(a * a + 4.0 * k * r))


def _curve_slope(u: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``d ratio / d u = (1 - k) + 2 k u``."""
    return (1.0 - k) + 2.0 * k * u


def _with_offset(platform: Platform, c: float) -> Platform:
    if hasattr(platform, "com_offset"):
        return replace(platform, com_offset=float(c))
    return platform


# -- the design: every prediction the likelihood needs, tabulated over c ------------
@dataclass(frozen=True, eq=False)
class _Design:
    """Thrusts of the statics at every point the model predicts, on a grid of CoM offsets."""

    c_grid: np.ndarray  # (G,)
    thrust: np.ndarray  # (P, G, n)

    def at(self, c: np.ndarray) -> np.ndarray:
        """Thrusts at offsets ``c`` (N,), shape ``(N, P, n)``."""
        g = self.c_grid
        if g.size == 1:
            return np.broadcast_to(self.thrust[None, :, 0, :], (c.size,) + self.thrust[:, 0].shape)
        x = np.clip((c - g[0]) / (g[-1] - g[0]) * (g.size - 1), 0.0, g.size - 1 - 1e-12)
        j = np.floor(x).astype(int)
        f = (x - j)[:, None, None]
        t0 = np.moveaxis(self.thrust[:, j, :], 1, 0)
        t1 = np.moveaxis(self.thrust[:, j + 1, :], 1, 0)
        return t0 + f * (t1 - t0)


def _design(platform: Platform, points: list[tuple[float, float]], c_grid, model) -> _Design:
    """``points`` are signed ``(beta, phi)`` in rad."""
    n = platform.n_rotors
    out = np.full((len(points), c_grid.size, n), np.nan)
    if points:
        b = np.array([p[0] for p in points])
        f = np.array([p[1] for p in points])
        for j, c in enumerate(c_grid):
            out[:, j, :] = equilibrium(_with_offset(platform, c), b, f, model).thrust
    return _Design(np.asarray(c_grid, float), out)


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

    def to_x(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Natural parameters ``(7, N)`` (:data:`PARAMETERS` order) and ``log |dx/dz|`` (N,)."""
        z = np.atleast_2d(z)
        x = np.empty((len(PARAMETERS), z.shape[1]))
        logj = np.zeros(z.shape[1])
        fi = 0
        for i, lo, hi, log, fixed in self._rows:
            if fixed:
                x[i] = lo
                continue
            zi = z[fi]
            v = lo + (hi - lo) * special.expit(zi)
            # log(e (1 - e)) written stably: -softplus(-z) - softplus(z)
            logj += math.log(hi - lo) - np.logaddexp(0, -zi) - np.logaddexp(0, zi)
            if log:
                logj += v
                v = np.exp(v)
            x[i] = v
            fi += 1
        return x, logj

    def to_z(self, x: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`to_x` (free rows only), ``x`` of shape ``(7, N)``."""
        rows = []
        for i, name in enumerate(PARAMETERS):
            if self.prior.term(name).fixed:
                continue
            lo, hi, log = self._bounds(name)
            v = np.log(x[i]) if log else x[i]
            p = np.clip((v - lo) / (hi - lo), 1e-12, 1 - 1e-12)
            rows.append(special.logit(p))
        return np.array(rows)

    def log_prior(self, x: np.ndarray) -> np.ndarray:
        return sum(self.prior.term(n).logpdf(x[i]) for i, n in enumerate(PARAMETERS))

    def prior_draws(self, size: int, rng: np.random.Generator) -> np.ndarray:
        return np.array([self.prior.term(n).rvs(size, rng) for n in PARAMETERS])


# -- the likelihood ---------------------------------------------------------------
def roll_direction(platform: Platform) -> np.ndarray:
    """``delta``: each rotor's share of a window's roll-torque offset, ``(py - mean) / max|.|``."""
    d = platform.py - platform.py.mean()
    return d / np.max(np.abs(d))


@dataclass(frozen=True, eq=False)
class _Likelihood:
    t_max0: float
    delta: np.ndarray  # (n,) roll_direction
    windows: _Design  # one point per used window
    u_meas: np.ndarray  # (W, n)
    groups: tuple[np.ndarray, ...]  # window indices of each kind (one shared offset each)
    cases: _Design  # one point per outcome term
    room: np.ndarray  # (C, n) the headroom, shares of t_max0
    sign: np.ndarray  # (C,) +1 saturation, -1 success
    room_std: float

    @cached_property
    def basis(self) -> np.ndarray:
        """Orthonormal rotor-space basis: common mode, roll-torque mode, then the rest."""
        n = self.delta.size
        q, _ = np.linalg.qr(np.column_stack([np.ones(n), self.delta, np.eye(n)]))
        return q[:, :n] * np.sign(q[0, 0])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        s, k, c, sig, ta, td, te = x
        out = np.zeros(s.shape)
        if self.u_meas.size:
            u = curve_command(
                self.windows.at(c) / (s * self.t_max0)[:, None, None], k[:, None, None]
            )
            y = (self.u_meas[None] - u) @ self.basis  # (N, W, n): residual per mode
            n = y.shape[2]
            v = np.repeat((sig**2)[:, None], n, axis=1)  # (N, n) per-window variance per mode
            v[:, 0] += n * ta**2
            v[:, 1] += float(self.delta @ self.delta) * td**2
            g = (te**2)[:, None]  # the shared offset of a kind of window, every mode
            for grp in self.groups:
                yg = y[:, grp]
                w = yg.shape[1]
                s1 = yg.sum(axis=1)
                s2 = np.sum(yg * yg, axis=1)
                big = v + w * g
                # W equicorrelated Gaussians per mode: variance v + g, covariance g
                out += -0.5 * np.sum(
                    (w - 1) * np.log(v) + np.log(big) + (s2 - g / big * s1 * s1) / v, axis=1
                )
            out -= 0.5 * y.shape[1] * n * math.log(2 * np.pi)
        if self.sign.size:
            umax, ulim, sf, *_ = _limit_terms(
                self.cases, self.t_max0, self.delta, x, self.room, self.room_std
            )
            out += np.sum(special.log_ndtr(self.sign[None] * (umax - ulim) / sf), axis=1)
        return out


def _limit_terms(
    design: _Design,
    t_max0: float,
    delta: np.ndarray,
    x: np.ndarray,
    room: np.ndarray,
    room_std: float,
):
    """At the cases of ``design``, for the critical rotor (the least margin ``1 - r_i - o_i``):
    its static command ``u``, its limit ``u_lim = g_k^-1(1 - o)``, the probit's ``sigma_f``,
    the predictive sd of its logged command and the rotor's index, each ``(N, C)``.

    ``room`` is ``(C, n)``, shares of ``t_max0``; shares of the sample's ceiling are
    ``room / s``.
    """
    s, k, c, sig, ta, td, te = x
    r = design.at(c) / (s * t_max0)[:, None, None]  # (N, C, n) static shares
    o = room[None] / s[:, None, None]
    j = np.argmin(1.0 - r - o, axis=2)
    rj = np.take_along_axis(r, j[..., None], axis=2)[..., 0]
    oj = np.take_along_axis(o, j[..., None], axis=2)[..., 0]
    kk = k[:, None]
    u = curve_command(rj, kk)
    ulim = curve_command(np.maximum(1.0 - oj, 0.0), kk)
    sd = np.sqrt(
        sig[:, None] ** 2 + ta[:, None] ** 2 + (td[:, None] * delta[j]) ** 2 + te[:, None] ** 2
    )
    sf = np.sqrt(sd**2 + (room_std / s[:, None] / _curve_slope(ulim, kk)) ** 2)
    return u, ulim, sf, sd, j, oj


# -- results ------------------------------------------------------------------------
@dataclass(frozen=True)
class Quantity:
    """One learned quantity: posterior and prior, 95 % intervals, and whether the data told it.

    Attributes
    ----------
    name, unit : str
    mean, std, low, high : float
        Posterior mean, standard deviation and 95 % interval (the shortest holding
        95 % of the draws, :func:`shortest_interval`).
    prior_mean, prior_low, prior_high : float
        The prior's.
    told : str
        ``"learned"`` (the 95 % interval is under 30 % of the prior's), ``"partly"``
        (under 70 %), ``"not told"`` (the data could not tell: the posterior is
        about the prior), or ``"fixed"``.
    """

    name: str
    unit: str
    mean: float
    std: float
    low: float
    high: float
    prior_mean: float
    prior_low: float
    prior_high: float
    told: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready({k: getattr(self, k) for k in self.__dataclass_fields__})


@dataclass(frozen=True)
class WindowFit:
    """Measured against predicted command for one window and rotor of a flown case.

    Attributes
    ----------
    flight : int
        Index of the flight (0-based, in the order given).
    beta_deg, phi_deg : float
        The case (signed).
    kind : str
        ``contact`` or ``hover``.
    t_start, t_end, phi0_deg : float
        The window and its measured roll.
    rotor : int
        1-based rotor number.
    measured : float
        Median logged command.
    predicted, low, high : float
        Posterior mean and 95 % interval of the model's command (without the noise).
    used : bool
        Whether the window entered the likelihood (not for a failed flight's contact).
    """

    flight: int
    beta_deg: float
    phi_deg: float
    kind: str
    t_start: float
    t_end: float
    phi0_deg: float
    rotor: int
    measured: float
    predicted: float
    low: float
    high: float
    used: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready({k: getattr(self, k) for k in self.__dataclass_fields__})


@dataclass(frozen=True)
class CasePrediction:
    """What the posterior says about one case before it is flown.

    Attributes
    ----------
    beta_deg, phi_deg : float
        The case (magnitudes), deg.
    rotor : int or None
        The critical rotor (1-based): least margin ``1 - t_i / T_max - o_i`` in most draws.
    command, command_low, command_high : float or None
        Its median command as a window would log it: mean and 95 % predictive
        interval (posterior and noise).
    command_limit : float or None
        ``g_k^-1(1 - o)`` (posterior mean): the command above which the push saturates.
    share : float or None
        Largest static thrust over the ceiling (posterior mean).
    headroom : float or None
        ``o``, the critical rotor's room, share of the learned ceiling;
        ``headroom_measured`` whether it was measured at this case.
    p_failure : float or None
        ``P(command > limit)`` under the posterior (probit with ``sigma_f``).
    note : str
        Why a value is missing.
    """

    beta_deg: float
    phi_deg: float
    rotor: int | None
    command: float | None
    command_low: float | None
    command_high: float | None
    command_limit: float | None
    share: float | None
    headroom: float | None
    headroom_measured: bool
    p_failure: float | None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready({k: getattr(self, k) for k in self.__dataclass_fields__})


_UNITS = {"max_per_rotor": "N", "thrust_scale": "ratio", "thrust_curve": "1"}
_UNITS |= {"com_offset_y": "m", "command_noise": "1", "window_thrust": "1", "window_torque": "1"}
_UNITS |= {"model_error": "1"}


def shortest_interval(x: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """The shortest interval holding ``level`` of the draws ``x`` (highest density, unimodal).

    For a quantity piled against a bound (a curve factor near 0) it reaches the
    bound, where a central interval never does.

    >>> shortest_interval(np.arange(100.0), 0.9)
    (0.0, 89.0)
    """
    v = np.sort(np.asarray(x, float))
    m = int(math.ceil(level * v.size)) - 1
    if v.size == 0 or m <= 0:
        return (float(v[0]), float(v[-1])) if v.size else (math.nan, math.nan)
    widths = v[m:] - v[: v.size - m]
    i = int(np.argmin(widths))
    return float(v[i]), float(v[i + m])


@dataclass(frozen=True, eq=False)
class LearnedVehicle:
    """The posterior over a vehicle's ceiling, curve, CoM offset and noise, learned from flights.

    Build it with :func:`learn` (or :meth:`load` from a ``learn --out`` folder).

    Attributes
    ----------
    platform : Platform
        The belief (the platform file the prior came from).
    prior : Prior
    headroom : Headroom
    model : str
        The statics' per-rotor model.
    flights : tuple of Flight
        The flights, with their windows.
    draws : ndarray, shape ``(7, M)``
        Equal-weight posterior draws, rows in :data:`~.prior.PARAMETERS` order.
    ess : float
        Effective sample size of the chain (its length over the autocorrelation time).
    method : str
        The method, in words.
    seconds : float
        Wall time of the update (windows already read), s.
    notes : tuple of str
        What the data could not tell, what was assumed, what was not used.
    """

    platform: Platform
    prior: Prior
    headroom: Headroom
    model: str
    flights: tuple[Flight, ...]
    draws: np.ndarray = field(repr=False)
    ess: float = 0.0
    method: str = ""
    seconds: float = 0.0
    notes: tuple[str, ...] = ()
    seed: int = 0

    # -- summaries ----------------------------------------------------------
    def _column(self, name: str) -> np.ndarray:
        if name == "max_per_rotor":
            return self.draws[0] * self.platform.t_max
        return self.draws[PARAMETERS.index(name)]

    def quantities(self) -> dict[str, Quantity]:
        """Each learned quantity (``max_per_rotor`` in N besides ``thrust_scale``)."""
        out = {}
        for name in ("max_per_rotor", *PARAMETERS):
            x = self._column(name)
            pname = "thrust_scale" if name == "max_per_rotor" else name
            term = self.prior.term(pname)
            scale = self.platform.t_max if name == "max_per_rotor" else 1.0
            plo, phi_ = term.interval(0.95)
            lo, hi = shortest_interval(x)
            if term.fixed:
                told = "fixed"
            else:
                ratio = (hi - lo) / max((phi_ - plo) * scale, 1e-300)
                told = "learned" if ratio < 0.3 else "partly" if ratio < 0.7 else "not told"
            out[name] = Quantity(
                name,
                _UNITS[name],
                float(np.mean(x)),
                float(np.std(x)),
                float(lo),
                float(hi),
                term.mean() * scale,
                plo * scale,
                phi_ * scale,
                told,
            )
        return out

    def correlation(self, a: str, b: str) -> float:
        """Posterior correlation of two quantities (NaN if one is fixed)."""
        x, y = self._column(a), self._column(b)
        if np.std(x) == 0 or np.std(y) == 0:
            return math.nan
        return float(np.corrcoef(x, y)[0, 1])

    def mean(self) -> dict[str, float]:
        """Posterior means of the parameters."""
        return {n: float(np.mean(self.draws[i])) for i, n in enumerate(PARAMETERS)}

    # -- predictions ----------------------------------------------------------
    def _c_grid(self) -> np.ndarray:
        lo, hi = self.prior.term("com_offset_y").support
        return np.array([lo]) if lo == hi else np.linspace(lo, hi, COM_GRID)

    def predict(
        self, cases: Iterable[Case | tuple[float, float]], *, seed: int | None = None
    ) -> tuple[CasePrediction, ...]:
        """The critical rotor's command (95 % predictive interval) and P(failure) at each case.

        The critical rotor is the one with the least margin ``1 - t_i / T_max - o_i``
        (``o_i`` its headroom); ``P(failure) = P(its command > g_k^-1(1 - o_i))``
        under the posterior (see the module docstring).
        """
        rows: list[tuple[float, float]] = []
        for c in cases:
            b, f = (c.beta_deg, c.phi_deg) if isinstance(c, Case) else c
            rows.append((abs(float(b)), abs(float(f))))
        ok = [bool(domain(math.radians(b), math.radians(f))[3]) for b, f in rows]
        keep = [r for r, v in zip(rows, ok, strict=True) if v]
        pts = [(math.radians(b), math.radians(f)) for b, f in keep]
        n = self.platform.n_rotors
        rooms = [self.headroom.at(b, f, n) for b, f in keep]
        out = []
        if keep:
            design = _design(self.platform, pts, self._c_grid(), self.model)
            x = self.draws
            rng = np.random.default_rng(self.seed if seed is None else seed)
            room = np.array([r for r, _ in rooms]).reshape(-1, n)
            u, ulim, sf, sd, j, oj = _limit_terms(
                design,
                self.platform.t_max,
                roll_direction(self.platform),
                x,
                room,
                self.headroom.std,
            )
            pf = np.mean(special.ndtr((u - ulim) / sf), axis=0)
            noisy = u + rng.standard_normal(u.shape) * sd
            lo, hi = np.quantile(noisy, (0.025, 0.975), axis=0)
            share = np.mean(
                np.max(design.at(x[2]), axis=2) / (x[0] * self.platform.t_max)[:, None], axis=0
            )
            rotor = [int(np.bincount(j[:, i]).argmax()) + 1 for i in range(len(keep))]
        i = 0
        for (b, f), v in zip(rows, ok, strict=True):
            if not v:
                out.append(
                    CasePrediction(
                        b,
                        f,
                        None,
                        None,
                        None,
                        None,
                        None,
                        None,
                        None,
                        False,
                        None,
                        "outside the model's domain",
                    )
                )
                continue
            measured = rooms[i][1]
            out.append(
                CasePrediction(
                    b,
                    f,
                    rotor[i],
                    float(np.mean(u[:, i])),
                    float(lo[i]),
                    float(hi[i]),
                    float(np.mean(ulim[:, i])),
                    float(share[i]),
                    float(np.mean(oj[:, i])),
                    measured,
                    float(pf[i]),
                    ""
                    if measured or not self.headroom.cases
                    else "headroom not measured at this case: the largest measured",
                )
            )
            i += 1
        return tuple(out)

    def window_fits(self) -> tuple[WindowFit, ...]:
        """Measured against predicted command, every flown window and rotor."""
        items = []
        for fi, fl in enumerate(self.flights):
            for w in fl.windows or ():
                items.append((fi, fl, w))
        if not items:
            return ()
        pts = [_window_point(fl, w) for _, fl, w in items]
        design = _design(self.platform, pts, self._c_grid(), self.model)
        x = self.draws
        u = curve_command(
            design.at(x[2]) / (x[0] * self.platform.t_max)[:, None, None], x[1][:, None, None]
        )
        mean = u.mean(axis=0)
        lo, hi = np.quantile(u, (0.025, 0.975), axis=0)
        out = []
        for j, (fi, fl, w) in enumerate(items):
            used = _window_used(fl, w)
            for i, um in enumerate(w.u):
                out.append(
                    WindowFit(
                        fi,
                        fl.beta_deg,
                        fl.phi_deg,
                        w.kind,
                        w.t_start,
                        w.t_end,
                        w.phi0_deg,
                        i + 1,
                        float(um),
                        float(mean[j, i]),
                        float(lo[j, i]),
                        float(hi[j, i]),
                        used,
                    )
                )
        return tuple(out)

    # -- conversions -------------------------------------------------------------
    def to_platform(self) -> Platform:
        """The belief platform with the posterior means (ceiling, curve, CoM offset)."""
        m = self.mean()
        kw: dict[str, Any] = {"t_max": m["thrust_scale"] * self.platform.t_max}
        if hasattr(self.platform, "thrust_curve"):
            from ..platform import ThrustCurve

            kw["thrust_curve"] = ThrustCurve(min(max(m["thrust_curve"], 0.0), 1.0))
        if hasattr(self.platform, "com_offset"):
            kw["com_offset"] = m["com_offset_y"]
        name = f"{self.platform.name} (learned)"
        return replace(self.platform, name=name, source="learned", **kw)

    def to_uncertainty(self, base=None):
        """An uncertainty (the sampling layer's) for the simulator, to go with :meth:`to_platform`.

        ``thrust_scale`` is the posterior of the ceiling over the learned mean
        (a truncated normal of its mean and spread, cut at the 0.1 and 99.9 %
        quantiles); ``com_offset_y`` the posterior of the CoM offset about the
        learned mean. Every other quantity is ``base``'s (default: the shipped
        default uncertainty). Independent marginals: the posterior's
        correlations are not kept. The curve does not enter the simulator's
        physics (its rotors make the thrust asked, clipped at the ceiling).
        """
        from ..sampling import Distribution, Uncertainty, load_uncertainty

        base = load_uncertainty(None) if base is None else base
        keep = [d for d in base.distributions if d.name not in ("thrust_scale", "com_offset_y")]
        m = self.mean()
        new = []
        s = self.draws[0] / m["thrust_scale"]
        new.append(_truncnorm_of("thrust_scale", s, Distribution))
        c = self.draws[2] - m["com_offset_y"]
        new.append(_truncnorm_of("com_offset_y", c, Distribution))
        return Uncertainty(tuple(keep + new), "learned")

    # -- output ----------------------------------------------------------------------
    def to_dict(self, predictions: Sequence[CasePrediction] = ()) -> dict[str, Any]:
        """JSON-ready: ``learned`` (each quantity's mean, 95 % low/high), fits, predictions."""
        q = self.quantities()
        return json_ready(
            {
                "platform": {
                    "name": self.platform.name,
                    "source": self.platform.source,
                    "max_per_rotor": self.platform.t_max,
                },
                "method": self.method,
                "model": self.model,
                "prior": self.prior.to_dict(),
                "headroom": self.headroom.to_dict(),
                "learned": {k: v.to_dict() for k, v in q.items()},
                "correlation_max_per_rotor_thrust_curve": self.correlation(
                    "max_per_rotor", "thrust_curve"
                ),
                "ess": self.ess,
                "draws": int(self.draws.shape[1]),
                "seconds": self.seconds,
                "seed": self.seed,
                "flights": [f.to_dict() for f in self.flights],
                "fits": [w.to_dict() for w in self.window_fits()],
                "predictions": [p.to_dict() for p in predictions],
                "notes": list(self.notes),
            }
        )

    def to_table(self, predictions: Sequence[CasePrediction] = ()) -> str:
        """The text the CLI prints (see :func:`pushsafe.learn.report.learn_table`)."""
        from .report import learn_table

        return learn_table(self, predictions)

    def plot(self, path: str | Path, predictions: Sequence[CasePrediction] = ()) -> list[Path]:
        """The figure: posterior against prior, measured vs predicted, predictions."""
        from ..viz.learn import learn_figure

        return learn_figure(self, path, predictions)

    def write(
        self,
        out: str | Path,
        predictions: Sequence[CasePrediction] = (),
        *,
        base=None,
        figure: bool = True,
    ) -> dict[str, Path]:
        """Write ``learned.toml``, ``learned-uncertainty.toml``, ``learn.json``,
        ``posterior.csv`` and ``learn.png`` into ``out``, all or nothing."""
        from .report import write_learned

        return write_learned(self, out, predictions, base=base, figure=figure)

    @classmethod
    def load(cls, folder: str | Path) -> LearnedVehicle:
        """Read a ``learn --out`` folder back (predictions then match the ones it wrote)."""
        from .report import read_learned

        return cls(**read_learned(folder))


def _truncnorm_of(name: str, v: np.ndarray, Distribution):
    mu, sd = float(np.mean(v)), float(np.std(v))
    lo, hi = (float(x) for x in np.quantile(v, (0.001, 0.999)))
    if sd <= 0 or hi <= lo:
        return Distribution(name, "fixed", (("value", mu),))
    return Distribution(name, "truncnorm", (("mean", mu), ("std", sd), ("low", lo), ("high", hi)))


def _window_point(fl: Flight, w: Window) -> tuple[float, float]:
    """Signed ``(beta, phi)`` rad of the statics a window is compared with."""
    side = fl.side
    if w.kind == "hover":
        alpha0 = math.radians(abs(fl.beta_deg) - abs(fl.phi_deg))
        return side * alpha0, 0.0
    phi = abs(fl.phi_deg) if abs(w.phi0_deg - abs(fl.phi_deg)) <= ROLL_TOLERANCE_DEG else w.phi0_deg
    return side * math.radians(abs(fl.beta_deg)), side * math.radians(phi)


def _window_used(fl: Flight, w: Window) -> bool:
    if w.kind == "contact" and fl.outcome is Outcome.FAILED:
        return False
    b, f = _window_point(fl, w)
    return bool(domain(b, f)[3]) and max(w.u) < 0.999


# -- learning ------------------------------------------------------------------------
def learn(
    flights: Sequence[Flight],
    platform: Platform,
    prior: Prior | None = None,
    *,
    headroom: Headroom | float = 0.05,
    model: str = "consistent",
    settings: WindowSettings | None = None,
    seed: int = 0,
) -> LearnedVehicle:
    """The posterior over the vehicle's ceiling, curve, CoM offset and noise (module docstring).

    Parameters
    ----------
    flights
        The flown cases; logs not yet read are read here (:func:`.flights.read_windows`).
    platform
        The belief: masses, geometry and the ``T_max`` the ceiling is a share of.
    prior
        Default :func:`~.prior.default_prior` of ``platform``.
    headroom
        A :class:`~.headroom.Headroom` (measured) or one value for every case.
    model
        The statics' per-rotor model.
    settings
        How windows are read from the logs.
    seed
        Seed of the sampler (same flights and seed, same posterior).

    Raises
    ------
    PushsafeError
        No flights; a log that cannot be read (``InputFileError``).
    """
    check_model(model)
    if not flights:
        raise PushsafeError(
            "flights: none given; learning needs at least one flown case", param="flights"
        )
    if seed < 0:
        raise PushsafeError(f"seed = {seed}: must be >= 0", param="seed")
    prior = prior or default_prior(platform)
    hr = headroom if isinstance(headroom, Headroom) else Headroom.given(float(headroom))
    flights = tuple(read_windows(f, platform, settings) for f in flights)
    t0 = time.perf_counter()
    notes: list[str] = []
    c_lo, c_hi = prior.term("com_offset_y").support
    c_grid = np.array([c_lo]) if c_lo == c_hi else np.linspace(c_lo, c_hi, COM_GRID)
    if not hasattr(platform, "com_offset") and not prior.term("com_offset_y").fixed:
        notes.append("this pushsafe's statics have no CoM offset: com_offset_y is the prior's")

    wpts, umeas, kinds = [], [], []
    for fl in flights:
        for w in fl.windows or ():
            if _window_used(fl, w):
                wpts.append(_window_point(fl, w))
                umeas.append(w.u)
                kinds.append(w.kind)
    cpts, hs, signs = [], [], []
    for fl in flights:
        b, f = math.radians(fl.case.beta_deg), math.radians(fl.case.phi_deg)
        if not bool(domain(b, f)[3]):
            notes.append(f"{fl.label}: case outside the model's domain: its outcome is not used")
            continue
        sat = fl.saturation
        if fl.outcome is Outcome.FAILED and sat is False:
            notes.append(
                f"{fl.label}: failed ({fl.reason}), not a saturation: says nothing of the ceiling"
            )
            continue
        if fl.outcome is Outcome.FAILED and sat is None:
            notes.append(f"{fl.label}: failed with no reason given: taken as a saturation")
        cpts.append((fl.side * b, fl.side * f))
        hs.append(hr.at(fl.beta_deg, fl.phi_deg, platform.n_rotors)[0])
        signs.append(1.0 if fl.outcome is Outcome.FAILED else -1.0)
    n = platform.n_rotors
    lik = _Likelihood(
        platform.t_max,
        roll_direction(platform),
        _design(platform, wpts, c_grid, model),
        np.array(umeas, float).reshape(-1, n),
        tuple(np.flatnonzero(np.array(kinds) == k) for k in sorted(set(kinds))),
        _design(platform, cpts, c_grid, model),
        np.array(hs, float).reshape(-1, n),
        np.array(signs, float),
        hr.std,
    )
    space = _Space(prior)
    rng = np.random.default_rng(seed)
    draws, ess, sampler = _posterior(lik, space, rng)
    if not wpts:
        notes.append("no window with motor commands: the outcomes alone speak (a wide posterior)")
    seconds = time.perf_counter() - t0
    method = (
        "statics forward model (u = g_k^-1(t_i / T_max)) against the median logged command of "
        f"each rotor in {len(wpts)} window(s) (Gaussian, noise learned) and {len(cpts)} outcome(s) "
        "(probit on the critical rotor's command against g_k^-1(1 - o)); posterior mode by "
        f"scipy.optimize, then {sampler}; effective sample size {ess:.0f}"
    )
    lv = LearnedVehicle(platform, prior, hr, model, flights, draws, ess, method, seconds, (), seed)
    return replace(lv, notes=tuple(notes + _what_not_told(lv)))


def _what_not_told(lv: LearnedVehicle) -> list[str]:
    out = []
    q = lv.quantities()
    for name in ("max_per_rotor", "thrust_curve", "com_offset_y"):
        if q[name].told == "not told":
            out.append(f"{name}: the data could not tell it (the posterior is about the prior)")
    rho = lv.correlation("max_per_rotor", "thrust_curve")
    if math.isfinite(rho) and abs(rho) > 0.8:
        out.append(
            f"max_per_rotor and thrust_curve are told only together (correlation {rho:+.2f}): "
            "the commands flown fix the thrust near them, not the curve's shape; pushes at "
            "other loads would separate them"
        )
    return out


def _posterior(lik: _Likelihood, space: _Space, rng: np.random.Generator):
    """Equal-weight posterior draws ``(7, POSTERIOR_DRAWS)``, the effective sample size and
    the sampler used, in words."""
    d = len(space.free)

    def logpost_z(z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, float)
        shape = z.shape[1:]
        zz = z.reshape(d, -1)
        x, logj = space.to_x(zz)
        lp = space.log_prior(x) + logj
        ok = np.isfinite(lp)
        out = np.full(lp.shape, -np.inf)
        if np.any(ok):
            out[ok] = lp[ok] + lik(x[:, ok])
        return out.reshape(shape)

    if d == 0:
        x, _ = space.to_x(np.zeros((0, POSTERIOR_DRAWS)))
        return x, float(POSTERIOR_DRAWS), "nothing to sample (every quantity fixed)"
    # the mode: BFGS from the prior mean and the best of a few prior draws
    starts = space.to_z(space.prior_draws(64, rng))
    mean_x = np.array([[space.prior.term(n).mean()] for n in PARAMETERS])
    starts = np.hstack([space.to_z(mean_x), starts])
    vals = logpost_z(starts)

    def grad(z):
        # central differences, every point in one vectorised evaluation
        h = 1e-5 * np.maximum(1.0, np.abs(z))
        pts = np.hstack([z[:, None] + np.diag(h), z[:, None] - np.diag(h)])
        v = logpost_z(pts)
        g = (v[:d] - v[d:]) / (2 * h)
        return -np.where(np.isfinite(g), g, 0.0)

    best = None
    for j in np.argsort(-vals)[:2]:
        res = optimize.minimize(
            lambda z: -float(logpost_z(z[:, None])[0]), starts[:, j], jac=grad, method="BFGS"
        )
        if best is None or res.fun < best.fun:
            best = res
    z0 = best.x
    cov = _laplace_cov(logpost_z, z0)
    zs, w, ess = _importance(logpost_z, space, z0, cov, rng)
    method = "importance sampling from the Laplace fit"
    if ess < TARGET_ESS:
        zs, ess = _mcmc(logpost_z, zs[:, rng.choice(zs.shape[1], size=4 * WALKERS, p=w)], rng)
        w = np.full(zs.shape[1], 1.0 / zs.shape[1])
        method = "MCMC (emcee's ensemble sampler; the Laplace fit did not cover the posterior)"
    if np.all(w == w[0]):
        pick = np.linspace(0, zs.shape[1] - 1, POSTERIOR_DRAWS).round().astype(int)
    else:
        pick = rng.choice(zs.shape[1], size=POSTERIOR_DRAWS, p=w)
    x, _ = space.to_x(zs[:, pick])
    return x, ess, method


def _importance(logpost_z, space: _Space, z0, cov, rng):
    """Adaptive defensive importance sampling: draws ``(d, N)``, weights and the ESS."""
    d = z0.size
    loc = z0
    zs, lw, ess = np.zeros((d, 0)), np.zeros(0), 0.0
    # a t on the Laplace fit, refitted to the weighted draws (moment matching) while the
    # effective sample size is short; 20 % prior draws keep the weights bounded
    for rnd in range(3):
        prop = stats.multivariate_t(loc=loc, shape=cov, df=T_DOF)
        n = IS_DRAWS * 2**rnd
        k_prior = int(round(DEFENSIVE * n))
        zp = space.to_z(space.prior_draws(k_prior, rng))
        zt = np.atleast_2d(prop.rvs(size=n - k_prior, random_state=rng)).reshape(n - k_prior, d).T
        z = np.hstack([zp, zt])
        xz, logj = space.to_x(z)
        lprior_z = space.log_prior(xz) + logj
        lq = np.logaddexp(
            math.log(DEFENSIVE) + lprior_z, math.log(1 - DEFENSIVE) + prop.logpdf(z.T)
        )
        lw_new = logpost_z(z) - lq
        w_new = _weights(lw_new)
        ess_new = 1.0 / float(np.sum(w_new**2))
        if rnd and ess_new <= ess:
            break
        zs, lw, ess = z, lw_new, ess_new
        if ess >= TARGET_ESS:
            break
        w = _weights(lw)
        loc = np.sum(w * zs, axis=1)
        dz = zs - loc[:, None]
        cov = (w * dz) @ dz.T + 1e-9 * np.eye(d)
    return zs, _weights(lw), ess


def _mcmc(logpost_z, start: np.ndarray, rng):
    """emcee's ensemble sampler (differential-evolution moves) from ``start`` ``(d, >= W)``.

    Runs until the effective sample size reaches :data:`TARGET_ESS` and the chain
    is 20 autocorrelation times long, or :data:`MAX_STEPS`; returns the chain ``(d, N)``
    and its effective sample size.
    """
    import emcee

    d = start.shape[0]
    nw = max(WALKERS, 4 * d)
    p0 = start.T[:nw]
    if p0.shape[0] < nw:  # pragma: no cover - start has 4 W rows
        p0 = np.vstack([p0, p0[: nw - p0.shape[0]] + 1e-6])
    # resampled starts repeat: jitter them apart (the ensemble needs distinct walkers)
    p0 = p0 + 1e-4 * rng.standard_normal(p0.shape)
    sampler = emcee.EnsembleSampler(
        nw,
        d,
        lambda z: logpost_z(z.T),
        vectorize=True,
        moves=[(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)],
    )
    seed = int(rng.integers(2**31))
    state = emcee.State(p0, random_state=np.random.RandomState(seed).get_state())
    state = sampler.run_mcmc(state, BURN_STEPS)
    sampler.reset()
    steps = 0
    while True:
        state = sampler.run_mcmc(state, CHAIN_STEPS)
        steps += CHAIN_STEPS
        tau = float(np.max(sampler.get_autocorr_time(tol=0)))
        ess = steps * nw / max(tau, 1.0)
        if (ess >= TARGET_ESS and steps >= 20 * tau) or steps >= MAX_STEPS:
            break
    return sampler.get_chain(flat=True).T, ess


def _weights(lw: np.ndarray) -> np.ndarray:
    lw = np.where(np.isfinite(lw), lw, -np.inf)
    w = np.exp(lw - np.max(lw))
    return w / w.sum()


def _laplace_cov(logpost_z, z0: np.ndarray) -> np.ndarray:
    """``-H^-1`` at the mode, regularised to a positive-definite matrix of sane size."""
    from scipy.differentiate import hessian

    d = z0.size
    try:
        res = hessian(logpost_z, z0, initial_step=0.05, order=4, maxiter=4)
        h = np.asarray(res.ddf, float)
        good = np.all(np.isfinite(h))
    except (ValueError, FloatingPointError):  # pragma: no cover - defensive
        good = False
    if not good:
        h = -np.eye(d)
    h = 0.5 * (h + h.T)
    evals, evecs = np.linalg.eigh(-h)
    # curvature at least that of a z-space sd of 3 (wider than any logistic prior), at most 1e12
    evals = np.clip(evals, 1.0 / 9.0, 1e12)
    return (evecs / evals) @ evecs.T
