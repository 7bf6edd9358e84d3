"""What an episode is given and what it gives back: its timing and its judged result.

:class:`EpisodeConfig` (the timing of a push) and :class:`Episode` (the
judged result) sit below the runner (:mod:`pushsafe.sim.rollout`), which
builds an :class:`Episode`, and below the nominal run and the files
(:mod:`pushsafe.sim.episode`), which call the runner: imports go one way.
The outcome rules and their thresholds are the table in
:mod:`pushsafe.sim.judge`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready
from ..errors import PushsafeError
from ..guard import MIN_RAMP_S, RAMP_DEG_S
from ..outcomes import EpisodeOutcome
from .judge import LIMITS, Series

__all__ = [
    "CONTROL_DT",
    "HOLD_WINDOW",
    "MAX_DURATION",
    "MIN_RAMP",
    "RAMP_RATE",
    "SETTLE_TIME",
    "Episode",
    "EpisodeConfig",
    "check_duration",
]

#: Seconds at the end of an episode over which the steady state is judged.
HOLD_WINDOW = LIMITS.hold_window
#: Controller period, s (the physics runs at :data:`pushsafe.sim.scene.TIMESTEP`).
CONTROL_DT = 0.008
#: Roll-reference ramp rate, deg/s, and shortest ramp, s (the guard's rules state them once).
RAMP_RATE = RAMP_DEG_S
MIN_RAMP = MIN_RAMP_S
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
