"""Calibration of uncertain quantities from recorded outcomes, by simulation.

Method (a likelihood on a grid, estimated from one sweep under the prior):

1. One sweep of the flown cases under the prior (``samples`` episodes per
   case, the chosen backend, ``seed``): each episode has its sampled values
   ``theta_i`` and a failure indicator ``y_i``.
2. For each case ``c`` and each point ``theta`` of a grid over the chosen
   quantities' prior support, ``p_c(theta) = P(failure | c, theta)`` is a
   Gaussian-kernel (Nadaraya-Watson) average of the case's ``y_i`` near
   ``theta``, shrunk towards the case's overall rate ``(k + 0.5) / (n + 1)``
   with the weight of one sample (so it is never 0 or 1, and it falls back to
   the overall rate where no sample is near): the other uncertain quantities
   are averaged over their prior.
3. The likelihood of the recorded outcomes is ``L(theta) = prod_c p_c^y_c
   (1 - p_c)^(1 - y_c)``; the posterior on the grid is ``prior(theta) *
   L(theta)``, normalised. Each quantity's mean and 95 % credible interval
   come from its marginal.
4. Per case, ``P(failure)`` under the prior is the sweep's share ``(k + 0.5)
   / (n + 1)`` with a Jeffreys interval; under the posterior it is ``sum
   post(theta) p_c(theta)``, with the posterior's 2.5-97.5 % quantiles of
   ``p_c(theta)`` as interval.
5. ``log_likelihood``: the log probability of the recorded outcomes under
   the prior's and the posterior's per-case P(failure) (the posterior one is
   in-sample; :attr:`Calibration.loo` is the leave-one-out check: each case
   predicted from a posterior that did not see it), beside a constant
   failure rate (fitted, and leave-one-out).

The calibrated file keeps every prior distribution and replaces the chosen
ones by a ``truncnorm`` with the posterior's mean and standard deviation on
the prior's support (a moment match; the grid posterior itself is in the
report).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._util import atomic_write, json_ready
from .errors import PushsafeError
from .outcomes import Outcome
from .platform import Platform

__all__ = [
    "Calibration",
    "CaseProbability",
    "calibrate",
    "case_failure_probabilities",
    "jeffreys",
    "model_text",
    "plan_failure_probabilities",
    "plan_probabilities",
    "probability_table",
]

#: Grid points per calibrated quantity (one or two quantities).
GRID_POINTS = {1: 161, 2: 41}
#: Kernel bandwidth as a share of the prior's support (at least).
BANDWIDTH_SHARE = 0.06
#: Jeffreys pseudo-counts of a case's overall failure rate.
PSEUDO = 0.5
#: Weight (in samples) of the case's overall rate in the kernel estimate at each grid point.
SHRINK = 1.0
Z95 = 1.959963984540054


@dataclass(frozen=True)
class CaseProbability:
    """One case's simulated P(failure) and its 95 % interval, with the model behind it."""

    beta_deg: float
    phi_deg: float
    p_failure: float
    low: float
    high: float
    failures: int
    episodes: int
    model: str

    def to_dict(self) -> dict[str, Any]:
        return json_ready(self.__dict__.copy())


def jeffreys(k: int, n: int) -> tuple[float, float, float]:
    """Point estimate ``(k + 0.5) / (n + 1)`` and the 95 % Jeffreys interval of ``k / n``."""
    from scipy.stats import beta as beta_dist

    lo = 0.0 if k == 0 else float(beta_dist.ppf(0.025, k + 0.5, n - k + 0.5))
    hi = 1.0 if k == n else float(beta_dist.ppf(0.975, k + 0.5, n - k + 0.5))
    return (k + 0.5) / (n + 1), lo, hi


def _run_chunk(backend, platform, uncertainty, tasks, seed):
    from .sweep.backends import make_backend

    return make_backend(backend).run(platform, uncertainty, tasks, seed)


def _sweep_rows(platform, cases, uncertainty, *, samples, seed, backend, workers):
    """Rows of ``samples`` episodes per case (magnitudes) under ``uncertainty``.

    The episodes are the sweep's (:func:`pushsafe.sweep.core.episode_rng`): a
    ``pushsafe sweep`` at the same seed gives the same rows for these cases.
    ``workers`` processes (default all cores; 0: in this process).
    """
    import os
    from concurrent.futures import ProcessPoolExecutor

    from .sweep.backends import make_backend
    from .sweep.core import Task

    be = make_backend(backend)
    tasks = [Task(float(b), float(f), s) for b, f in cases for s in range(samples)]
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n <= 1:
        return be.run(platform, uncertainty, tasks, seed)
    size = max(1, min(be.default_chunk, -(-len(tasks) // (2 * n))))
    chunks = [tasks[i : i + size] for i in range(0, len(tasks), size)]
    with ProcessPoolExecutor(max_workers=n) as pool:
        futs = [pool.submit(_run_chunk, backend, platform, uncertainty, c, seed) for c in chunks]
        return [r for f in futs for r in f.result()]


def _by_case(rows, cases):
    out = {}
    for b, f in cases:
        rs = sorted(
            (r for r in rows if r["beta_deg"] == b and r["phi_deg"] == f), key=lambda r: r["sample"]
        )
        out[(b, f)] = rs
    return out


def model_text(uncertainty, samples: int, seed: int, backend: str) -> str:
    """The model behind a simulated P(failure), in words."""
    return (
        f"{backend} backend, uncertainty {uncertainty.source}, "
        f"{samples} samples per case, seed {seed}"
    )


def case_failure_probabilities(
    platform: Platform,
    cases,
    uncertainty,
    *,
    samples: int = 100,
    seed: int = 0,
    backend: str = "sim",
    workers: int | None = None,
) -> list[CaseProbability]:
    """Per case, the simulated P(failure) under ``uncertainty`` with a 95 % Jeffreys interval.

    Parameters
    ----------
    cases
        ``(beta_deg, phi_deg)`` pairs (magnitudes).
    uncertainty
        A prior or a calibrated file (:func:`~pushsafe.sweep.uncertainty.load_uncertainty`).
    samples, seed, backend, workers
        The sweep behind it (``workers=0``: in this process).
    """
    cases = [(float(abs(b)), float(abs(f))) for b, f in cases]
    rows = _sweep_rows(
        platform,
        cases,
        uncertainty,
        samples=samples,
        seed=seed,
        backend=backend,
        workers=workers,
    )
    model = model_text(uncertainty, samples, seed, backend)
    out = []
    for (b, f), rs in _by_case(rows, cases).items():
        k = sum(r["outcome"] != "success" for r in rs)
        p, lo, hi = jeffreys(k, len(rs))
        out.append(CaseProbability(b, f, p, lo, hi, k, len(rs), model))
    return out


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
        Per flown case: outcome, P(failure) under prior and posterior with intervals.
    grid : dict
        ``{name: values}``, and the marginal prior and posterior densities.
    model : str
        The sweep behind every number.
    calibrated : object
        The calibrated :class:`~pushsafe.sweep.uncertainty.Uncertainty`.
    """

    params: dict[str, dict[str, float]]
    log_likelihood: dict[str, float]
    cases: list[dict[str, Any]]
    grid: dict[str, Any]
    model: str
    calibrated: Any = field(repr=False)
    prior_source: str = ""
    episodes: list = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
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
            "log P(recorded outcomes):",
            f"  prior {ll['prior']:.2f}, posterior {ll['posterior']:.2f} (in-sample), "
            f"posterior leave-one-out {ll['posterior_loo']:.2f}",
            f"  constant failure rate (fitted) {ll['constant_rate']:.2f}, "
            f"leave-one-out {ll['constant_rate_loo']:.2f}",
        ]
        return "\n".join(lines)

    def write(self, out: str | Path) -> dict[str, Path]:
        """Write ``calibrated.toml``, ``calibration.json``, ``report.md``, ``calibration.png``.

        Also ``prior-episodes.csv``: every episode of the sweep under the prior.
        """
        from .sweep.uncertainty import to_toml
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
        files = {"calibrated": out / "calibrated.toml", "json": out / "calibration.json"}
        atomic_write(files["calibrated"], to_toml(self.calibrated, notes, header))
        atomic_write(files["json"], json.dumps(self.to_dict(), indent=2, allow_nan=False))
        if self.episodes:
            import csv
            import io

            buf = io.StringIO()
            w = csv.DictWriter(buf, fieldnames=list(self.episodes[0]))
            w.writeheader()
            w.writerows(self.episodes)
            files["episodes"] = out / "prior-episodes.csv"
            atomic_write(files["episodes"], buf.getvalue())
        figs = calibration_figure(self, out / "calibration.png")
        files["figure"] = figs[0]
        atomic_write(
            out / "report.md", "```\n" + self.to_table() + "\n```\n\n![](calibration.png)\n"
        )
        files["report"] = out / "report.md"
        return files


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
    outcomes: dict,
    prior,
    params: list[str],
    *,
    samples: int = 100,
    seed: int = 0,
    backend: str = "sim",
    workers: int | None = None,
) -> Calibration:
    """Update ``params`` of ``prior`` from recorded ``outcomes`` (method in the module docstring).

    Parameters
    ----------
    outcomes
        ``{Case: Outcome}`` (:func:`pushsafe.planning.read_outcomes`).
    prior
        The prior :class:`~pushsafe.sweep.uncertainty.Uncertainty`; each
        calibrated quantity must be uniform or truncnorm there.
    params
        One or two quantity names.
    samples, seed, backend, workers
        The sweep under the prior (``workers=0``: in this process).
    """
    from .sweep.uncertainty import QUANTITIES, Distribution, Uncertainty

    if not params:
        raise PushsafeError("params: name at least one quantity", param="params")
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
    if samples < 2:
        raise PushsafeError(f"samples = {samples}: must be >= 2", param="samples")
    cases = [(float(c.beta_deg), float(c.phi_deg)) for c in outcomes]
    if not cases:
        raise PushsafeError("outcomes: no flown case recorded", param="outcomes")
    y = np.array([1.0 if outcomes[c] is Outcome.FAILED else 0.0 for c in outcomes])
    rows = _sweep_rows(
        platform,
        cases,
        prior,
        samples=samples,
        seed=seed,
        backend=backend,
        workers=workers,
    )
    by = _by_case(rows, cases)

    # the grid and the prior on it
    npts = GRID_POINTS[len(params)]
    axes = [np.linspace(*_support(d), npts) for d in dists]
    mesh = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([m.ravel() for m in mesh], axis=1)  # (G, P)
    prior_w = np.ones(len(pts))
    for j, d in enumerate(dists):
        prior_w *= _prior_pdf(d, pts[:, j])
    prior_w /= prior_w.sum()

    # p_c(theta): kernel estimate per case
    spans = np.array([hi - lo for lo, hi in map(_support, dists)])
    pc = np.empty((len(cases), len(pts)))
    for i, c in enumerate(cases):
        rs = by[c]
        th = np.array([[r[n] for n in params] for r in rs])
        fail = np.array([r["outcome"] != "success" for r in rs], float)
        sd = np.maximum(th.std(axis=0) * 1.06 * len(rs) ** -0.2, BANDWIDTH_SHARE * spans)
        z = (pts[:, None, :] - th[None, :, :]) / sd
        k = np.exp(-0.5 * (z * z).sum(axis=2))  # (G, n)
        # shrunk towards the case's overall rate where few samples are near theta
        p0 = (fail.sum() + PSEUDO) / (len(rs) + 2 * PSEUDO)
        pc[i] = (k @ fail + SHRINK * p0) / (k.sum(axis=1) + SHRINK)

    def posterior(mask):
        ll = (y[mask, None] * np.log(pc[mask]) + (1 - y[mask, None]) * np.log1p(-pc[mask])).sum(0)
        w = prior_w * np.exp(ll - ll.max())
        return w / w.sum()

    allc = np.ones(len(cases), bool)
    post = posterior(allc)

    # per-case numbers
    out_cases = []
    p_prior, p_post, p_loo = [], [], []
    for i, c in enumerate(cases):
        rs = by[c]
        k = sum(r["outcome"] != "success" for r in rs)
        pp, lo, hi = jeffreys(k, len(rs))
        q = float(post @ pc[i])
        mask = allc.copy()
        mask[i] = False
        loo = float(posterior(mask) @ pc[i]) if mask.any() else pp
        order = np.argsort(pc[i])
        out_cases.append(
            {
                "beta_deg": c[0],
                "phi_deg": c[1],
                "outcome": "failed" if y[i] else "success",
                "p_failure_prior": pp,
                "prior_low": lo,
                "prior_high": hi,
                "p_failure_posterior": q,
                "posterior_low": _quantile(pc[i][order], post[order], 0.025),
                "posterior_high": _quantile(pc[i][order], post[order], 0.975),
                "p_failure_loo": loo,
                "failures_prior": k,
                "episodes_prior": len(rs),
            }
        )
        p_prior.append(pp)
        p_post.append(q)
        p_loo.append(loo)

    def logp(p):
        p = np.asarray(p)
        return float(np.sum(y * np.log(p) + (1 - y) * np.log1p(-p)))

    n, kf = len(y), int(y.sum())
    const = min(max(kf / n, 1e-12), 1 - 1e-12)  # the fitted constant rate (its MLE)
    # leave-one-out: the rate fitted to the other cases (Jeffreys, so never 0 or 1)
    const_loo = [(kf - y[i] + PSEUDO) / (n - 1 + 2 * PSEUDO) for i in range(n)]
    log_likelihood = {
        "prior": logp(p_prior),
        "posterior": logp(p_post),
        "posterior_loo": logp(p_loo),
        "constant_rate": logp([const] * n),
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
        model=model_text(prior, samples, seed, backend),
        calibrated=calibrated,
        prior_source=str(prior.source),
        episodes=rows,
    )


def plan_failure_probabilities(
    platform: Platform,
    plan,
    uncertainty,
    *,
    samples: int = 50,
    seed: int = 0,
    backend: str = "sim",
) -> list[dict[str, Any]] | None:
    """Each planned case's simulated P(failure) beside lambda (``None`` without ``uncertainty``).

    ``uncertainty`` is a file or preset name (a prior or a calibrated file) or an
    :class:`~pushsafe.sweep.uncertainty.Uncertainty`; cases outside the model's
    domain are not simulated. See :func:`case_failure_probabilities`.
    """
    if uncertainty is None:
        return None
    from .statics import domain
    from .sweep.uncertainty import Uncertainty, load_uncertainty

    unc = uncertainty if isinstance(uncertainty, Uncertainty) else load_uncertainty(uncertainty)
    if samples < 1:
        raise PushsafeError(f"samples = {samples}: must be >= 1", param="samples")
    cases = [
        (pc.case.beta_deg, pc.case.phi_deg)
        for pc in plan.cases
        if bool(domain(np.radians(pc.case.beta_deg), np.radians(pc.case.phi_deg))[3])
    ]
    probs = case_failure_probabilities(
        platform, cases, unc, samples=samples, seed=seed, backend=backend
    )
    return plan_probabilities(plan, probs)


def plan_probabilities(plan, probs: list[CaseProbability]) -> list[dict[str, Any]]:
    """Each planned case with its lambda (risk) and simulated P(failure) [95 %] side by side."""
    by = {(p.beta_deg, p.phi_deg): p for p in probs}
    rows = []
    for pc in plan.cases:
        p = by.get((float(pc.case.beta_deg), float(pc.case.phi_deg)))
        rows.append(
            {
                "beta_deg": pc.case.beta_deg,
                "phi_deg": pc.case.phi_deg,
                "zone": str(getattr(pc.zone, "value", pc.zone)),
                "lambda": pc.risk,
                "p_failure": None if p is None else p.p_failure,
                "p_failure_low": None if p is None else p.low,
                "p_failure_high": None if p is None else p.high,
                "model": None if p is None else p.model,
            }
        )
    return rows


def probability_table(rows: list[dict[str, Any]]) -> str:
    """:func:`plan_probabilities` as text, with the model behind the numbers."""
    lines = [f"{'case':<10} {'zone':<13} {'lambda':>7}  {'P(failure) [95 %]'}"]
    for r in rows:
        lam = "-" if r["lambda"] is None else f"{r['lambda']:.3f}"
        pf = (
            "not simulated"
            if r["p_failure"] is None
            else f"{r['p_failure']:.2f} [{r['p_failure_low']:.2f}, {r['p_failure_high']:.2f}]"
        )
        lab = f"({r['beta_deg']:g},{r['phi_deg']:g})"
        lines.append(f"{lab:<10} {r['zone']:<13} {lam:>7}  {pf}")
    models = sorted({r["model"] for r in rows if r["model"]})
    if models:
        lines.append(f"P(failure): simulated, {models[0]}; Jeffreys 95 % interval")
    return "\n".join(lines)
