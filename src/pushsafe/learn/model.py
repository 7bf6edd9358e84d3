"""Learn the vehicle from its flights: the forward model, the posterior, the predictions.

This module holds :func:`learn` and :func:`prior_vehicle`; the ideas they join are in
:mod:`.forward` (the forward model), :mod:`.likelihood` (windows and outcomes),
:mod:`.sampler` (the posterior's draws) and :mod:`.result` (:class:`LearnedVehicle`).

Forward model
-------------
For a ceiling ``T_max = s T_max0`` (``T_max0`` the platform file's), a thrust
curve ``k`` and a CoM offset ``c`` along body ``y`` towards the surface, a
window of a flight at surface angle ``beta`` predicts rotor ``i``'s command

    u_i = g_k^-1(t_i(beta, phi; c) / T_max),   g_k(u) = (1 - k) u + k u^2,

with ``t_i`` the statics' rotor thrusts (:func:`pushsafe.statics.equilibrium`
of the platform with ``com_offset = c``). A contact window is taken at the
planned roll, the controller's reference whose feed-forward sets the total
thrust, when its measured roll is within :data:`.forward.ROLL_TOLERANCE_DEG` of it
(else at its measured roll); a hover window is the statics with no contact
force: roll 0 with the link locked at ``alpha0 = beta0 - phi0``, i.e. the
point ``(alpha0, 0)``. Where flights carry their battery's charge ``c``, each flight's
ceilings are ``1 - sag (1 - c)`` of the full battery's, ``sag`` learned.

What is not used
----------------
A flight whose case lies outside the model's domain, or whose logs' roll in contact is
another case's (:func:`.forward.flight_unused`), gets one note and adds nothing.

Likelihood and posterior
------------------------
The likelihood of the flown windows and outcomes is described in :mod:`.likelihood`,
the sampler (sequential Monte Carlo, tempered from the prior) in :mod:`.sampler`;
each is stated there once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ..errors import PushsafeError
from ..outcomes import Outcome
from ..platform import Platform
from ..statics import check_model, domain
from .flights import MAX_FLIGHTS, Flight, WindowSettings, flight_charges, read_windows
from .forward import (
    COM_GRID,
    _design,
    _window_point,
    _window_used,
    curve_command,
    flight_unused,
    roll_direction,
)
from .forward import _Design as _Design
from .headroom import Headroom
from .likelihood import _Likelihood as _Likelihood
from .likelihood import _Space, battery_factor, ceilings
from .prior import Prior, PriorTerm, default_prior
from .result import CasePrediction, LearnedVehicle, Quantity, WindowFit, shortest_interval
from .sampler import POSTERIOR_DRAWS, _posterior

__all__ = [
    "MAX_OUTCOME_POINTS",
    "CasePrediction",
    "LearnedVehicle",
    "Quantity",
    "WindowFit",
    "curve_command",
    "learn",
    "prior_vehicle",
    "roll_direction",
    "shortest_interval",
]


#: The most distinct outcome points (case or roll reached, headroom, level and charge) one
#: learning takes: outcomes at one point are one term with their counts, but each distinct
#: point is evaluated at every particle in every step (about 37 s for 1,000 on this
#: project's 2-core machine; memory stays flat, :data:`.forward.CHUNK_VALUES`).
MAX_OUTCOME_POINTS = 1000


# -- learning ------------------------------------------------------------------------
def learn(
    flights: Sequence[Flight],
    platform: Platform,
    prior: Prior | None = None,
    *,
    headroom: Headroom | float = 0.05,
    model: str = "consistent",
    settings: WindowSettings | None = None,
    seed: int = 0,
) -> LearnedVehicle:
    """The posterior over the vehicle's ceiling, curve, CoM offset and noise (module docstring).

    Parameters
    ----------
    flights
        The flown cases; logs not yet read are read here (:func:`.flights.read_windows`).
    platform
        The belief: masses, geometry and the ``T_max`` the ceiling is a share of.
    prior
        Default :func:`~.prior.default_prior` of ``platform``.
    headroom
        A :class:`~.headroom.Headroom` (measured) or one value for every case.
    model
        The statics' per-rotor model.
    settings
        How windows are read from the logs.
    seed
        Seed of the sampler (same flights and seed, same posterior).

    Raises
    ------
    PushsafeError
        No flights; a log that cannot be read (``InputFileError``).
    """
    check_model(model)
    if not flights:
        raise PushsafeError(
            "flights: none given; learning needs at least one flown case", param="flights"
        )
    if seed < 0:
        raise PushsafeError(f"seed = {seed}: must be >= 0", param="seed")
    if len(flights) > MAX_FLIGHTS:
        where, param = _source(flights)
        raise PushsafeError(
            f"{where}: {len(flights):,} flights; at most {MAX_FLIGHTS:,}", param=param
        )
    prior = prior or default_prior(platform)
    hr = headroom if isinstance(headroom, Headroom) else Headroom.given(float(headroom))
    flights = tuple(read_windows(f, platform, settings) for f in flights)
    t0 = time.perf_counter()
    notes: list[tuple[str, str]] = []  # (the flight's label or "", what is said of it)
    unused = [flight_unused(fl) for fl in flights]
    for fl, why in zip(flights, unused, strict=True):
        if why:
            notes.append((fl.label, why))
    used = [fl for fl, why in zip(flights, unused, strict=True) if not why]
    charge, charge_how = flight_charges(flights)
    charge = np.array([c for c, why in zip(charge, unused, strict=True) if not why], float)
    prior = _sag_prior(prior, platform, charge, notes, charge_how)
    text: list[str] = []
    prior = _px4_curve_prior(prior, used, text)
    notes += [("", t) for t in text]
    c_lo, c_hi = prior.term("com_offset_y").support
    c_grid = np.array([c_lo]) if c_lo == c_hi else np.linspace(c_lo, c_hi, COM_GRID)
    if not hasattr(platform, "com_offset") and not prior.term("com_offset_y").fixed:
        notes.append(
            ("", "this pushsafe's statics have no CoM offset: com_offset_y is the prior's")
        )

    wpts, umeas, kinds, wcharge = [], [], [], []
    for fl, ch in zip(used, charge, strict=True):
        for w in fl.windows or ():
            if _window_used(fl, w):
                wpts.append(_window_point(fl, w))
                umeas.append(w.u)
                kinds.append(w.kind)
                wcharge.append(ch)
    # outcomes at one point (case, headroom, level and charge alike) are one term: counts
    terms: dict[tuple, list[int]] = {}
    for fl, ch in zip(used, charge, strict=True):
        b, f = math.radians(fl.case.beta_deg), math.radians(fl.case.phi_deg)
        sat = fl.saturation
        at_charge = None if not math.isfinite(ch) else float(ch)
        if fl.aborted:  # a censored observation: the level was reached at that roll
            why = _abort_unusable(fl, b)
            if why:
                notes.append((fl.label, f"aborted, {why}: its abort is not used"))
                continue
            fa = math.radians(fl.aborted_at_phi_deg)
            room = hr.at(fl.beta_deg, fl.aborted_at_phi_deg, platform.n_rotors)[0]
            key = ((fl.side * b, fl.side * fa), tuple(room), float(fl.guard_level), at_charge)
            terms.setdefault(key, [0, 0])[0] += 1
            continue
        if fl.outcome is Outcome.FAILED and sat is False:
            notes.append(
                (fl.label, f"failed ({fl.reason}), not a saturation: says nothing of the ceiling")
            )
            continue
        if fl.outcome is Outcome.FAILED and sat is None:
            notes.append((fl.label, "failed with no reason given: taken as a saturation"))
        room = hr.at(fl.beta_deg, fl.phi_deg, platform.n_rotors)[0]
        key = ((fl.side * b, fl.side * f), tuple(room), math.nan, at_charge)
        terms.setdefault(key, [0, 0])[0 if fl.outcome is Outcome.FAILED else 1] += 1
    n = platform.n_rotors
    keys = list(terms)
    if len(keys) > MAX_OUTCOME_POINTS:
        where, param = _source(flights)
        raise PushsafeError(
            f"{where}: outcomes at {len(keys):,} distinct points (case or roll reached, "
            f"headroom, battery charge); at most {MAX_OUTCOME_POINTS:,}: each costs the "
            "sampler about 0.04 s on two cores (repeats of one point cost nothing)",
            param=param,
        )
    counts = np.array([terms[k] for k in keys], float).reshape(-1, 2)
    n_outcomes = int(counts.sum())
    lik = _Likelihood(
        platform.t_max,
        roll_direction(platform),
        _design(platform, wpts, c_grid, model),
        np.array(umeas, float).reshape(-1, n),
        tuple(np.flatnonzero(np.array(kinds) == k) for k in sorted(set(kinds))),
        _design(platform, [k[0] for k in keys], c_grid, model),
        np.array([k[1] for k in keys], float).reshape(-1, n),
        counts[:, 0],
        counts[:, 1],
        hr.std,
        np.array([k[2] for k in keys], float),
        np.array(wcharge, float),
        np.array([math.nan if k[3] is None else k[3] for k in keys], float),
    )
    text = []
    lik = _with_px4_hover(lik, platform, used, charge, c_grid, model, text)
    notes += [("", t) for t in text]
    space = _Space(prior)
    rng = np.random.default_rng(seed)
    draws, ess, sampler = _posterior(lik, space, rng)
    if not wpts:
        notes.append(
            ("", "no window with motor commands: the outcomes alone speak (a wide posterior)")
        )
    seconds = time.perf_counter() - t0
    points = f" at {len(keys)} distinct point(s)" if len(keys) < n_outcomes else ""
    method = (
        "statics forward model (u_i = g_k^-1(t_i / T_max,i), each rotor's own ceiling"
        + (", on its flight's battery: times 1 - sag (1 - charge)" if _sag_learned(prior) else "")
        + ") against the median logged command of "
        f"each rotor in {len(wpts)} window(s) (Gaussian, noise learned) and {n_outcomes} "
        f"outcome(s){points} (probit on the critical rotor's command against g_k^-1(1 - o); "
        "a guard's abort censored at its roll, against g_k^-1(g_k(L) - o)); "
        f"{sampler}; effective sample size {ess:.0f}"
    )
    at = _lowest_charge(charge) if _sag_learned(prior) else None
    lv = LearnedVehicle(
        platform, prior, hr, model, flights, draws, ess, method, seconds, (), seed, at
    )
    return replace(lv, notes=tuple(_grouped_notes(notes) + _what_not_told(lv)))


def _source(flights) -> tuple[str, str | None]:
    """What to name in a message of the flights as a whole, and its parameter: the file
    whose rows they are (``flights file F``), else ``flights``."""
    heads = {f.label.rpartition(": row ")[0] for f in flights}
    if len(heads) == 1 and next(iter(heads)):
        return heads.pop(), None
    return "flights", "flights"


def _lowest_charge(charge: np.ndarray) -> float:
    """The charge the predictions assume: the lowest a flight flew at (1 without any)."""
    c = np.asarray(charge, float)
    c = c[np.isfinite(c)]
    return float(np.min(c)) if c.size else 1.0


def _sag_learned(prior: Prior) -> bool:
    term = prior.term("sag")
    return not (term.fixed and term.p("value") == 0.0)


def _sag_prior(prior: Prior, platform: Platform, charge: np.ndarray, notes, how: str) -> Prior:
    """The prior of ``sag`` as the flights allow: fixed at 0 where no flight carries its
    battery's charge (nothing changes: the ceiling is the flights' own)."""
    have = np.isfinite(charge)
    term = prior.term("sag")
    if not np.any(have):
        if term.fixed and term.p("value") == 0.0:
            return prior
        if term != default_prior(platform).term("sag"):  # a prior file's: say why it is unused
            notes.append(("", "sag: no flight carries its battery's charge: not learned"))
        new = PriorTerm(
            "sag",
            "fixed",
            (("value", 0.0),),
            "no flight carries its battery's charge: not learned (the ceiling is the flights')",
        )
        terms = tuple(new if t.name == "sag" else t for t in prior.terms)
        return replace(prior, terms=terms)
    notes.append(("", f"battery: {int(np.sum(have))} flight(s) carry their charge; {how}"))
    if not np.all(have):
        notes.append(
            (
                "",
                f"battery: {int(np.sum(~have))} flight(s) carry no charge: taken on a full battery",
            )
        )
    return prior


def _grouped_notes(notes: Sequence[tuple[str, str]], show: int = 3) -> list[str]:
    """One line per thing said, naming the flights it is said of once: ``label: text``, the
    labels of the same file's rows merged (``rows 1, 2, 3 and 997 more``); a note without a
    label is its text."""
    by: dict[str, list[str]] = {}
    for label, text in notes:
        by.setdefault(text, [])
        if label and label not in by[text]:
            by[text].append(label)
    out = []
    for text, labels in by.items():
        out.append(f"{_labels(labels, show)}: {text}" if labels else text)
    return out


def _labels(labels: list[str], show: int) -> str:
    heads = [lab.rpartition(": row ") for lab in labels]
    more = len(labels) - show
    if len(labels) > 1 and all(h[1] and h[0] == heads[0][0] for h in heads):
        rows = ", ".join(h[2] for h in heads[:show])
        tail = f" and {more} more" if more > 0 else ""
        return f"{heads[0][0]}: rows {rows}{tail}"
    tail = f" and {more} more" if more > 0 else ""
    return "; ".join(labels[:show]) + tail


def _abort_unusable(fl, beta: float) -> str:
    """Why an aborted flight's abort cannot be used ('' when it can)."""
    if fl.aborted_at_phi_deg is None:
        return "the roll it reached is not recorded (aborted_at_phi_deg)"
    if fl.guard_level is None:
        return "its abort level is not recorded (guard_level)"
    if fl.aborted_at_phi_deg > fl.case.phi_deg + 0.5:
        return (
            f"the roll it reached, {fl.aborted_at_phi_deg:g} deg, lies beyond the case's "
            f"{fl.case.phi_deg:g} deg"
        )
    if not bool(domain(beta, math.radians(fl.aborted_at_phi_deg))[3]):
        return "the roll it reached lies outside the model's domain"
    return ""


def prior_vehicle(
    platform: Platform,
    prior: Prior | None = None,
    *,
    headroom: Headroom | float = 0.05,
    model: str = "consistent",
    seed: int = 0,
) -> LearnedVehicle:
    """What is known before any flight: a :class:`LearnedVehicle` whose draws are the prior's.

    Its :meth:`~LearnedVehicle.predict` is the prediction a campaign makes of
    its first case (nothing flown yet); :func:`learn` with flights replaces it.
    """
    check_model(model)
    if seed < 0:
        raise PushsafeError(f"seed = {seed}: must be >= 0", param="seed")
    prior = prior or default_prior(platform)
    prior = _sag_prior(prior, platform, np.zeros(0), [], "")  # no flight, no charge
    hr = headroom if isinstance(headroom, Headroom) else Headroom.given(float(headroom))
    draws = _Space(prior).prior_draws(POSTERIOR_DRAWS, np.random.default_rng(seed))
    method = f"the prior alone ({POSTERIOR_DRAWS} draws): no flight yet"
    return LearnedVehicle(
        platform, prior, hr, model, (), draws, float(POSTERIOR_DRAWS), method, 0.0, (), seed
    )


#: The spread of PX4's hover thrust estimate as evidence on the ceiling (normalised thrust):
#: its estimator settles within a few thousandths (``hover_thrust_var``), and a flight's
#: estimate moves with the battery and the air by about a percent.
PX4_HOVER_STD = 0.01


def _px4_curve_prior(prior: Prior, flights, notes: list[str]) -> Prior:
    """The thrust curve as PX4 was configured, where the logs say and the prior is the default.

    A ``THR_MDL_FAC`` above 0 is a setting a team made (from a thrust stand or PX4's
    guide): the default uniform prior of ``thrust_curve`` becomes a truncated normal about
    it (std 0.05, for what that setting misses). 0 is PX4's default (not configured) and
    says nothing: the prior stays.
    """
    facs = sorted(
        {f.px4["thr_mdl_fac"] for f in flights if f.px4 and f.px4["thr_mdl_fac"] is not None}
    )
    if not facs:
        return prior
    term = prior.term("thrust_curve")
    if len(facs) > 1:
        notes.append(
            f"the logs' THR_MDL_FAC differ ({', '.join(f'{v:g}' for v in facs)}): not used"
        )
        return prior
    fac = facs[0]
    if fac <= 0:
        notes.append("THR_MDL_FAC = 0 in the logs (PX4's default, the curve not configured): "
                     "thrust_curve keeps its prior")  # fmt: skip
        return prior
    if term.dist != "uniform" or term.support != (0.0, 1.0):
        notes.append(f"THR_MDL_FAC = {fac:g} in the logs; the prior file's thrust_curve is kept")
        return prior
    new = PriorTerm(
        "thrust_curve",
        "truncnorm",
        (("mean", fac), ("std", 0.05), ("low", 0.0), ("high", 1.0)),
        f"the logs' THR_MDL_FAC = {fac:g}: the curve PX4 was configured with; 0.05 for what "
        "that setting misses",
    )
    notes.append(f"thrust_curve: prior about the logs' THR_MDL_FAC = {fac:g} (std 0.05)")
    terms = tuple(new if t.name == "thrust_curve" else t for t in prior.terms)
    return replace(prior, terms=terms, source=f"{prior.source}; thrust_curve from THR_MDL_FAC")


def _with_px4_hover(lik, platform, flights, charge, c_grid, model, notes: list[str]):
    """``lik`` with PX4's hover thrust estimate of each flight that has no hover window.

    PX4's ``hover_thrust`` is the collective thrust set-point in steady hover, in its own
    thrust units (before its thrust model ``f = THR_MDL_FAC``): the model's is the mean over
    the rotors of ``f u_i^2 + (1 - f) u_i`` with ``u_i`` each rotor's hover command
    (the hover point of :mod:`.forward`, on the flight's battery), compared with a Gaussian
    of :data:`PX4_HOVER_STD`. A flight with hover windows already tells it: not used twice.
    """
    pts, obs, facs, chs = [], [], [], []
    for fl, ch in zip(flights, charge, strict=True):
        px = fl.px4 or {}
        h = px.get("hover_thrust")
        if h is None:
            continue
        has_hover = any(w.kind == "hover" for w in fl.windows or ())
        notes.append(
            f"{fl.label}: PX4's hover thrust estimate {h:.3f}"
            + (" (its hover windows tell the same; not used twice)" if has_hover else " (used)")
        )
        if has_hover:
            continue
        alpha0 = math.radians(abs(fl.beta_deg) - abs(fl.phi_deg))
        pts.append((fl.side * alpha0, 0.0))
        obs.append(h)
        facs.append(px.get("thr_mdl_fac") or 0.0)
        chs.append(ch)
    if not pts:
        return lik
    d = _design(platform, pts, c_grid, model)
    obs_a, f_a, ch_a = np.array(obs), np.array(facs), np.array(chs, float)
    t0 = platform.t_max
    n = platform.n_rotors

    def total(x):
        out = lik(x)
        cap = ceilings(x, n)[:, None, :] * t0  # (N, 1, n)
        f = battery_factor(x, ch_a)
        if f is not None:
            cap = cap * f[:, :, None]
        u = curve_command(d.at(x[2]) / cap, x[1][:, None, None])  # (N, H, n)
        pred = np.mean(f_a[None, :, None] * u**2 + (1 - f_a[None, :, None]) * u, axis=2)
        r = (obs_a[None] - pred) / PX4_HOVER_STD
        return out - 0.5 * np.sum(r * r, axis=1)

    return total


def _what_not_told(lv: LearnedVehicle) -> list[str]:
    out = []
    q = lv.quantities()
    for name in ("max_per_rotor", "thrust_curve", "com_offset_y", "sag"):
        if name in q and q[name].told == "not told":
            out.append(f"{name}: the data could not tell it (the posterior is about the prior)")
    rho = lv.correlation("max_per_rotor", "thrust_curve")
    if math.isfinite(rho) and abs(rho) > 0.8:
        out.append(
            f"max_per_rotor and thrust_curve are told only together (correlation {rho:+.2f}): "
            "the commands flown fix the thrust near them, not the curve's shape; pushes at "
            "other loads would separate them"
        )
    return out
