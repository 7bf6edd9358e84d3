"""Sampling: what is uncertain, and each episode's identity and random stream.

The layer under both the simulator (:mod:`pushsafe.sim`) and the sweeps
(:mod:`pushsafe.sweep`): a sweep episode, a calibration episode and
``pushsafe simulate`` all draw from here, so the same task at the same seed
is the same push wherever it flies.

**Episode identity.** Every episode is a :class:`Task` ``(beta0, phi0,
sample)``; its random stream (:func:`episode_rng`) is seeded from ``(seed,
beta0, phi0, sample)`` alone (NumPy ``SeedSequence``), so a result never
depends on scheduling, worker count or resumption. The sampled values are
drawn first from that stream (:func:`draw`), then the simulator draws the
rest of the episode's randomness from it.

**Uncertain quantities.** Each top-level table of an uncertainty file names
one uncertain quantity and its distribution::

    [thrust_scale]          # factor on T_max (battery sag, prop wear)
    dist = "truncnorm"
    mean = 0.97
    std = 0.03
    low = 0.85
    high = 1.02

Distributions: ``uniform`` (low, high), ``truncnorm`` (mean, std, low, high:
a normal cut to [low, high], drawn exactly by rejection), ``fixed`` (value)
and ``normal`` (mean, std). Every quantity here has a bounded physical range
(:data:`QUANTITIES`), and a sample is never clipped into it: a distribution
whose support leaves the range is refused, so ``normal`` (unbounded) is
refused with a hint to use ``truncnorm``. Quantities not named keep their
nominal value (:class:`Sample`). Every value is checked; a bad entry is
refused with one line naming the table, the key and what is allowed.

Examples
--------
>>> rng = episode_rng(3, Task(60.0, 10.0, 0))
>>> Uncertainty().sample(rng) == Sample.nominal()
True
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._util import read_toml
from .errors import PushsafeError

__all__ = [
    "QUANTITIES",
    "Distribution",
    "Sample",
    "Task",
    "Uncertainty",
    "UncertaintyError",
    "draw",
    "dist_params",
    "episode_rng",
    "load_uncertainty",
    "to_toml",
    "uncertainty_from_dict",
]


@dataclass(frozen=True)
class Task:
    """One episode: a planned operating point and the sample's number there.

    Attributes
    ----------
    beta_deg, phi_deg
        The planned operating point, degrees (magnitudes).
    sample
        The sample's number at this point, ``0 .. samples - 1``.
    """

    beta_deg: float
    phi_deg: float
    sample: int

    def key(self) -> tuple[float, float, int]:
        """``(beta_deg, phi_deg, sample)`` rounded so stored and planned tasks compare equal."""
        return (round(self.beta_deg, 9), round(self.phi_deg, 9), int(self.sample))


def episode_rng(seed: int, task: Task) -> np.random.Generator:
    """The random stream of one episode: a function of ``(seed, beta0, phi0, sample)`` only."""
    b, f, s = task.key()
    entropy = [int(seed), int(round(b * 1_000_000)), int(round(f * 1_000_000)), s]
    return np.random.default_rng(np.random.SeedSequence(entropy))


def draw(
    tasks: Iterable[Task], seed: int, uncertainty: Uncertainty
) -> Iterator[tuple[Task, np.random.Generator, Sample]]:
    """``(task, rng, sampled values)`` for each task, the values drawn first from its stream.

    Parameters
    ----------
    tasks
        The episodes.
    seed
        The seed of every episode's stream (with the task).
    uncertainty
        What to sample.
    """
    for t in tasks:
        rng = episode_rng(seed, t)
        yield t, rng, uncertainty.sample(rng)


class UncertaintyError(PushsafeError):
    """An uncertainty description is invalid."""


#: quantity -> (unit, nominal value, allowed range of samples, description)
QUANTITIES: dict[str, tuple[str, float, tuple[float, float], str]] = {
    "mass_scale": ("ratio", 1.0, (0.5, 2.0), "factor on the vehicle mass m_b"),
    "com_offset_y": ("m", 0.0, (-0.1, 0.1), "CoM offset along body y (towards the surface)"),
    "com_offset_z": ("m", 0.0, (-0.1, 0.1), "CoM offset along body z"),
    "thrust_scale": ("ratio", 1.0, (0.3, 1.5), "factor on T_max (battery sag, prop wear)"),
    "motor_time_constant": (
        "s",
        math.nan,
        (0.001, 0.5),
        "first-order motor lag (nominal: platform)",
    ),
    "attitude_bias_deg": ("deg", 0.0, (-10.0, 10.0), "roll estimation bias"),
    "attitude_noise_deg": ("deg", 0.0, (0.0, 5.0), "roll estimation noise (std)"),
    "surface_angle_error_deg": ("deg", 0.0, (-15.0, 15.0), "true minus planned beta0"),
    "friction": ("1", 1.2, (0.05, 3.0), "tip-surface friction coefficient"),
    "standoff": ("m", 0.05, (0.0, 0.5), "tip-board gap at the stand-off point (position control)"),
    "drag": ("N*s/m", 0.7, (0.0, 10.0), "linear (rotor) drag on the vehicle's translation"),
    "spring_damping": ("N*s/m", 35.0, (0.0, 500.0), "damping of the spring behind the tip"),
    "gust_std": ("N", 0.0, (0.0, 10.0), "std of a lateral gust force on the vehicle"),
}


@dataclass(frozen=True)
class Sample:
    """One episode's values of every quantity of :data:`QUANTITIES` (units there).

    Nominal where the uncertainty file leaves a quantity out; a NaN
    ``motor_time_constant`` means "the platform's own".
    """

    mass_scale: float = 1.0
    com_offset_y: float = 0.0
    com_offset_z: float = 0.0
    thrust_scale: float = 1.0
    motor_time_constant: float = math.nan
    attitude_bias_deg: float = 0.0
    attitude_noise_deg: float = 0.0
    surface_angle_error_deg: float = 0.0
    friction: float = 1.2
    standoff: float = 0.05
    drag: float = 0.7
    spring_damping: float = 35.0
    gust_std: float = 0.0

    @classmethod
    def nominal(cls) -> Sample:
        """Every quantity at its nominal value."""
        return cls(**{k: v[1] for k, v in QUANTITIES.items()})

    def as_dict(self) -> dict[str, float]:
        """``{quantity: value}`` in the order of :data:`QUANTITIES`."""
        return asdict(self)

    def replace(self, **values: float) -> Sample:
        """A copy with some quantities changed."""
        return type(self)(**(asdict(self) | values))


_DIST_KEYS = {
    "normal": ("mean", "std"),
    "uniform": ("low", "high"),
    "truncnorm": ("mean", "std", "low", "high"),
    "fixed": ("value",),
}


@dataclass(frozen=True)
class Distribution:
    """One quantity's distribution (``params`` in the units of :data:`QUANTITIES`)."""

    name: str
    dist: str
    params: tuple[tuple[str, float], ...]

    def p(self, key: str) -> float:
        """The parameter ``key`` (``"low"``, ``"mean"``, ...)."""
        return dict(self.params)[key]

    def sample(self, rng: np.random.Generator) -> float:
        """One draw (``truncnorm`` by rejection, which is exact)."""
        if self.dist == "fixed":
            return self.p("value")
        if self.dist == "uniform":
            return float(rng.uniform(self.p("low"), self.p("high")))
        if self.dist == "normal":
            return float(rng.normal(self.p("mean"), self.p("std")))
        lo, hi, mu, sd = self.p("low"), self.p("high"), self.p("mean"), self.p("std")
        for _ in range(100_000):
            x = rng.normal(mu, sd)
            if lo <= x <= hi:
                return float(x)
        raise UncertaintyError(  # pragma: no cover - refused when the file is read
            f"{self.name}: truncnorm has almost no mass in [{lo:g}, {hi:g}]"
        )

    def describe(self) -> str:
        unit = QUANTITIES[self.name][0]
        args = ", ".join(f"{k} = {v:g}" for k, v in self.params)
        return f"{self.name}: {self.dist}({args}) {unit}"


@dataclass(frozen=True)
class Uncertainty:
    """A set of uncertain quantities; the rest stay nominal."""

    distributions: tuple[Distribution, ...] = ()
    source: str = "<none>"

    def names(self) -> list[str]:
        return [d.name for d in self.distributions]

    def sample(self, rng: np.random.Generator) -> Sample:
        """Every quantity of :data:`QUANTITIES`: drawn if uncertain, else nominal.

        Draws happen in the sorted order of the names, so a sample depends only
        on the generator and the file, not on the file's table order.
        """
        values = {d.name: d.sample(rng) for d in sorted(self.distributions, key=lambda d: d.name)}
        return Sample.nominal().replace(**values)

    def get(self, name: str) -> Distribution | None:
        """The distribution of quantity ``name``, or None where it is nominal."""
        return next((d for d in self.distributions if d.name == name), None)

    def to_dict(self) -> dict:
        return {"source": self.source, "quantities": [d.describe() for d in self.distributions]}


def dist_params(
    name: str,
    table: Any,
    allowed: dict[str, tuple[str, ...]],
    error: type[PushsafeError] = UncertaintyError,
) -> tuple[str, dict[str, float]]:
    """``(dist, params)`` of one ``[name]`` table of a distribution file (uncertainty or prior).

    ``dist`` must be a key of ``allowed`` and the table must hold exactly that
    distribution's keys, each a finite number; otherwise ``error`` says which.
    """
    if not isinstance(table, dict):
        raise error(f"{name} must be a table [{name}] with a dist key")
    kind = table.get("dist")
    if kind not in allowed:
        raise error(f"{name}.dist = {kind!r}; allowed: {', '.join(allowed)}")
    keys = allowed[kind]
    extra = sorted(set(table) - set(keys) - {"dist"})
    if extra:
        raise error(
            f"unknown key {name}.{extra[0]} for dist = {kind!r}; allowed: {', '.join(keys)}"
        )
    params = {}
    for key in keys:
        if key not in table:
            raise error(f"{name}: missing key {key}")
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise error(f"{name}.{key} = {v!r} is not a finite number")
        params[key] = float(v)
    return kind, params


def uncertainty_from_dict(data: dict, source: str = "<dict>") -> Uncertainty:
    """Build and check an :class:`Uncertainty` from parsed TOML."""
    dists = []
    for name, table in data.items():
        if name not in QUANTITIES:
            raise UncertaintyError(
                f"unknown quantity [{name}]; allowed: {', '.join(sorted(QUANTITIES))}"
            )
        kind, params = dist_params(name, table, _DIST_KEYS)
        unit, _, (lo, hi), _ = QUANTITIES[name]
        if "std" in params and params["std"] < 0:
            raise UncertaintyError(f"{name}.std = {params['std']:g} {unit} must be >= 0")
        if "low" in params and not params["low"] < params["high"]:
            raise UncertaintyError(
                f"{name}: low = {params['low']:g} must be below high = {params['high']:g} {unit}"
            )
        if kind == "normal":
            raise UncertaintyError(
                f'{name}: dist = "normal" is unbounded but {name} must stay in '
                f'[{lo:g}, {hi:g}] {unit}; use dist = "truncnorm" with low and high '
                "(samples are never clipped)"
            )
        if kind == "truncnorm" and params["std"] > 0:
            # at least 1e-4 of the normal's mass inside [low, high] (rejection sampling)
            zl = (params["low"] - params["mean"]) / params["std"]
            zh = (params["high"] - params["mean"]) / params["std"]
            if _phi(zh) - _phi(zl) < 1e-4:
                raise UncertaintyError(
                    f"{name}: truncnorm mean = {params['mean']:g}, std = {params['std']:g} "
                    f"leaves almost nothing in [{params['low']:g}, {params['high']:g}] {unit}"
                )
        for k in ("mean", "value", "low", "high"):
            if k in params and not lo <= params[k] <= hi:
                raise UncertaintyError(
                    f"{name}.{k} = {params[k]:g} {unit} is out of range; "
                    f"allowed [{lo:g}, {hi:g}] {unit}"
                )
        dists.append(Distribution(name, kind, tuple(params.items())))
    return Uncertainty(tuple(dists), source)


def _phi(z: float) -> float:
    """Standard normal CDF."""
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


def to_toml(u: Uncertainty, notes: dict[str, str] | None = None, header: str = "") -> str:
    """An uncertainty file (TOML) for ``u``, readable by :func:`load_uncertainty`.

    ``notes`` adds a comment line above a quantity's table.
    """
    lines = [f"# {x}" for x in header.splitlines()] if header else []
    for d in u.distributions:
        lines.append("")
        if notes and d.name in notes:
            lines += [f"# {x}" for x in notes[d.name].splitlines()]
        lines.append(f"[{d.name}]")
        lines.append(f'dist = "{d.dist}"')
        lines += [f"{k} = {v!r}" for k, v in d.params]
    return "\n".join(lines).lstrip("\n") + "\n"


PRESET = "default"


def load_uncertainty(spec: str | Path | None = None) -> Uncertainty:
    """Load an uncertainty file, or the shipped ``default`` description when ``spec`` is None."""
    data, source = read_toml(
        PRESET if spec is None else spec,
        {PRESET: "uncertainty-default.toml"},
        "uncertainty",
        UncertaintyError,
    )
    try:
        return uncertainty_from_dict(data, source)
    except UncertaintyError as exc:
        raise UncertaintyError(f"uncertainty file {source}: {exc}") from None
