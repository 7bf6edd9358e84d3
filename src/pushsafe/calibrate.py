"""Calibration of uncertain quantities from recorded outcomes, by simulation.

Method (a likelihood on a grid, estimated from one run of episodes under the prior):

1. ``samples`` episodes of each flown case under the prior (the chosen
   backend, ``seed``), flown by the one estimator
   (:func:`pushsafe.sweep.estimate.estimate_failures`, so the episodes are the
   sweep's and the case's prior P(failure) is the one every command prints):
   each episode has its sampled values ``theta_i`` and a failure indicator ``y_i``.
2. For each case ``c`` and each point ``theta`` of a grid over the chosen
   quantities' prior support, ``p_c(theta) = P(failure | c, theta)`` is a
   Gaussian-kernel (Nadaraya-Watson) average of the case's ``y_i`` near
   ``theta``, shrunk towards the case's overall rate ``(k + 0.5) / (n + 1)``
   with the weight of one sample (so it is never 0 or 1, and it falls back to
   the overall rate where no sample is near): the other uncertain quantities
   are averaged over their prior.
3. The likelihood of the recorded flights is ``L(theta) = prod_j p_c(j)^y_j
   (1 - p_c(j))^(1 - y_j)`` over every recorded flight ``j`` (a case flown
   three times counts three times); the posterior on the grid is
   ``prior(theta) * L(theta)``, normalised. Each quantity's mean and 95 %
   credible interval come from its marginal.
4. Per case, ``P(failure)`` under the prior is the estimator's: the posterior
   mean ``(k + 0.5) / (n + 1)`` with the 95 % Jeffreys interval. Under the
   posterior it is ``sum post(theta) p_c(theta)``; its 95 % interval is that
   of the posterior *predictive*: the 2.5 and 97.5 % quantiles of the mixture
   over the grid (weights ``post(theta)``) of ``Beta(k_eff + 1/2, n_eff -
   k_eff + 1/2)``, where ``k_eff(theta)``, ``n_eff(theta)`` are the
   kernel-weighted failures and episodes near ``theta`` (widened, where
   needed, to hold the point estimate). So the interval
   carries the Monte-Carlo uncertainty of the per-case estimate as well as the
   posterior's spread: with few samples it is wide (0 failures in 10 episodes
   cannot give an upper bound below the Jeffreys bound of 0/10, about 0.22).
5. ``log_likelihood``: the log probability of the recorded flights under the
   prior's and the posterior's per-case P(failure) (the posterior one is
   in-sample; :attr:`Calibration.loo` is the leave-one-out check: each case's
   flights predicted from a posterior that did not see that case), beside a
   constant failure rate (fitted, and leave-one-out).

Recorded outcomes (:func:`read_trials`): each row of the CSV is one flight.
Rows of one case that differ in any column (the outcome, ``recorded_at``, a
flight number, a note) are repeated flights and count as repeated trials; a
row identical to an earlier one in every column is refused as a duplicate
(add a column that tells repeat flights apart). ``--params`` names each
quantity once.

The calibrated file keeps every prior distribution and replaces the chosen
ones by a ``truncnorm`` with the posterior's mean and standard deviation on
the prior's support (a moment match; the grid posterior itself is in the
report).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._util import atomic_write, json_ready, staged_dir
from .errors import InputFileError, PushsafeError
from .outcomes import Outcome
from .planning import Case
from .platform import Platform
from .sampling import QUANTITIES, Distribution, Uncertainty, to_toml
from .sweep.estimate import estimate_failures

__all__ = ["Calibration", "calibrate", "read_trials"]

#: Grid points per calibrated quantity (one or two quantities).
GRID_POINTS = {1: 161, 2: 41}
#: Kernel bandwidth as a share of the prior's support (at least).
BANDWIDTH_SHARE = 0.06
#: Jeffreys pseudo-counts of a case's overall failure rate.
PSEUDO = 0.5
#: Weight (in samples) of the case's overall rate in the kernel estimate at each grid point.
SHRINK = 1.0

#: One recorded flight: the case and how it ended.
Trial = tuple[Case, Outcome]


def read_trials(path: str | Path) -> list[Trial]:
    """Recorded flights from a CSV ``beta_deg,phi_deg,outcome`` (other columns kept apart).

    Every row is one flight. Rows of one case that differ in some column are
    repeated flights (each one a trial); a row equal to an earlier one in
    every column is refused as a duplicate.

    Raises
    ------
    InputFileError
        An unreadable file, a missing column, a bad angle or outcome, or a
        duplicate row: one line naming the file and the row.
    """
    path = Path(path)
    what = f"outcomes file {path}"
    try:
        text = path.read_text(encoding="utf-8-sig")  # a BOM from spreadsheets is fine
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{what}: cannot be read ({exc})", param="outcomes") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    try:
        reader = csv.reader(lines)
        head = [h.strip() for h in next(reader, [])]
        rows = list(reader)
    except csv.Error as exc:
        raise InputFileError(f"{what}: not a readable CSV ({exc})", param="outcomes") from None
    need = ("beta_deg", "phi_deg", "outcome")
    if not set(need) <= set(head):
        raise InputFileError(
            f"{what}: needs the columns {','.join(need)}; found {','.join(head) or 'none'}",
            param="outcomes",
        )
    col = {h: head.index(h) for h in need}
    seen: dict[tuple[str, ...], int] = {}
    trials: list[Trial] = []
    for n, raw in enumerate(rows, start=1):
        row = tuple(x.strip() for x in raw)
        if row in seen:
            raise InputFileError(
                f"{what}: row {n} repeats row {seen[row]} exactly; a repeat flight of a case "
                "must differ in some column (add recorded_at or a flight number)",
                param="outcomes",
            )
        seen[row] = n
        cell = dict(zip(head, row, strict=False))
        angles = []
        for key in ("beta_deg", "phi_deg"):
            try:
                v = float(cell.get(key, ""))
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise InputFileError(
                    f"{what}: row {n}: {key} = {cell.get(key)!r} is not a finite number (deg)",
                    param="outcomes",
                )
            angles.append(v)
        b, f = angles
        if f != 0 and (b < 0) != (f < 0):
            raise InputFileError(
                f"{what}: row {n}: beta = {b:g}, phi = {f:g} deg must have one sign",
                param="outcomes",
            )
        word = cell.get("outcome", "").lower()
        if word not in ("success", "failed"):
            raise InputFileError(
                f"{what}: row {n}: outcome = {row[col['outcome']]!r}; allowed: success, failed",
                param="outcomes",
            )
        trials.append((Case(abs(b), abs(f)), Outcome(word)))
    if not trials:
        raise InputFileError(f"{what}: has no data rows", param="outcomes")
    return trials


def _trials(outcomes: Mapping[Case, Outcome] | Sequence[Trial]) -> list[Trial]:
    """``{Case: Outcome}`` (one flight per case) or a list of flights, as flights."""
    if isinstance(outcomes, Mapping):
        return list(outcomes.items())
    return [(c, Outcome(o)) for c, o in outcomes]


def _beta_mixture_interval(w: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """2.5 and 97.5 % quantiles of ``sum_g w_g Beta(a_g, b_g)`` (``w`` sums to 1)."""
    from scipy.optimize import brentq
    from scipy.special import betainc

    keep = w > 1e-12 * w.max()
    w, a, b = w[keep] / w[keep].sum(), a[keep], b[keep]

    def cdf(x: float) -> float:
        return float(w @ betainc(a, b, x))

    return tuple(brentq(lambda x, q=q: cdf(x) - q, 0.0, 1.0, xtol=1e-9) for q in (0.025, 0.975))


@dataclass(frozen=True)
class Calibration:
    """The result of :func:`calibrate`: posterior, per-case probabilities, likelihoods.

    Attributes
    ----------
    params : dict
        ``{name: {"mean", "low", "high", "std", "prior_mean", "prior_low", "prior_high"}}``
        (95 % credible and prior intervals).
    log_likelihood : dict
        ``{"prior", "posterior", "constant_rate", "constant_rate_loo", "posterior_loo"}``.
    cases : list of dict
        Per flown case: its recorded flights, P(failure) under prior and posterior
        with intervals.
    grid : dict
        ``{name: values}``, and the marginal prior and posterior densities.
    model : str
        The episodes behind every number.
    calibrated : Uncertainty
        The calibrated uncertainty description.
    prior_source : str
        Where the prior came from.
    episodes : list of dict
        Every episode under the prior.
    """

    params: dict[str, dict[str, float]]
    log_likelihood: dict[str, float]
    cases: list[dict[str, Any]]
    grid: dict[str, Any]
    model: str
    calibrated: Uncertainty = field(repr=False)
    prior_source: str = ""
    episodes: list = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (``calibration.json``): the summary, then every detail."""
        return json_ready(
            {
                "params": {
                    k: {kk: v[kk] for kk in ("mean", "low", "high")} for k, v in self.params.items()
                },
                "log_likelihood": {
                    "prior": self.log_likelihood["prior"],
                    "posterior": self.log_likelihood["posterior"],
                },
                "cases": [
                    {
                        k: c[k]
                        for k in (
                            "beta_deg",
                            "phi_deg",
                            "outcome",
                            "p_failure_prior",
                            "p_failure_posterior",
                        )
                    }
                    for c in self.cases
                ],
                "details": {
                    "params": self.params,
                    "log_likelihood": self.log_likelihood,
                    "cases": self.cases,
                    "model": self.model,
                    "prior": self.prior_source,
                },
            }
        )

    def to_table(self) -> str:
        """The posterior, the per-case P(failure) and the likelihoods as text."""
        lines = [f"Calibration ({self.model})", ""]
        lines.append(f"{'quantity':<18} {'prior mean [95 %]':>26} {'posterior mean [95 % CI]':>28}")
        for k, v in self.params.items():
            pr = f"{v['prior_mean']:.3g} [{v['prior_low']:.3g}, {v['prior_high']:.3g}]"
            po = f"{v['mean']:.3g} [{v['low']:.3g}, {v['high']:.3g}]"
            lines.append(f"{k:<18} {pr:>26} {po:>28}")
        lines += [
            "",
            f"{'case':<10} {'real':<8} {'P(fail) prior [95 %]':>24} "
            f"{'posterior [95 %]':>22} {'LOO':>6}",
        ]
        for c in self.cases:
            pr = f"{c['p_failure_prior']:.2f} [{c['prior_low']:.2f}, {c['prior_high']:.2f}]"
            po = (
                f"{c['p_failure_posterior']:.2f} "
                f"[{c['posterior_low']:.2f}, {c['posterior_high']:.2f}]"
            )
            lab = f"({c['beta_deg']:g},{c['phi_deg']:g})"
            lines.append(
                f"{lab:<10} {c['outcome']:<8} {pr:>24} {po:>22} {c['p_failure_loo']:>6.2f}"
            )
        ll = self.log_likelihood
        lines += [
            "",
            "P(fail) prior: the posterior mean (k + 1/2)/(n + 1) of the case's episodes, 95 % "
            "Jeffreys; posterior: with the episodes' Monte-Carlo uncertainty",
            "log P(recorded outcomes):",
            f"  prior {ll['prior']:.2f}, posterior {ll['posterior']:.2f} (in-sample), "
            f"posterior leave-one-out {ll['posterior_loo']:.2f}",
            f"  constant failure rate (fitted) {ll['constant_rate']:.2f}, "
            f"leave-one-out {ll['constant_rate_loo']:.2f}",
        ]
        return "\n".join(lines)

    def write(self, out: str | Path) -> dict[str, Path]:
        """Write ``calibrated.toml``, ``calibration.json``, ``report.md``, ``calibration.png``.

        Also ``prior-episodes.csv``: every episode under the prior. All or
        nothing (:func:`pushsafe._util.staged_dir`): a full disk leaves ``out``
        as it was and raises one :class:`~pushsafe.errors.OutputError`.
        """
        from .viz.calibration import calibration_figure

        out = Path(out)
        notes = {
            k: (
                f"calibrated from recorded outcomes: posterior mean {v['mean']:.4g}, "
                f"95 % [{v['low']:.4g}, {v['high']:.4g}] ({self.model})"
            )
            for k, v in self.params.items()
        }
        header = (
            "Calibrated by `pushsafe calibrate` from the prior " + self.prior_source + ".\n"
            "Quantities without a calibration note keep their prior distribution."
        )
        names = {"calibrated": "calibrated.toml", "json": "calibration.json"}
        if self.episodes:
            names["episodes"] = "prior-episodes.csv"
        names |= {"figure": "calibration.png", "report": "report.md"}
        with staged_dir(out) as tmp:
            atomic_write(tmp / names["calibrated"], to_toml(self.calibrated, notes, header))
            atomic_write(tmp / names["json"], json.dumps(self.to_dict(), indent=2, allow_nan=False))
            if self.episodes:
                buf = io.StringIO()
                w = csv.DictWriter(buf, fieldnames=list(self.episodes[0]))
                w.writeheader()
                w.writerows(self.episodes)
                atomic_write(tmp / names["episodes"], buf.getvalue())
            calibration_figure(self, tmp / names["figure"])
            atomic_write(
                tmp / names["report"],
                "```\n" + self.to_table() + "\n```\n\n![](calibration.png)\n",
            )
        return {k: out / v for k, v in names.items()}


def _prior_pdf(dist, x: np.ndarray) -> np.ndarray:
    if dist.dist == "uniform":
        return np.where((x >= dist.p("low")) & (x <= dist.p("high")), 1.0, 0.0)
    if dist.dist == "truncnorm":
        z = (x - dist.p("mean")) / dist.p("std")
        return np.where((x >= dist.p("low")) & (x <= dist.p("high")), np.exp(-0.5 * z * z), 0.0)
    raise PushsafeError(
        f"params = {dist.name}: its prior is {dist.dist!r}; calibration needs a uniform "
        "or truncnorm prior",
        param="params",
    )


def _support(dist) -> tuple[float, float]:
    return dist.p("low"), dist.p("high")


def _quantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    c = np.cumsum(w)
    c = c / c[-1]
    return float(np.interp(q, c, x))


def calibrate(
    platform: Platform,
    outcomes: Mapping[Case, Outcome] | Sequence[Trial],
    prior: Uncertainty,
    params: Sequence[str],
    *,
    samples: int = 100,
    seed: int = 0,
    backend: str = "sim",
    scheduler: str = "local",
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Calibration:
    """Update ``params`` of ``prior`` from recorded flights (method in the module docstring).

    Parameters
    ----------
    outcomes
        The recorded flights: ``{Case: Outcome}`` (one per case) or a list of
        ``(Case, Outcome)`` (:func:`read_trials`; a case flown twice is two trials).
    prior
        The prior :class:`~pushsafe.sampling.Uncertainty`; each calibrated
        quantity must be uniform or truncnorm there.
    params
        One or two quantity names, each once.
    samples, seed, backend, scheduler, workers, progress
        The episodes under the prior
        (:func:`~pushsafe.sweep.estimate.estimate_failures`).

    Raises
    ------
    PushsafeError
        A bad quantity list, prior, sample count or seed (before any episode).
    SweepInterrupted
        Ctrl-C while the episodes run: the workers are stopped at once.
    """
    if not params:
        raise PushsafeError("params: name at least one quantity", param="params")
    twice = sorted({p for p in params if list(params).count(p) > 1})
    if twice:
        raise PushsafeError(
            f"params = {','.join(params)}: {twice[0]} is named twice; name each quantity once",
            param="params",
        )
    if len(params) > 2:
        raise PushsafeError(
            f"params = {','.join(params)}: at most two quantities at once (a grid)",
            param="params",
        )
    dists = []
    for name in params:
        if name not in QUANTITIES:
            raise PushsafeError(
                f"params = {name}: unknown quantity; allowed: {', '.join(sorted(QUANTITIES))}",
                param="params",
            )
        d = prior.get(name)
        if d is None or d.dist == "fixed":
            raise PushsafeError(
                f"params = {name}: not uncertain in the prior {prior.source}; give it a "
                "uniform or truncnorm distribution there",
                param="params",
            )
        _prior_pdf(d, np.zeros(1))
        dists.append(d)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise PushsafeError(f"samples = {samples!r}: must be an integer >= 2", param="samples")
    trials = _trials(outcomes)
    if not trials:
        raise PushsafeError("outcomes: no flown case recorded", param="outcomes")
    cases: list[tuple[float, float]] = []
    for c, _ in trials:
        key = (float(c.beta_deg), float(c.phi_deg))
        if key not in cases:
            cases.append(key)
    case_of = np.array([cases.index((float(c.beta_deg), float(c.phi_deg))) for c, _ in trials])
    y = np.array([1.0 if o is Outcome.FAILED else 0.0 for _, o in trials])
    est = estimate_failures(
        platform, cases, prior, backend=backend, samples=samples, seed=seed,
        scheduler=scheduler, workers=workers, progress=progress,
    )  # fmt: skip

    # the grid and the prior on it
    npts = GRID_POINTS[len(params)]
    axes = [np.linspace(*_support(d), npts) for d in dists]
    mesh = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([m.ravel() for m in mesh], axis=1)  # (G, P)
    prior_w = np.ones(len(pts))
    for j, d in enumerate(dists):
        prior_w *= _prior_pdf(d, pts[:, j])
    prior_w /= prior_w.sum()

    # p_c(theta): kernel estimate per case, with its effective counts
    spans = np.array([hi - lo for lo, hi in map(_support, dists)])
    pc = np.empty((len(cases), len(pts)))
    k_eff = np.empty_like(pc)
    n_eff = np.empty_like(pc)
    for i, e in enumerate(est):
        rs = e.episodes
        th = np.array([[r[n] for n in params] for r in rs])
        fail = np.array([r["outcome"] != "success" for r in rs], float)
        sd = np.maximum(th.std(axis=0) * 1.06 * len(rs) ** -0.2, BANDWIDTH_SHARE * spans)
        z = (pts[:, None, :] - th[None, :, :]) / sd
        k = np.exp(-0.5 * (z * z).sum(axis=2))  # (G, n)
        # shrunk towards the case's overall rate where few samples are near theta
        p0 = (fail.sum() + PSEUDO) / (len(rs) + 2 * PSEUDO)
        k_eff[i], n_eff[i] = k @ fail, k.sum(axis=1)
        pc[i] = (k_eff[i] + SHRINK * p0) / (n_eff[i] + SHRINK)

    def posterior(mask):  # mask over cases: the flights of the cases kept
        m = mask[case_of]
        p = pc[case_of[m]]
        ll = (y[m, None] * np.log(p) + (1 - y[m, None]) * np.log1p(-p)).sum(0)
        w = prior_w * np.exp(ll - ll.max())
        return w / w.sum()

    allc = np.ones(len(cases), bool)
    post = posterior(allc)

    # per-case numbers
    out_cases = []
    p_prior, p_post, p_loo = np.empty(len(cases)), np.empty(len(cases)), np.empty(len(cases))
    for i, (c, e) in enumerate(zip(cases, est, strict=True)):
        q = float(post @ pc[i])
        mask = allc.copy()
        mask[i] = False
        loo = float(posterior(mask) @ pc[i]) if mask.any() else e.mean
        lo, hi = _beta_mixture_interval(post, k_eff[i] + PSEUDO, n_eff[i] - k_eff[i] + PSEUDO)
        flown = y[case_of == i]
        word = ("failed" if flown[0] else "success") if flown.size == 1 else (
            f"{int(flown.sum())}/{flown.size} failed"
        )  # fmt: skip
        out_cases.append(
            {
                "beta_deg": c[0],
                "phi_deg": c[1],
                "outcome": word,
                "flights": int(flown.size),
                "flights_failed": int(flown.sum()),
                "p_failure_prior": e.mean,
                "prior_low": e.low,
                "prior_high": e.high,
                "p_failure_posterior": q,
                "posterior_low": min(lo, q),
                "posterior_high": max(hi, q),
                "p_failure_loo": loo,
                "failures_prior": e.failures,
                "episodes_prior": e.samples,
            }
        )
        p_prior[i], p_post[i], p_loo[i] = e.mean, q, loo

    def logp(p):  # per case -> per flight
        p = np.asarray(p)[case_of]
        return float(np.sum(y * np.log(p) + (1 - y) * np.log1p(-p)))

    n, kf = len(y), int(y.sum())
    const = min(max(kf / n, 1e-12), 1 - 1e-12)  # the fitted constant rate (its MLE)
    # leave-one-out: the rate fitted to the other cases' flights (Jeffreys, so never 0 or 1)
    const_loo = np.empty(len(cases))
    for i in range(len(cases)):
        rest = y[case_of != i]
        const_loo[i] = (rest.sum() + PSEUDO) / (rest.size + 2 * PSEUDO)
    log_likelihood = {
        "prior": logp(p_prior),
        "posterior": logp(p_post),
        "posterior_loo": logp(p_loo),
        "constant_rate": logp(np.full(len(cases), const)),
        "constant_rate_loo": logp(const_loo),
        "constant_rate_value": const,
    }

    # marginals, summaries, calibrated file
    shape = tuple(len(a) for a in axes)
    post_g, prior_g = post.reshape(shape), prior_w.reshape(shape)
    summary, grid = {}, {}
    new = {d.name: d for d in prior.distributions}
    for j, (name, d, ax) in enumerate(zip(params, dists, axes, strict=True)):
        other = tuple(a for a in range(len(params)) if a != j)
        mp = post_g.sum(axis=other) if other else post_g
        m0 = prior_g.sum(axis=other) if other else prior_g
        mean = float(ax @ mp)
        std = float(math.sqrt(max(((ax - mean) ** 2) @ mp, 0.0)))
        pm = float(ax @ m0)
        summary[name] = {
            "mean": mean,
            "low": _quantile(ax, mp, 0.025),
            "high": _quantile(ax, mp, 0.975),
            "std": std,
            "prior_mean": pm,
            "prior_low": _quantile(ax, m0, 0.025),
            "prior_high": _quantile(ax, m0, 0.975),
        }
        grid[name] = {"x": ax, "prior": m0, "posterior": mp}
        lo, hi = _support(d)
        new[name] = Distribution(
            name,
            "truncnorm",
            (("mean", mean), ("std", max(std, 1e-6 * (hi - lo))), ("low", lo), ("high", hi)),
        )
    calibrated = Uncertainty(
        tuple(new[d.name] for d in prior.distributions),
        f"calibrated from {prior.source}",
    )
    return Calibration(
        params=summary,
        log_likelihood=log_likelihood,
        cases=out_cases,
        grid=grid,
        model=est[0].model_text(),
        calibrated=calibrated,
        prior_source=str(prior.source),
        episodes=[r for e in est for r in e.episodes],
    )
