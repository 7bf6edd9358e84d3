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

What an estimate is, :class:`FailureEstimate` with its 95 % **Jeffreys**
interval (:func:`interval95`, named by :data:`INTERVAL`), lives in
:mod:`pushsafe.estimates`, below both this sweep and :mod:`pushsafe.design`;
it is imported here too, so ``pushsafe.sweep.estimate.FailureEstimate`` and
the rest keep their names.

Examples
--------
>>> interval95(0, 40)[1] > 0.05
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..design import DesignPoint, DesignTable
from ..estimates import INTERVAL, FailureEstimate, interval95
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
    "GUARD_STRESS",
    "GuardRisk",
    "design_failures",
    "estimate_failures",
    "estimate_guard_risk",
    "interval95",
    "plan_failure_probabilities",
    "probability_table",
]

#: Samples per case of ``design`` and the rig unless asked otherwise (quick, static backend).
DEFAULT_SAMPLES = 40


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
    guard_level: float | None = None,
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
    guard_level
        Fly every episode under the run-time guard at this abort level (sim backend
        only; :mod:`pushsafe.guard`): the estimate is then of P(failure) with the
        guard, an abort counting as no failure.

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
    if guard_level is not None and backend != "sim":
        raise SweepError(
            f"guard = {guard_level:g}: the guard acts in a flight; it needs the sim backend",
            param="guard",
        )
    settings = {} if guard_level is None else {"guard_level": guard_level}
    be = make_backend(backend, model=model, duration=duration, **settings)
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


#: The guard-risk estimate's stress: each episode's ceiling is drawn (``thrust_scale``,
#: uniform) so that the critical rotor's static share at the case lies in this range, a
#: push the guard must stop or that saturates; never so low that the hover command
#: exceeds :data:`GUARD_STRESS_HOVER`, where the vehicle saturates before any push.
GUARD_STRESS = (0.95, 1.25)
#: The highest hover command share a stressed vehicle may have.
GUARD_STRESS_HOVER = 0.85
#: Episodes per case of the guard-risk estimate unless asked otherwise.
GUARD_SAMPLES = 8


@dataclass(frozen=True)
class GuardRisk:
    """P(a saturation the guard does not stop | the guard must act), from the simulator.

    Attributes
    ----------
    level : float
        The abort level flown.
    estimates : tuple of FailureEstimate
        Per case: the guarded episodes of the stressed vehicle (:data:`GUARD_STRESS`);
        a failure is a saturation (or any failure) despite the guard.
    failures, samples : int
        Pooled over the cases.
    low, high : float
        The pooled 95 % Jeffreys interval.
    """

    level: float
    estimates: tuple[FailureEstimate, ...]
    failures: int
    samples: int
    low: float
    high: float

    @property
    def aborts(self) -> int:
        """Episodes the guard stopped."""
        return sum(e.aborts for e in self.estimates)

    def describe(self) -> str:
        """The number and the model behind it, in words."""
        e = self.estimates[0] if self.estimates else None
        model = (
            "no episodes"
            if e is None
            else f"sim backend (MuJoCo episodes), {e.samples} per case at {len(self.estimates)} "
            f"case(s), seed {e.seed}, otherwise {e.uncertainty.split(' with ')[0]}"
        )
        return (
            f"P(saturation despite the guard at {self.level:g} | it must act) <= "
            f"{self.high:.3f} (95 % {INTERVAL}: {self.failures}/{self.samples} guarded episodes "
            f"failed, {self.aborts} aborted; each case's ceiling drawn so its static share is "
            f"{GUARD_STRESS[0]:g}-{GUARD_STRESS[1]:g}; {model})"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "level": self.level,
            "failures": self.failures,
            "samples": self.samples,
            "aborts": self.aborts,
            "low": self.low,
            "high": self.high,
            "interval": f"95 % {INTERVAL}",
            "stress_share": list(GUARD_STRESS),
            "text": self.describe(),
        }


def estimate_guard_risk(
    platform: Platform,
    cases: Sequence[tuple[float, float]],
    level: float,
    uncertainty: Uncertainty | str | Path | None = None,
    *,
    samples: int = GUARD_SAMPLES,
    seed: int = 0,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> GuardRisk:
    """The guard's own risk: how often a push it must stop saturates anyway.

    At each case, ``samples`` sim episodes under ``uncertainty`` (default the shipped
    description) with ``thrust_scale`` replaced by a uniform draw that puts the
    critical rotor's static share at the case in :data:`GUARD_STRESS` (the push would
    saturate, or nearly: the guard must act), flown under the guard at ``level``,
    through :func:`estimate_failures` (the one estimator: an abort is no failure).
    Cases whose push is too close to hover to be stressed so are left out. A lower
    level trips earlier, so the number bounds the risk of every level below ``level``.
    """
    from ..sampling import Distribution
    from ..statics import equilibrium

    unc = uncertainty if isinstance(uncertainty, Uncertainty) else load_uncertainty(uncertainty)
    hover = platform.total_weight / float(sum(platform.rotor_t_max))
    out = []
    for b, f in _cases(cases):
        if not bool(domain(math.radians(b), math.radians(f))[3]):
            continue
        eq = equilibrium(platform, math.radians(b), math.radians(f), "consistent")
        share = float(max(eq.thrust / platform.rotor_t_max))
        lo = max(share / GUARD_STRESS[1], hover / GUARD_STRESS_HOVER)
        hi = share / GUARD_STRESS[0]
        if not lo < hi:
            continue
        dist = Distribution("thrust_scale", "uniform", (("low", lo), ("high", hi)))
        stressed = replace(
            unc,
            distributions=tuple(d for d in unc.distributions if d.name != "thrust_scale") + (dist,),
            source=f"{unc.source} with thrust_scale uniform({lo:.3f}, {hi:.3f})",
        )
        out += estimate_failures(
            platform, [(b, f)], stressed, backend="sim", samples=samples, seed=seed,
            workers=workers, progress=progress, guard_level=level,
        )  # fmt: skip
    k = sum(e.failures for e in out)
    n = sum(e.samples for e in out)
    lo95, hi95 = interval95(k, n) if n else (0.0, 1.0)
    return GuardRisk(float(level), tuple(out), k, n, lo95, hi95)
