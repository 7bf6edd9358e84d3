"""Rehearse a campaign against a vehicle that is not what you think (``campaign --truth``).

A campaign is planned with the belief (the platform file the team has) but
flown with an executor that flies the vehicle as it is: in the simulator,
:class:`~pushsafe.sim.executor.SimulationExecutor` with ``truth``, whose
case folders hold the logs ``simulate --export csv`` writes. :func:`rehearse`
runs the paper's order and stop rule, and before each case records what is
known of it (:meth:`~.model.LearnedVehicle.predict`: the largest rotor's
command with its 95 % interval and P(failure)).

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

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._util import json_ready
from ..planning import Case, CaseResult, Executor, Outcome, Plan, PlannedCase, hold_back, record
from ..platform import Platform
from .flights import Flight, FlightLogs, WindowSettings, read_windows
from .headroom import Headroom
from .model import CasePrediction, LearnedVehicle, learn, prior_vehicle
from .prior import Prior

__all__ = ["Rehearsal", "RehearsedCase", "flight_of", "measured_command", "rehearse"]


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
    """

    case: Case
    flown: bool
    outcome: str | None
    reason: str
    prediction: CasePrediction | None
    measured: float | None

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
            f"{'measured':>8}  {'P(sat)':>6}  reason"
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
            rows.append(
                f"{c.case.label():>10}  {'yes' if c.flown else 'no':>5}  {c.outcome or '-':>8}  "
                f"{pred:>22}  {meas:>8}  {ps:>6}  {c.reason}"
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
    return Flight(
        pc.case.beta_deg,
        pc.case.phi_deg,
        result.outcome,
        result.reason,
        logs,
        str(folder) if folder is not None else pc.case.label(),
    )


def measured_command(flight: Flight) -> float | None:
    """The largest rotor's median command over the flight's last quasi-static contact window."""
    contact = [w for w in flight.windows or () if w.kind == "contact"]
    return max(contact[-1].u) if contact else None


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
) -> Rehearsal:
    """Fly ``plan`` with ``executor`` (the paper's order and stop rule), predicting each case first.

    Parameters
    ----------
    plan
        Planned with the belief ``platform``.
    executor
        Flies a case; its result's ``details["folder"]`` (or ``folder_of``) is
        the case's folder with the logs of :data:`LOG_FILES`.
    platform
        The belief: the prior is its (default :func:`~.prior.default_prior`).
    learn_each
        Learn after every flight and hold back a case above ``max_risk``.
    headroom, prior, model, settings, seed
        As :func:`~.model.learn`.
    on_case
        Called ``(planned_case, current_plan)`` after each case (progress).
    """
    if learn_each:  # checked before any flight
        hold_back(plan, {}, max_risk)
    known = prior_vehicle(platform, prior, headroom=headroom, model=model, seed=seed)
    kw = {"headroom": known.headroom, "model": model, "settings": settings, "seed": seed}
    base = view = plan
    flights: list[Flight] = []
    before: dict[Case, CasePrediction] = {}
    last: dict[Case, CasePrediction] = {}
    measured: dict[Case, float | None] = {}
    seconds: list[float] = []
    history: list[LearnedVehicle] = []
    source = "the prior"
    while True:
        todo = base.to_run()
        if not todo:
            view = base
            break
        preds = known.predict([pc.case for pc in todo])
        for pc, p in zip(todo, preds, strict=True):
            last[pc.case] = p
        if learn_each:
            risks = {pc.case: p.p_failure for pc, p in zip(todo, preds, strict=True)}
            risks = {c: v for c, v in risks.items() if v is not None}
            view = hold_back(base, risks, max_risk, f"learned from {source}")
        else:
            view = base
        nxt = view.to_run()
        if not nxt:
            break
        pc = nxt[0]
        before[pc.case] = last[pc.case]
        history.append(known)
        result = executor.execute(pc)
        folder = folder_of(pc, result) if folder_of else result.details.get("folder")
        fl = read_windows(flight_of(pc, result, folder), platform, settings)
        flights.append(fl)
        measured[pc.case] = measured_command(fl)
        base = record(base, pc.case, result)
        if learn_each:
            t0 = time.perf_counter()
            known = learn(flights, platform, prior, **kw)
            seconds.append(time.perf_counter() - t0)
            source = f"{len(flights)} flight(s)"
        if result.outcome is Outcome.FAILED:
            view = record(view, pc.case, result)
            if on_case is not None:
                on_case(view.find(pc.case.beta_deg, pc.case.phi_deg), view)
            break
        if on_case is not None:
            on_case(base.find(pc.case.beta_deg, pc.case.phi_deg), base)
    if flights and not learn_each:
        t0 = time.perf_counter()
        known = learn(flights, platform, prior, **kw)
        seconds.append(time.perf_counter() - t0)
    rows = []
    for c in view.cases:
        flown = c.case in measured or c.case in before
        rows.append(
            RehearsedCase(
                c.case,
                flown,
                None if c.outcome is None else c.outcome.value,
                (c.result.reason if c.result is not None else "")
                if flown
                else (c.note or c.status.value),
                before.get(c.case, last.get(c.case)),
                measured.get(c.case),
            )
        )
    return Rehearsal(
        view,
        tuple(rows),
        known if flights else None,
        learn_each,
        tuple(seconds),
        tuple(history),
    )
