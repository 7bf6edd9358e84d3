"""What ``pushsafe learn`` believes before it reads a log: the prior, with a reason per number.

Quantities learned (names as in the uncertainty file where it has them):

``thrust_scale``
    The rotor thrust ceiling as a share of the platform file's ``T_max``
    (``thrust.max_per_rotor``). Default ``truncnorm(mean 1, std 0.15)``: the
    platform's ``T_max`` comes from the hover throttle read as proportional to
    thrust, and real ESC/propeller curves and battery sag move the top end by
    tens of percent (the same reason and spread as ``[thrust_scale]`` in the
    shipped uncertainty file). Cut below at 2 % above the ceiling that just
    hovers (``G_t / (n T_max)``: a vehicle that flew cannot be weaker) and
    above at 1.5 (the largest factor the sampling layer accepts).
``thrust_curve``
    ``k`` of ``T / T_max = (1 - k) u + k u^2`` (PX4's ``THR_MDL_FAC``).
    Default ``uniform(0, 1)``: the whole range the model allows, no preference
    (a thrust-stand curve, where one exists, belongs in a prior file).
``com_offset_y``
    The vehicle's CoM offset along body ``y`` towards the surface, m.
    Default ``truncnorm(mean = the platform's, std 0.01, +-0.04 around it)``:
    the battery strap and the link's mount move the CoM by millimetres (the
    uncertainty file says 5 mm); the prior is twice as wide because a learning
    prior should not decide what the logs can measure, and cut at 4 cm (a
    battery moved by its own width).
``command_noise``, ``window_thrust``, ``window_torque``
    The noise model (normalised command units): each rotor's median command
    scatters about the model's with ``command_noise``; on top, each window's
    commands are off the statics' together, by an offset common to every rotor
    (``window_thrust``: a vertical acceleration, a gust, battery sag) and by one
    along the roll-torque direction (``window_torque``, the largest on the
    rotors farthest from the roll axis: the tip's friction moment, a link not
    exactly where the file says). Default ``loguniform(1e-4, 0.05)`` each: a
    scale prior over more than two decades, from a simulator's residuals
    (below 1e-3) to 5 % of full command (battery sag over a campaign, gusts:
beyond that the statics are not what the logs measure).
``model_error``
    What more windows cannot average away: each rotor's command is off the
    statics' by one offset shared by every window of a kind (one for the hover
    windows, one for the contact windows: a link or a mass not quite what the
    file says, the approach's dynamics inside a hover window, a propeller's
    inflow near the surface, the tip's friction in a push). Learned, default
    ``loguniform(5e-4, 0.03)`` (to twice the largest of the effects below): a real
    vehicle's statics miss by a few tenths
    of a percent to a few percent (a 1 cm error in a lever moves a share by
    about 1 %; ground effect adds about 1.6 % thrust at two propeller radii
    from a surface, Cheeseman and Bennett 1955). It is partly confounded with
    the ceiling, the curve and the CoM offset: its posterior widens the others'
    intervals by what the logs cannot separate. A number measured on this
    project's simulator is not a reason for a real vehicle's prior; a prior
    file may fix it (0 is allowed: independent windows).
``rotor_spread`` and ``rotor_1`` .. ``rotor_n``
    Each rotor's ceiling: the common one (``thrust_scale``) times
    ``exp(rotor_spread (rotor_i - mean_j rotor_j))``, the ``rotor_i``
    standard normal (cut at 4) and ``rotor_spread`` the rotors' spread of
    log-ceilings, learned (default ``truncnorm(0, 0.04, 0.002 .. 0.3)``: rotors of
    one batch differ by a few percent on a thrust stand; a chipped propeller or a
    tired motor, 10-20 % down, lies in the tail the logs can reach). Hover
    windows, where the rotors share the load the statics say, measure their
    ratios; pushes load them unevenly and tell them apart from the CoM offset.
    ``rotor_i`` past the platform's rotor count are fixed at 0.
``sag``
    The share of every rotor's ceiling a battery loses from full to empty (the
    platform file's ``thrust.sag``): a flight at charge ``c`` (1 full, 0 empty, as
    ``campaign.csv`` records it) has the ceiling ``thrust_scale (1 - sag (1 - c))``,
    ``thrust_scale`` the full battery's. Learned only where some flight carries its
    charge (else fixed at 0: the ceiling is the flights' own). Default ``truncnorm(mean
    0.1, std 0.1, 0 .. 0.5)``: a LiPo pack loses roughly 5-15 % of a rotor's static
    thrust at full command from full charge (4.2 V per cell) to storage voltage (about
    3.8 V): the motor's speed at full command follows the voltage and static thrust its
    square. Towards the landing voltage (about 3.5 V per cell, under load lower) it loses
    more, up to about a third; 0 is a tethered or regulated supply; 0.5 is the platform
    file's bound.

A prior file (``--prior FILE.toml``) replaces any of them; each table names
one quantity and its distribution (``uniform``: low, high; ``truncnorm``:
mean, std, low, high; ``loguniform``: low, high; ``fixed``: value, which
takes the quantity out of the fit)::

    [thrust_curve]    # from a thrust stand
    dist = "truncnorm"
    mean = 0.35
    std = 0.05
    low = 0.0
    high = 1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy import stats

from .._util import read_toml
from ..errors import PushsafeError
from ..platform import Platform
from ..sampling import dist_params

__all__ = [
    "CEILING_MAX",
    "MAX_ROTORS",
    "PARAMETERS",
    "ROTOR_FACTORS",
    "SCALES",
    "Prior",
    "PriorError",
    "PriorTerm",
    "default_prior",
    "hover_bound",
    "load_prior",
]

#: Most rotors a vehicle may have (PX4's ``actuator_motors`` carries 12).
MAX_ROTORS = 12
#: Each rotor's standardised log-ceiling (see ``rotor_spread`` in the module docstring).
ROTOR_FACTORS = tuple(f"rotor_{i}" for i in range(1, MAX_ROTORS + 1))
#: The learned quantities, in the order of every parameter vector (rotors past the
#: platform's count are fixed at 0 and take no part).
PARAMETERS = (
    "thrust_scale",
    "thrust_curve",
    "com_offset_y",
    "command_noise",
    "window_thrust",
    "window_torque",
    "model_error",
    "rotor_spread",
    *ROTOR_FACTORS,
    "sag",
)
#: The scale parameters (of the noise model and the rotors' spread), fitted in log space.
SCALES = ("command_noise", "window_thrust", "window_torque", "model_error", "rotor_spread")

#: The largest ceiling, as a share of the platform file's ``T_max``, that any prior may allow
#: (the largest factor the sampling layer accepts).
CEILING_MAX = 1.5

#: quantity -> (unit, the allowed support, description)
_LIMITS: dict[str, tuple[str, tuple[float, float], str]] = {
    "thrust_scale": ("ratio", (0.0, CEILING_MAX), "rotor thrust ceiling over the platform's T_max"),
    "thrust_curve": ("1", (0.0, 1.0), "k of T/T_max = (1 - k) u + k u^2"),
    "com_offset_y": ("m", (-0.1, 0.1), "CoM offset along body y, towards the surface"),
    "command_noise": ("1", (1e-6, 1.0), "std of one rotor's median command about the model"),
    "window_thrust": ("1", (1e-6, 1.0), "std of a window's common offset of every command"),
    "window_torque": ("1", (1e-6, 1.0), "std of a window's roll-torque offset of the commands"),
    "model_error": ("1", (0.0, 1.0), "std of each rotor's offset shared by every window"),
    "rotor_spread": ("1", (0.0, 1.0), "std of the rotors' log-ceilings about the common one"),
    **{
        name: ("1", (-10.0, 10.0), f"rotor {name[6:]}'s log-ceiling in units of rotor_spread")
        for name in ROTOR_FACTORS
    },
    "sag": ("1", (0.0, 0.5), "share of the ceiling a battery loses from full to empty"),
}

_DIST_KEYS = {
    "uniform": ("low", "high"),
    "truncnorm": ("mean", "std", "low", "high"),
    "loguniform": ("low", "high"),
    "fixed": ("value",),
}


class PriorError(PushsafeError):
    """A prior description is invalid."""


@dataclass(frozen=True)
class PriorTerm:
    """One quantity's prior distribution.

    Attributes
    ----------
    name : str
        One of :data:`PARAMETERS`.
    dist : str
        ``uniform``, ``truncnorm``, ``loguniform`` or ``fixed``.
    params : tuple of (str, float)
        The distribution's parameters (units of the quantity).
    reason : str
        Why these numbers.
    """

    name: str
    dist: str
    params: tuple[tuple[str, float], ...]
    reason: str = ""

    def p(self, key: str) -> float:
        """Parameter ``key``."""
        return self._params[key]

    @cached_property
    def _params(self) -> dict[str, float]:
        return dict(self.params)

    @property
    def fixed(self) -> bool:
        """Whether the quantity is not fitted (``dist = "fixed"``)."""
        return self.dist == "fixed"

    @property
    def support(self) -> tuple[float, float]:
        """``(low, high)``; a fixed value gives ``(value, value)``."""
        if self.fixed:
            v = self.p("value")
            return v, v
        return self.p("low"), self.p("high")

    @cached_property
    def _frozen(self):
        lo, hi = self.support
        if self.dist == "uniform":
            return stats.uniform(lo, hi - lo)
        if self.dist == "loguniform":
            return stats.loguniform(lo, hi)
        mu, sd = self.p("mean"), self.p("std")
        return stats.truncnorm((lo - mu) / sd, (hi - mu) / sd, loc=mu, scale=sd)

    def logpdf(self, x: np.ndarray) -> np.ndarray:
        """Log density at ``x`` (``-inf`` outside the support); 0 for a fixed value.

        The closed forms (the same numbers as ``scipy.stats``' ``logpdf``, without
        its per-call checks: the fit calls this thousands of times).
        """
        x = np.asarray(x, float)
        if self.fixed:
            return np.zeros_like(x)
        lo, hi = self.support
        inside = (x >= lo) & (x <= hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.dist == "uniform":
                v = np.full_like(x, -math.log(hi - lo))
            elif self.dist == "loguniform":
                v = -np.log(x) - math.log(math.log(hi / lo))
            else:
                mu, sd = self._params["mean"], self._params["std"]
                v = self._normal_const - 0.5 * ((x - mu) / sd) ** 2
        return np.where(inside, v, -np.inf)

    @cached_property
    def _normal_const(self) -> float:
        """``-log(std sqrt(2 pi) Z)``, ``Z`` the normal mass inside ``[low, high]``."""
        lo, hi = self.support
        mu, sd = self.p("mean"), self.p("std")
        mass = float(stats.norm.cdf(hi, mu, sd) - stats.norm.cdf(lo, mu, sd))
        return -math.log(self.p("std") * math.sqrt(2 * math.pi) * mass)

    def rvs(self, size: int, rng: np.random.Generator) -> np.ndarray:
        """``size`` draws."""
        if self.fixed:
            return np.full(size, self.p("value"))
        return np.asarray(self._frozen.rvs(size=size, random_state=rng), float)

    def mean(self) -> float:
        """The distribution's mean."""
        return self.p("value") if self.fixed else float(self._frozen.mean())

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        """Central interval holding ``level`` of the mass."""
        if self.fixed:
            v = self.p("value")
            return v, v
        lo, hi = self._frozen.interval(level)
        return float(lo), float(hi)

    def describe(self) -> str:
        """``thrust_curve: uniform(low = 0, high = 1)``."""
        args = ", ".join(f"{k} = {v:g}" for k, v in self.params)
        return f"{self.name}: {self.dist}({args}) {_LIMITS[self.name][0]}"


@dataclass(frozen=True)
class Prior:
    """The prior of every learned quantity (one :class:`PriorTerm` each, :data:`PARAMETERS` order).

    Attributes
    ----------
    terms : tuple of PriorTerm
    source : str
        ``"default"`` or the prior file, with the quantities it replaced.
    """

    terms: tuple[PriorTerm, ...]
    source: str = "default"

    def term(self, name: str) -> PriorTerm:
        """The term of quantity ``name``."""
        return next(t for t in self.terms if t.name == name)

    @property
    def free(self) -> tuple[str, ...]:
        """The fitted quantities (not ``fixed``), in :data:`PARAMETERS` order."""
        return tuple(t.name for t in self.terms if not t.fixed)

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {
            "source": self.source,
            "quantities": {
                t.name: {"dist": t.dist, **dict(t.params), "reason": t.reason} for t in self.terms
            },
        }


def hover_bound(platform: Platform) -> float:
    """The ``thrust_scale`` at which every rotor at full thrust just carries the weight."""
    return platform.total_weight / (platform.n_rotors * platform.t_max)


def _com(platform: Platform) -> float:
    return float(getattr(platform, "com_offset", 0.0) or 0.0)


def default_prior(platform: Platform) -> Prior:
    """The stated default prior for ``platform`` (see the module docstring for the reasons)."""
    lo = round(1.02 * hover_bound(platform), 4)
    c0 = _com(platform)
    terms = (
        (
            PriorTerm(
                "thrust_scale",
                "truncnorm",
                (("mean", 1.0), ("std", 0.15), ("low", lo), ("high", CEILING_MAX)),
                "T_max from the hover throttle read as proportional; ESC/prop curves and battery "
                "sag move the top end by tens of percent (as the uncertainty file); at least "
                "2 % above the ceiling that just hovers",
            ),
            PriorTerm(
                "thrust_curve",
                "uniform",
                (("low", 0.0), ("high", 1.0)),
                "the whole range of PX4's THR_MDL_FAC, no preference",
            ),
            PriorTerm(
                "com_offset_y",
                "truncnorm",
                (("mean", c0), ("std", 0.01), ("low", c0 - 0.04), ("high", c0 + 0.04)),
                "battery strap and link mount move the CoM by millimetres; twice the uncertainty "
                "file's 5 mm so that the logs decide",
            ),
        )
        + tuple(
            PriorTerm(
                name,
                "loguniform",
                (("low", 1e-4), ("high", 0.05)),
                "a scale prior from a simulator's residuals to 5 % of full command",
            )
            for name in SCALES
            if name not in ("model_error", "rotor_spread")
        )
        + (
            PriorTerm(
                "model_error",
                "loguniform",
                (("low", 5e-4), ("high", 0.03)),
                "what the statics miss on a real vehicle, the same in every window of a kind: "
                "a mass, a link or an arm not quite the file's (a 1 cm error in the link's "
                "lever moves a rotor's share by about 1 %), the inflow a propeller gains near "
                "a surface (ground effect: about +1.6 % thrust at two radii, Cheeseman and "
                "Bennett 1955); a scale prior from a careful bench's 0.05 % to 3 %, twice the "
                "largest of these",
            ),
            PriorTerm(
                "rotor_spread",
                "truncnorm",
                (("mean", 0.0), ("std", 0.04), ("low", 0.002), ("high", 0.3)),
                "rotors of one batch differ by a few percent in static thrust on a thrust stand "
                "(std 0.04 of the log-ceiling); a chipped propeller or a tired motor, 10-20 % "
                "down, is in the tail the logs can reach; 0.3 (a rotor at 74 % or 135 % of the "
                "others) bounds a vehicle that still flies a campaign",
            ),
        )
        + tuple(
            PriorTerm(
                name,
                "truncnorm",
                (("mean", 0.0), ("std", 1.0), ("low", -4.0), ("high", 4.0)),
                "standardised: rotor i's ceiling is the common one times "
                "exp(rotor_spread (rotor_i - mean over the rotors))",
            )
            if i <= platform.n_rotors
            else PriorTerm(name, "fixed", (("value", 0.0),), "the platform has no such rotor")
            for i, name in enumerate(ROTOR_FACTORS, start=1)
        )
        + (
            PriorTerm(
                "sag",
                "truncnorm",
                (("mean", 0.1), ("std", 0.1), ("low", 0.0), ("high", 0.5)),
                SAG_REASON,
            ),
        )
    )
    return Prior(terms, "default")


#: Why the default prior of ``sag`` is what it is (see the module docstring).
SAG_REASON = (
    "a LiPo pack loses roughly 5-15 % of a rotor's static thrust at full command from full "
    "charge (4.2 V per cell) to storage voltage (about 3.8 V; speed follows the voltage, "
    "static thrust its square), more towards the landing voltage (about 3.5 V: up to a "
    "third); 0 a tethered or regulated supply; 0.5 the platform file's bound"
)


def _term(name: str, table, platform: Platform, source: str) -> PriorTerm:
    unit, (lo_ok, hi_ok), _ = _LIMITS[name]
    kind, params = dist_params(name, table, _DIST_KEYS, PriorError)
    if name == "thrust_scale":
        lo_ok = hover_bound(platform)
    if "std" in params and params["std"] <= 0:
        raise PriorError(f"{name}.std = {params['std']:g} {unit} must be > 0")
    if "low" in params and not params["low"] < params["high"]:
        raise PriorError(
            f"{name}: low = {params['low']:g} must be below high = {params['high']:g} {unit}"
        )
    if kind == "loguniform" and params["low"] <= 0:
        raise PriorError(f"{name}.low = {params['low']:g} {unit}: a loguniform needs low > 0")
    for k in ("low", "high", "value", "mean"):
        if k not in params:
            continue
        v = params[k]
        open_low = name == "thrust_scale" or (
            name in SCALES and name not in ("model_error", "rotor_spread")
        )
        too_low = v <= lo_ok if open_low else v < lo_ok
        if too_low or v > hi_ok:
            why = (
                f" (below {lo_ok:.4g} the rotors cannot carry the weight of {platform.name})"
                if name == "thrust_scale"
                else ""
            )
            bracket = "(" if open_low else "["
            raise PriorError(
                f"{name}.{k} = {v:g} {unit} is out of range; allowed "
                f"{bracket}{lo_ok:.4g}, {hi_ok:g}] {unit}{why}"
            )
    return PriorTerm(name, kind, tuple(params.items()), f"from {source}")


def load_prior(spec: str | Path | None, platform: Platform) -> Prior:
    """The default prior of ``platform``, with the tables of the file ``spec`` replacing terms.

    Raises
    ------
    PriorError
        One line naming the file and the table: unknown quantity, bad
        distribution or out-of-range value.
    """
    base = default_prior(platform)
    if spec is None:
        return base
    data, source = read_toml(spec, {}, "prior", PriorError)
    terms = list(base.terms)
    for name, table in data.items():
        if name not in PARAMETERS:
            raise PriorError(
                f"prior file {source}: unknown quantity [{name}]; allowed: {', '.join(PARAMETERS)}"
            )
        try:
            term = _term(name, table, platform, source)
        except PriorError as exc:
            raise PriorError(f"prior file {source}: {exc}", param="prior") from None
        terms[PARAMETERS.index(name)] = term
    if not data:
        raise PriorError(f"prior file {source}: names no quantity", param="prior")
    return replace(base, terms=tuple(terms), source=f"{source} ({', '.join(data)}; rest default)")
