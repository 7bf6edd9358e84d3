"""Rehearse a campaign against a vehicle that is not what you think (``campaign --truth``).

A campaign is planned with the belief (the platform file the team has) but
flown with an executor that flies the vehicle as it is: in the simulator,
:class:`~pushsafe.sim.executor.SimulationExecutor` with ``truth``, whose
case folders hold the logs ``simulate --export csv`` writes. :func:`rehearse`
runs the paper's order and stop rule, and before each case records what is
known of it (:meth:`~.model.LearnedVehicle.predict`: the largest rotor's
command with its 95 % interval and P(failure)). The learning is a step of the
one campaign runner (:class:`Rehearsing`, a :class:`~pushsafe.planning.CampaignStep`
of :func:`pushsafe.planning.run_campaign`), not a loop of its own.

With ``learn_each`` (``--learn``) the vehicle is learned (:func:`~.model.learn`)
after every flown case, before the next is chosen, and a case whose
predicted P(failure) exceeds ``max_risk`` is not run
(:func:`pushsafe.planning.hold_back`). Without it the predictions are the
prior's throughout (what the belief alone says) and the plan is the paper's;
the flights are learned once at the end, to show what their logs told.

A case's *measured* command is the largest rotor's median command over its
last quasi-static contact window (:func:`~.flights.read_windows`, the
windows ``validate`` finds); a case with no such window (a failure, often)
has none.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import special

from .._util import json_ready
from ..errors import PushsafeError
from ..guard import GuardSettings
from ..outcomes import Outcome
from ..planning import (
    CampaignStep,
    Case,
    CaseResult,
    Executor,
    Plan,
    PlannedCase,
    Status,
    guard_levels,
    hold_back,
    run_campaign,
)
from ..platform import Platform
from ..statics import domain
from ..sweep.estimate import FailureEstimate, estimate_failures
from ..zones import Zone
from .flights import Flight, FlightLogs, WindowSettings, read_windows
from .forward import _design, roll_direction
from .headroom import Headroom
from .likelihood import _limit_terms
from .model import CasePrediction, LearnedVehicle, learn, prior_vehicle
from .prior import Prior
from .result import beyond_measured, prequential_fit

__all__ = [
    "EXPLORE_KNOWN_DEG",
    "EXPLORE_MAX",
    "EXPLORE_STEP_DEG",
    "GUARDED_SAMPLES",
    "Rehearsal",
    "RehearsedCase",
    "Rehearsing",
    "critical_end",
    "end_known",
    "explore_grid",
    "explore_score",
    "flight_of",
    "guarded_risk",
    "measured_command",
    "rehearse",
]


@dataclass(frozen=True)
class RehearsedCase:
    """One case of a rehearsed campaign.

    Attributes
    ----------
    case : Case
    flown : bool
    outcome : str or None
        ``success`` / ``failed`` when flown.
    reason : str
        How it ended (flown), or why it was not run.
    prediction : CasePrediction or None
        Made before it flew (for a case not flown: the last made).
    measured : float or None
        The largest rotor's median command over its quasi-static window.
    guard_level : float or None
        The abort level it was (or would be) flown with; None: unguarded.
    aborted_at_phi_deg : float or None
        For an aborted push, the roll it reached when the guard acted, deg.
    added_by : str or None
        The rule that proposed the case (``explore``), None for the plan's own.
    """

    case: Case
    flown: bool
    outcome: str | None
    reason: str
    prediction: CasePrediction | None
    measured: float | None
    guard_level: float | None = None
    aborted_at_phi_deg: float | None = None
    added_by: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``campaign --truth --format json`` row."""
        p = self.prediction
        return json_ready(
            {
                "beta_deg": self.case.beta_deg,
                "phi_deg": self.case.phi_deg,
                "flown": self.flown,
                "outcome": self.outcome,
                "reason": self.reason,
                "predicted_max_command": None if p is None else p.command,
                "predicted_max_command_low": None if p is None else p.command_low,
                "predicted_max_command_high": None if p is None else p.command_high,
                "measured_max_command": self.measured,
                "p_saturation": None if p is None else p.p_failure,
                "guard_level": self.guard_level,
                "aborted_at_phi_deg": self.aborted_at_phi_deg,
                "added_by": self.added_by,
            }
        )


@dataclass(frozen=True)
class Rehearsal:
    """A rehearsed campaign: the plan as flown, each case, what was learned.

    Attributes
    ----------
    plan : Plan
        Outcomes recorded; cases held back (``--learn``) or stopped marked so.
    cases : tuple of RehearsedCase
        In the plan's row order.
    learned : LearnedVehicle or None
        After the last flight (None if nothing flew).
    learned_each : bool
        Whether it learned after every flight.
    update_seconds : tuple of float
        Wall time of each learning update (windows read, sampler run), s.
    history : tuple of LearnedVehicle
        The vehicle known before each flight, in flight order (the prior's first).
    """

    plan: Plan
    cases: tuple[RehearsedCase, ...]
    learned: LearnedVehicle | None
    learned_each: bool
    update_seconds: tuple[float, ...] = ()
    history: tuple[LearnedVehicle, ...] = field(default=(), repr=False)

    def to_dict(self) -> dict[str, Any]:
        """``{"cases": [...], "learned": {QUANTITY: {"mean", "low", "high"}}}`` and the context."""
        q = {} if self.learned is None else self.learned.quantities()
        return json_ready(
            {
                "cases": [c.to_dict() for c in self.cases],
                "learned": {
                    k: {"mean": v.mean, "low": v.low, "high": v.high} for k, v in q.items()
                },
                "learned_after_each_flight": self.learned_each,
                "update_seconds": list(self.update_seconds),
                "method": None if self.learned is None else self.learned.method,
                "headroom": None if self.learned is None else self.learned.headroom.describe(),
                "plan": self.plan.to_dict(),
            }
        )

    def to_table(self) -> str:
        """The cases (predicted before flight, measured) and the learned quantities."""
        head = (
            f"{'case':>10}  {'flown':>5}  {'outcome':>8}  {'predicted [95 %]':>22}  "
            f"{'measured':>8}  {'P(sat)':>6}  {'guard':>5}  reason"
        )
        rows = [head]
        for c in self.cases:
            p = c.prediction
            pred = (
                "-"
                if p is None or p.command is None
                else f"{p.command:.3f} [{p.command_low:.3f}, {p.command_high:.3f}]"
            )
            ps = "-" if p is None or p.p_failure is None else f"{p.p_failure:.3f}"
            meas = "-" if c.measured is None else f"{c.measured:.3f}"
            gl = "-" if c.guard_level is None else f"{c.guard_level:.3f}"
            why = c.reason + (f" [added by {c.added_by}]" if c.added_by else "")
            rows.append(
                f"{c.case.label():>10}  {'yes' if c.flown else 'no':>5}  {c.outcome or '-':>8}  "
                f"{pred:>22}  {meas:>8}  {ps:>6}  {gl:>5}  {why}"
            )
        if self.learned is not None:
            when = "after every flight" if self.learned_each else "once, after the campaign"
            rows.append(f"learned ({when}):")
            for k, v in self.learned.quantities().items():
                rows.append(f"  {k:<14} {v.mean:.4g} [{v.low:.4g}, {v.high:.4g}] {v.unit}")
        return "\n".join(rows)


def flight_of(pc: PlannedCase, result: CaseResult, folder: str | Path | None) -> Flight:
    """The :class:`~.flights.Flight` of a flown case whose logs are in ``folder`` (or none)."""
    logs = None if folder is None else FlightLogs.in_folder(folder)
    phi_a = result.details.get("aborted_at_phi_deg")
    level = result.details.get("guard_level")
    return Flight(
        pc.case.beta_deg,
        pc.case.phi_deg,
        result.outcome,
        result.reason,
        logs,
        str(folder) if folder is not None else pc.case.label(),
        aborted_at_phi_deg=None if phi_a is None else abs(float(phi_a)),
        guard_level=None if level is None else float(level),
        charge=None if result.details.get("charge") is None else float(result.details["charge"]),
        battery=None if result.details.get("battery") is None else str(result.details["battery"]),
    )


#: Episodes of :func:`guarded_risk` per case: with none failed its Jeffreys mean is 0.029.
GUARDED_SAMPLES = 16
#: Cases above ``max_risk`` whose guarded risk is measured before each choice, at most (in
#: the plan's order; the first within ``max_risk`` flies).
GUARD_TRIES = 3


def guarded_risk(
    known: LearnedVehicle,
    case: Case,
    level: float,
    *,
    samples: int = GUARDED_SAMPLES,
    seed: int = 0,
) -> FailureEstimate:
    """P(saturation before the guard acts) at ``case``, flown guarded at ``level``.

    ``samples`` MuJoCo episodes of the learned vehicle (:meth:`~.model.LearnedVehicle.
    to_platform`, its ceiling, curve and CoM offset; :meth:`~.model.LearnedVehicle.
    to_uncertainty`, the posterior's spread and the default uncertainty of the rest)
    under the guard, through the one estimator
    (:func:`pushsafe.sweep.estimate.estimate_failures`: an abort is no failure). Its
    Jeffreys mean ``(k + 1/2) / (n + 1)`` is the number the guard rule compares with
    ``max_risk``; the estimate states the model behind it.
    """
    return estimate_failures(
        known.to_platform(),
        [(case.beta_deg, case.phi_deg)],
        known.to_uncertainty(),
        backend="sim",
        samples=samples,
        seed=seed,
        guard_level=level,
    )[0]


#: ``explore``'s grid: the plan's surfaces, roll every this many degrees.
EXPLORE_STEP_DEG = 1.0
#: ``explore``: a surface whose critical end is known within this is not explored further, deg.
EXPLORE_KNOWN_DEG = 1.0
#: ``explore``: at most this many flights beyond the plan, by default.
EXPLORE_MAX = 10
#: ``explore_score``'s floor on P(abort): a case sure to hold is not infinitely worth it.
EXPLORE_ABORT_FLOOR = 0.01


def explore_grid(plan: Plan, step: float = EXPLORE_STEP_DEG) -> list[Case]:
    """The plan's surfaces (its betas), roll from ``step`` up to below beta every ``step``."""
    out = []
    for b in sorted({c.case.beta_deg for c in plan.cases}):
        k = 1
        while k * step < b - 1e-9:
            f = round(k * step, 9)
            if bool(domain(math.radians(b), math.radians(f))[3]):
                out.append(Case(b, f))
            k += 1
    return out


def explore_score(p: CasePrediction, level: float) -> tuple[float, float]:
    """``explore``'s information per risk of a case: ``(score, P(abort))``.

    The information is the entropy (bits) of the case's outcome under the learned
    vehicle, ``H(p)`` of its P(failure) ``p``: nothing for a case sure to hold or to
    fail, most for one at the critical end, where a flight moves what is known of the
    end; the risk is P(abort), the chance that its command with the headroom passes the
    abort level (a normal of the predicted mean and 95 % interval against
    ``command_limit - (1 - level)``). Score: ``H(p) / (P(abort) + EXPLORE_ABORT_FLOOR)``.
    """
    width = max(p.command_high - p.command_low, 0.0)
    sd = max(width / 3.92, 1e-6)
    limit = p.command_limit - (1.0 - level)
    p_abort = float(special.ndtr((p.command - limit) / sd))
    q = min(max(float(p.p_failure or 0.0), 1e-12), 1.0 - 1e-12)
    info = -(q * math.log2(q) + (1.0 - q) * math.log2(1.0 - q))
    return info / (p_abort + EXPLORE_ABORT_FLOOR), p_abort


def critical_end(
    known: LearnedVehicle, beta_deg: float, step: float = EXPLORE_STEP_DEG
) -> tuple[float, float] | None:
    """What the learned vehicle knows of the critical end at ``beta_deg``: a 95 % interval, deg.

    For each posterior draw the end is the first roll of the ``step`` grid at which the
    critical rotor's static command reaches its limit ``g_k^-1(1 - o)`` (the draw's
    ceiling, curve, CoM offset and the headroom: what the learner knows, not the
    outcome's noise); the interval is the 2.5 and 97.5 % quantiles over the draws. A draw
    that holds the whole grid ends beyond it (``inf``); None where the grid is empty.
    """
    phis = [float(f) for f in np.arange(step, beta_deg - 1e-9, step)]
    phis = [f for f in phis if bool(domain(math.radians(beta_deg), math.radians(f))[3])]
    if not phis:
        return None
    n = known.platform.n_rotors
    pts = [(math.radians(beta_deg), math.radians(f)) for f in phis]
    design = _design(known.platform, pts, known._c_grid(), known.model)
    room = np.array([known.headroom.at(beta_deg, f, n)[0] for f in phis]).reshape(-1, n)
    u, ulim, *_ = _limit_terms(
        design, known.platform.t_max, roll_direction(known.platform), known.draws, room,
        known.headroom.std,
    )  # fmt: skip
    over = u >= ulim  # (draws, rolls)
    first = np.where(over.any(axis=1), np.argmax(over, axis=1), len(phis))
    grid = np.array([*phis, math.inf])
    ends = grid[first]
    lo, hi = (
        np.quantile(ends, (0.025, 0.975), method="lower"),
        np.quantile(ends, 0.975, method="higher"),
    )
    return float(lo if np.ndim(lo) == 0 else lo[0]), float(hi)


def end_known(known: LearnedVehicle, beta_deg: float) -> bool:
    """The critical end known within :data:`EXPLORE_KNOWN_DEG` (or beyond the grid)."""
    end = critical_end(known, beta_deg)
    if end is None:
        return True
    lo, hi = end
    return math.isinf(lo) or hi - lo <= EXPLORE_KNOWN_DEG


def measured_command(flight: Flight, rotor: int | None = None) -> float | None:
    """The median command over the flight's last quasi-static contact window: of ``rotor``
    (1-based; the one predicted critical, so that like is compared with like), or of the
    largest rotor."""
    contact = [w for w in flight.windows or () if w.kind == "contact"]
    if not contact:
        return None
    u = contact[-1].u
    return max(u) if rotor is None else u[rotor - 1]


class Rehearsing(CampaignStep):
    """The learning of a rehearsed campaign, as a :class:`~pushsafe.planning.CampaignStep`.

    Before each choice it predicts every case still to run with what is known
    (:meth:`~.model.LearnedVehicle.predict`) and, with ``learn_each``, holds back a case
    whose predicted P(failure) exceeds ``max_risk`` (:func:`pushsafe.planning.hold_back`);
    after each case it reads the case's logs (its folder, :data:`LOG_KINDS
    <pushsafe.logs.sources.LOG_KINDS>`) and, with ``learn_each``, learns. Pass it to the
    campaign runner (:func:`pushsafe.planning.run_campaign`, or the simulator's
    :func:`pushsafe.sim.executor.fly_campaign`, which keeps the files), then
    :meth:`rehearsal` of the plan it returned. :func:`rehearse` does all three.

    Parameters
    ----------
    platform
        The belief: the prior is its (default :func:`~.prior.default_prior`).
    learn_each
        Learn after every flight and hold back a case above ``max_risk``.
    headroom, prior, model, settings, seed
        As :func:`~.model.learn`.
    max_risk
        The largest predicted P(failure) of a case run (``learn_each``), in ``[0, 1]``.
    folder_of
        ``folder_of(case, result)``: the case's folder with its logs (default: the
        result's ``details["folder"]``, as the simulator's executor reports it).
    guard
        The run-time guard (:class:`pushsafe.guard.GuardSettings`; default off): each
        case still to run gets its abort level (``auto``: from its prediction). With
        ``learn_each``, a case whose P(failure) is above ``max_risk`` is flown guarded
        when its P(saturation before the guard acts) is at most ``max_risk`` (the guard
        rule of :func:`pushsafe.planning.hold_back`), that risk measured by
        :func:`guarded_risk` for the first :data:`GUARD_TRIES` such cases in the order
        before each choice (the first within ``max_risk`` flies).
    guard_samples
        Episodes of :func:`guarded_risk` per case considered.
    explore
        Learning finds capability too (needs ``learn_each`` and a guard): once no case of
        the plan is left to run, a case of the exploration grid (:func:`explore_grid`: the
        plan's surfaces, roll every :data:`EXPLORE_STEP_DEG`) that the belief's zones put
        in the failure zone, or that is not in the plan, and that the learned vehicle holds
        with P(failure) <= ``max_risk`` becomes a candidate, flown guarded; the next is the
        candidate with the most information per risk, :func:`explore_score`. At most
        ``explore_max`` such flights; a surface whose critical end is known within
        :data:`EXPLORE_KNOWN_DEG` (:func:`critical_end`) gets no more.
    zones
        The belief's zones (:class:`~pushsafe.zones.ZoneSource`), for ``explore``'s zone test.
    """

    def __init__(
        self,
        platform: Platform,
        *,
        learn_each: bool,
        headroom: Headroom | float = 0.05,
        max_risk: float = 0.05,
        prior: Prior | None = None,
        model: str = "consistent",
        settings: WindowSettings | None = None,
        seed: int = 0,
        folder_of: Callable[[PlannedCase, CaseResult], str | Path | None] | None = None,
        guard: GuardSettings | None = None,
        guard_samples: int = GUARDED_SAMPLES,
        explore: bool = False,
        explore_max: int = EXPLORE_MAX,
        zones: Any = None,
    ) -> None:
        if learn_each:  # checked before any flight
            hold_back(Plan((), ""), {}, max_risk)
        self.guard = guard or GuardSettings()
        self.guard_samples, self.seed = guard_samples, seed
        if explore and not (learn_each and self.guard.on and zones is not None):
            raise PushsafeError(
                "explore: flies cases beyond the plan guarded, as the learned vehicle holds "
                "them: needs learning after every flight and a guard (--learn --guard ...)",
                param="explore",
            )
        self.explore, self.explore_max, self.zones = explore, int(explore_max), zones
        self.explored = 0
        #: Why each case explore added was added.
        self.why: dict[Case, str] = {}
        #: Every guarded-risk estimate made: ``(flights known, case, FailureEstimate)``.
        self.guarded: list[tuple[int, Case, FailureEstimate]] = []
        self.platform, self.learn_each, self.max_risk = platform, learn_each, max_risk
        self.prior, self.settings, self.folder_of = prior, settings, folder_of
        self.known = prior_vehicle(platform, prior, headroom=headroom, model=model, seed=seed)
        self.kw = {"headroom": self.known.headroom, "model": model, "settings": settings,
                   "seed": seed}  # fmt: skip
        self.flights: list[Flight] = []
        self.before_flight: dict[Case, CasePrediction] = {}
        self.last: dict[Case, CasePrediction] = {}
        self.measured: dict[Case, float | None] = {}
        self.seconds: list[float] = []
        self.history: list[LearnedVehicle] = []
        self.source = "the prior"

    def before(self, plan: Plan) -> Plan:
        """Predict every case still to run; with ``learn_each`` hold back the risky ones."""
        todo = plan.to_run()
        preds = self.known.predict([pc.case for pc in todo])
        for pc, p in zip(todo, preds, strict=True):
            self.last[pc.case] = p
        if self.guard.on:
            levels = {pc.case: self._level(p) for pc, p in zip(todo, preds, strict=True)}
            plan = guard_levels(plan, levels)
        if not self.learn_each:
            return plan
        risks = {pc.case: p.p_failure for pc, p in zip(todo, preds, strict=True)}
        risks = {c: v for c, v in risks.items() if v is not None}
        held = beyond_measured(self.known, preds)  # while the logs do not fit
        source = f"learned from {self.source}"
        out = hold_back(plan, risks, self.max_risk, source, held=held)
        if not self.guard.on:
            return self._explore(out)
        # the guard rule: the next case in the order above max_risk, if guarded it is not
        nxt = out.to_run()[0].order if out.to_run() else math.inf
        over = [
            pc
            for pc in todo
            if risks.get(pc.case, 0.0) > self.max_risk
            and pc.case not in held
            and (pc.order or 0) < nxt
        ]
        if not over:
            return self._explore(out)
        guarded: dict[Case, float] = {}
        for cand in sorted(over, key=lambda c: c.order or 0)[:GUARD_TRIES]:
            pc = plan.find(cand.case.beta_deg, cand.case.phi_deg)
            if pc.guard_level is None:
                continue
            est = guarded_risk(
                self.known, pc.case, pc.guard_level, samples=self.guard_samples, seed=self.seed
            )
            self.guarded.append((len(self.flights), pc.case, est))
            guarded[pc.case] = est.mean
            if est.mean <= self.max_risk:
                break  # the next case to fly, guarded
        if not guarded:
            return self._explore(out)
        return self._explore(
            hold_back(plan, risks, self.max_risk, source, held=held, guarded=guarded)
        )

    def _explore(self, plan: Plan) -> Plan:
        """``explore``: with nothing of the plan left to run, add the best candidate."""
        if not self.explore or plan.to_run() or self.explored >= self.explore_max:
            return plan
        if not self.known.fit().ok:  # the logs do not fit: nothing beyond what is known
            return plan
        if any(c.outcome is Outcome.FAILED for c in plan.cases):
            return plan  # the stop rule
        grid = explore_grid(plan, EXPLORE_STEP_DEG)
        known = {(c.case.beta_deg, c.case.phi_deg) for c in plan.cases}
        flown = [d.case for d in plan.cases if d.outcome is not None]
        cand = [
            c
            for c in grid
            if not any(c.same_as(f) for f in flown)
            and (
                (c.beta_deg, c.phi_deg) not in known
                or self.zones.zone_of(c.beta_deg, c.phi_deg) is Zone.FAILURE
            )
        ]
        if not cand:
            return plan
        settled = {b for b in {c.beta_deg for c in cand} if end_known(self.known, b)}
        cand = [c for c in cand if c.beta_deg not in settled]
        if not cand:
            return plan
        preds = self.known.predict(cand)
        best = None
        best_score = -math.inf
        for c, p in zip(cand, preds, strict=True):
            if p.p_failure is None or p.p_failure > self.max_risk or p.command is None:
                continue
            level = self._level(p)
            if level is None:
                continue
            score, p_abort = explore_score(p, level)
            if score > best_score:
                inplan = (c.beta_deg, c.phi_deg) in known
                where = "the belief's failure zone" if inplan else "not in the plan"
                why = (
                    f"added by explore: {where}; learned P(failure) {p.p_failure:.3f} <= "
                    f"{self.max_risk:g}; predicted command {p.command:.3f} [{p.command_low:.3f}, "
                    f"{p.command_high:.3f}] per P(abort) {p_abort:.3f}: the most information "
                    "per risk"
                )
                best, best_score, best_level, best_pred, best_why = c, score, level, p, why
        if best is None:
            return plan
        self.explored += 1
        self.last[best] = best_pred
        self.why[best] = best_why
        order = 1 + max((c.order or 0) for c in plan.cases)
        zone = self.zones.zone_of(best.beta_deg, best.phi_deg)
        added = PlannedCase(
            best, zone, None, order, Status.TO_RUN, note=best_why, guard_level=best_level,
            added_by="explore",
        )  # fmt: skip
        kept = tuple(c for c in plan.cases if not c.case.same_as(best))
        return replace(plan, cases=(*kept, added))

    def _level(self, p: CasePrediction) -> float | None:
        """A case's abort level: ``auto`` from what is known now (before any flight, the
        prior's prediction; a learned vehicle's once flights are in)."""
        if not self.learn_each and self.guard.mode == "auto":
            return self.guard.level_for()  # the prior's spread is no prediction to set it by
        return self.guard.level_for(p.command_high, p.command_limit)

    def after(self, case: PlannedCase, result: CaseResult, plan: Plan) -> None:
        """Read the flown case's logs; with ``learn_each`` learn from every flight so far."""
        self.before_flight[case.case] = self.last[case.case]
        self.history.append(self.known)
        folder = self.folder_of(case, result) if self.folder_of else result.details.get("folder")
        fl = read_windows(flight_of(case, result, folder), self.platform, self.settings)
        self.flights.append(fl)
        self.measured[case.case] = measured_command(fl, self.last[case.case].rotor)
        if self.learn_each:
            self._learn()
            self.source = f"{len(self.flights)} flight(s)"

    def _learn(self) -> None:
        t0 = time.perf_counter()
        known = learn(self.flights, self.platform, self.prior, **self.kw)
        # judged by what it predicted before each flight (the prequential fit check)
        checked = [(self.before_flight.get(c), m) for c, m in self.measured.items()]
        self.known = known.with_fit(prequential_fit(checked))
        self.seconds.append(time.perf_counter() - t0)

    def rehearsal(self, plan: Plan) -> Rehearsal:
        """The :class:`Rehearsal` of ``plan``, the plan the runner returned.

        Without ``learn_each`` the flights are learned here, once (what their logs told).
        """
        if self.flights and not self.learn_each and len(self.seconds) == 0:
            self._learn()
        rows = []
        for c in plan.cases:
            flown = c.case in self.measured or c.case in self.before_flight
            d = c.result.details if c.result is not None else {}
            phi_a = d.get("aborted_at_phi_deg")
            why = self.why.get(c.case)
            rows.append(
                RehearsedCase(
                    c.case,
                    flown,
                    None if c.outcome is None else c.outcome.value,
                    "; ".join(
                        x for x in (c.result.reason if c.result is not None else "", why) if x
                    )
                    if flown
                    else (c.note or c.status.value),
                    self.before_flight.get(c.case, self.last.get(c.case)),
                    self.measured.get(c.case),
                    c.guard_level,
                    None if phi_a is None else abs(float(phi_a)),
                    c.added_by,
                )
            )
        return Rehearsal(
            plan,
            tuple(rows),
            self.known if self.flights else None,
            self.learn_each,
            tuple(self.seconds),
            tuple(self.history),
        )


def rehearse(
    plan: Plan,
    executor: Executor,
    platform: Platform,
    *,
    learn_each: bool,
    headroom: Headroom | float = 0.05,
    max_risk: float = 0.05,
    prior: Prior | None = None,
    model: str = "consistent",
    settings: WindowSettings | None = None,
    seed: int = 0,
    folder_of: Callable[[PlannedCase, CaseResult], str | Path | None] | None = None,
    on_case: Callable[[PlannedCase, Plan], None] | None = None,
    steps: Sequence[CampaignStep] = (),
    guard: GuardSettings | None = None,
    explore: bool = False,
    zones: Any = None,
) -> Rehearsal:
    """Fly ``plan`` with ``executor`` (the paper's order and stop rule), predicting each case first.

    :func:`pushsafe.planning.run_campaign` with :class:`Rehearsing` (whose parameters
    these are) after ``steps``; no files are kept (``campaign --truth`` keeps them with
    :func:`pushsafe.sim.executor.fly_campaign` and the same step).

    Parameters
    ----------
    plan
        Planned with the belief ``platform``.
    executor
        Flies a case; its result's ``details["folder"]`` (or ``folder_of``) is
        the case's folder with its logs.
    on_case
        Called ``(planned_case, current_plan)`` after each case (progress).
    steps
        Other :class:`~pushsafe.planning.CampaignStep` s, asked before this one.
    """
    step = Rehearsing(
        platform, learn_each=learn_each, headroom=headroom, max_risk=max_risk, prior=prior,
        model=model, settings=settings, seed=seed, folder_of=folder_of, guard=guard,
        explore=explore, zones=zones,
    )  # fmt: skip
    done = run_campaign(plan, executor, on_case, steps=(*steps, step))
    return step.rehearsal(done)
