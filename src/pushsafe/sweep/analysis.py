"""What a sweep measured: P(failure) per grid point, against the zones and the risk.

* ``P(failure)`` per grid point with its 95 % Jeffreys interval (the one
  interval of :func:`pushsafe.sweep.estimate.interval95`);
* the pooled ``P(failure)`` inside the safe zone, and along ``lambda`` in the
  critical zone (binned, and a logistic fit ``P = 1 / (1 + exp(-(a + b lambda)))``);
  grid points at ``phi0 = 0`` ask for ``f_e = 0``, no push at all: they are
  reported on their own and left out of the pooled numbers and the eta scan;
* the largest ``eta`` whose safe zone keeps the pooled ``P(failure)`` at or
  under a target (default 1 %), and the largest one shown with 95 % confidence
  (see :func:`analyse` for the rule; the second is never above the first);
* the ``lambda`` at which the fitted ``P(failure)`` crosses 5 % and 50 %.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._util import atomic_write, json_ready
from ..errors import PushsafeError
from ..estimates import INTERVAL, interval95
from ..platform import Platform
from ..sampling import Uncertainty
from ..zones import Zone, ZoneSettings, zone_intervals, zone_settings
from .runner import SweepRun, run_sweep
from .spec import SweepSpec
from .store import read_episodes

if TYPE_CHECKING:  # pragma: no cover
    from .backends import Backend

__all__ = [
    "ETA_SCAN",
    "GridPoint",
    "SweepAnalysis",
    "SweepReport",
    "analyse",
    "check_target",
    "run_and_report",
    "write_report",
]

#: The safety factors scanned for the largest eta meeting the target.
ETA_SCAN = tuple(float(e) for e in np.round(np.arange(0.30, 0.9 + 1e-9, 0.01), 2))


@dataclass(frozen=True)
class GridPoint:
    """Episodes at one ``(beta0, phi0)``.

    Attributes
    ----------
    beta_deg, phi_deg
        The grid point, degrees.
    n, failures
        Episodes flown there and how many did not succeed.
    zone
        The model's zone of the point.
    risk
        The risk ``lambda`` in the critical zone, else ``None``.
    """

    beta_deg: float
    phi_deg: float
    n: int
    failures: int
    zone: Zone
    risk: float | None

    @property
    def p_failure(self) -> float:
        """Measured failure share, ``failures / n`` (NaN without episodes)."""
        return self.failures / self.n if self.n else math.nan

    def to_dict(self) -> dict[str, Any]:
        """The point as JSON-ready data, with its 95 % interval."""
        lo, hi = interval95(self.failures, self.n)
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
    """The numbers a sweep measured (see the module docstring and :func:`analyse`).

    Pooled counts are ``(failures, episodes)``. ``eta_max`` and
    ``eta_max_confident`` are ``None`` where no scanned eta qualifies;
    ``settings`` are the zones the points were classified by.
    """

    points: tuple[GridPoint, ...]
    settings: ZoneSettings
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

    def plot(self, platform: Platform, out: str | Path) -> list[Path]:
        """Draw ``pfailure_map.png`` and ``pfailure_lambda.png`` into the folder ``out``.

        Returns
        -------
        list of Path
            The files written (no lambda figure without critical-zone points).
        """
        from ..viz.sweep import lambda_figure, pfail_map_figure

        out = Path(out)
        figs = pfail_map_figure(self, platform, out / "pfailure_map.png")
        return figs + lambda_figure(self, out / "pfailure_lambda.png")

    def summary_lines(self) -> list[str]:
        """What the sweep measured, one finding a line (printed by the CLI, listed in report.md).

        Returns
        -------
        list of str
            Pooled P(failure) in the safe and critical zones and at ``phi0 = 0``, the
            largest eta meeting the target (estimate and 95 % bound), the lambda
            crossings, then the notes.
        """
        t = f"{100 * self.target:g} %"
        lines = [
            f"P(failure) inside the safe zone: {_pct(self.safe_pooled)}",
            f"P(failure) inside the critical zone: {_pct(self.critical_pooled)}",
            f"P(failure) at phi0 = 0 (f_e = 0, no push; not counted above): "
            f"{_pct(self.no_push_pooled)}",
            f"largest eta whose safe zone keeps P(failure) <= {t} (estimate, and at every "
            "smaller eta): "
            + (_eta_text(self.eta_max) if self.eta_max is not None else "none in [0.30, 0.90]"),
            f"of those, the largest whose 95 % {INTERVAL} upper bound of P(failure) is <= {t}: "
            + (
                _eta_text(self.eta_max_confident)
                if self.eta_max_confident is not None
                else "none (more episodes needed to show it)"
            ),
            "lambda where the fitted P(failure) crosses 5 %: "
            + (f"{self.lambda_5:.3f}" if self.lambda_5 is not None else "not found"),
            "lambda where it crosses 50 %: "
            + (f"{self.lambda_50:.3f}" if self.lambda_50 is not None else "not found"),
        ]
        return lines + [f"note: {n}" for n in self.notes]

    def to_dict(self) -> dict[str, Any]:
        """The analysis as JSON-ready data (``analysis.json``)."""

        def pooled(kn):
            k, n = kn
            return {
                "failures": k,
                "episodes": n,
                "p_failure": k / n if n else None,
                "ci95": list(interval95(k, n)),
            }

        return {
            "eta": self.settings.eta,
            "target": self.target,
            "interval": f"95 % {INTERVAL}",
            "model": self.settings.model,
            "rotors": self.settings.rotors,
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


def check_target(target: float) -> float:
    """Return ``target`` if it is a P(failure) in ``(0, 1)``, else raise (``param="target"``)."""
    if not (isinstance(target, (int, float)) and 0 < target < 1):
        raise PushsafeError(f"target = {target!r}: must be in (0, 1)", param="target")
    return float(target)


def analyse(
    table,
    platform: Platform,
    *,
    settings: ZoneSettings | None = None,
    target: float = 0.01,
) -> SweepAnalysis:
    """Analyse the episodes of a sweep.

    The eta scan (:data:`ETA_SCAN`, 0.30 to 0.90): the safe zone grows with
    eta, and pools the episodes of the grid points (``phi0 > 0``) inside it.

    * ``eta_max`` is the largest eta whose pooled P(failure) estimate is at or
      under ``target`` there **and at every smaller eta** (so a large safe zone
      cannot hide a failing boundary of a smaller one by pooling);
    * ``eta_max_confident`` is the largest eta up to ``eta_max`` whose 95 %
      Jeffreys upper bound is at or under ``target``. It is never above
      ``eta_max``; smaller etas need not meet the bound themselves (their safe
      zones hold fewer episodes, so their bounds are wider).

    An eta whose safe zone holds no episode says nothing and is skipped.

    Parameters
    ----------
    table
        The episodes (a ``pyarrow.Table`` from
        :func:`~pushsafe.sweep.store.read_episodes`).
    platform
        The nominal platform the zones are computed for.
    settings
        The zones (safety factor, per-rotor model, rotors checked); default
        :class:`~pushsafe.zones.ZoneSettings`. The eta scan keeps its model and rotors.
    target
        The P(failure) target.

    Returns
    -------
    SweepAnalysis
    """
    settings = zone_settings(settings)
    check_target(target)
    cols = table.select(["beta_deg", "phi_deg", "outcome"]).to_pydict()
    b = np.asarray(cols["beta_deg"], float)
    f = np.asarray(cols["phi_deg"], float)
    fail = np.asarray([o != "success" for o in cols["outcome"]], bool)
    keys = sorted(set(zip(b.tolist(), f.tolist(), strict=True)))
    betas = sorted({k[0] for k in keys})
    zis = {
        bb: zi
        for bb, zi in zip(betas, zone_intervals(platform, np.radians(betas), settings), strict=True)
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
    scan = []
    eta_max = None
    for e in ETA_SCAN:
        zs = zone_intervals(platform, np.radians(betas), replace(settings, eta=e))
        zmap = dict(zip(betas, zs, strict=True))
        sel = [
            p
            for p in points
            if p.phi_deg > 0 and zmap[p.beta_deg].zone_of(math.radians(p.phi_deg)) is Zone.SAFE
        ]
        scan.append((e, sum(p.failures for p in sel), sum(p.n for p in sel)))
    for e, k, n in scan:  # the estimate, at this eta and every smaller one
        if n and k / n > target:
            break
        if n:
            eta_max = e
    eta_conf = None
    if eta_max is not None:  # the bound, at etas up to eta_max
        ok = [e for e, k, n in scan if n and e <= eta_max and interval95(k, n)[1] <= target]
        eta_conf = max(ok) if ok else None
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
        settings=settings,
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


def _pct(kn: tuple[int, int]) -> str:
    k, n = kn
    if not n:
        return "no episodes"
    lo, hi = interval95(k, n)
    return f"{100 * k / n:.2f} % ({k}/{n}; 95 % {INTERVAL} {100 * lo:.2f}-{100 * hi:.2f} %)"


def write_report(
    an: SweepAnalysis, platform: Platform, out: str | Path, *, header: dict[str, Any]
) -> list[Path]:
    """Write the figures, ``analysis.json`` and ``report.md`` into the folder ``out``.

    Every file is written atomically: a full disk or a read-only folder raises
    :class:`~pushsafe.errors.OutputError` and leaves no partial file; the
    episodes stay, so the sweep can be resumed to write the report again.

    Parameters
    ----------
    an
        The analysis.
    platform
        The nominal platform (title, zone boundaries).
    out
        The sweep's folder.
    header
        ``backend``, ``episodes``, ``samples``, ``seed``, ``uncertainty``: the
        report's first lines.

    Returns
    -------
    list of Path
        The files written, ``report.md`` last.
    """
    out = Path(out)
    figs = an.plot(platform, out)
    doc = json.dumps(json_ready(an.to_dict()), indent=2)
    files = [*figs, atomic_write(out / "analysis.json", doc)]
    lines = [
        f"# Uncertainty sweep: {platform.name}",
        "",
        f"- backend: {header['backend']}; episodes: {header['episodes']}; "
        f"samples per point: {header['samples']}; seed: {header['seed']}",
        f"- uncertainty: {header['uncertainty']}",
        f"- zones: eta = {an.settings.eta:g}, model = {an.settings.model}, "
        f"rotors = {an.settings.rotors}",
        "",
        "## What the sweep measured",
        "",
        *(f"- {line}" for line in an.summary_lines()),
        "",
        "| zone | outcome | episodes |",
        "|---|---|---|",
        *(f"| {z} | {o} | {n} |" for z, o, n in an.outcomes),
        "",
    ]
    for fig, alt in zip(figs, ("P(failure) map", "P(failure) against lambda"), strict=False):
        lines += [f"![{alt}]({fig.name})", ""]
    lines += [
        "The paper judged eta = 0.7 and lambda <= 0.5 by eye for one vehicle; these numbers are",
        "the same judgement measured under the uncertainty above. They are only as good as the",
        "uncertainty description and the backend: the static backend sees no dynamics.",
        "",
    ]
    files.append(atomic_write(out / "report.md", "\n".join(lines)))
    return files


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_and_report` did: the run, its analysis and the files written."""

    run: SweepRun
    analysis: SweepAnalysis
    files: tuple[Path, ...]

    def summary_lines(self) -> list[str]:
        """The run, what it measured (:meth:`SweepAnalysis.summary_lines`) and where it is."""
        r = self.run
        return [
            f"sweep: {r.ran} episodes run, {r.skipped} already done, "
            f"{r.episodes_per_second:.1f} episodes/s ({r.scheduler})",
            *(f"- {line}" for line in self.analysis.summary_lines()),
            f"Wrote {r.out}/episodes/*.parquet, analysis.json, report.md and figures",
        ]


def run_and_report(
    spec: SweepSpec,
    platform: Platform,
    uncertainty: Uncertainty,
    backend: Backend,
    out: str | Path,
    *,
    settings: ZoneSettings | None = None,
    target: float = 0.01,
    scheduler: str = "local",
    workers: int | None = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepReport:
    """Run (or resume) a sweep, analyse every stored episode and write the report.

    The analysis settings are checked before the sweep starts. Parameters are
    those of :func:`~pushsafe.sweep.runner.run_sweep` and :func:`analyse`.

    Returns
    -------
    SweepReport
    """
    settings = zone_settings(settings)
    check_target(target)
    run = run_sweep(
        spec,
        platform,
        uncertainty,
        backend,
        out,
        scheduler=scheduler,
        workers=workers,
        resume=resume,
        chunk_size=chunk_size,
        progress=progress,
    )
    table = read_episodes(run.out)
    an = analyse(table, platform, settings=settings, target=target)
    header = {
        "backend": spec.backend,
        "episodes": table.num_rows,
        "samples": spec.samples,
        "seed": spec.seed,
        "uncertainty": getattr(uncertainty, "source", "?"),
    }
    files = write_report(an, platform, run.out, header=header)
    return SweepReport(run, an, tuple(files))
