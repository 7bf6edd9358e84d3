"""What a P(failure) estimate is: ``k`` failures in ``n`` episodes and its 95 % interval.

Below both the force-first design (:mod:`pushsafe.design`, whose points carry
one) and the sweep (:mod:`pushsafe.sweep.estimate`, the one estimator that
makes them), so that neither imports the other for it.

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

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["INTERVAL", "FailureEstimate", "interval95"]

#: The interval every P(failure) states (see the module docstring).
INTERVAL = "Jeffreys"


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


#: Episode outcomes that are not failures: a success, and a guard's abort.
NOT_FAILURES = frozenset({"success", "aborted"})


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
        """Count the failures in one case's rows: every outcome but ``success`` and ``aborted``.

        An aborted episode (the run-time guard stopped the push before any rotor
        saturated, :mod:`pushsafe.guard`) is no failure; :attr:`aborts` counts them.
        """
        words = [str(r["outcome"]) for r in rows]
        k, n = sum(w not in NOT_FAILURES for w in words), len(words)
        lo, hi = interval95(k, n)
        counts = tuple(sorted((w, words.count(w)) for w in set(words)))
        return cls(
            float(beta_deg), float(phi_deg), k, n, lo, hi, backend, str(uncertainty), int(seed),
            model, counts, tuple(sorted(rows, key=lambda r: r["sample"])),
        )  # fmt: skip

    @property
    def aborts(self) -> int:
        """Episodes the guard aborted (neither successes nor failures)."""
        return dict(self.outcomes).get("aborted", 0)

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
