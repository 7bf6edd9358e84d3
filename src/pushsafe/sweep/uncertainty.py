"""What is uncertain, and how: distributions read from a TOML file.

Each top-level table names one uncertain quantity and its distribution::

    [thrust_scale]          # factor on T_max (battery sag, prop wear)
    dist = "truncnorm"
    mean = 0.97
    std = 0.03
    low = 0.85
    high = 1.02

Distributions: ``normal`` (mean, std), ``uniform`` (low, high), ``truncnorm``
(mean, std, low, high: a normal cut to [low, high]) and ``fixed`` (value).
Quantities not named keep their nominal value. Every value is checked; a bad
entry is refused with one line naming the table, the key and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .._util import read_toml
from ..errors import PushsafeError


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
    "approach_speed": ("m/s", 0.3, (0.02, 2.0), "speed along the normal at contact"),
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
    approach_speed: float = 0.3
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
    """One quantity's distribution."""

    name: str
    dist: str
    params: tuple[tuple[str, float], ...]

    def p(self, key: str) -> float:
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
        for _ in range(10_000):
            x = rng.normal(mu, sd)
            if lo <= x <= hi:
                return float(x)
        return float(np.clip(mu, lo, hi))  # pragma: no cover - mass far outside [lo, hi]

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
        values = {}
        for d in sorted(self.distributions, key=lambda d: d.name):
            lo, hi = QUANTITIES[d.name][2]
            values[d.name] = float(np.clip(d.sample(rng), lo, hi))
        return Sample.nominal().replace(**values)

    def to_dict(self) -> dict:
        return {"source": self.source, "quantities": [d.describe() for d in self.distributions]}


def _number(table: dict, key: str, where: str) -> float:
    if key not in table:
        raise UncertaintyError(f"{where}: missing key {key}")
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise UncertaintyError(f"{where}.{key} = {v!r} is not a finite number")
    return float(v)


def uncertainty_from_dict(data: dict, source: str = "<dict>") -> Uncertainty:
    """Build and check an :class:`Uncertainty` from parsed TOML."""
    dists = []
    for name, table in data.items():
        if name not in QUANTITIES:
            raise UncertaintyError(
                f"unknown quantity [{name}]; allowed: {', '.join(sorted(QUANTITIES))}"
            )
        if not isinstance(table, dict):
            raise UncertaintyError(f"{name} must be a table [{name}] with a dist key")
        kind = table.get("dist")
        if kind not in _DIST_KEYS:
            raise UncertaintyError(f"{name}.dist = {kind!r}; allowed: {', '.join(_DIST_KEYS)}")
        keys = _DIST_KEYS[kind]
        extra = sorted(set(table) - set(keys) - {"dist"})
        if extra:
            raise UncertaintyError(
                f"unknown key {name}.{extra[0]} for dist = {kind!r}; allowed: {', '.join(keys)}"
            )
        params = {k: _number(table, k, name) for k in keys}
        unit, _, (lo, hi), _ = QUANTITIES[name]
        if "std" in params and params["std"] < 0:
            raise UncertaintyError(f"{name}.std = {params['std']:g} {unit} must be >= 0")
        if "low" in params and not params["low"] < params["high"]:
            raise UncertaintyError(
                f"{name}: low = {params['low']:g} must be below high = {params['high']:g} {unit}"
            )
        for k in ("mean", "value", "low", "high"):
            if k in params and not lo <= params[k] <= hi:
                raise UncertaintyError(
                    f"{name}.{k} = {params[k]:g} {unit} is out of range; "
                    f"allowed [{lo:g}, {hi:g}] {unit}"
                )
        dists.append(Distribution(name, kind, tuple(params.items())))
    return Uncertainty(tuple(dists), source)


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
