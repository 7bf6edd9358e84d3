"""The simulator as a campaign executor (:class:`pushsafe.planning.Executor`), and its campaign.

:class:`SimulationExecutor` flies one planned case (against a truth, optionally) and
writes its folder; :func:`fly_campaign` is the one campaign runner of ``pushsafe
campaign`` (with or without ``--truth``/``--learn``): the plan flown by
:func:`pushsafe.planning.run_campaign` with ``campaign.csv`` kept current after every
case, Ctrl-C turned into :class:`CampaignInterrupted` that counts what is kept, and
``evaluation.png`` at the end. What else is done around each case (the learning of
``--learn``, :class:`pushsafe.learn.rehearse.Rehearsing`) comes in as a
:class:`~pushsafe.planning.CampaignStep`.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._util import atomic_write, replacing_dir, staged_dir
from ..errors import PushsafeError
from ..planning import (
    CampaignStep,
    CaseResult,
    Outcome,
    Plan,
    PlannedCase,
    Status,
    record,
    run_campaign,
)
from ..platform import Platform
from .controllers import DEFAULT_CONTROLLER, ControllerEntry, get_controller
from .episode import nominal_plan, run_episode, write_episode
from .guard import Guard
from .result import Episode, EpisodeConfig, check_duration
from .rollout import run_one
from .scene import build_scene

__all__ = [
    "CASE_LOG_FORMATS",
    "Battery",
    "CampaignInterrupted",
    "SimulationExecutor",
    "CampaignFiles",
    "case_folder_name",
    "check_truth",
    "fly_campaign",
    "run_truth_episode",
]

#: The formats of the logs a case flown against a truth gets (``simulate --export csv``'s).
CASE_LOG_FORMATS = ("csv",)


def case_folder_name(case: PlannedCase) -> str:
    """Folder of a case's files: ``case-03_beta60_phi15`` (order, then the angles)."""
    order = "xx" if case.order is None else f"{case.order:02d}"
    return f"case-{order}_beta{case.case.beta_deg:g}_phi{case.case.phi_deg:g}"


def check_truth(truth: Platform, belief: Platform) -> None:
    """Refuse a truth the belief's controller cannot fly: another number of rotors.

    Raises
    ------
    PushsafeError
        One line (``param="truth"``).
    """
    if truth.n_rotors != belief.n_rotors:
        raise PushsafeError(
            f"truth = {truth.name!r}: {truth.n_rotors} rotors, but the belief (the platform "
            f"planned with) has {belief.n_rotors}; a truth is the belief's vehicle with other "
            "values (ceiling, curve, mass, CoM), its rotors the same",
            param="truth",
        )


def run_truth_episode(
    truth: Platform,
    belief: Platform,
    beta_deg: float,
    phi_deg: float,
    config: EpisodeConfig | None = None,
    seed: int = 0,
    controller: str | ControllerEntry | None = None,
    guard: Guard | None = None,
) -> Episode:
    """Fly the vehicle as it is (``truth``) with a controller that believes ``belief``.

    The MuJoCo scene, the actuators' limit and the judge are the truth's
    (:func:`~pushsafe.sim.episode.nominal_plan` of ``truth``); the controller is
    reset with ``belief`` and the belief's scene of the same case, so it
    allocates and feeds forward with the thrusts, ceiling and CoM it believes.
    With ``truth == belief`` this is :func:`~pushsafe.sim.episode.run_episode`.
    A truth with another number of rotors is refused (:func:`check_truth`).
    ``controller``: a name or entry of :mod:`pushsafe.sim.controllers` (default
    ``interaction``). ``guard``: the run-time guard (:mod:`pushsafe.sim.guard`), watching
    the commands the vehicle flown is given.
    """
    check_truth(truth, belief)
    plan, flown = nominal_plan(
        truth, beta_deg, phi_deg, config, seed, controller=controller, guard=guard
    )
    told = belief.mirrored() if beta_deg < 0 else belief
    sc = plan.scene
    scene = build_scene(told, sc.beta0, sc.phi0).with_standoff(sc.standoff)
    return run_one(flown, plan, belief=(scene, told))


@dataclass
class Battery:
    """The batteries of a campaign against a truth: which one flies, and its charge.

    With the truth's ``thrust.battery_s`` a battery is swapped when the next flight would
    not fit in the charge left; with ``thrust.sag`` every rotor's ceiling during a flight
    is ``1 - sag (1 - c)`` of the full battery's, ``c`` the charge at its middle.
    """

    number: int = 1
    charge: float = 1.0

    def fly(self, truth: Platform, flight_s: float) -> tuple[Platform, dict[str, Any]]:
        """The truth as this flight's battery leaves it, and what to record of the battery
        (nothing without ``battery_s``)."""
        if truth.battery_s is None:
            return truth, {}
        if self.charge * truth.battery_s < flight_s:
            self.number, self.charge = self.number + 1, 1.0
        start = self.charge
        mid = start - 0.5 * flight_s / truth.battery_s
        self.charge = max(0.0, start - flight_s / truth.battery_s)
        if truth.sag:
            f = 1.0 - truth.sag * (1.0 - mid)
            base = truth.rotor_scale or (1.0,) * truth.n_rotors
            truth = replace(truth, rotor_scale=tuple(min(1.5, max(0.5, s * f)) for s in base))
        return truth, {"battery": self.number, "charge": round(start, 6)}


@dataclass
class SimulationExecutor:
    """Flies each planned case in the simulator and reports its outcome.

    Parameters
    ----------
    platform
        The vehicle (as believed, when ``truth`` is given).
    duration
        Episode length, s (``None``: :meth:`EpisodeConfig.for_case`).
    seed
        Seed of every episode's initial perturbation.
    out
        Folder for per-case folders (episode files); ``None`` writes nothing.
    render
        Also render ``scene.png`` for each case.
    truth
        The vehicle as it is: flown instead of ``platform``, whose controller
        still believes ``platform`` (:func:`run_truth_episode`); each case's
        folder then also holds its logs (``simulate --export csv``'s files:
        :func:`~pushsafe.logs.writers.write_episode_logs`). ``None``: fly
        ``platform`` itself, exactly as before.
    controller
        The controller every case is flown with: a name of
        :mod:`pushsafe.sim.controllers` (``interaction``, ``hold``, ``module:Class``)
        or an entry.
    log_formats
        The formats of a truth's case logs (:data:`~pushsafe.logs.writers.LOG_FORMATS`:
        ``csv``, the default, or ``ulog``, PX4's format with the wrench as CSV).

    With a truth that has ``thrust.battery_s`` the flights run on numbered batteries,
    swapped when the next flight would not fit in the charge left; with ``thrust.sag``
    each flight's rotors lose ``sag (1 - c)`` of their ceiling, ``c`` the charge at the
    middle of the flight. ``campaign.csv`` records each flight's battery and its charge
    at the start.

    Attributes
    ----------
    episodes : list of Episode
        Every episode flown, in order.
    finished : list of (PlannedCase, CaseResult)
        Every case whose folder is written, in order (a campaign interrupted between
        the folder and its row in ``campaign.csv`` still counts it: :func:`fly_campaign`).
    """

    platform: Platform
    duration: float | None = None
    seed: int = 0
    out: Path | None = None
    render: bool = True
    truth: Platform | None = None
    controller: str | ControllerEntry = DEFAULT_CONTROLLER
    log_formats: tuple[str, ...] = CASE_LOG_FORMATS
    episodes: list[Episode] = field(default_factory=list)
    render_notes: list[str] = field(default_factory=list)
    finished: list[tuple[PlannedCase, CaseResult]] = field(default_factory=list)
    battery: Battery = field(default_factory=lambda: Battery(), repr=False)

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise PushsafeError(f"seed = {self.seed}: must be >= 0", param="seed")
        if self.duration is not None:
            check_duration(self.duration)
        if self.truth is not None:
            check_truth(self.truth, self.platform)
        get_controller(self.controller)  # an unknown name: one line, before any flight

    def check(self, plan: Plan) -> None:
        """Refuse, before any flight, a case to run whose episode does not fit ``duration``."""
        for pc in plan.to_run():
            EpisodeConfig.for_case(pc.case.phi_deg, self.duration)

    def execute(self, case: PlannedCase) -> CaseResult:
        """Run one episode; ``SUCCESS`` only if the push settled and held."""
        cfg = EpisodeConfig.for_case(case.case.phi_deg, self.duration)
        b, f = case.case.beta_deg, case.case.phi_deg
        ctrl = self.controller
        battery: dict[str, Any] = {}
        flown = self.truth
        guard = None if case.guard_level is None else Guard(case.guard_level)
        if self.truth is None:
            ep = run_episode(self.platform, b, f, cfg, self.seed, ctrl, guard=guard)
        else:
            flown, battery = self.battery.fly(self.truth, cfg.duration)
            ep = run_truth_episode(flown, self.platform, b, f, cfg, self.seed, ctrl, guard)
        self.episodes.append(ep)
        details: dict[str, Any] = {
            k: v
            for k, v in ep.to_dict().items()
            if k
            in (
                "f_e_measured",
                "f_e_predicted",
                "roll_measured_deg",
                "rotor_thrust_measured",
                "rotor_thrust_predicted",
                "saturated_rotors",
                "realtime_factor",
            )
        }
        outcome = ep.outcome.to_outcome()
        reason = ep.outcome.value
        if ep.saturated_rotor_labels:
            reason += f" ({', '.join(ep.saturated_rotor_labels)})"
        if guard is not None:
            d = ep.details
            details["guard_level"] = guard.level
            details["aborted_at_phi_deg"] = d.get("aborted_at_phi_deg")
            if outcome is Outcome.ABORTED:
                lab = self.platform.rotor_labels()[int(d["abort_rotor"]) - 1]
                reason += (
                    f" at roll {abs(d['aborted_at_phi_deg']):.1f} deg (rotor {lab} command "
                    f"{d['abort_command']:.3f} > {guard.level:.3f})"
                )
        details.update(battery)
        result = CaseResult(outcome, reason=reason, details=details)
        if self.out is not None:
            # the case's folder appears whole or not at all (Ctrl-C, full disk)
            folder = Path(self.out) / case_folder_name(case)
            details["folder"] = str(folder)
            logs = self.log_formats if self.truth is not None else ()
            with staged_dir(self.out) as tmp:
                written = write_episode(
                    ep, tmp / folder.name, render=self.render, logs=logs, vehicle=flown
                )
            self.finished.append((case, result))
            if written["render"] not in (None, "not requested"):
                self.render_notes.append(written["render"])
        return result


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C during a simulated campaign; the cases flown so far are kept.

    ``str()`` of it is the line to print: what was flown and where it is kept.

    Attributes
    ----------
    flown, total : int
        Cases flown and kept (each a row of ``campaign.csv`` and its folder), and
        cases planned to run.
    out : Path
        The campaign's folder (removed again, or as an earlier run left it, when
        nothing was flown).
    """

    def __init__(self, flown: int, total: int, out: Path) -> None:
        self.flown, self.total, self.out = flown, total, Path(out)
        if flown:
            text = (
                f"interrupted: {flown} of {total} cases flown and kept in "
                f"{self.out / 'campaign.csv'} and their folders"
            )
        else:
            text = f"interrupted: 0 of {total} cases flown; nothing kept in {self.out}"
        super().__init__(text)


class CampaignFiles(CampaignStep):
    """The step that keeps ``campaign.csv`` in ``out`` current: rewritten after every case.

    It is :func:`fly_campaign`'s first step, so the row of a flown case is written
    before any later step (learning, seconds to minutes) runs.
    """

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.kept: Plan | None = None

    def after(self, case: PlannedCase, result: CaseResult, plan: Plan) -> None:
        """Write ``plan`` as ``campaign.csv`` (atomically)."""
        self.write(plan)

    def write(self, plan: Plan) -> None:
        """Replace ``campaign.csv`` with ``plan`` in one rename (with each flight's
        ``battery`` and its ``charge`` at the start, where the truth has a battery, and
        ``aborted_at_phi_deg``, the roll an aborted push reached, where pushes are guarded)."""
        text = plan.to_csv()
        got = {
            (c.case.beta_deg, c.case.phi_deg): c.result.details
            for c in plan.cases
            if c.result is not None
        }
        extra = [
            k
            for k in ("aborted_at_phi_deg", "battery", "charge")
            if any(k in d for d in got.values())
            or (k == "aborted_at_phi_deg" and any(c.guard_level is not None for c in plan.cases))
        ]
        if extra:
            rows = list(csv.reader(io.StringIO(text)))
            head = rows[0]
            ib, ip = head.index("beta_deg"), head.index("phi_deg")
            out = [head + extra]
            for r in rows[1:]:
                d = got.get((float(r[ib]), float(r[ip])), {})
                out.append(r + [_cell(k, d.get(k)) for k in extra])
            buf = io.StringIO()
            csv.writer(buf, lineterminator="\n").writerows(out)
            text = buf.getvalue()
        atomic_write(self.out / "campaign.csv", text)
        self.kept = plan


def _cell(key: str, value: Any) -> str:
    """One extra column's text: empty for none, an aborted roll to 0.001 deg."""
    if value is None:
        return ""
    if key == "aborted_at_phi_deg":
        return f"{abs(float(value)):.3f}"
    return str(value)


class _NothingFlown(Exception):
    """Ctrl-C before any case was kept: not a KeyboardInterrupt, so the folder rolls back."""


def fly_campaign(
    plan: Plan,
    executor: SimulationExecutor,
    *,
    steps: Sequence[CampaignStep] = (),
    on_case: Callable[[PlannedCase, Plan], None] | None = None,
) -> Plan:
    """Fly ``plan`` with ``executor`` into its folder: the one campaign runner.

    ``executor.out`` is made this run's folder (:func:`pushsafe._util.replacing_dir`: an
    earlier run's files are replaced as a whole). The plan is flown by
    :func:`pushsafe.planning.run_campaign` (order, stop rule, ``steps``), with
    :class:`CampaignFiles` first: after every case ``campaign.csv`` is replaced
    atomically and the case's folder appears whole (:func:`pushsafe._util.staged_dir`),
    so an interruption keeps every case flown. At the end ``evaluation.png`` is drawn.

    Parameters
    ----------
    steps
        What else is done around every case (:class:`~pushsafe.planning.CampaignStep`:
        the learning of ``campaign --truth --learn``), after ``campaign.csv`` is written.
    on_case
        Called with ``(planned_case, current_plan)`` after each case (progress).

    Returns
    -------
    Plan
        The plan with every outcome recorded.

    Raises
    ------
    CampaignInterrupted
        On Ctrl-C, counting the cases kept: each a row of ``campaign.csv`` and its
        folder. A case whose folder was written but not yet its row gets its row first.
        With none kept, the folder is as before the run (removed, or an earlier run's).
    """
    files = CampaignFiles(executor.out)
    total = len(plan.to_run())
    flown = 0
    try:
        with replacing_dir(executor.out, keep_on_interrupt=True):
            try:
                plan = run_campaign(plan, executor, on_case, steps=(files, *steps))
                files.write(plan)
                plan.plot(files.out / "evaluation.png", svg=False)
            except KeyboardInterrupt:
                flown = _keep(files, plan, executor)
                if not flown:
                    raise _NothingFlown from None
                raise
    except (KeyboardInterrupt, _NothingFlown):
        raise CampaignInterrupted(flown, total, files.out) from None
    return plan


def _keep(files: CampaignFiles, plan: Plan, executor: SimulationExecutor) -> int:
    """On Ctrl-C: give every case with a folder its row in ``campaign.csv``; how many are kept."""
    kept = files.kept or plan
    missing = [
        (pc, res)
        for pc, res in executor.finished
        if kept.find(pc.case.beta_deg, pc.case.phi_deg).status is not Status.DONE
    ]
    for pc, res in missing:
        kept = record(kept, pc.case, res)
    if missing:
        files.write(kept)
    return sum(1 for c in kept.cases if c.status is Status.DONE)
