"""The result of :func:`.model.learn`: the learned vehicle, its quantities and predictions."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import special, stats

from .._util import json_ready
from ..errors import PushsafeError
from ..planning import Case
from ..platform import Platform, ThrustCurve
from ..sampling import Distribution, Uncertainty, load_uncertainty
from ..statics import domain
from .flights import Flight, flight_charges
from .forward import (
    COM_GRID,
    _design,
    _window_point,
    _window_unused,
    _window_used,
    chunks,
    curve_command,
    roll_direction,
)
from .headroom import Headroom
from .likelihood import _limit_terms, _Space, battery_factor, ceilings
from .prior import PARAMETERS, Prior
from .report import learn_table, read_learned, write_learned

__all__ = [
    "FIT_ALPHA",
    "FIT_STEP",
    "CasePrediction",
    "FitCheck",
    "LearnedVehicle",
    "Quantity",
    "WindowFit",
    "beyond_measured",
    "prequential_fit",
    "shortest_interval",
]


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
    why : str
        Why it did not, in a few words ('' when it did).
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
    why: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready({k: getattr(self, k) for k in self.__dataclass_fields__})


#: The posterior predictive check's false-alarm rate: the logs "do not fit" when the
#: statistic exceeds its ``1 - FIT_ALPHA`` quantile under the model.
FIT_ALPHA = 0.01
#: While the logs do not fit, no case is flown whose predicted command (critical rotor) lies
#: more than this above the largest command measured in a flown contact window.
FIT_STEP = 0.05


@dataclass(frozen=True)
class FitCheck:
    """Do the flights fit the learned model? A posterior predictive check, one of two kinds.

    * ``prequential`` (a campaign that learns as it flies: ``campaign --learn``, the rig):
      each flown case's measured command (its critical rotor, the one predicted) against
      the 95 % interval predicted *before it flew*. Where the model holds, the number
      outside is binomial with ``p = 0.05``; the logs do not fit when it exceeds the
      ``1 - FIT_ALPHA`` quantile (with 10 flights: 4 or more outside).
    * ``in-sample`` (``pushsafe learn`` on a set of flights, no prediction made before
      them): every used window's rotor commands ``y_w`` against the posterior predictive
      (mean ``m``, covariance ``S``: the model's spread over the draws plus the noise
      model's covariance of one window), ``d_w = (y_w - m)' S^-1 (y_w - m)``, statistic
      ``sum_w d_w`` against the ``1 - FIT_ALPHA`` quantile of chi-square with ``n W``
      degrees of freedom. The data are used twice, so this is the weaker check: it flags
      what the model cannot bend to, not what the learned noise absorbed.

    Attributes
    ----------
    kind : str
        ``"prequential"`` or ``"in-sample"``.
    ok : bool
        ``statistic <= threshold`` (True with nothing to check).
    statistic, threshold : float
    windows : int
        Windows (in-sample) or flown cases (prequential) checked.
    worst : tuple of dict
        Up to three windows or cases farthest from their prediction.
    widen : float
        Factor on the predictive spread while the fit does not hold (the root mean square
        of the standardised misses; 1 when it holds).
    largest_measured : float or None
        The largest rotor command measured in a used window.
    step : float
        :data:`FIT_STEP`.
    """

    kind: str
    ok: bool
    statistic: float
    threshold: float
    windows: int
    worst: tuple = ()
    widen: float = 1.0
    largest_measured: float | None = None
    step: float = FIT_STEP

    def describe(self) -> str:
        """One line for the output."""
        what = "window(s)" if self.kind == "in-sample" else "flown case(s)"
        if not self.windows:
            return f"fit ({self.kind}): nothing to check yet"
        stat = (
            f"{self.statistic:.1f} vs threshold {self.threshold:.1f}"
            if self.kind == "in-sample"
            else f"{self.statistic:.0f} outside their 95 % interval, at most "
            f"{self.threshold:.0f} expected"
        )
        head = (
            f"fit ({self.kind}): {'holds' if self.ok else 'DOES NOT HOLD'} ({stat}, "
            f"{self.windows} {what})"
        )
        if self.ok:
            return head
        w = self.worst[0]
        worst = ", ".join(
            f"rotor {r['rotor']} {r['measured']:.3f} vs {r['predicted']:.3f} "
            f"[{r['low']:.3f}, {r['high']:.3f}]"
            for r in w["rotors"]
        )
        lim = (
            ""
            if self.largest_measured is None
            else f"; until it holds no case is flown whose predicted command exceeds "
            f"{self.largest_measured:.3f} + {self.step:g}"
        )
        return (
            f"{head}; worst ({w['beta_deg']:g}, {w['phi_deg']:g}) {w['kind']}: {worst}; "
            f"predictive spread widened x{self.widen:.2f}{lim}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``ok``, ``statistic``, ``threshold``, ``worst`` and the rest."""
        return json_ready({k: getattr(self, k) for k in self.__dataclass_fields__})


def beyond_measured(lv, predictions: Sequence[CasePrediction]) -> dict[Case, str]:
    """The cases not to fly while ``lv``'s logs do not fit: predicted beyond the largest
    measured command by more than the step (:class:`FitCheck`), each with its reason."""
    fit = lv.fit()
    return {
        Case(p.beta_deg, p.phi_deg): (
            f"the logs do not fit the model ({fit.kind}) and its predicted command "
            f"{p.command:.3f} exceeds the largest measured {fit.largest_measured:.3f} + "
            f"{fit.step:g}"
        )
        for p in predictions
        if p.beyond_measured
    }


def prequential_fit(checked: Sequence[tuple[Any, float]], largest_measured=None) -> FitCheck:
    """The prequential :class:`FitCheck` of flown cases: ``(prediction before the flight,
    measured command)`` pairs (the prediction a :class:`CasePrediction` with an interval)."""
    pairs = [
        (p, float(m))
        for p, m in checked
        if p is not None and p.command is not None and m is not None and math.isfinite(m)
    ]
    k = len(pairs)
    if not k:
        return FitCheck("prequential", True, 0.0, 0.0, 0, (), 1.0, largest_measured)
    out, zs, rows = 0, [], []
    for p, m in pairs:
        half = max((p.command_high - p.command_low) / 2.0, 1e-9)
        z = (m - p.command) / (half / 1.96)
        zs.append(z)
        outside = not p.command_low <= m <= p.command_high
        out += outside
        rows.append(
            {
                "beta_deg": p.beta_deg,
                "phi_deg": p.phi_deg,
                "kind": "case",
                "distance": abs(z),
                "rotors": [
                    {
                        "rotor": p.rotor,
                        "measured": m,
                        "predicted": p.command,
                        "low": p.command_low,
                        "high": p.command_high,
                    }
                ],
            }
        )
    threshold = float(stats.binom.ppf(1.0 - FIT_ALPHA, k, 0.05))
    ok = out <= threshold
    worst = tuple(sorted(rows, key=lambda r: -r["distance"])[:3])
    widen = 1.0 if ok else max(1.0, math.sqrt(float(np.mean(np.square(zs)))))
    largest = largest_measured if largest_measured is not None else max(m for _, m in pairs)
    return FitCheck("prequential", ok, float(out), threshold, k, worst, widen, largest)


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
    beyond_measured : bool
        The logs do not fit (:class:`FitCheck`) and ``command`` lies more than
        :data:`FIT_STEP` above the largest command measured: not to be flown.
    charge : float or None
        The battery charge the prediction is for (None: no battery model, the flights
        carried no charge).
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
    beyond_measured: bool = False
    charge: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready({k: getattr(self, k) for k in self.__dataclass_fields__})


_UNITS = {"max_per_rotor": "N", "thrust_scale": "ratio", "thrust_curve": "1"}
_UNITS |= {"com_offset_y": "m", "command_noise": "1", "window_thrust": "1", "window_torque": "1"}
_UNITS |= {"model_error": "1", "rotor_spread": "1", "sag": "1"}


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
    seed : int
        The sampler's seed.
    charge : float or None
        The battery charge :meth:`predict` assumes where the flights carried their charges
        (``sag`` learned): the lowest a flight flew at, the battery a campaign still flies
        (1 is a full one); None: no battery model (the ceiling is the flights' own).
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
    charge: float | None = None

    # -- summaries ----------------------------------------------------------
    def _column(self, name: str, draws: np.ndarray | None = None) -> np.ndarray:
        x = self.draws if draws is None else draws
        if name == "max_per_rotor":
            return x[0] * self.platform.t_max
        if name.startswith("max_rotor_"):
            i = int(name.rsplit("_", 1)[1]) - 1
            return ceilings(x, self.platform.n_rotors)[:, i] * self.platform.t_max
        return x[PARAMETERS.index(name)]

    def shown(self) -> tuple[str, ...]:
        """The quantities a person reads: the common ceiling in N, the parameters (not the
        rotors' standardised factors) and each rotor's own ceiling in N."""
        n = self.platform.n_rotors
        base = PARAMETERS[: PARAMETERS.index("rotor_1")]
        sag = self.prior.term("sag")
        battery = () if sag.fixed and sag.p("value") == 0.0 else ("sag",)
        return ("max_per_rotor", *base, *battery, *(f"max_rotor_{i}" for i in range(1, n + 1)))

    @property
    def _prior_draws(self) -> np.ndarray:
        got = self.__dict__.get("_prior_cache")
        if got is None:
            got = _Space(self.prior).prior_draws(4000, np.random.default_rng(0))
            object.__setattr__(self, "_prior_cache", got)
        return got

    def quantities(self) -> dict[str, Quantity]:
        """Each learned quantity (``max_per_rotor`` and each rotor's ``max_rotor_i`` in N)."""
        out = {}
        for name in self.shown():
            x = self._column(name)
            if name.startswith("max_rotor_"):
                px = self._column(name, self._prior_draws)
                fixed = self.prior.term("rotor_spread").fixed and np.ptp(px) == 0
                pmean, (plo, phi_) = float(np.mean(px)), shortest_interval(px)
                scale = 1.0
            else:
                pname = "thrust_scale" if name == "max_per_rotor" else name
                term = self.prior.term(pname)
                scale = self.platform.t_max if name == "max_per_rotor" else 1.0
                fixed = term.fixed
                pmean = term.mean()
                plo, phi_ = term.interval(0.95)
            lo, hi = shortest_interval(x)
            if fixed:
                told = "fixed"
            else:
                ratio = (hi - lo) / max((phi_ - plo) * scale, 1e-300)
                told = "learned" if ratio < 0.3 else "partly" if ratio < 0.7 else "not told"
            unit = "N" if name.startswith("max_rotor_") else _UNITS[name]
            out[name] = Quantity(
                name,
                unit,
                float(np.mean(x)),
                float(np.std(x)),
                float(lo),
                float(hi),
                pmean * scale,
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
        self,
        cases: Iterable[Case | tuple[float, float]],
        *,
        seed: int | None = None,
        charge: float | None = None,
    ) -> tuple[CasePrediction, ...]:
        """The critical rotor's command (95 % predictive interval) and P(failure) at each case.

        The critical rotor is the one with the least margin ``1 - t_i / T_max - o_i``
        (``o_i`` its headroom); ``P(failure) = P(its command > g_k^-1(1 - o_i))``
        under the posterior (see the module docstring). ``charge``: the battery's charge
        of the flight predicted, where ``sag`` was learned (default :attr:`charge`, the
        lowest flown; 1 a full battery).
        """
        if charge is not None and not 0.0 <= float(charge) <= 1.0:
            raise PushsafeError(f"charge = {charge!r}: must be in [0, 1]", param="charge")
        at = self.charge if charge is None else float(charge)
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
                charge=None if at is None else np.full(len(keep), at),
            )
            fit = self.fit()
            if not fit.ok:  # the logs do not fit: the predictive spread widens
                sd, sf = sd * fit.widen, sf * fit.widen
            pf = np.mean(special.ndtr((u - ulim) / sf), axis=0)
            # one draw of the logged noise per particle, the same for every case: a case's
            # interval depends on the case alone, not on the others predicted with it
            noisy = u + rng.standard_normal(u.shape[0])[:, None] * sd
            lo, hi = np.quantile(noisy, (0.025, 0.975), axis=0)
            cap = ceilings(x, n)[:, None, :] * self.platform.t_max
            f = battery_factor(x, None if at is None else np.full(len(keep), at))
            cap = cap if f is None else cap * f[:, :, None]
            share = np.mean(np.max(design.at(x[2]) / cap, axis=2), axis=0)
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
                        False,
                        at,
                    )
                )
                continue
            measured = rooms[i][1]
            beyond = (
                not fit.ok
                and fit.largest_measured is not None
                and float(np.mean(u[:, i])) > fit.largest_measured + fit.step
            )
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
                    beyond,
                    at,
                )
            )
            i += 1
        return tuple(out)

    def fit(self) -> FitCheck:
        """The fit check (:class:`FitCheck`): the one given by :meth:`with_fit` (a campaign's
        prequential check), else the in-sample check of the flown windows; cached."""
        got = self.__dict__.get("_fit_cache")
        if got is None:
            got = self._fit()
            object.__setattr__(self, "_fit_cache", got)
        return got

    def with_fit(self, check: FitCheck) -> LearnedVehicle:
        """The same posterior judged by ``check`` (e.g. :func:`prequential_fit` of the
        predictions a campaign made before each flight)."""
        new = replace(self)
        if check.largest_measured is None:
            check = replace(check, largest_measured=self.fit().largest_measured)
        object.__setattr__(new, "_fit_cache", check)
        return new

    def _model_commands(self, items):
        """The model's commands (no noise) at the windows ``items`` (``(index, flight,
        window)``), each rotor on its flight's battery: ``(slice, (S, w, n))`` chunks."""
        x = self.draws
        n = self.platform.n_rotors
        pts = [_window_point(fl, w) for _, fl, w in items]
        design = _design(self.platform, pts, self._c_grid(), self.model)
        charge, _ = flight_charges(self.flights)
        wc = np.array([charge[fi] for fi, _, _ in items], float)
        cap = ceilings(x, n)[:, None, :] * self.platform.t_max
        for sl in chunks(len(items), x.shape[1], n):
            f = battery_factor(x, wc[sl])
            c = cap if f is None else cap * f[:, :, None]
            yield sl, curve_command(design.at(x[2], sl) / c, x[1][:, None, None])

    def _fit(self) -> FitCheck:
        items = [
            (fi, fl, w)
            for fi, fl in enumerate(self.flights)
            for w in fl.windows or ()
            if _window_used(fl, w)
        ]
        n = self.platform.n_rotors
        if not items:
            return FitCheck("in-sample", True, 0.0, 0.0, 0)
        x = self.draws
        y = np.array([w.u for _, _, w in items], float)  # (W, n)
        delta = roll_direction(self.platform)
        q, _ = np.linalg.qr(np.column_stack([np.ones(n), delta, np.eye(n)]))
        basis = q[:, :n] * np.sign(q[0, 0])
        sig, ta, td, te = x[3], x[4], x[5], x[6]
        v = np.repeat((sig**2 + te**2)[:, None], n, axis=1)  # (S, n) noise per mode
        v[:, 0] += n * ta**2
        if n > 1:
            v[:, 1] += float(delta @ delta) * td**2
        cov_noise = basis @ np.diag(v.mean(axis=0)) @ basis.T
        stats_, rows = [], []
        for sl, mu in self._model_commands(items):  # mu (S, w, n)
            m_all = mu.mean(axis=0)  # (w, n) posterior mean of the model's commands
            for jj, (_fi, fl, w) in enumerate(items[sl]):
                j = sl.start + jj
                m = m_all[jj]
                dm = mu[:, jj, :] - m
                cov = dm.T @ dm / dm.shape[0] + cov_noise
                res = y[j] - m
                d = float(res @ np.linalg.solve(cov, res))
                stats_.append(d)
                sd = np.sqrt(np.diag(cov))
                rows.append(
                    {
                        "beta_deg": fl.beta_deg,
                        "phi_deg": fl.phi_deg,
                        "kind": w.kind,
                        "t_start": w.t_start,
                        "t_end": w.t_end,
                        "distance": d,
                        "rotors": [
                            {
                                "rotor": i + 1,
                                "measured": float(y[j, i]),
                                "predicted": float(m[i]),
                                "low": float(m[i] - 1.96 * sd[i]),
                                "high": float(m[i] + 1.96 * sd[i]),
                            }
                            for i in range(n)
                        ],
                    }
                )
        total = float(np.sum(stats_))
        dof = n * len(items)
        threshold = float(stats.chi2.ppf(1.0 - FIT_ALPHA, dof))
        ok = total <= threshold
        worst = tuple(rows[i] for i in np.argsort(stats_)[::-1][:3])
        largest = max(max(w.u) for _, _, w in items)
        widen = 1.0 if ok else max(1.0, math.sqrt(total / dof))
        return FitCheck("in-sample", ok, total, threshold, len(items), worst, widen, float(largest))

    def window_fits(self) -> tuple[WindowFit, ...]:
        """Measured against predicted command, every flown window and rotor."""
        items = []
        for fi, fl in enumerate(self.flights):
            for w in fl.windows or ():
                items.append((fi, fl, w))
        if not items:
            return ()
        out = []
        for sl, u in self._model_commands(items):
            mean = u.mean(axis=0)
            lo, hi = np.quantile(u, (0.025, 0.975), axis=0)
            for jj, (fi, fl, w) in enumerate(items[sl]):
                why = _window_unused(fl, w)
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
                            float(mean[jj, i]),
                            float(lo[jj, i]),
                            float(hi[jj, i]),
                            not why,
                            why,
                        )
                    )
        return tuple(out)

    # -- conversions -------------------------------------------------------------
    def to_platform(self) -> Platform:
        """The belief platform with the posterior means (ceiling, curve, CoM offset)."""
        m = self.mean()
        kw: dict[str, Any] = {"t_max": m["thrust_scale"] * self.platform.t_max}
        if hasattr(self.platform, "thrust_curve"):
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
                "charge": self.charge,
                "draws": int(self.draws.shape[1]),
                "seconds": self.seconds,
                "seed": self.seed,
                "flights": [f.to_dict() for f in self.flights],
                "fit": self.fit().to_dict(),
                "fits": [w.to_dict() for w in self.window_fits()],
                "predictions": [p.to_dict() for p in predictions],
                "notes": list(self.notes),
            }
        )

    def to_table(self, predictions: Sequence[CasePrediction] = ()) -> str:
        """The text the CLI prints (see :func:`pushsafe.learn.report.learn_table`)."""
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
        return write_learned(self, out, predictions, base=base, figure=figure)

    @classmethod
    def load(cls, folder: str | Path) -> LearnedVehicle:
        """Read a ``learn --out`` folder back (predictions then match the ones it wrote)."""
        return cls(**read_learned(folder))


def _truncnorm_of(name: str, v: np.ndarray, Distribution):
    mu, sd = float(np.mean(v)), float(np.std(v))
    lo, hi = (float(x) for x in np.quantile(v, (0.001, 0.999)))
    if sd <= 0 or hi <= lo:
        return Distribution(name, "fixed", (("value", mu),))
    return Distribution(name, "truncnorm", (("mean", mu), ("std", sd), ("low", lo), ("high", hi)))
