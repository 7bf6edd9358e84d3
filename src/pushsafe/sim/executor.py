"""The simulator as a campaign executor (:class:`pushsafe.planning.Executor`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._util import staged_dir
from ..logs.writers import write_episode_logs
from ..planning import CaseResult, Outcome, PlannedCase
from ..platform import Platform
from .episode import nominal_plan, run_episode, write_episode
from .result import Episode, EpisodeConfig
from .rollout import run_one
from .scene import build_scene

__all__ = [
    "CASE_LOG_FORMATS",
    "CampaignInterrupted",
    "SimulationExecutor",
    "case_folder_name",
    "fly_campaign",
    "run_truth_episode",
]

#: The formats of the logs a case flown against a truth gets (``simulate --export csv``'s).
CASE_LOG_FORMATS = ("csv",)


def case_folder_name(case: PlannedCase) -> str:
    """Folder of a case's files: ``case-03_beta60_phi15`` (order, then the angles)."""
    order = "xx" if case.order is None else f"{case.order:02d}"
    return f"case-{order}_beta{case.case.beta_deg:g}_phi{case.case.phi_deg:g}"


def run_truth_episode(
    truth: Platform,
    belief: Platform,
    beta_deg: float,
    phi_deg: float,
    config: EpisodeConfig | None = None,
    seed: int = 0,
) -> Episode:
    """Fly the vehicle as it is (``truth``) with a controller that believes ``belief``.

    The MuJoCo scene, the actuators' limit and the judge are the truth's
    (:func:`~pushsafe.sim.episode.nominal_plan` of ``truth``); the controller is
    reset with ``belief`` and the belief's scene of the same case, so it
    allocates and feeds forward with the thrusts, ceiling and CoM it believes.
    With ``truth == belief`` this is :func:`~pushsafe.sim.episode.run_episode`.
    """
    plan, flown = nominal_plan(truth, beta_deg, phi_deg, config, seed)
    told = belief.mirrored() if beta_deg < 0 else belief
    sc = plan.scene
    scene = build_scene(told, sc.beta0, sc.phi0).with_standoff(sc.standoff)
    return run_one(flown, plan, belief=(scene, told))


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

    Attributes
    ----------
    episodes : list of Episode
        Every episode flown, in order.
    """

    platform: Platform
    duration: float | None = None
    seed: int = 0
    out: Path | None = None
    render: bool = True
    truth: Platform | None = None
    episodes: list[Episode] = field(default_factory=list)
    render_notes: list[str] = field(default_factory=list)

    def execute(self, case: PlannedCase) -> CaseResult:
        """Run one episode; ``SUCCESS`` only if the push settled and held."""
        cfg = EpisodeConfig.for_case(case.case.phi_deg, self.duration)
        b, f = case.case.beta_deg, case.case.phi_deg
        if self.truth is None:
            ep = run_episode(self.platform, b, f, cfg, self.seed)
        else:
            ep = run_truth_episode(self.truth, self.platform, b, f, cfg, self.seed)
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
        if self.out is not None:
            # the case's folder appears whole or not at all (Ctrl-C, full disk)
            folder = Path(self.out) / case_folder_name(case)
            with staged_dir(self.out) as tmp:
                written = write_episode(ep, tmp / folder.name, render=self.render)
                if self.truth is not None:
                    write_episode_logs(ep, self.truth, tmp / folder.name, CASE_LOG_FORMATS)
            details["folder"] = str(folder)
            if written["render"] not in (None, "not requested"):
                self.render_notes.append(written["render"])
        outcome = Outcome.SUCCESS if ep.outcome.ok else Outcome.FAILED
        reason = ep.outcome.value
        if ep.saturated_rotor_labels:
            reason += f" ({', '.join(ep.saturated_rotor_labels)})"
        return CaseResult(outcome, reason=reason, details=details)


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C during a simulated campaign; the cases flown so far are kept.

    Attributes
    ----------
    flown, total : int
        Cases flown and kept (``campaign.csv`` and their folders), and cases planned to run.
    out : Path
        The campaign's folder.
    """

    def __init__(self, flown: int, total: int, out: Path) -> None:
        super().__init__(f"{flown} of {total} cases flown")
        self.flown, self.total, self.out = flown, total, out


def fly_campaign(
    plan,
    executor: SimulationExecutor,
    *,
    on_case=None,
):
    """Fly ``plan`` with ``executor`` (stop rule applied), keeping ``campaign.csv`` current.

    After every case ``campaign.csv`` in ``executor.out`` is replaced atomically and
    the case's folder appears whole (:func:`pushsafe._util.staged_dir`), so an
    interruption keeps every case flown. At the end ``evaluation.png`` is drawn.

    Parameters
    ----------
    on_case
        Called with ``(planned_case, current_plan)`` after each case (progress).

    Returns
    -------
    Plan
        The plan with every outcome recorded.

    Raises
    ------
    CampaignInterrupted
        On Ctrl-C, after keeping what was flown.
    """
    from .._util import atomic_write
    from ..planning import run_campaign

    out = Path(executor.out)
    total = len(plan.to_run())
    state = {"plan": plan}

    def record(pc, current):
        state["plan"] = current
        atomic_write(out / "campaign.csv", current.to_csv())
        if on_case is not None:
            on_case(pc, current)

    try:
        plan = run_campaign(plan, executor, on_result=record)
    except KeyboardInterrupt:
        done = total - len(state["plan"].to_run())
        raise CampaignInterrupted(done, total, out) from None
    atomic_write(out / "campaign.csv", plan.to_csv())
    plan.plot(out / "evaluation.png", svg=False)
    return plan
