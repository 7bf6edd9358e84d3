"""The run-time guard's rules: its settings, the ramp it is flown on, and its abort level.

A guarded push (``--guard LEVEL|auto|off``) is the paper's procedure with a watch on
every rotor: the roll reference is brought to ``phi0`` along the ramp
(:data:`RAMP_DEG_S`, at least :data:`MIN_RAMP_S` long, smoothstep), every rotor's
normalised command (0..1, what a flight controller sends its motors) is low-passed
at :data:`FILTER_HZ`, and when any filtered command exceeds the case's *abort level*
the push stops tilting and backs off: the roll reference starts from the roll the
vehicle reads at that moment and goes back to 0 at :data:`BACKOFF_DEG_S`
(smoothstep; where the roll falls faster, the contact rolling the vehicle back or letting
it go, the back-off starts again from the roll read, so the reference never lies more
than :data:`pushsafe.sim.control.BACKOFF_FOLLOW`, 0.5 deg, above it and never asks to roll
back up towards the surface) and, once level, the position controller holds the vehicle
where it is, 5 cm off the surface. From the trip on, no rotor is commanded above
:func:`desaturation_cap` (:data:`LEVEL_CAP`, or the level if higher): where the
controller asks more, the excess is taken off the collective thrust (along the
allocation's collective direction, which leaves the torques as they are; never below a
rotor's ``T_min``), so backing off keeps its attitude at the cost of a little height.
Backing off in contact needs more of the torque the push already loads the critical
rotor with; without this the back-off itself saturated that rotor. It is what a flight
controller's allocator does when a motor saturates (PX4's control allocator gives up
thrust to keep the torque: its sequential desaturation). The outcome is ``aborted``;
the simulator's mechanism is :mod:`pushsafe.sim.guard`.

The level, by mode:

* ``off`` (the default): no guard, the paper's procedure;
* a number in ``(0, 1)``: that level for every case;
* ``auto``: each case's level from its predicted command distribution and the
  measured control headroom (:func:`auto_level`)::

      level = min(LEVEL_CAP, command_high + room + AUTO_ALLOWANCE)

  ``command_high`` is the upper end of the 95 % predicted interval of the critical
  rotor's quasi-static command, ``room`` the control headroom in command units
  (``1 - command_limit``: how far above its quasi-static value the command goes in
  the transients), so a flight as predicted does not reach the level; and
  :data:`LEVEL_CAP` ``= 1 - GUARD_MARGIN`` keeps room for what the command still
  rises after the guard trips (the filter's lag, the attitude loop's, the motors').
  Without a predicted distribution (no learned vehicle) the level is
  :data:`LEVEL_CAP`.

:data:`GUARD_MARGIN` is a number of the guard's own, checked in the simulator: the
guard's risk, a saturation before it acts, is measured there through the one
P(failure) estimator (:func:`pushsafe.sweep.estimate.estimate_guard_risk`) and stated
wherever a guarded case is let fly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import PushsafeError

__all__ = [
    "AUTO_ALLOWANCE",
    "BACKOFF_DEG_S",
    "FILTER_HZ",
    "GUARD_MARGIN",
    "GUARD_MODES",
    "LEVEL_CAP",
    "MIN_RAMP_S",
    "RAMP_DEG_S",
    "GuardSettings",
    "auto_level",
    "desaturation_cap",
    "parse_guard",
    "ramp_seconds",
]

#: The roll ramp of a push, deg/s (the paper's procedure; the simulator's default timing).
RAMP_DEG_S = 6.0
#: The shortest ramp, s.
MIN_RAMP_S = 1.0
#: Cut-off of the first-order low-pass on every rotor command the guard watches, Hz: it
#: passes the ramp's quasi-static rise (time constant 0.04 s) and keeps out spikes much
#: shorter than the judge's 0.25 s saturation rule (the impact).
FILTER_HZ = 4.0
#: The back-off: roll reference back to 0 from the roll at the abort, deg/s (the ramp's rate).
BACKOFF_DEG_S = 6.0
#: Room kept between the abort level and full command for what the command still rises
#: after the guard trips (normalised command).
GUARD_MARGIN = 0.05
#: The highest level ``auto`` sets.
LEVEL_CAP = 1.0 - GUARD_MARGIN
#: ``auto``: above the predicted 95 % upper end plus the headroom, so that a flight as
#: predicted does not abort (normalised command).
AUTO_ALLOWANCE = 0.03

#: The modes ``--guard`` takes besides a number.
GUARD_MODES = ("off", "auto")


def ramp_seconds(phi_deg: float) -> float:
    """Seconds the ramp to ``phi_deg`` takes (:data:`RAMP_DEG_S`, at least :data:`MIN_RAMP_S`)."""
    return max(MIN_RAMP_S, abs(float(phi_deg)) / RAMP_DEG_S)


@dataclass(frozen=True)
class GuardSettings:
    """What ``--guard`` asked for.

    Attributes
    ----------
    mode : {"off", "auto", "level"}
        No guard, the level by :func:`auto_level`, or one level for every case.
    level : float or None
        The level of mode ``level`` (normalised command in ``(0, 1)``).
    """

    mode: str = "off"
    level: float | None = None

    def __post_init__(self) -> None:
        if self.mode not in (*GUARD_MODES, "level"):
            raise PushsafeError(
                f"guard = {self.mode!r}: allowed: off, auto or a level in (0, 1)", param="guard"
            )
        if self.mode == "level":
            v = self.level
            if v is None or not (math.isfinite(v) and 0.0 < v < 1.0):
                raise PushsafeError(
                    f"guard = {v!r}: a level is a normalised motor command in (0, 1), e.g. 0.93",
                    param="guard",
                )

    @property
    def on(self) -> bool:
        """Whether pushes are guarded."""
        return self.mode != "off"

    def level_for(
        self, command_high: float | None = None, command_limit: float | None = None
    ) -> float | None:
        """The abort level of one case (None: unguarded); ``auto`` by :func:`auto_level`."""
        if self.mode == "off":
            return None
        if self.mode == "level":
            return self.level
        return auto_level(command_high, command_limit)

    def describe(self) -> str:
        """In words, for outputs."""
        if self.mode == "off":
            return "no guard (the paper's procedure)"
        how = (
            f"abort if any motor command > {self.level:g}"
            if self.mode == "level"
            else (
                f"abort level per case: min({LEVEL_CAP:g}, predicted 95 % upper command + "
                f"headroom + {AUTO_ALLOWANCE:g})"
            )
        )
        cap = desaturation_cap(self.level) if self.mode == "level" else LEVEL_CAP
        return (
            f"guarded: {how}; commands low-passed at {FILTER_HZ:g} Hz; ramp {RAMP_DEG_S:g} "
            f"deg/s; back-off: roll to 0 at {BACKOFF_DEG_S:g} deg/s (or faster, following the "
            f"roll) with every command at most "
            f"{cap:g} (collective thrust gives way), then hold 5 cm off the surface"
        )


def parse_guard(text: str | float | GuardSettings | None) -> GuardSettings:
    """``--guard``'s value: ``off``, ``auto`` or a level in ``(0, 1)`` (e.g. ``0.93``)."""
    if isinstance(text, GuardSettings):
        return text
    if text is None:
        return GuardSettings()
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return GuardSettings("level", float(text))
    word = str(text).strip().lower()
    if word in GUARD_MODES:
        return GuardSettings(word)
    try:
        v = float(word)
    except ValueError:
        raise PushsafeError(
            f"guard = {text!r}: allowed: off, auto or a level in (0, 1), e.g. 0.93",
            param="guard",
        ) from None
    return GuardSettings("level", v)


def auto_level(command_high: float | None, command_limit: float | None = None) -> float:
    """``auto``'s abort level of a case (module docstring).

    ``command_high``: the upper end of the 95 % predicted interval of the critical
    rotor's quasi-static command; ``command_limit``: the command above which the push
    saturates (``1 - room``; None: no headroom known, 1). Without a prediction
    (``command_high`` None) the level is :data:`LEVEL_CAP`.
    """
    if command_high is None or not math.isfinite(command_high):
        return LEVEL_CAP
    room = 0.0 if command_limit is None else max(0.0, 1.0 - float(command_limit))
    return float(min(LEVEL_CAP, command_high + room + AUTO_ALLOWANCE))


def desaturation_cap(level: float) -> float:
    """The highest command any rotor is given after the guard trips (module docstring).

    :data:`LEVEL_CAP`, or ``level`` where it is higher (a level set above the cap).
    """
    return float(max(LEVEL_CAP, level))
