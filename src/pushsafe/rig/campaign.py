"""A campaign at the rig: the plan, the next case's set-points, and what may be recorded.

:class:`Campaign` joins the library pieces the console needs and nothing else:
:func:`~pushsafe.planning.make_plan` and :func:`~pushsafe.planning.record`
(order and stop rule), :func:`~pushsafe.design.design_at_roll` (set-points)
and, where an uncertainty description is given,
:func:`~pushsafe.sweep.estimate.estimate_failures` (static backend).
Records are replayed in recording order onto the plan, so the state after a
restart is the state before it.

Only the *next* case of the plan may be recorded: the stop rule depends on
the order, and a stale page (or a double click) must not record the case
after it.

With a run-time guard (``--guard LEVEL|auto``, :mod:`pushsafe.guard`) every case
carries its abort level: the level given, or for ``auto`` the level of
:meth:`~pushsafe.guard.GuardSettings.level_for` from the learned prediction of the
case (the cap without one), at :data:`LEVEL_STEP` and never above ``auto``'s.
A case is then ``success``, ``failed`` or ``aborted`` (the guard stopped it
before any rotor saturated, at the roll ``aborted_at_phi_deg``, in ``[0, phi0]``);
an abort does not stop the campaign (:func:`~pushsafe.planning.record`). Each
record keeps the level it was flown with.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from .._util import json_ready
from ..design import design_at_roll
from ..errors import PushsafeError
from ..guard import RAMP_DEG_S, GuardSettings, parse_guard
from ..outcomes import OUTCOME_WORDS
from ..planning import (
    Case,
    CaseResult,
    Outcome,
    Plan,
    PlannedCase,
    Status,
    hold_back,
    make_plan,
    record,
)
from ..platform import Platform
from ..zones import ZoneSettings, ZoneSource, zone_settings
from .store import Record

__all__ = [
    "FORCE_MAX",
    "LEVEL_STEP",
    "NOTE_MAX",
    "Campaign",
    "NewRecord",
    "OUTCOMES_COLUMNS",
    "RigConflict",
    "RigInputError",
    "guard_text",
    "outcomes_csv",
    "parse_record",
    "ramp_text",
]

#: Largest note kept with a record, characters.
NOTE_MAX = 500
#: Largest measured force accepted, N (a typing slip, not a push, above it).
FORCE_MAX = 10_000.0
#: ``auto``'s abort levels are shown, set and kept at this step (normalised command), rounded
#: down: the level the person sets on the vehicle is the one the console keeps.
LEVEL_STEP = 0.001
_FIELDS = {"beta_deg", "phi_deg", "outcome", "f_measured_n", "note", "aborted_at_phi_deg"}


def guard_text(level: float | None) -> str:
    """The abort level in words: ``abort if any motor command > 0.93`` (or ``no guard``)."""
    if level is None:
        return "no guard (the paper's procedure)"
    return f"abort if any motor command > {round(level, 3):g}"


def ramp_text(ramp_deg_s: float | None = RAMP_DEG_S) -> str:
    """``ramp 6 deg/s``."""
    return "" if ramp_deg_s is None else f"ramp {ramp_deg_s:g} deg/s"


class RigInputError(PushsafeError):
    """A record is malformed (HTTP 400)."""


class RigConflict(PushsafeError):
    """A well-formed record for a case that is not to be run now (HTTP 409)."""


@dataclass(frozen=True)
class NewRecord:
    """A checked record, ready to store."""

    beta_deg: float
    phi_deg: float
    outcome: Outcome
    f_measured_n: float | None
    note: str
    aborted_at_phi_deg: float | None = None


def _number(doc: dict, key: str, required: bool = True) -> float | None:
    v = doc.get(key)
    if v is None and not required:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise RigInputError(f"{key} = {v!r}: must be a finite number")
    return float(v)


def parse_record(doc: Any, guard: GuardSettings | None = None) -> NewRecord:
    """Check a ``POST /api/outcomes`` body; raise :class:`RigInputError` naming the field.

    ``aborted_at_phi_deg`` (the roll the push had reached when the guard acted) is
    required for ``aborted`` and refused otherwise; ``aborted`` needs a console with a
    guard (``guard`` on).
    """
    if not isinstance(doc, dict):
        raise RigInputError("the body must be a JSON object")
    extra = sorted(set(doc) - _FIELDS)
    if extra:
        raise RigInputError(f"unknown field {extra[0]!r}; allowed: {', '.join(sorted(_FIELDS))}")
    beta = _number(doc, "beta_deg")
    phi = _number(doc, "phi_deg")
    word = doc.get("outcome")
    if not isinstance(word, str) or word not in {o.value for o in Outcome}:
        raise RigInputError(f"outcome = {word!r}; allowed: {OUTCOME_WORDS}")
    reached = _number(doc, "aborted_at_phi_deg", required=False)
    if word == Outcome.ABORTED.value:
        if guard is None or not guard.on:
            raise RigInputError(
                "outcome = 'aborted': this console flies no guard (--guard off), so no push is "
                "aborted by it; start pushsafe rig with --guard LEVEL or --guard auto"
            )
        if reached is None:
            raise RigInputError(
                "aborted_at_phi_deg: required for an aborted case (the roll the push had "
                "reached when the guard acted, deg)"
            )
        if not 0.0 <= reached <= abs(phi) + 1e-9:
            raise RigInputError(
                f"aborted_at_phi_deg = {reached:g} deg: allowed 0 to the case's phi0 = "
                f"{abs(phi):g} deg"
            )
    elif reached is not None:
        raise RigInputError(f"aborted_at_phi_deg: only for an aborted case (outcome = {word!r})")
    force = _number(doc, "f_measured_n", required=False)
    if force is not None and not 0 <= force <= FORCE_MAX:
        raise RigInputError(f"f_measured_n = {force:g} N: allowed 0 to {FORCE_MAX:g} N")
    note = doc.get("note", "")
    if note is None:
        note = ""
    if not isinstance(note, str):
        raise RigInputError("note must be text")
    note = note.strip()
    if len(note) > NOTE_MAX:
        raise RigInputError(f"note has {len(note)} characters; at most {NOTE_MAX}")
    if any(ord(c) < 32 or ord(c) == 127 for c in note):
        raise RigInputError("note must be one line of text (no control characters)")
    return NewRecord(abs(beta), abs(phi), Outcome(word), force, note, reached)


@dataclass
class Campaign:
    """The cases of one campaign, where their zones come from, and the vehicle.

    Attributes
    ----------
    platform : Platform
        The vehicle (for set-points and the file's fingerprint).
    cases : sequence of Case
        The planned cases.
    zones : ZoneSource
        Model zones or a zone table.
    settings : ZoneSettings
        Settings of the set-point model (forces and rotor shares).
    pfail : dict
        ``(beta_deg, phi_deg) -> FailureEstimate`` where an uncertainty
        description was given (see :meth:`with_failure_probability`).
    """

    platform: Platform
    cases: Sequence[Case]
    zones: ZoneSource
    settings: ZoneSettings = ZoneSettings()
    pfail: dict = field(default_factory=dict)
    pfail_model: str = ""
    learner: Any = None
    max_risk: float = 0.05
    guard: GuardSettings = GuardSettings()

    def __post_init__(self) -> None:
        self.settings = zone_settings(self.settings)
        self.guard = parse_guard(self.guard)

    @property
    def learning_on(self) -> bool:
        """Whether the console learns from the uploaded logs (``--headroom`` given)."""
        return self.learner is not None and self.learner.on

    def fingerprint(self) -> dict[str, Any]:
        """What a campaign file must have been made for."""
        phys = {k: v for k, v in self.platform.to_dict().items() if k != "source"}
        return {
            "platform": json_ready(phys),
            "cases": [[c.beta_deg, c.phi_deg] for c in self.cases],
            "zones": self.zones.description,
        }

    def with_failure_probability(
        self, uncertainty, samples: int | None = None, seed: int = 0
    ) -> Campaign:
        """P(failure) of every case in the domain (static backend), kept for the page."""
        from ..sampling import Uncertainty, load_uncertainty
        from ..sweep.estimate import DEFAULT_SAMPLES, INTERVAL, estimate_failures

        # read (and checked) even when no case is in the domain
        unc = uncertainty if isinstance(uncertainty, Uncertainty) else load_uncertainty(uncertainty)
        n = DEFAULT_SAMPLES if samples is None else samples
        cases = [
            (c.beta_deg, c.phi_deg)
            for c in self.cases
            if 0 < c.beta_deg <= 90 and 0 <= c.phi_deg < c.beta_deg
        ]
        est = {}
        if cases:
            found = estimate_failures(
                self.platform, cases, unc, backend="static", samples=n, seed=seed,
                model=self.settings.model,
            )  # fmt: skip
            est = dict(zip(cases, found, strict=True))
        self.pfail = est
        first = next(iter(est.values()), None)
        self.pfail_model = f"{first.model_text()}; 95 % {INTERVAL} intervals" if first else ""
        return self

    # -- plan -------------------------------------------------------------------
    def plan(self, records: Sequence[Record], learned=None) -> Plan:
        """The plan with every record applied in recording order (stop rule included).

        With ``learned`` (a :class:`~.learning.LearnedState` of these records),
        no case still to run whose predicted P(failure) exceeds
        :attr:`max_risk` is run (:func:`~pushsafe.planning.hold_back`).
        """
        plan = make_plan(self.cases, self.zones)
        for r in records:
            details = {
                "id": r.id,
                "f_measured_n": r.f_measured_n,
                "note": r.note,
                "aborted_at_phi_deg": r.aborted_at_phi_deg,
                "guard_level": r.guard_level,
            }
            plan = record(plan, Case(r.beta_deg, r.phi_deg), CaseResult(r.outcome, details=details))
        learned_on = learned is not None and learned.vehicle is not None and self.learning_on
        if learned_on:
            preds = self.learner.predict(learned, [pc.case for pc in plan.to_run()])
            risks = {Case(*k): p.p_failure for k, p in preds.items() if p.p_failure is not None}
            from ..learn import beyond_measured

            held = beyond_measured(learned.vehicle, list(preds.values()))
            plan = hold_back(
                plan, risks, self.max_risk, "learned from the flights at the rig", held=held
            )
        return self._with_guard(plan, learned if learned_on else None)

    def _with_guard(self, plan: Plan, learned) -> Plan:
        """Every case with its ramp, and its abort level: a flown one's as recorded, a case
        to run by the guard (``auto``: from the learned prediction of the case, as the page
        shows it, the cap without one); a case not run has none (as ``pushsafe plan``)."""
        todo = [pc.case for pc in plan.cases if pc.status is Status.TO_RUN]
        preds = {}
        if self.guard.mode == "auto" and learned is not None and todo:
            preds = self.learner.predict(learned, todo)
        out = []
        for pc in plan.cases:
            if pc.outcome is not None:
                level = (pc.result.details if pc.result else {}).get("guard_level")
            elif pc.status is Status.TO_RUN:
                p = preds.get((pc.case.beta_deg, pc.case.phi_deg))
                level = self.guard_level(p)
            else:
                level = None
            out.append(replace(pc, guard_level=level, ramp_deg_s=RAMP_DEG_S))
        return replace(plan, cases=tuple(out))

    def guard_level(self, prediction=None) -> float | None:
        """The abort level of a case with this learned prediction (a
        :class:`~pushsafe.learn.result.CasePrediction`, or None), None unguarded.

        ``auto``'s is :meth:`~pushsafe.guard.GuardSettings.level_for` rounded down to
        :data:`LEVEL_STEP` (what the person sets is what is kept).
        """
        if self.guard.mode != "auto":
            return self.guard.level_for()
        high = None if prediction is None else prediction.command_high
        limit = None if prediction is None else prediction.command_limit
        level = self.guard.level_for(high, limit)
        steps = round(1.0 / LEVEL_STEP)
        return math.floor(level * steps + 1e-6) / steps

    def check_next(self, records: Sequence[Record], rec: NewRecord, learned=None) -> PlannedCase:
        """The plan's next case (with its abort level); :class:`RigConflict` unless ``rec`` is
        for it."""
        if learned is not None and tuple(r.id for r in records) != tuple(k[0] for k in learned.key):
            raise RigConflict("the records changed while this one was sent: reload and retry")
        plan = self.plan(records, learned)
        todo = plan.to_run()
        label = Case(rec.beta_deg, rec.phi_deg).label()
        if not todo:
            why = "the campaign is stopped" if _stopped(plan) else "every case is done"
            raise RigConflict(f"case {label} is not to be run now: {why}")
        nxt = todo[0]
        if not nxt.case.same_as(Case(rec.beta_deg, rec.phi_deg)):
            try:
                pc = plan.find(rec.beta_deg, rec.phi_deg)
                where = pc.status_text
            except KeyError:
                where = "not in the plan"
            raise RigConflict(
                f"case {label} is not to be run now ({where}); the next case is {nxt.case.label()}"
            )
        return nxt

    # -- what the page shows ----------------------------------------------------------
    def setpoints(self, pc: PlannedCase) -> dict[str, Any]:
        """The next case as the rig sets it up."""
        c = pc.case
        doc: dict[str, Any] = {
            "beta_deg": c.beta_deg,
            "phi_deg": c.phi_deg,
            "phi_ref_deg": c.phi_deg,
            "alpha_deg": c.beta_deg - c.phi_deg,
            "zone": pc.zone.value,
            "risk": pc.risk,
            "order": pc.order,
            "p_failure": self._pfail(c),
            "guard_level": pc.guard_level,
            "guard_text": guard_text(pc.guard_level),
            "ramp_deg_s": pc.ramp_deg_s,
            "ramp_text": ramp_text(pc.ramp_deg_s),
        }
        try:
            d = design_at_roll(self.platform, c.beta_deg, c.phi_deg, self.settings)
        except PushsafeError as exc:
            doc.update(f_e_n=None, t_sum_n=None, rotor_thrust_n=None, setpoint_note=str(exc))
            return doc
        doc.update(
            f_e_n=d.force_n,
            t_sum_n=d.t_sum_n,
            rotor_thrust_n=list(d.rotor_thrust_n),
            rotor_share_of_t_max=list(d.rotor_share),
            rotor_labels=list(d.rotor_labels),
            t_max_n=d.t_max_n,
            model_zone=d.zone.value,
            setpoint_note=(
                f"forces from the {self.settings.model} model of {self.platform.name}; "
                "phi_ref is the roll reference, alpha the joint lock angle (alpha = beta - phi)"
            ),
        )
        return doc

    def _pfail(self, c: Case) -> dict | None:
        e = self.pfail.get((c.beta_deg, c.phi_deg))
        return None if e is None else e.to_dict()

    def state(
        self,
        records: Sequence[Record],
        learned=None,
        before: dict | None = None,
        logs: dict | None = None,
        uploads: dict | None = None,
        running: bool = False,
    ) -> dict[str, Any]:
        """The ``GET /api/state`` document.

        ``learned`` is the latest :class:`~.learning.LearnedState` (of ``records``, or of
        earlier ones while ``running``: a learning run of the records and uploads now is
        under way), ``before`` the predictions made before each case flew (by record id),
        ``logs`` the file names of the latest upload and ``uploads`` the
        numbers of every upload (by record id; the latest is the one used).
        """
        plan = self.plan(records, learned)
        by_case = {(r.beta_deg, r.phi_deg): r for r in records}
        cases = []
        for pc in plan.cases:
            d = pc.to_dict()
            r = by_case.get((pc.case.beta_deg, pc.case.phi_deg))
            d["p_failure"] = self._pfail(pc.case)
            d["f_measured_n"] = None if r is None else r.f_measured_n
            d["record_note"] = "" if r is None else r.note
            d["aborted_at_phi_deg"] = None if r is None else r.aborted_at_phi_deg
            d["guard_text"] = guard_text(pc.guard_level)
            cases.append(d)
        todo = plan.to_run()
        return json_ready(
            {
                "platform": self.platform.name,
                "zones": plan.zones_description,
                "settings": self.settings.to_dict(),
                "guard": {
                    "on": self.guard.on,
                    "mode": self.guard.mode,
                    "level": self.guard.level,
                    "ramp_deg_s": RAMP_DEG_S,
                    "text": self.guard.describe(),
                },
                "p_failure_model": self.pfail_model or None,
                "cases": cases,
                "next": self.setpoints(todo[0]) if todo else None,
                "stopped": _stopped(plan),
                "finished": not todo,
                "records": len(records),
                "last": records[-1].to_dict() if records else None,
                **self._learning(
                    plan, records, learned, before or {}, logs or {}, uploads or {}, running
                ),
            }
        )

    def _learning(
        self, plan: Plan, records, learned, before: dict, logs: dict, uploads: dict, running=False
    ) -> dict:
        """``learning``, ``learned`` and ``predictions`` of the state document.

        ``learning.running``: a learning run from every record and upload now
        (``learning.learning_from`` flown cases) is under way, and what is shown
        was learned from ``learned.flights`` of them before (none: ``learned`` None).
        A flown case's row says how many uploads it had (``uploads``) and which
        of them is used (``upload_used``, 1-based: the latest) and its number
        in the file (``upload_id``).
        """
        on = self.learning_on
        running = bool(on and running)
        lv = learned.vehicle if learned is not None else None
        why = ""
        if not on:
            why = "learning is off: start pushsafe rig with --headroom auto or a number"
        elif lv is None:
            if running:
                why = f"learning from {len(records)} flown case(s)…"
            else:
                why = learned.why if learned is not None else "nothing learned yet"
        doc: dict[str, Any] = {
            "learning": {
                "on": on,
                "running": running,
                "learning_from": len(records) if running else None,
                "max_risk": self.max_risk,
                "headroom": self.learner.headroom.describe() if on else None,
                "why": why,
                "method": lv.method if lv is not None else None,
                "notes": list(lv.notes) if lv is not None else [],
            },
            "learned": None,
            "predictions": [],
        }
        if lv is not None:
            q = lv.quantities()
            doc["learned"] = {
                name: {k: getattr(q[name], k) for k in ("mean", "low", "high", "unit", "told")}
                for name in ("max_per_rotor", "thrust_curve", "com_offset_y")
            }
            doc["learned"]["flights"] = len(learned.key)
            doc["learned"]["seconds"] = lv.seconds
            doc["learned"]["fit"] = lv.fit().to_dict() | {"text": lv.fit().describe()}
        todo = [pc.case for pc in plan.cases if pc.outcome is None]
        now = self.learner.predict(learned, todo) if on and learned is not None else {}
        measured = (learned.measured or {}) if learned is not None else {}
        flown = {}  # record id -> its flight, as learned (by the ids the state was learned of)
        if learned is not None:
            flown = {k[0]: f for k, f in zip(learned.key, learned.flights, strict=False)}
        rows = []
        for r in records:
            p = before.get(r.id)
            fl = flown.get(r.id)
            notes = list(fl.notes) if fl is not None and r.id in logs else []
            ups = uploads.get(r.id, [])
            rows.append(
                {
                    "beta_deg": r.beta_deg,
                    "phi_deg": r.phi_deg,
                    "flown": True,
                    "outcome": r.outcome.value,
                    "aborted_at_phi_deg": r.aborted_at_phi_deg,
                    "guard_level": r.guard_level,
                    "logs": logs.get(r.id, []),
                    "uploads": len(ups),
                    "upload_used": len(ups) if ups else None,
                    "upload_id": ups[-1] if ups else None,
                    "predicted_max_command": None if p is None else p.get("command"),
                    "predicted_max_command_low": None if p is None else p.get("command_low"),
                    "predicted_max_command_high": None if p is None else p.get("command_high"),
                    "p_saturation": None if p is None else p.get("p_failure"),
                    "measured_max_command": measured.get(r.id),
                    "log_notes": notes,
                }
            )
        for pc in plan.cases:
            if pc.outcome is not None:
                continue
            p = now.get((pc.case.beta_deg, pc.case.phi_deg))
            rows.append(
                {
                    "beta_deg": pc.case.beta_deg,
                    "phi_deg": pc.case.phi_deg,
                    "flown": False,
                    "status": pc.status.value,
                    "predicted_max_command": None if p is None else p.command,
                    "predicted_max_command_low": None if p is None else p.command_low,
                    "predicted_max_command_high": None if p is None else p.command_high,
                    "p_saturation": None if p is None else p.p_failure,
                    "note": "" if p is None else p.note,
                }
            )
        doc["predictions"] = rows
        return doc

    def prediction_for(self, learned, beta_deg: float, phi_deg: float) -> dict | None:
        """The prediction of a case under ``learned``, JSON-ready, to keep with its record."""
        if not self.learning_on or learned is None or learned.vehicle is None:
            return None
        p = self.learner.predict(learned, [Case(beta_deg, phi_deg)])
        got = next(iter(p.values()), None)
        if got is None:
            return None
        doc = got.to_dict()
        doc["learned_from"] = len(learned.key)
        return json_ready(doc)


def _stopped(plan: Plan) -> bool:
    """A failure was recorded: by the stop rule, the campaign is over."""
    return any(pc.outcome is Outcome.FAILED for pc in plan.cases)


#: The columns of ``GET /api/outcomes.csv``.
OUTCOMES_COLUMNS = (
    "beta_deg",
    "phi_deg",
    "outcome",
    "f_measured_n",
    "note",
    "recorded_at",
    "aborted_at_phi_deg",
    "guard_level",
)


def outcomes_csv(records: Sequence[Record]) -> str:
    """The records as a ``plan --outcomes`` file (extra columns are ignored there), which
    ``pushsafe learn`` also reads as a manifest without logs: an ``aborted`` row with the roll
    it reached (``aborted_at_phi_deg``, deg) and every row with the abort level it was flown
    with (``guard_level``; empty: unguarded)."""
    import csv
    import io

    def opt(v: float | None) -> str:
        return "" if v is None else _exact(v)

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(OUTCOMES_COLUMNS)
    for r in records:
        w.writerow(
            [
                _exact(r.beta_deg),
                _exact(r.phi_deg),
                r.outcome.value,
                opt(r.f_measured_n),
                r.note,
                r.recorded_at,
                opt(r.aborted_at_phi_deg),
                opt(r.guard_level),
            ]
        )
    return buf.getvalue()


def _exact(v: float) -> str:
    """``30`` for 30.0, and every digit where fewer would change the number."""
    short = f"{v:g}"
    return short if float(short) == v else repr(float(v))
