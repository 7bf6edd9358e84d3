"""What a run of episodes is: a grid sweep or a list of cases, checked on construction.

A :class:`SweepSpec` is a grid ``betas x phis`` (``pushsafe sweep``); a
:class:`CaseSpec` is a list of operating points (a P(failure) estimate:
:mod:`pushsafe.sweep.estimate`). Both list their episodes
(:class:`~pushsafe.sampling.Task`, ``samples`` per point), and both are
stored as ``sweep.json`` beside the episodes, so a resume can refuse a
change. Every field is checked when the spec is made, before anything runs:
one :class:`SweepError` naming the parameter.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import PushsafeError
from ..platform import Platform
from ..sampling import Task, Uncertainty

if TYPE_CHECKING:  # pragma: no cover
    from .backends import Backend

__all__ = [
    "MAX_EPISODES",
    "CaseSpec",
    "Spec",
    "SweepError",
    "SweepSpec",
    "check_int",
    "parse_range",
]

#: The most episodes one run may hold (and the most values one grid axis may
#: have); a larger one is refused before any work. Split a bigger study into sweeps.
MAX_EPISODES = 1_000_000


class SweepError(PushsafeError):
    """A sweep (or an estimate) cannot be set up, stored or resumed as asked."""


def check_int(value: Any, param: str, lowest: int) -> None:
    """Raise :class:`SweepError` naming ``param`` unless ``value`` is an integer ``>= lowest``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lowest:
        raise SweepError(f"{param} = {value!r}: must be an integer >= {lowest}", param=param)


def parse_range(text: str, param: str) -> list[float]:
    """Parse a grid axis: ``"10:90:5"`` (inclusive), ``"10,30,60"`` or ``"60"``, degrees.

    Parameters
    ----------
    text
        The axis as written.
    param
        The parameter it is for (``"beta"``, ``"phi"``): errors name it.

    Returns
    -------
    list of float
        The values, degrees.

    Raises
    ------
    SweepError
        Not a range, a list or a number; ``STOP < START`` or ``STEP <= 0``; or more
        than :data:`MAX_EPISODES` values (checked before the list is built).
    """
    text = str(text).strip()

    def bad(why: str) -> SweepError:
        return SweepError(f"{param} {text!r}: {why}", param=param)

    try:
        if ":" in text:
            parts = [float(x) for x in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            lo, hi, step = parts
            if not all(math.isfinite(x) for x in parts):
                raise bad("START, STOP and STEP must be finite numbers")
            if step <= 0:
                raise bad(f"STEP {step:g} must be > 0")
            if hi < lo:
                raise bad(f"STOP {hi:g} is below START {lo:g}")
            n = math.floor((hi - lo) / step + 1e-9) + 1
            if n > MAX_EPISODES:
                raise bad(f"{n} values, more than the limit of {MAX_EPISODES}; use a larger STEP")
            return [round(lo + k * step, 9) for k in range(n)]
        values = [float(x) for x in text.split(",")]
    except ValueError as exc:
        if isinstance(exc, SweepError):
            raise
        raise bad("expected START:STOP:STEP (deg), a list 10,30,60 or one number") from None
    if not all(math.isfinite(v) for v in values):
        raise bad("every value must be a finite number")
    return values


def _stored(samples, seed, platform, uncertainty, backend, model) -> dict[str, Any]:
    """The fields a spec stores of its run (dicts, so a resume can refuse a change)."""
    return {
        "samples": samples,
        "seed": seed,
        "backend": backend.name,
        "platform": platform.to_dict(),
        "uncertainty": uncertainty.to_dict(),
        "options": {"model": model} | backend.options(),
    }


def _check_episodes(points: int, samples: int) -> None:
    if points * samples > MAX_EPISODES:
        raise SweepError(
            f"samples = {samples}: {points} points x {samples} samples = "
            f"{points * samples} episodes, more than the limit of {MAX_EPISODES}",
            param="samples",
        )


@dataclass(frozen=True)
class SweepSpec:
    """A grid sweep; stored in ``DIR/sweep.json`` and checked on resume.

    The fields are checked on construction (:class:`SweepError` naming the
    parameter): every ``beta0`` in ``(0, 90]`` deg, every ``phi0`` in ``[0, 90)``
    deg, ``samples >= 1``, ``seed >= 0``, at least one point with
    ``phi0 < beta0`` and at most :data:`MAX_EPISODES` episodes.

    Attributes
    ----------
    betas_deg, phis_deg
        The grid axes, degrees; points with ``phi0 >= beta0`` are not flown.
    samples
        Episodes per grid point.
    seed
        Seed of every episode's random stream (with the task).
    backend
        The backend's registry name.
    platform, uncertainty, options
        The platform, the uncertainty and the backend's settings as dicts.
    """

    betas_deg: tuple[float, ...]
    phis_deg: tuple[float, ...]
    samples: int
    seed: int
    backend: str
    platform: dict
    uncertainty: dict
    options: dict

    def __post_init__(self) -> None:
        object.__setattr__(self, "betas_deg", tuple(float(b) for b in self.betas_deg))
        object.__setattr__(self, "phis_deg", tuple(float(f) for f in self.phis_deg))
        bad_b = [b for b in self.betas_deg if not 0 < b <= 90]
        if not self.betas_deg or bad_b:
            raise SweepError(
                f"beta = {bad_b[0] if bad_b else 'none'}: every beta0 must be in (0, 90] deg",
                param="beta",
            )
        bad_f = [f for f in self.phis_deg if not 0 <= f < 90]
        if not self.phis_deg or bad_f:
            raise SweepError(
                f"phi = {bad_f[0] if bad_f else 'none'}: every phi0 must be in [0, 90) deg",
                param="phi",
            )
        check_int(self.samples, "samples", 1)
        check_int(self.seed, "seed", 0)
        if self.n_points == 0:
            raise SweepError("phi: the grid has no point with phi0 < beta0", param="phi")
        _check_episodes(self.n_points, self.samples)

    @classmethod
    def build(
        cls,
        *,
        betas: str | Sequence[float],
        phis: str | Sequence[float],
        samples: int,
        seed: int,
        platform: Platform,
        uncertainty: Uncertainty,
        backend: Backend,
        model: str = "consistent",
    ) -> SweepSpec:
        """The spec of a sweep of ``backend`` over a grid given as text or values.

        Parameters
        ----------
        betas, phis
            Grid axes, degrees: values, or text for :func:`parse_range`
            (``"10:90:5"``, ``"10,30,60"``, ``"60"``).
        samples, seed
            Episodes per grid point; the seed.
        platform, uncertainty, backend
            Stored as dicts (the backend's :meth:`~pushsafe.sweep.backends.Backend.options`
            with the statics ``model``), so a resume can refuse a change.
        """
        return cls(
            betas_deg=tuple(parse_range(betas, "beta") if isinstance(betas, str) else betas),
            phis_deg=tuple(parse_range(phis, "phi") if isinstance(phis, str) else phis),
            **_stored(samples, seed, platform, uncertainty, backend, model),
        )

    @property
    def n_points(self) -> int:
        """Grid points that are flown (``phi0 < beta0``), counted without listing them."""
        phis = np.sort(np.asarray(self.phis_deg, float))
        return int(np.searchsorted(phis, np.asarray(self.betas_deg, float), side="left").sum())

    @property
    def n_tasks(self) -> int:
        """Episodes of the sweep: flown grid points times samples."""
        return self.n_points * self.samples

    def points(self) -> list[tuple[float, float]]:
        """The flown grid points ``(beta_deg, phi_deg)`` (``phi0 < beta0``)."""
        return [(b, f) for b in self.betas_deg for f in self.phis_deg if 0 <= f < b]

    def tasks(self) -> list[Task]:
        """Every task of the grid inside the model's domain (``phi0 < beta0``)."""
        return [Task(b, f, s) for b, f in self.points() for s in range(self.samples)]

    def to_dict(self) -> dict[str, Any]:
        """The spec as stored in ``sweep.json`` (JSON types only)."""
        return json.loads(json.dumps(asdict(self)))


@dataclass(frozen=True)
class CaseSpec:
    """``samples`` episodes at each of a list of operating points (a P(failure) estimate).

    Checked on construction like :class:`SweepSpec`: every case finite with
    ``0 <= phi0 < beta0 <= 90`` deg (magnitudes; a repeated case is listed
    once), ``samples >= 1``, ``seed >= 0``, at most :data:`MAX_EPISODES`
    episodes. Stored as ``sweep.json`` (with ``"kind": "cases"``) where the
    episodes are kept in a folder.

    Attributes
    ----------
    cases
        The operating points ``(beta_deg, phi_deg)``, in the order given.
    samples, seed, backend, platform, uncertainty, options
        As in :class:`SweepSpec`.
    """

    cases: tuple[tuple[float, float], ...]
    samples: int
    seed: int
    backend: str
    platform: dict
    uncertainty: dict
    options: dict

    def __post_init__(self) -> None:
        seen: dict[tuple[float, float], None] = {}
        for c in self.cases:
            try:
                b, f = (float(x) for x in c)
            except (TypeError, ValueError):
                raise SweepError(
                    f"cases: {c!r} is not a (beta_deg, phi_deg) pair", param="cases"
                ) from None
            if not (math.isfinite(b) and math.isfinite(f) and 0 <= f < b <= 90):
                raise SweepError(
                    f"cases: beta = {b:g}, phi = {f:g} deg is outside the model's domain "
                    "(need 0 <= phi0 < beta0 <= 90)",
                    param="cases",
                )
            seen[(b, f)] = None
        if not seen:
            raise SweepError("cases: no case to estimate", param="cases")
        object.__setattr__(self, "cases", tuple(seen))
        check_int(self.samples, "samples", 1)
        check_int(self.seed, "seed", 0)
        _check_episodes(len(self.cases), self.samples)

    @classmethod
    def build(
        cls,
        *,
        cases: Sequence[tuple[float, float]],
        samples: int,
        seed: int,
        platform: Platform,
        uncertainty: Uncertainty,
        backend: Backend,
        model: str = "consistent",
    ) -> CaseSpec:
        """``samples`` episodes of ``backend`` at each case (as :meth:`SweepSpec.build`)."""
        return cls(
            cases=tuple(cases),
            **_stored(samples, seed, platform, uncertainty, backend, model),
        )

    @property
    def n_tasks(self) -> int:
        """Episodes: cases times samples."""
        return len(self.cases) * self.samples

    def points(self) -> list[tuple[float, float]]:
        """The cases ``(beta_deg, phi_deg)``."""
        return list(self.cases)

    def tasks(self) -> list[Task]:
        """Every episode, case by case."""
        return [Task(b, f, s) for b, f in self.cases for s in range(self.samples)]

    def to_dict(self) -> dict[str, Any]:
        """The spec as stored in ``sweep.json`` (JSON types only)."""
        return {"kind": "cases"} | json.loads(json.dumps(asdict(self)))


#: Either kind of run.
Spec = SweepSpec | CaseSpec
