"""One simulated push: its timing, its result, its files, and the nominal run.

:func:`run_episode` is ``pushsafe simulate``: the nominal
:class:`~pushsafe.sim.rollout.EpisodePlan` of a case (every uncertain
quantity at its nominal value, the random stream of sweep sample 0 at the
same seed) flown by :func:`~pushsafe.sim.rollout.run_one`. A sweep with an
empty uncertainty file flies exactly this episode. The outcome rules and
their thresholds are the table in :mod:`pushsafe.sim.judge`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._util import atomic_write, json_ready, prepare_out_dir, staged_dir
from ..errors import PushsafeError
from ..outcomes import EpisodeOutcome
from ..platform import Platform
from .control import Controller
from .judge import LIMITS, Limits, Series

__all__ = [
    "Episode",
    "EpisodeConfig",
    "Series",
    "check_angles",
    "check_duration",
    "nominal_plan",
    "run_episode",
    "write_episode",
]

#: Seconds at the end of an episode over which the steady state is judged.
HOLD_WINDOW = LIMITS.hold_window
#: Controller period, s (the physics runs at :data:`pushsafe.sim.scene.TIMESTEP`).
CONTROL_DT = 0.008
#: Roll-reference ramp rate, deg/s, and shortest ramp, s.
RAMP_RATE = 6.0
MIN_RAMP = 1.0
#: Time after the ramp to settle and hold, s (default episodes).
SETTLE_TIME = 6.0
#: Longest episode accepted, s (the logs are preallocated: an hour is 3.6 M steps).
MAX_DURATION = 3600.0


def check_duration(duration: float) -> float:
    """Return ``duration`` if it is a finite number of seconds in ``(0, MAX_DURATION]``."""
    if not (math.isfinite(duration) and 0 < duration <= MAX_DURATION):
        raise PushsafeError(
            f"duration = {duration:g}: must be a number of seconds in (0, {MAX_DURATION:g}]",
            param="duration",
        )
    return duration


@dataclass(frozen=True)
class EpisodeConfig:
    """Timing of an episode.

    Attributes
    ----------
    duration : float
        Simulated time, s.
    t_switch : float
        Switch from position to attitude control, s.
    t_ramp : float
        Roll-reference ramp, s.
    control_dt : float
        Controller period, s (a multiple of the physics step).
    """

    duration: float = 10.0
    t_switch: float = 1.5
    t_ramp: float = 1.5
    control_dt: float = CONTROL_DT

    @classmethod
    def for_case(cls, phi_deg: float, duration: float | None = None) -> EpisodeConfig:
        """The default timing of a push at roll ``phi_deg``.

        The roll reference is ramped at :data:`RAMP_RATE` (at least
        :data:`MIN_RAMP` long) and the push then gets :data:`SETTLE_TIME` to
        settle and hold; ``duration`` overrides the total.
        """
        t_ramp = max(MIN_RAMP, abs(phi_deg) / RAMP_RATE)
        t_switch = 2.0
        if duration is None:
            duration = t_switch + t_ramp + SETTLE_TIME
        return cls(duration=duration, t_switch=t_switch, t_ramp=t_ramp)

    def __post_init__(self) -> None:
        check_duration(self.duration)
        need = self.t_switch + self.t_ramp + HOLD_WINDOW
        if self.duration < need:
            raise PushsafeError(
                f"duration = {self.duration:g}: must be >= {need:g} s (approach "
                f"{self.t_switch:g} s + ramp {self.t_ramp:g} s + hold {HOLD_WINDOW:g} s)",
                param="duration",
            )


@dataclass(frozen=True)
class Episode:
    """Result of one simulated push.

    Attributes
    ----------
    outcome : EpisodeOutcome
        How it ended.
    reason : str
        A sentence: the outcome's message and the specifics.
    beta_deg, phi_deg : float
        Surface orientation and roll reference, deg.
    f_e_measured, f_e_predicted : float or None
        Surface-normal force from the F/T sensor (mean over the hold window)
        and from the statics, N.
    roll_measured_deg, roll_reference_deg : float or None
        Mean roll over the hold window and its reference, deg.
    rotor_thrust_measured : list of float or None
        Mean thrust of each rotor over the hold window, N (platform order).
    rotor_thrust_predicted : list of float
        ``equilibrium(..., model="consistent").thrust``, N.
    rotor_thrust_predicted_paper : list of float
        The printed ``paper`` formula, N.
    saturated_rotors : list of int
        1-based indices of rotors that saturated (platform order).
    saturated_rotor_labels : list of str
        Their labels (``Platform.rotor_labels()``).
    sim_seconds, wall_seconds, realtime_factor : float
        Simulated time, wall time of the loop, and their ratio.
    seed : int
        Seed of the initial perturbation.
    series : Series
        The time series.
    details : dict
        Further numbers (roll error, slip, ...).
    """

    outcome: EpisodeOutcome
    reason: str
    beta_deg: float
    phi_deg: float
    f_e_measured: float | None
    f_e_predicted: float
    roll_measured_deg: float | None
    roll_reference_deg: float
    rotor_thrust_measured: list[float] | None
    rotor_thrust_predicted: list[float]
    rotor_thrust_predicted_paper: list[float]
    saturated_rotors: list[int]
    saturated_rotor_labels: list[str]
    sim_seconds: float
    wall_seconds: float
    realtime_factor: float
    seed: int
    platform_name: str
    series: Series = field(repr=False)
    details: dict[str, Any] = field(default_factory=dict)
    scene_xml: str = field(default="", repr=False)
    final_qpos: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (no NaN: missing values are ``None``)."""
        d = {
            "outcome": self.outcome.value,
            "success": self.outcome.ok,
            "reason": self.reason,
            "platform": self.platform_name,
            "beta_deg": self.beta_deg,
            "phi_deg": self.phi_deg,
            "f_e_measured": self.f_e_measured,
            "f_e_predicted": self.f_e_predicted,
            "roll_measured_deg": self.roll_measured_deg,
            "roll_reference_deg": self.roll_reference_deg,
            "rotor_thrust_measured": self.rotor_thrust_measured,
            "rotor_thrust_predicted": self.rotor_thrust_predicted,
            "rotor_thrust_predicted_model": "consistent",
            "rotor_thrust_predicted_paper": self.rotor_thrust_predicted_paper,
            "saturated_rotors": self.saturated_rotors,
            "saturated_rotor_labels": self.saturated_rotor_labels,
            "sim_seconds": self.sim_seconds,
            "wall_seconds": self.wall_seconds,
            "realtime_factor": self.realtime_factor,
            "seed": self.seed,
            "details": self.details,
        }
        return json_ready(d)

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def plot(self, path: str | Path) -> list[Path]:
        """Draw the paper's Fig. "plots" for this episode (see :mod:`pushsafe.viz.episode`)."""
        from ..viz.episode import episode_figure

        return episode_figure(self, path)


def write_episode(ep: Episode, out: str | Path, *, render: bool = True) -> dict[str, Any]:
    """Write ``episode.json``, ``timeseries.csv``, ``plots.png`` and ``scene.png`` to ``out``.

    All or nothing (:func:`pushsafe._util.staged_dir`): a full disk or a read-only
    folder leaves ``out`` as it was and raises one
    :class:`~pushsafe.errors.OutputError`. The folder is made if needed. Returns
    the names of the files written and, under ``"render"``, why no scene image
    was made (``None`` if it was).
    """
    from .render import render_scene

    out = prepare_out_dir(out)
    files = {
        "episode": "episode.json",
        "timeseries": "timeseries.csv",
        "plots": "plots.png",
    }
    with staged_dir(out) as tmp:
        ep.series.write_csv(tmp / files["timeseries"])
        ep.plot(tmp / files["plots"])
        why = "not requested"
        if render and ep.final_qpos is not None and ep.scene_xml:
            why = render_scene(ep.scene_xml, ep.final_qpos, tmp / "scene.png")
            if why is None:
                files["scene"] = "scene.png"
        d = ep.to_dict()
        d["files"] = files
        atomic_write(tmp / files["episode"], json.dumps(json_ready(d), indent=2, allow_nan=False))
    return {"files": files, "render": why}


# -- running ------------------------------------------------------------------
def check_angles(beta_deg: float, phi_deg: float) -> tuple[float, float]:
    """Signed degrees to radian magnitudes, or the statics' :class:`DomainError`.

    A mirrored push (negative angles) is simulated as its mirror image.
    """
    from ..errors import DomainError
    from ..statics import domain, domain_message

    b, f = math.radians(beta_deg), math.radians(phi_deg)
    beta0, phi0, _, valid = domain(b, f)
    if not bool(valid):
        raise DomainError(domain_message(b, f))
    return float(beta0), float(phi0)


def nominal_plan(
    platform: Platform,
    beta_deg: float,
    phi_deg: float,
    config: EpisodeConfig | None = None,
    seed: int = 0,
    *,
    controller: Controller | None = None,
    standoff: float | None = None,
    limits: Limits = LIMITS,
):
    """The :class:`~pushsafe.sim.rollout.EpisodePlan` of ``pushsafe simulate``.

    Every uncertain quantity nominal; the random stream (the initial
    perturbation) is sweep sample 0's at ``seed``, so a sweep with an empty
    uncertainty file flies this very episode. Returns ``(plan, platform)``
    with the platform mirrored for a negative ``beta``.
    """
    from ..sweep.core import Task, episode_rng
    from ..sweep.uncertainty import Sample
    from .rollout import plan_episode
    from .scene import build_scene

    cfg = config or EpisodeConfig.for_case(phi_deg)
    beta0, phi0 = check_angles(beta_deg, phi_deg)
    if beta_deg < 0:
        platform = platform.mirrored()
    values = Sample.nominal()
    if standoff is not None:
        values = values.replace(standoff=float(standoff))
    rng = episode_rng(seed, Task(abs(beta_deg), abs(phi_deg), 0))
    scene = build_scene(platform, beta0, phi0)
    factory = None
    if controller is not None:

        def factory():
            return controller

    plan = plan_episode(
        platform,
        scene,
        beta_deg=beta_deg,
        phi_deg=phi_deg,
        rng=rng,
        values=values,
        config=cfg,
        controller=factory,
        seed=seed,
        limits=limits,
    )
    return plan, platform


def run_episode(
    platform: Platform,
    beta_deg: float,
    phi_deg: float,
    config: EpisodeConfig | None = None,
    seed: int = 0,
    controller: Controller | None = None,
    *,
    standoff: float | None = None,
    limits: Limits = LIMITS,
) -> Episode:
    """Fly one nominal push and judge it (:func:`nominal_plan` + :func:`~.rollout.run_one`).

    Parameters
    ----------
    platform
        The vehicle (mirrored pushes are flown as their mirror image).
    beta_deg, phi_deg
        Surface orientation and roll reference, deg (one sign).
    config
        Timing (default :meth:`EpisodeConfig.for_case`).
    seed
        Seed of the initial position perturbation. Same seed, same numbers.
    controller
        Default :class:`~pushsafe.sim.control.InteractionController`. Its
        first command (asked once at ``t = 0``) sets the rotors' initial
        thrust, so the run starts in trim. A controller without a
        ``reference_roll(t)`` method is judged against the roll the link is
        locked for.
    standoff
        Gap at the stand-off point, m (default the nominal
        :data:`pushsafe.sim.scene.STANDOFF`).
    limits
        The judge's thresholds (:class:`~pushsafe.sim.judge.Limits`).

    Raises
    ------
    DomainError
        If ``(beta, phi)`` lies outside the statics' domain.
    """
    from .rollout import run_one

    plan, platform = nominal_plan(
        platform,
        beta_deg,
        phi_deg,
        config,
        seed,
        controller=controller,
        standoff=standoff,
        limits=limits,
    )
    return run_one(platform, plan)
