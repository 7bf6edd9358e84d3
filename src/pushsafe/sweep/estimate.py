"""P(failure) of operating points under uncertainty: one estimator, one interval.

:func:`estimate_failures` flies ``samples`` sampled episodes at each case
through the sweep's own runner (:func:`~pushsafe.sweep.runner.run_episodes`:
the same schedulers, local or Dask, the same Ctrl-C handling, and with a
``store`` folder the same resumable Parquet store) and counts ``k``
failures in ``n`` episodes. The episodes are the sweep's: the same seed gives
the rows ``pushsafe sweep`` writes at that grid point. Every command that
reports a simulated P(failure) uses it: ``design --uncertainty``, the rig
page, ``plan --uncertainty``, ``campaign --uncertainty`` and ``calibrate``,
so one case, backend, sample count and seed give one ``k/n [low, high]``.

The interval is the 95 % **Jeffreys** interval (:func:`interval95`): the
2.5 % and 97.5 % quantiles of ``Beta(k + 1/2, n - k + 1/2)``, the posterior
of the failure probability under the Jeffreys prior, with the ends set to 0
when ``k = 0`` and to 1 when ``k = n``. Why this one: Brown, Cai and
DasGupta (Statist. Sci. 16, 2001) recommend Jeffreys or Wilson for small
``n`` (both cover close to 95 %, the textbook Wald interval does not); of
the two, Jeffreys is a posterior, which is the language of the calibration
(:mod:`pushsafe.calibrate` adds each case's Monte-Carlo uncertainty as this
very Beta posterior), so one distribution stands behind every interval
pushsafe prints. Its point estimate is the posterior mean ``(k + 1/2) / (n +
1)`` (:attr:`FailureEstimate.mean`), beside the plain share ``k / n``
(:attr:`FailureEstimate.p_failure`). With few episodes the interval is wide
and says so: 0 failures in 40 bound P(failure) at about 6 %, not 0.

Examples
--------
>>> interval95(0, 40)[1] > 0.05
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..design import DesignPoint, DesignTable
from ..platform import Platform
from ..sampling import Uncertainty, load_uncertainty
from ..statics import domain
from .backends import make_backend
from .runner import run_episodes
from .spec import CaseSpec, SweepError
from .store import MemoryStore, ParquetStore

__all__ = [
    "DEFAULT_SAMPLES",
    "INTERVAL",
    "FailureEstimate",
    "design_failures",
    "estimate_failures",
    "interval95",
    "plan_failure_probabilities",
    "probability_table",
]

#: The interval every P(failure) states (see the module docstring).
INTERVAL = "Jeffreys"
#: Samples per case of ``design`` and the rig unless asked otherwise (quick, static backend).
DEFAULT_SAMPLES = 40


def interval95(k: int, n: int) -> tuple[float, float]:
    """The 95 % Jeffreys interval of a failure probability from ``k`` failures in ``n`` episodes.

    Returns
    -------
    tuple of float
        ``(low, high)``; ``low = 0`` when ``k = 0``, ``high = 1`` when ``k = n``,
        ``(0, 1)`` when ``n = 0``.
    """
    if n == 0:
        return (0.0, 1.0)
    from scipy.stats import beta as beta_dist

    lo = 0.0 if k == 0 else float(beta_dist.ppf(0.025, k + 0.5, n - k + 0.5))
    hi = 1.0 if k == n else float(beta_dist.ppf(0.975, k + 0.5, n - k + 0.5))
    return (lo, hi)


@dataclass(frozen=True)
class FailureEstimate:
    """``k`` failures in ``n`` sampled episodes at one case, the interval and the model.

    Attributes
    ----------
    beta_deg, phi_deg : float
        The operating point, deg (magnitudes).
    failures, samples : int
        ``k`` and ``n``.
    low, high : float
        The 95 % Jeffreys interval of P(failure) (:func:`interval95`).
    backend : str
        ``"static"`` (perturbed statics) or ``"sim"`` (MuJoCo episodes).
    uncertainty : str
        Source of the uncertainty description (file path or preset name).
    seed : int
        Seed of the episodes.
    model : str
        The statics' per-rotor model (the static backend's).
    outcomes : tuple of (str, int)
        Episode outcome words and their counts.
    episodes : tuple of dict
        The episodes' rows, sorted by sample (the sampled values and the outcome).
    """

    beta_deg: float
    phi_deg: float
    failures: int
    samples: int
    low: float
    high: float
    backend: str
    uncertainty: str
    seed: int
    model: str = "consistent"
    outcomes: tuple[tuple[str, int], ...] = ()
    episodes: tuple[dict[str, Any], ...] = field(default=(), repr=False, compare=False)

    @classmethod
    def from_rows(
        cls,
        beta_deg: float,
        phi_deg: float,
        rows: Sequence[dict[str, Any]],
        *,
        backend: str,
        uncertainty: str,
        seed: int,
        model: str,
    ) -> FailureEstimate:
        """Count the failures (every outcome but ``success``) in one case's rows."""
        words = [str(r["outcome"]) for r in rows]
        k, n = sum(w != "success" for w in words), len(words)
        lo, hi = interval95(k, n)
        counts = tuple(sorted((w, words.count(w)) for w in set(words)))
        return cls(
            float(beta_deg), float(phi_deg), k, n, lo, hi, backend, str(uncertainty), int(seed),
            model, counts, tuple(sorted(rows, key=lambda r: r["sample"])),
        )  # fmt: skip

    @property
    def p_failure(self) -> float:
        """The share of failed episodes, ``k / n``."""
        return self.failures / self.samples

    @property
    def mean(self) -> float:
        """The posterior mean ``(k + 1/2) / (n + 1)`` (Jeffreys prior)."""
        return (self.failures + 0.5) / (self.samples + 1)

    def model_text(self) -> str:
        """The model behind the number, in words."""
        what = {
            "static": f"perturbed statics, model = {self.model}",
            "sim": "MuJoCo episodes",
        }.get(self.backend, f"episodes of the {self.backend!r} backend")
        return (
            f"{self.backend} backend ({what}), uncertainty {self.uncertainty}, "
            f"{self.samples} samples per case, seed {self.seed}"
        )

    def interval_text(self, digits: int = 2) -> str:
        """``k/n [low, high]``: the count and the 95 % Jeffreys interval."""
        return f"{self.failures}/{self.samples} [{self.low:.{digits}f}, {self.high:.{digits}f}]"

    def short(self) -> str:
        """``2/40 (95 % Jeffreys 0.012 - 0.150)``."""
        return f"{self.failures}/{self.samples} (95 % {INTERVAL} {self.low:.3f} - {self.high:.3f})"

    def describe(self) -> str:
        """``P(failure) = 2/40 = 0.050 (95 % Jeffreys 0.012 - 0.150); simulated: <model>``."""
        return (
            f"P(failure) = {self.failures}/{self.samples} = {self.p_failure:.3f} "
            f"(95 % {INTERVAL} {self.low:.3f} - {self.high:.3f}); simulated: {self.model_text()}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (the episodes' rows left out)."""
        return {
            "beta_deg": self.beta_deg,
            "phi_deg": self.phi_deg,
            "failures": self.failures,
            "samples": self.samples,
            "p_failure": self.p_failure,
            "mean": self.mean,
            "ci95": [self.low, self.high],
            "interval": f"95 % {INTERVAL}",
            "backend": self.backend,
            "uncertainty": self.uncertainty,
            "seed": self.seed,
            "model": self.model,
            "outcomes": dict(self.outcomes),
            "note": "simulated under the stated uncertainty, not a measured rate",
        }


def _cases(cases: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    out = []
    for c in cases:
        try:
            b, f = (abs(float(x)) for x in c)
        except (TypeError, ValueError):
            raise SweepError(
                f"cases: {c!r} is not a (beta_deg, phi_deg) pair", param="cases"
            ) from None
        out.append((b, f))
    return out


def estimate_failures(
    platform: Platform,
    cases: Sequence[tuple[float, float]],
    uncertainty: Uncertainty | str | Path | None = None,
    *,
    backend: str = "static",
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    model: str = "consistent",
    duration: float | None = None,
    scheduler: str = "local",
    workers: int | None = None,
    store: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[FailureEstimate]:
    """Estimate P(failure) at each case from ``samples`` sampled episodes (module docstring).

    Parameters
    ----------
    platform
        The nominal vehicle.
    cases
        ``(beta_deg, phi_deg)`` pairs (signs dropped: a mirrored push is its mirror
        image), each with ``0 <= phi0 < beta0 <= 90``.
    uncertainty
        An :class:`~pushsafe.sampling.Uncertainty`, a TOML path or preset name,
        or ``None`` for the shipped default description.
    backend
        A key of :data:`pushsafe.sweep.backends.BACKENDS`: ``"static"`` (default,
        fast) or ``"sim"`` (MuJoCo; needs ``pushsafe[sim]``).
    samples
        Episodes per case, ``>= 1``.
    seed
        Seed of the episodes, ``>= 0``.
    model
        The statics' per-rotor model (the static backend's).
    duration
        Simulated seconds per episode (sim backend; default as ``pushsafe simulate``).
    scheduler, workers
        Where the episodes run (:func:`~pushsafe.sweep.runner.run_episodes`).
    store
        A folder to keep the episodes in (a sweep folder: ``sweep.json`` and
        Parquet parts); a rerun with the same settings runs only what is
        missing. ``None``: kept in memory only.
    progress
        Called with ``(episodes_done, episodes_total)``.

    Returns
    -------
    list of FailureEstimate
        One per case, in the order of ``cases``.

    Raises
    ------
    PushsafeError
        A bad case, count, seed, backend, uncertainty file or store (before any work).
    SweepInterrupted
        Ctrl-C: the workers are stopped (with a ``store``, the finished chunks are kept).
    """
    pts = _cases(cases)
    unc = uncertainty if isinstance(uncertainty, Uncertainty) else load_uncertainty(uncertainty)
    be = make_backend(backend, model=model, duration=duration)
    spec = CaseSpec.build(
        cases=pts, samples=samples, seed=seed, platform=platform, uncertainty=unc, backend=be,
        model=model,
    )  # fmt: skip
    kept = MemoryStore() if store is None else ParquetStore(store)
    run_episodes(
        spec, platform, unc, be, kept, scheduler=scheduler, workers=workers, resume=True,
        progress=progress,
    )  # fmt: skip
    by: dict[tuple[float, float], list[dict[str, Any]]] = {c: [] for c in spec.cases}
    for r in kept.rows():
        by[(r["beta_deg"], r["phi_deg"])].append(r)
    return [
        FailureEstimate.from_rows(
            b, f, by[(b, f)], backend=backend, uncertainty=unc.source, seed=seed, model=model
        )
        for b, f in pts
    ]


def design_failures(
    result: DesignPoint | DesignTable,
    platform: Platform,
    uncertainty: Uncertainty | str | Path | None,
    *,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    workers: int | None = None,
) -> DesignPoint | DesignTable:
    """``result`` (``pushsafe design``) with P(failure) at each of its points.

    The static backend under ``uncertainty`` (``samples`` episodes per point,
    ``seed``, the design's per-rotor model), all points in one run of
    :func:`estimate_failures`.
    """
    points = [result] if isinstance(result, DesignPoint) else list(result.points)
    est = estimate_failures(
        platform, [(p.beta_deg, p.phi_deg) for p in points], uncertainty, backend="static",
        samples=samples, seed=seed, model=result.settings.model, workers=workers,
    )  # fmt: skip
    points = [replace(p, pfail=e) for p, e in zip(points, est, strict=True)]
    return points[0] if isinstance(result, DesignPoint) else replace(result, points=tuple(points))


def plan_failure_probabilities(
    platform: Platform,
    plan,
    uncertainty: Uncertainty | str | Path | None,
    *,
    samples: int = 50,
    seed: int = 0,
    backend: str = "sim",
    workers: int | None = None,
) -> list[dict[str, Any]] | None:
    """Each planned case's simulated P(failure) beside its lambda (``None`` without uncertainty).

    ``uncertainty`` is a file or preset name (a prior or a calibrated file) or an
    :class:`~pushsafe.sampling.Uncertainty`. Cases outside the model's domain
    are not simulated (their row says so). Each row: ``beta_deg, phi_deg, zone,
    lambda``, ``p_failure`` (the posterior mean), ``p_failure_low,
    p_failure_high`` (95 % Jeffreys), ``failures, episodes, interval, model``.
    See :func:`estimate_failures`.
    """
    if uncertainty is None:
        return None
    cases = [
        (float(pc.case.beta_deg), float(pc.case.phi_deg))
        for pc in plan.cases
        if bool(domain(math.radians(pc.case.beta_deg), math.radians(pc.case.phi_deg))[3])
    ]
    est = {
        (e.beta_deg, e.phi_deg): e
        for e in estimate_failures(
            platform,
            cases,
            uncertainty,
            backend=backend,
            samples=samples,
            seed=seed,
            workers=workers,
        )  # fmt: skip
    }
    rows = []
    for pc in plan.cases:
        e = est.get((abs(float(pc.case.beta_deg)), abs(float(pc.case.phi_deg))))
        rows.append(
            {
                "beta_deg": pc.case.beta_deg,
                "phi_deg": pc.case.phi_deg,
                "zone": str(getattr(pc.zone, "value", pc.zone)),
                "lambda": pc.risk,
                "p_failure": None if e is None else e.mean,
                "p_failure_low": None if e is None else e.low,
                "p_failure_high": None if e is None else e.high,
                "failures": None if e is None else e.failures,
                "episodes": None if e is None else e.samples,
                "interval": None if e is None else f"95 % {INTERVAL}",
                "model": None if e is None else e.model_text(),
            }
        )
    return rows


def probability_table(rows: list[dict[str, Any]]) -> str:
    """:func:`plan_failure_probabilities` as text, with the model behind the numbers."""
    lines = [f"{'case':<10} {'zone':<13} {'lambda':>7}  {'P(failure) [95 %]':<19} k/n"]
    for r in rows:
        lam = "-" if r["lambda"] is None else f"{r['lambda']:.3f}"
        if r["p_failure"] is None:
            pf = "not simulated"
        else:
            pf = f"{r['p_failure']:.2f} [{r['p_failure_low']:.2f}, {r['p_failure_high']:.2f}]"
            pf = f"{pf:<19} {r['failures']}/{r['episodes']}"
        lab = f"({r['beta_deg']:g},{r['phi_deg']:g})"
        lines.append(f"{lab:<10} {r['zone']:<13} {lam:>7}  {pf}")
    models = sorted({r["model"] for r in rows if r["model"]})
    if models:
        lines.append(
            f"P(failure): simulated, {models[0]}; the posterior mean (k + 1/2)/(n + 1) "
            f"and its {INTERVAL} 95 % interval"
        )
    return "\n".join(lines)
