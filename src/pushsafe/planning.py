"""Risk-ordered experiment planning and campaign execution (paper Sec. VI).

A plan classifies each case ``(beta0, phi0)`` (degrees, magnitudes) with a
:class:`~pushsafe.zones.ZoneSource` (the model, or a table such as Table 1),
then orders it:

1. safe cases first, least loaded first (``phi0`` over the upper end of the
   safe interval holding it), ties in input order;
2. critical cases next, by increasing risk ``lambda = phi0 / phi_u``;
3. failure and out-of-domain cases are not run.

The campaign stops at the first failed case: every case after it in the
order is marked *not run*. For a critical case this is the paper's rule; a
failed *safe* case stops it too (an extension: the model then disagrees with
the vehicle, and nothing riskier should fly until that is understood).

A campaign is run case by case through an :class:`Executor`: the simulator is
one, a person at a real rig recording outcomes another. :func:`run_campaign` is
the one loop that flies a plan (the order and the stop rule); whatever else a
campaign does around each case (keep its files current, learn from the logs and
hold back what is then predicted to fail, swap a battery) is a
:class:`CampaignStep` passed to it.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from ._util import atomic_write, check_path_name, csv_records
from .errors import InputFileError, OutputError
from .guard import RAMP_DEG_S
from .outcomes import OUTCOME_WORDS, Outcome
from .zones import Zone, ZoneSource

OUTCOME_WORDS_SET = frozenset(o.value for o in Outcome)

__all__ = [
    "Outcome",
    "Case",
    "CampaignStep",
    "CaseResult",
    "check_plan_path",
    "Executor",
    "guard_levels",
    "hold_back",
    "make_plan",
    "paper_cases",
    "Plan",
    "PlannedCase",
    "PromptExecutor",
    "read_cases",
    "read_outcomes",
    "record",
    "RecordedExecutor",
    "run_campaign",
    "Status",
    "write_plan",
]


class Status(StrEnum):
    """Where a case stands in the campaign."""

    DONE = "done"
    TO_RUN = "to run"
    NOT_RUN_FAILURE_ZONE = "not run: failure zone"
    NOT_RUN_DOMAIN = "not run: outside the model's domain"
    NOT_RUN_STOPPED = "not run: campaign stopped"
    NOT_RUN_PREDICTED = "not run: predicted P(failure) above the limit"

    @property
    def token(self) -> str:
        """Short machine-readable form, as in ``experiments.csv``'s outcome column."""
        return {
            Status.DONE: "done",
            Status.TO_RUN: "to_run",
            Status.NOT_RUN_FAILURE_ZONE: "not_run_failure_zone",
            Status.NOT_RUN_DOMAIN: "not_run_out_of_domain",
            Status.NOT_RUN_STOPPED: "not_run_stopped",
            Status.NOT_RUN_PREDICTED: "not_run_predicted",
        }[self]


@dataclass(frozen=True)
class Case:
    """A planned operating point, degrees (magnitudes)."""

    beta_deg: float
    phi_deg: float

    def label(self) -> str:
        return f"({self.beta_deg:g}, {self.phi_deg:g})"

    def same_as(self, other: Case) -> bool:
        """Whether ``other`` is this operating point: each angle within 1e-9 deg (a case read
        back from a file, a record or the rig's page is the case planned)."""
        return (
            abs(self.beta_deg - other.beta_deg) < 1e-9 and abs(self.phi_deg - other.phi_deg) < 1e-9
        )


@dataclass(frozen=True)
class CaseResult:
    """What an executor reports for one case.

    Attributes
    ----------
    outcome : Outcome
        Success or failure.
    reason : str
        A short reason (``"rotor saturation"``, ``"recorded"``, ...).
    details : dict
        Anything else worth keeping (forces, paths of files written).
    """

    outcome: Outcome
    reason: str = ""
    details: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PlannedCase:
    """One row of a plan.

    Attributes
    ----------
    case : Case
        The operating point.
    zone : Zone
        Its zone.
    risk : float or None
        ``lambda`` for critical cases.
    order : int or None
        Execution order (1-based); ``None`` for cases not to be run.
    status : Status
        Done / to run / not run and why.
    outcome : Outcome or None
        For done cases.
    note : str
        Human-readable remark (why not run, the reason of a failure, ...).
    guard_level : float or None
        The run-time guard's abort level (normalised rotor command, 0..1: "abort if any
        motor command > level"); None: flown unguarded, the paper's procedure.
    ramp_deg_s : float or None
        The roll ramp the case is flown with, deg/s (:data:`pushsafe.guard.RAMP_DEG_S`).
    added_by : str or None
        The rule that proposed the case when it was not in the plan as made (``explore``),
        else None.
    """

    case: Case
    zone: Zone
    risk: float | None
    order: int | None
    status: Status
    outcome: Outcome | None = None
    note: str = ""
    result: CaseResult | None = None
    guard_level: float | None = None
    ramp_deg_s: float | None = RAMP_DEG_S
    added_by: str | None = None

    @property
    def status_text(self) -> str:
        if self.status is Status.DONE and self.outcome is not None:
            return f"done: {self.outcome.value}"
        return self.status.value

    @property
    def outcome_token(self) -> str:
        """``success`` / ``failed`` for done cases, else the status token."""
        if self.status is Status.DONE and self.outcome is not None:
            return self.outcome.value
        return self.status.token

    def to_dict(self) -> dict[str, Any]:
        return {
            "beta_deg": self.case.beta_deg,
            "phi_deg": self.case.phi_deg,
            "zone": self.zone.value,
            "risk": None if self.risk is None else round(self.risk, 6),
            "order": self.order,
            "status": self.status_text,
            "outcome": self.outcome_token,
            "note": self.note,
            "guard_level": self.guard_level,
            "ramp_deg_s": self.ramp_deg_s,
            "added_by": self.added_by,
            "aborted_at_phi_deg": None
            if self.result is None or self.result.details.get("aborted_at_phi_deg") is None
            else abs(float(self.result.details["aborted_at_phi_deg"])),
        }


@dataclass(frozen=True)
class Plan:
    """A campaign plan: cases in their execution order, then those not to run."""

    cases: tuple[PlannedCase, ...]
    zones_description: str = ""

    def to_run(self) -> list[PlannedCase]:
        """Cases still to run, in order."""
        return sorted(
            (c for c in self.cases if c.status is Status.TO_RUN), key=lambda c: c.order or 0
        )

    def find(self, beta_deg: float, phi_deg: float) -> PlannedCase:
        for c in self.cases:
            if c.case.same_as(Case(beta_deg, phi_deg)):
                return c
        raise KeyError((beta_deg, phi_deg))

    def to_dict(self) -> dict[str, Any]:
        return {"zones": self.zones_description, "cases": [c.to_dict() for c in self.cases]}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        cols = ["beta_deg", "phi_deg", "zone", "risk", "order", "status", "outcome", "note"]
        cols += ["guard_level", "ramp_deg_s", "added_by"]
        w.writerow(cols)
        for c in self.cases:
            d = c.to_dict()
            d["risk"] = "" if c.risk is None else f"{c.risk:.3f}"
            d["order"] = "" if c.order is None else c.order
            d["guard_level"] = "" if c.guard_level is None else f"{c.guard_level:.3f}"
            d["ramp_deg_s"] = "" if c.ramp_deg_s is None else f"{c.ramp_deg_s:g}"
            d["added_by"] = c.added_by or ""
            w.writerow([_fmt(d[k]) for k in cols])
        return buf.getvalue()

    def plot(self, path, *, svg: bool = True) -> list:
        """Draw the paper's Fig. "evaluation" for this plan (see :mod:`pushsafe.viz.model`)."""
        from .viz.model import evaluation_figure

        return evaluation_figure(self, path, svg=svg)

    def to_table(self) -> str:
        guarded = any(c.guard_level is not None for c in self.cases)
        rows = [("beta", "phi", "zone", "risk", "order", "status", "note")]
        if guarded:  # the abort level: "abort if any motor command > level"
            rows = [("beta", "phi", "zone", "risk", "order", "status", "abort >", "note")]
        for c in self.cases:
            row = (
                f"{c.case.beta_deg:g}",
                f"{c.case.phi_deg:g}",
                c.zone.value,
                "" if c.risk is None else f"{c.risk:.3f}",
                "" if c.order is None else str(c.order),
                c.status_text,
                c.note,
            )
            if guarded:
                lv = "" if c.guard_level is None else f"{c.guard_level:.3f}"
                row = (*row[:6], lv, row[6])
            rows.append(row)
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        lines = [
            "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows
        ]
        lines.insert(1, "  ".join("-" * w for w in widths))
        return "\n".join(lines)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return "" if v is None else str(v)


# -- cases and outcomes -------------------------------------------------------
def paper_cases() -> list[Case]:
    """The paper's 15 planned cases: beta0 in 10, 30, 60, 80, 90 x phi0 in 5, 10, 15."""
    return [Case(b, f) for b in (10, 30, 60, 80, 90) for f in (5, 10, 15)]


def _csv_records(path: Path, what: str, required: Sequence[str]) -> list[dict[str, str]]:
    try:
        text = path.read_text(encoding="utf-8-sig")  # a BOM from spreadsheets is fine
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{what} {path}: cannot be read ({exc})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    header, recs = csv_records(lines, f"{what} {path}")
    missing = set(required) - set(header)
    if missing:
        raise InputFileError(
            f"{what} {path}: needs the columns {','.join(required)}; "
            f"found {','.join(header) or 'none'}"
        )
    if not recs:
        raise InputFileError(f"{what} {path}: has no data rows")
    return recs


def _case(rec: dict[str, str], path: Path, what: str, n: int) -> Case:
    """A case from a CSV row: signed angles of one sign (mirrored) become magnitudes."""
    b = _angle(rec, "beta_deg", path, what, n)
    f = _angle(rec, "phi_deg", path, what, n)
    if f != 0 and (b < 0) != (f < 0):
        raise InputFileError(
            f"{what} {path}: row {n}: beta = {b:g}, phi = {f:g} deg: beta and phi must have "
            "the same sign (a mirrored push has both negative)"
        )
    return Case(abs(b), abs(f))


def _angle(rec: dict[str, str], key: str, path: Path, what: str, n: int) -> float:
    try:
        v = float(rec[key])
    except (TypeError, ValueError):
        raise InputFileError(
            f"{what} {path}: row {n}: {key} = {rec.get(key)!r} is not a number (degrees)"
        ) from None
    if not math.isfinite(v):
        raise InputFileError(f"{what} {path}: row {n}: {key} = {v} is not finite")
    return v


def read_cases(path: str | Path) -> list[Case]:
    """Read cases from a CSV with columns ``beta_deg,phi_deg`` (others ignored)."""
    path = Path(path)
    recs = _csv_records(path, "cases file", ("beta_deg", "phi_deg"))
    cases: list[Case] = []
    for n, r in enumerate(recs, start=1):
        c = _case(r, path, "cases file", n)
        if c in cases:
            raise InputFileError(
                f"cases file {path}: row {n}: {c.label()} repeats row {cases.index(c) + 1}; "
                "list each case once"
            )
        cases.append(c)
    return cases


def read_outcomes(path: str | Path) -> dict[Case, Outcome]:
    """Read recorded outcomes: CSV ``beta_deg,phi_deg,outcome`` (success | failed | aborted)."""
    path = Path(path)
    recs = _csv_records(path, "outcomes file", ("beta_deg", "phi_deg", "outcome"))
    out: dict[Case, Outcome] = {}
    for n, r in enumerate(recs, start=1):
        case = _case(r, path, "outcomes file", n)
        word = (r["outcome"] or "").strip().lower()
        if word not in OUTCOME_WORDS_SET:
            raise InputFileError(
                f"outcomes file {path}: row {n}: outcome = {r['outcome']!r}; "
                f"allowed: {OUTCOME_WORDS}"
            )
        if case in out and out[case] is not Outcome(word):
            raise InputFileError(
                f"outcomes file {path}: row {n}: {case.label()} is recorded both "
                f"{out[case].value} and {word}"
            )
        out[case] = Outcome(word)
    return out


# -- planning -----------------------------------------------------------------
def make_plan(
    cases: Iterable[Case],
    zones: ZoneSource,
    outcomes: dict[Case, Outcome] | None = None,
) -> Plan:
    """Classify, order and (with recorded outcomes) apply the stop rule.

    Parameters
    ----------
    cases
        The planned cases (duplicates are dropped).
    zones
        Where the zones come from (:class:`~pushsafe.zones.ModelZones` or
        :class:`~pushsafe.zones.TableZones`).
    outcomes
        Outcomes recorded so far, in any order: they are applied in the plan's
        order (a set of records, not a sequence), so listing them otherwise gives
        the same plan. Cases may be missing (they stay to run). The rig's console,
        recording live, is stricter: it takes only the plan's next case.

    Raises
    ------
    InputFileError
        If an outcome names a case that is not planned, not to be run, or one
        after a recorded failure in the plan's order (the stop rule says it was
        not to be flown).
    """
    uniq: list[Case] = []
    for c in cases:
        if not any(u.same_as(c) for u in uniq):
            uniq.append(c)

    rows = []
    for i, c in enumerate(uniq):
        zone = zones.zone_of(c.beta_deg, c.phi_deg)
        note = zones.note(c.beta_deg, c.phi_deg)
        risk = None
        key: tuple = (9, 0.0, i)
        if zone is Zone.CRITICAL:
            risk = c.phi_deg / zones.phi_upper_deg(c.beta_deg, c.phi_deg)
            key = (1, risk, i)
        elif zone is Zone.SAFE:
            key = (0, _safe_load(zones, c), i)
        rows.append((key, c, zone, risk, note))

    rows.sort(key=lambda r: r[0])
    planned = []
    order = 0
    for _key, c, zone, risk, note in rows:
        if zone in (Zone.SAFE, Zone.CRITICAL):
            order += 1
            planned.append(PlannedCase(c, zone, risk, order, Status.TO_RUN, note=note))
        elif zone is Zone.FAILURE:
            planned.append(PlannedCase(c, zone, risk, None, Status.NOT_RUN_FAILURE_ZONE, note=note))
        else:
            planned.append(PlannedCase(c, zone, risk, None, Status.NOT_RUN_DOMAIN, note=note))
    plan = Plan(tuple(planned), zones_description=zones.description)

    # Recorded outcomes are a set, not a sequence: they are applied in the plan's order,
    # whatever order they were listed in, so the same outcomes always give the same plan.
    runnable = {}
    for case in outcomes or {}:
        try:
            pc = plan.find(case.beta_deg, case.phi_deg)
        except KeyError:
            raise InputFileError(
                f"outcome for {case.label()}: that case is not in the plan", param="outcomes"
            ) from None
        if pc.status is not Status.TO_RUN:
            raise InputFileError(
                f"outcome for {case.label()}: that case is {pc.status.value} ({pc.zone.value} "
                "zone)",
                param="outcomes",
            )
        runnable[case] = pc.order
    for case in sorted(runnable, key=runnable.__getitem__):
        pc = plan.find(case.beta_deg, case.phi_deg)
        if pc.status is not Status.TO_RUN:  # after a failure earlier in the plan
            failed = min(
                (c for c in plan.cases if c.outcome is Outcome.FAILED), key=lambda c: c.order or 0
            )
            raise InputFileError(
                f"outcome for {case.label()}: not to be flown, it comes after the recorded "
                f"failure of {failed.case.label()} in the plan (the stop rule)",
                param="outcomes",
            )
        plan = record(plan, case, CaseResult(outcomes[case], reason="recorded"))
    return plan


def _safe_load(zones: ZoneSource, c: Case) -> float:
    """Share of the safe interval used: phi0 over the upper end of the safe range."""
    hi = zones.safe_upper_deg(c.beta_deg, c.phi_deg)
    return c.phi_deg / hi if hi else 0.0


def record(plan: Plan, case: Case, result: CaseResult) -> Plan:
    """A new plan with ``result`` recorded for ``case`` and the stop rule applied.

    A failure stops the campaign: every case still to run after it in the
    order becomes *not run: campaign stopped*. An abort (the run-time guard stopped
    the push before a rotor saturated) does not: nothing failed, and what comes
    next is flown under the same guard; its reason is kept in the note.
    """
    pc = plan.find(case.beta_deg, case.phi_deg)
    new = []
    for c in plan.cases:
        if c is pc:
            note = c.note
            if result.outcome is not Outcome.SUCCESS and result.reason:
                note = "; ".join(x for x in (c.note, result.reason) if x)
            c = replace(c, status=Status.DONE, outcome=result.outcome, result=result, note=note)
            if result.details.get("guard_level") is not None:  # the level it was flown with
                c = replace(c, guard_level=float(result.details["guard_level"]))
        new.append(c)
    plan = replace(plan, cases=tuple(new))
    if result.outcome is Outcome.FAILED:
        stopped = []
        for c in plan.cases:
            if c.status is Status.TO_RUN and (c.order or 0) > (pc.order or 0):
                c = replace(
                    c,
                    status=Status.NOT_RUN_STOPPED,
                    order=None,
                    note=f"stopped after the failure of {case.label()}",
                )
            stopped.append(c)
        plan = replace(plan, cases=tuple(stopped))
    return plan


def guard_levels(plan: Plan, levels: dict[Case, float | None]) -> Plan:
    """A new plan whose cases still to run carry their abort level (None: unguarded).

    Cases not in ``levels`` keep theirs; cases done keep the level they were flown with.
    """
    new = []
    for c in plan.cases:
        if c.status is Status.TO_RUN:
            lv = next((v for k, v in levels.items() if c.case.same_as(k)), c.guard_level)
            c = replace(c, guard_level=None if lv is None else float(lv))
        new.append(c)
    return replace(plan, cases=tuple(new))


def hold_back(
    plan: Plan,
    p_failure: dict[Case, float],
    max_risk: float,
    source: str = "predicted",
    held: dict[Case, str] | None = None,
    guarded: dict[Case, float] | None = None,
) -> Plan:
    """A new plan in which no case still to run has a predicted P(failure) above ``max_risk``.

    Each such case becomes *not run: predicted P(failure) above the limit*, its
    order dropped; every other case keeps its place in the paper's order (the
    numbers keep their gaps), and the stop rule applies as before. Cases done,
    or without a prediction, are left as they are.

    Parameters
    ----------
    p_failure
        Predicted P(failure) per case (magnitudes, degrees).
    max_risk
        The largest P(failure) a case may have to be run, in ``[0, 1]``.
    source
        Where the predictions come from, for the note.
    held
        Cases held back whatever their P(failure), each with its reason (a learned
        model whose logs do not fit holds back what lies beyond the measured commands).
    guarded
        Per case flown under the run-time guard: P(a saturation before the guard acts)
        (:mod:`pushsafe.guard`). A case above ``max_risk`` whose guarded risk is at most
        ``max_risk`` stays to run, flown guarded, and its note says which rule let it fly.

    Raises
    ------
    PushsafeError
        ``max_risk`` outside ``[0, 1]`` (``param="max_risk"``).
    """
    from .errors import PushsafeError

    if not (isinstance(max_risk, (int, float)) and 0.0 <= max_risk <= 1.0):
        raise PushsafeError(f"max_risk = {max_risk!r}: must be in [0, 1]", param="max_risk")
    new = []
    for c in plan.cases:
        p = next((v for k, v in p_failure.items() if c.case.same_as(k)), None)
        why = next((v for k, v in (held or {}).items() if c.case.same_as(k)), None)
        pg = next((v for k, v in (guarded or {}).items() if c.case.same_as(k)), None)
        if c.status is Status.TO_RUN and p is not None and p > max_risk and why is None:
            if pg is not None and pg <= max_risk and c.guard_level is not None:
                note = (
                    f"flown guarded (abort if any motor command > {c.guard_level:.3f}): "
                    f"P(failure) {p:.3f} > {max_risk:g} ({source}), but P(saturation before "
                    f"the guard acts) {pg:.3f} <= {max_risk:g} (the guard rule)"
                )
                c = replace(c, note="; ".join(x for x in (c.note, note) if x))
            else:
                note = f"P(failure) {p:.3f} > {max_risk:g} ({source})"
                if pg is not None:
                    note += f"; guarded {pg:.3f} > {max_risk:g} too"
                c = replace(c, status=Status.NOT_RUN_PREDICTED, order=None, note=note)
        elif c.status is Status.TO_RUN and why is not None:
            c = replace(c, status=Status.NOT_RUN_PREDICTED, order=None, note=f"{why} ({source})")
        new.append(c)
    return replace(plan, cases=tuple(new))


@runtime_checkable
class Executor(Protocol):
    """Runs one planned case and reports its outcome.

    The simulator is one executor; a person at a real rig entering outcomes
    is another (:class:`RecordedExecutor`, :class:`PromptExecutor`).
    """

    def execute(self, case: PlannedCase) -> CaseResult:
        """Fly ``case`` and say what happened."""
        ...


@dataclass
class RecordedExecutor:
    """Replays outcomes recorded elsewhere (a rig log, a spreadsheet)."""

    outcomes: dict[Case, Outcome]

    def execute(self, case: PlannedCase) -> CaseResult:
        for c, o in self.outcomes.items():
            if case.case.same_as(c):
                return CaseResult(o, reason="recorded")
        raise InputFileError(f"no recorded outcome for case {case.case.label()}")


@dataclass
class PromptExecutor:
    """Asks the person at the rig for each outcome (``s``uccess / ``f``ailed)."""

    ask: Callable[[str], str] = input

    def execute(self, case: PlannedCase) -> CaseResult:
        risk = "" if case.risk is None else f", risk {case.risk:.2f}"
        while True:
            answer = (
                self.ask(
                    f"Fly case {case.order}: beta0 = {case.case.beta_deg:g} deg, "
                    f"phi0 = {case.case.phi_deg:g} deg ({case.zone.value}{risk}). "
                    "Outcome [s]uccess/[f]ailed/[a]borted? "
                )
                .strip()
                .lower()
            )
            if answer in ("s", "success"):
                return CaseResult(Outcome.SUCCESS, reason="recorded at the rig")
            if answer in ("f", "failed", "fail"):
                return CaseResult(Outcome.FAILED, reason="recorded at the rig")
            if answer in ("a", "aborted", "abort"):
                return CaseResult(Outcome.ABORTED, reason="recorded at the rig: aborted")


class CampaignStep:
    """Something a campaign does around every case (:func:`run_campaign`'s ``steps``).

    The base class does nothing; a step overrides what it needs. Steps are asked in
    the order given, while a case is left to run or, with none left, until a failure
    (a step may then add a case: ``campaign --explore``).
    """

    def before(self, plan: Plan) -> Plan:
        """Before the next case is chosen: the plan to choose it from.

        ``plan`` has every result so far recorded; a step may hold cases back
        (:func:`hold_back`), which counts for this choice only: the next one starts
        again from the recorded plan. Return ``plan`` to change nothing.
        """
        return plan

    def after(self, case: PlannedCase, result: CaseResult, plan: Plan) -> None:
        """After ``case`` flew: ``result`` is recorded in ``plan`` (its stop rule applied)."""


def run_campaign(
    plan: Plan,
    executor: Executor,
    on_result: Callable[[PlannedCase, Plan], None] | None = None,
    *,
    steps: Sequence[CampaignStep] = (),
) -> Plan:
    """Execute the cases still to run, in order, until done or stopped.

    Each round: the steps' :meth:`~CampaignStep.before` (in order) give the plan to
    choose from; its first case still to run is executed and recorded; the steps'
    :meth:`~CampaignStep.after` run, then ``on_result``. A failure ends the campaign
    (the stop rule: nothing after it in the order runs).

    Parameters
    ----------
    plan
        The plan (recorded outcomes already applied).
    executor
        Runs each case.
    on_result
        Called after each case with the case as recorded and the updated plan
        (for progress bars and incremental files).
    steps
        What is done around every case (:class:`CampaignStep`).

    Returns
    -------
    Plan
        The plan as flown: every result recorded, with the last choice's cases held
        back (a step's :meth:`~CampaignStep.before`) where nothing was left to run.
    """
    recorded = plan
    while True:
        view = recorded
        if recorded.to_run() or not any(c.outcome is Outcome.FAILED for c in recorded.cases):
            for step in steps:  # also with none left: a step may add a case (explore)
                view = step.before(view)
        todo = view.to_run()
        if not todo:
            return view
        pc = todo[0]
        result = executor.execute(pc)
        if pc.added_by is not None:  # a step added it (or re-planned a case not to be run)
            rest = tuple(c for c in recorded.cases if not c.case.same_as(pc.case))
            recorded = replace(recorded, cases=(*rest, pc))
        recorded = record(recorded, pc.case, result)
        view = record(view, pc.case, result)
        done = view.find(pc.case.beta_deg, pc.case.phi_deg)
        for step in steps:
            step.after(done, result, view)
        if on_result is not None:
            on_result(done, view)
        if result.outcome is Outcome.FAILED:
            return view


def check_plan_path(path: str | Path) -> Path:
    """Check, before any work, that a plan can be written to ``path`` (``.csv`` or ``.json``).

    Raises
    ------
    OutputError
        One line naming ``path``: a folder, a missing or read-only folder, another suffix.
    """
    path = check_path_name(path, param="out")
    if path.is_dir():
        raise OutputError(
            f"out = {path}: is a folder; give a file name ending in .csv or .json", param="out"
        )
    if path.suffix.lower() not in (".csv", ".json"):
        raise OutputError(f"out = {path}: the plan is written as .csv or .json", param="out")
    if not path.parent.is_dir():
        raise OutputError(f"out = {path}: folder {path.parent} does not exist", param="out")
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise OutputError(f"out = {path}: cannot write there (permission denied)", param="out")
    return path


def write_plan(plan: Plan, path: str | Path) -> Path:
    """Write a plan as CSV or JSON, by the file's suffix, atomically (all or nothing)."""
    path = check_plan_path(path)
    text = plan.to_json() if path.suffix.lower() == ".json" else plan.to_csv()
    return atomic_write(path, text)
