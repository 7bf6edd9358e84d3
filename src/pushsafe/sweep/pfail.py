"""P(failure) at one operating point under uncertainty: fly N samples, count failures.

:func:`failure_probability` draws ``samples`` episodes of ``(beta0, phi0)``
from an uncertainty description, runs them through a sweep backend (the
perturbed statics by default, MuJoCo with ``backend="sim"``), and reports
``k / n`` failures with the 95 % Wilson score interval. Episodes are the
sweep's own: the same seed gives the same samples as ``pushsafe sweep`` at
that grid point. Only the sweep package's public pieces are used (``Task``,
the backends' ``run``, :func:`~pushsafe.sweep.analysis.wilson`).

The default of 40 samples takes well under a second with the static backend;
it bounds P(failure) only roughly (0 failures in 40 gives a 95 % upper bound
of about 9 %), which :meth:`FailureEstimate.describe` says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import PushsafeError
from ..platform import Platform
from .analysis import wilson
from .backends import make_backend
from .core import Task
from .uncertainty import Uncertainty, load_uncertainty

__all__ = ["DEFAULT_SAMPLES", "FailureEstimate", "failure_probability"]

#: Samples per point unless asked otherwise (quick with the static backend).
DEFAULT_SAMPLES = 40


@dataclass(frozen=True)
class FailureEstimate:
    """``k`` failures in ``n`` episodes at one point, and the model behind the number.

    Attributes
    ----------
    beta_deg, phi_deg : float
        The operating point, deg (magnitudes).
    failures, samples : int
        ``k`` and ``n``.
    low, high : float
        95 % Wilson score interval of ``k / n``.
    backend : str
        ``"static"`` (perturbed statics) or ``"sim"`` (MuJoCo episodes).
    uncertainty : str
        Source of the uncertainty description (file path or preset name).
    seed : int
        Sweep seed.
    outcomes : tuple of (str, int)
        Episode outcome words and their counts.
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
    model: str
    outcomes: tuple[tuple[str, int], ...] = ()

    @property
    def p_failure(self) -> float:
        """``k / n``."""
        return self.failures / self.samples

    def model_text(self) -> str:
        """The model behind the number, in words."""
        what = "perturbed statics" if self.backend == "static" else "MuJoCo episodes"
        return (
            f"{self.backend} backend ({what}, model = {self.model}), uncertainty "
            f"{self.uncertainty}, {self.samples} samples, seed {self.seed}"
        )

    def describe(self) -> str:
        """``P(failure) = 2/40 = 0.050 (95 % Wilson 0.014 - 0.165); <model>``."""
        return (
            f"P(failure) = {self.failures}/{self.samples} = {self.p_failure:.3f} "
            f"(95 % Wilson {self.low:.3f} - {self.high:.3f}); simulated: {self.model_text()}"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "beta_deg": self.beta_deg,
            "phi_deg": self.phi_deg,
            "failures": self.failures,
            "samples": self.samples,
            "p_failure": self.p_failure,
            "wilson95": [self.low, self.high],
            "backend": self.backend,
            "uncertainty": self.uncertainty,
            "seed": self.seed,
            "model": self.model,
            "outcomes": dict(self.outcomes),
            "note": "simulated under the stated uncertainty, not a measured rate",
        }


def failure_probability(
    platform: Platform,
    beta_deg: float,
    phi_deg: float,
    uncertainty: Uncertainty | str | Path | None = None,
    *,
    backend: str = "static",
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    model: str = "consistent",
) -> FailureEstimate:
    """Estimate P(failure) at ``(beta0, phi0)`` by flying ``samples`` sampled episodes.

    Parameters
    ----------
    platform
        The nominal vehicle.
    beta_deg, phi_deg
        The operating point, deg (magnitudes, ``0 <= phi0 < beta0 <= 90``).
    uncertainty
        An :class:`~pushsafe.sweep.uncertainty.Uncertainty`, a TOML path, or
        ``None`` for the shipped default description.
    backend
        A key of :data:`pushsafe.sweep.backends.BACKENDS`: ``"static"`` (default,
        fast) or ``"sim"`` (MuJoCo; needs ``pushsafe[sim]``).
    samples
        Episodes, at least 1 (default :data:`DEFAULT_SAMPLES`).
    seed
        Sweep seed, ``>= 0``.
    model
        Per-rotor model of the static backend.

    Raises
    ------
    PushsafeError
        For a bad count, seed, backend or point, or an invalid uncertainty file.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise PushsafeError(f"samples = {samples!r}: must be a whole number >= 1", param="samples")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise PushsafeError(f"seed = {seed!r}: must be a whole number >= 0", param="seed")
    b, f = abs(float(beta_deg)), abs(float(phi_deg))
    if not (math.isfinite(b) and math.isfinite(f) and 0 < b <= 90 and 0 <= f < b):
        raise PushsafeError(
            f"P(failure) at beta = {beta_deg:g}, phi = {phi_deg:g} deg: "
            "need 0 <= phi0 < beta0 <= 90"
        )
    unc = uncertainty if isinstance(uncertainty, Uncertainty) else load_uncertainty(uncertainty)
    runner = make_backend(backend, model=model)
    rows = runner.run(platform, unc, [Task(b, f, i) for i in range(samples)], seed)
    words = [str(r["outcome"]) for r in rows]
    k = sum(w != "success" for w in words)
    lo, hi = wilson(k, samples)
    counts = tuple(sorted((w, words.count(w)) for w in set(words)))
    return FailureEstimate(b, f, k, samples, lo, hi, backend, unc.source, seed, model, counts)
