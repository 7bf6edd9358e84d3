"""What a sweep measured: P(failure) per grid point, against the zones and the risk.

* ``P(failure)`` per grid point with a 95 % Wilson score interval;
* the pooled ``P(failure)`` inside the safe zone, and along ``lambda`` in the
  critical zone (binned, and a logistic fit ``P = 1 / (1 + exp(-(a + b lambda)))``);
  grid points at ``phi0 = 0`` ask for ``f_e = 0``, no push at all: they are
  reported on their own and left out of the pooled numbers and the eta scan;
* the largest ``eta`` whose safe zone keeps the pooled ``P(failure)`` at or
  under a target (default 1 %);
* the ``lambda`` at which the fitted ``P(failure)`` crosses 5 % and 50 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..platform import Platform
from ..zones import Zone, zone_intervals

Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion ``k / n``."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return (lo, hi)


@dataclass(frozen=True)
class GridPoint:
    """Episodes at one ``(beta0, phi0)``."""

    beta_deg: float
    phi_deg: float
    n: int
    failures: int
    zone: Zone
    risk: float | None

    @property
    def p_failure(self) -> float:
        return self.failures / self.n if self.n else math.nan

    def to_dict(self) -> dict[str, Any]:
        lo, hi = wilson(self.failures, self.n)
        return {
            "beta_deg": self.beta_deg,
            "phi_deg": self.phi_deg,
            "episodes": self.n,
            "failures": self.failures,
            "p_failure": self.p_failure,
            "ci95": [lo, hi],
            "zone": self.zone.value,
            "risk": self.risk,
        }


@dataclass(frozen=True)
class SweepAnalysis:
    """The numbers a sweep measured (see module docstring)."""

    points: tuple[GridPoint, ...]
    eta: float
    target: float
    safe_pooled: tuple[int, int]
    critical_pooled: tuple[int, int]
    no_push_pooled: tuple[int, int]
    eta_max: float | None
    eta_max_confident: float | None
    eta_scan: tuple[tuple[float, int, int], ...]
    logistic: tuple[float, float] | None
    lambda_5: float | None
    lambda_50: float | None
    outcomes: tuple[tuple[str, str, int], ...] = ()
    notes: tuple[str, ...] = field(default=())

    def plot(self, platform, out, *, model: str = "consistent", criterion: str = "all") -> list:
        """Draw ``pfailure_map.png`` and ``pfailure_lambda.png`` into the folder ``out``."""
        from ..viz.sweep import lambda_figure, pfail_map_figure

        out = Path(out)
        figs = pfail_map_figure(self, platform, out / "pfailure_map.png", model, criterion)
        return figs + lambda_figure(self, out / "pfailure_lambda.png")

    def to_dict(self) -> dict[str, Any]:
        def pooled(kn):
            k, n = kn
            return {
                "failures": k,
                "episodes": n,
                "p_failure": k / n if n else None,
                "ci95": list(wilson(k, n)),
            }

        return {
            "eta": self.eta,
            "target": self.target,
            "safe_zone": pooled(self.safe_pooled),
            "critical_zone": pooled(self.critical_pooled),
            "phi0_zero_no_push": pooled(self.no_push_pooled),
            "eta_max_for_target": self.eta_max,
            "eta_max_for_target_95": self.eta_max_confident,
            "eta_scan": [{"eta": e, "failures": k, "episodes": n} for e, k, n in self.eta_scan],
            "logistic_a_b": None if self.logistic is None else list(self.logistic),
            "lambda_at_p5": self.lambda_5,
            "lambda_at_p50": self.lambda_50,
            "outcomes_by_zone": [
                {"zone": z, "outcome": o, "episodes": n} for z, o, n in self.outcomes
            ],
            "notes": list(self.notes),
            "points": [p.to_dict() for p in self.points],
        }


def _fit_logistic(x: np.ndarray, y: np.ndarray) -> tuple[float, float] | None:
    """Maximum-likelihood ``(a, b)`` with a tiny ridge (keeps separable data finite)."""
    from scipy.optimize import minimize

    if x.size < 5 or y.min() == y.max():
        return None

    def nll(theta):
        a, b = theta
        z = a + b * x
        return float(np.sum(np.logaddexp(0.0, z) - y * z) + 1e-4 * (a * a + b * b))

    res = minimize(nll, x0=np.array([-3.0, 3.0]), method="BFGS")
    return (float(res.x[0]), float(res.x[1])) if res.success or res.fun < np.inf else None


def analyse(
    table,
    platform: Platform,
    eta: float = 0.7,
    target: float = 0.01,
    model: str = "consistent",
    criterion: str = "all",
) -> SweepAnalysis:
    """Analyse the episodes of a sweep (a ``pyarrow.Table`` from ``read_episodes``)."""
    cols = table.select(["beta_deg", "phi_deg", "outcome"]).to_pydict()
    b = np.asarray(cols["beta_deg"], float)
    f = np.asarray(cols["phi_deg"], float)
    fail = np.asarray([o != "success" for o in cols["outcome"]], bool)
    keys = sorted(set(zip(b.tolist(), f.tolist(), strict=True)))
    betas = sorted({k[0] for k in keys})
    zis = {
        bb: zi
        for bb, zi in zip(
            betas, zone_intervals(platform, np.radians(betas), eta, model, criterion), strict=True
        )
    }
    points = []
    for bb, ff in keys:
        m = (b == bb) & (f == ff)
        zi = zis[bb]
        z = zi.zone_of(math.radians(ff))
        points.append(
            GridPoint(bb, ff, int(m.sum()), int(fail[m].sum()), z, zi.risk(math.radians(ff)))
        )

    zone_of_key = {(p.beta_deg, p.phi_deg): p.zone.value for p in points}
    counts: dict[tuple[str, str], int] = {}
    for bb, ff, o in zip(b.tolist(), f.tolist(), cols["outcome"], strict=True):
        k = (zone_of_key[(bb, ff)], o)
        counts[k] = counts.get(k, 0) + 1
    outcomes = tuple((z, o, n) for (z, o), n in sorted(counts.items()))

    def pooled(zone):
        sel = [p for p in points if p.zone is zone and p.phi_deg > 0]
        return (sum(p.failures for p in sel), sum(p.n for p in sel))

    zero = [p for p in points if p.phi_deg == 0]
    no_push = (sum(p.failures for p in zero), sum(p.n for p in zero))

    notes = []
    # eta scan: the safe zone grows with eta. eta_max is the largest eta such that
    # the pooled safe-zone P(failure) stays <= target at that eta and every smaller
    # one (pooling alone could let a larger safe set hide a failing boundary); an
    # eta whose safe zone holds no episode says nothing and does not break the run.
    scan = []
    eta_max = eta_conf = None
    ok_pt = ok_conf = True
    for e in np.round(np.arange(0.30, 0.9 + 1e-9, 0.01), 2):
        zs = zone_intervals(platform, np.radians(betas), float(e), model, criterion)
        zmap = dict(zip(betas, zs, strict=True))
        sel = [
            p
            for p in points
            if p.phi_deg > 0 and zmap[p.beta_deg].zone_of(math.radians(p.phi_deg)) is Zone.SAFE
        ]
        k, n = sum(p.failures for p in sel), sum(p.n for p in sel)
        scan.append((float(e), k, n))
        if not n:
            continue
        ok_pt = ok_pt and k / n <= target
        ok_conf = ok_conf and wilson(k, n)[1] <= target
        if ok_pt:
            eta_max = float(e)
        if ok_conf:
            eta_conf = float(e)
    if eta_max is None:
        notes.append(f"no eta in [0.30, 0.90] keeps the safe zone's P(failure) <= {target:g}")
    elif eta_max >= 0.9:
        notes.append("eta_max is the end of the scan (0.90): the safe zone may hold beyond it")

    crit = [p for p in points if p.zone is Zone.CRITICAL and p.risk is not None]
    lam5 = lam50 = None
    fit = None
    if crit:
        x = np.concatenate([np.full(p.n, p.risk) for p in crit])
        y = np.concatenate([np.r_[np.ones(p.failures), np.zeros(p.n - p.failures)] for p in crit])
        fit = _fit_logistic(x, y)
        if fit is None:
            notes.append("lambda crossings: too few critical episodes or no variation in outcome")
        else:
            a, bb = fit
            if bb > 0:

                def crossing(level: float) -> float | None:
                    lam = (math.log(level / (1 - level)) - a) / bb
                    if lam < 0:
                        notes.append(
                            f"P(failure) is above {100 * level:g} % across the whole critical "
                            f"zone (the fit crosses it at lambda = {lam:.2f} < 0)"
                        )
                        return None
                    if lam > 1:
                        notes.append(
                            f"P(failure) stays below {100 * level:g} % in the critical zone "
                            f"(the fit crosses it at lambda = {lam:.2f} > 1)"
                        )
                        return None
                    return lam

                lam5 = crossing(0.05)
                lam50 = crossing(0.5)
            else:
                notes.append("fitted P(failure) does not grow with lambda")
    else:
        notes.append("no grid point lies in the critical zone")
    return SweepAnalysis(
        points=tuple(points),
        eta=eta,
        target=target,
        safe_pooled=pooled(Zone.SAFE),
        critical_pooled=pooled(Zone.CRITICAL),
        no_push_pooled=no_push,
        eta_max=eta_max,
        eta_max_confident=eta_conf,
        eta_scan=tuple(scan),
        logistic=fit,
        lambda_5=lam5,
        lambda_50=lam50,
        outcomes=outcomes,
        notes=tuple(notes),
    )


# -- report ----------------------------------------------------------------------------
def _eta_text(eta: float) -> str:
    return ">= 0.90 (end of the scan)" if eta >= 0.9 else f"{eta:.2f}"


def write_report(an: SweepAnalysis, platform: Platform, out: Path, header: dict) -> Path:
    """``report.md`` with the numbers and the figures, and ``analysis.json``."""
    import json

    from ..viz.sweep import lambda_figure, pfail_map_figure

    fig1 = pfail_map_figure(an, platform, out / "pfailure_map.png")[0]
    fig2 = next(iter(lambda_figure(an, out / "pfailure_lambda.png")), None)
    (out / "analysis.json").write_text(json.dumps(an.to_dict(), indent=2, default=float))

    def pct(kn):
        k, n = kn
        if not n:
            return "no episodes"
        lo, hi = wilson(k, n)
        return f"{100 * k / n:.2f} % ({k}/{n}; 95 % CI {100 * lo:.2f}-{100 * hi:.2f} %)"

    lines = [
        f"# Uncertainty sweep: {platform.name}",
        "",
        f"- backend: {header['backend']}; episodes: {header['episodes']}; "
        f"samples per point: {header['samples']}; seed: {header['seed']}",
        f"- uncertainty: {header['uncertainty']}",
        f"- zones: eta = {an.eta:g}, model = {header['model']}, rotors = {header['rotors']}",
        "",
        "## What the sweep measured",
        "",
        f"- P(failure) inside the safe zone: {pct(an.safe_pooled)}",
        f"- P(failure) inside the critical zone: {pct(an.critical_pooled)}",
        f"- P(failure) at phi0 = 0 (f_e = 0, no push; not counted above): {pct(an.no_push_pooled)}",
        f"- largest eta whose safe zone keeps P(failure) <= {100 * an.target:g} %: "
        + (_eta_text(an.eta_max) if an.eta_max is not None else "none in [0.30, 0.90]"),
        f"- largest eta whose safe zone keeps the 95 % upper bound of P(failure) <= "
        f"{100 * an.target:g} %: "
        + (
            _eta_text(an.eta_max_confident)
            if an.eta_max_confident is not None
            else "none in [0.30, 0.90] (more episodes needed to show it)"
        ),
        "- lambda where the fitted P(failure) crosses 5 %: "
        + (f"{an.lambda_5:.3f}" if an.lambda_5 is not None else "not found"),
        "- lambda where it crosses 50 %: "
        + (f"{an.lambda_50:.3f}" if an.lambda_50 is not None else "not found"),
    ]
    for n in an.notes:
        lines.append(f"- note: {n}")
    lines += ["", "| zone | outcome | episodes |", "|---|---|---|"]
    lines += [f"| {z} | {o} | {n} |" for z, o, n in an.outcomes]
    lines += ["", f"![P(failure) map]({fig1.name})", ""]
    if fig2 is not None:
        lines += [f"![P(failure) against lambda]({fig2.name})", ""]
    lines += [
        "The paper judged eta = 0.7 and lambda <= 0.5 by eye for one vehicle; these numbers are",
        "the same judgement measured under the uncertainty above. They are only as good as the",
        "uncertainty description and the backend: the static backend sees no dynamics.",
        "",
    ]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
