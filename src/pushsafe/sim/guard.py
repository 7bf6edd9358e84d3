"""The run-time guard in the simulator: watching every rotor's command, and the abort.

The rules (level, filter, ramp, back-off) are stated once in :mod:`pushsafe.guard`;
this module is their mechanism in a simulated flight. :class:`GuardWatch` sees each
control period's rotor thrust commands as the flight controller sends them: the
normalised command ``u_i`` (0..1) that rotor ``i`` of the vehicle flown is given for
that thrust (:meth:`~pushsafe.platform.Platform.command`, through its thrust curve
and its own ceiling, clamped to ``[0, 1]`` as a motor output is), low-passed at
:data:`~pushsafe.guard.FILTER_HZ` (first order). After the switch to the push, the
first period a filtered command exceeds the level trips it: the runner calls the
controller's ``abort(t)`` (:meth:`pushsafe.sim.control.InteractionController.abort`),
which stops tilting and backs off. From the trip on, the runner passes every
period's thrusts through :meth:`GuardWatch.desaturate`: no rotor above
:func:`~pushsafe.guard.desaturation_cap`, the excess taken off the collective along
the allocation's collective direction (the torques kept), never below ``T_min``, and
where the collective has no room left, part of the yaw torque
(:func:`~pushsafe.sim.control.desaturate`; roll and pitch always kept).
The watch keeps when, which rotor and which filtered command tripped it, and how
much collective thrust the back-off gave up; the judge (:func:`pushsafe.sim.judge.judge`) makes the
outcome ``aborted`` of it when no rotor saturated, else the saturation stands (the
guard acted too late).

A guarded flight flies on the one-by-one runner (:func:`~pushsafe.sim.rollout.run_one`);
the batched runner refuses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import PushsafeError
from ..guard import BACKOFF_DEG_S, FILTER_HZ, desaturation_cap
from ..platform import Platform
from .control import desaturate, positive_or_even

__all__ = ["Guard", "GuardWatch", "check_guardable"]


@dataclass(frozen=True)
class Guard:
    """The guard of one flight.

    Attributes
    ----------
    level : float
        Abort when any filtered rotor command exceeds this (normalised, in ``(0, 1)``).
    filter_hz : float
        Cut-off of the first-order low-pass on each command, Hz.
    backoff_deg_s : float
        Rate at which the roll reference goes back to 0 after the abort, deg/s.
    """

    level: float
    filter_hz: float = FILTER_HZ
    backoff_deg_s: float = BACKOFF_DEG_S

    def __post_init__(self) -> None:
        if not (math.isfinite(self.level) and 0.0 < self.level < 1.0):
            raise PushsafeError(
                f"guard = {self.level!r}: a level is a normalised motor command in (0, 1)",
                param="guard",
            )
        if not (math.isfinite(self.filter_hz) and self.filter_hz > 0):
            raise PushsafeError(f"filter_hz = {self.filter_hz!r}: must be > 0", param="guard")


def check_guardable(controller) -> None:
    """Refuse, before any flight, a controller that cannot be guarded (no ``abort(t)``).

    ``controller``: a name or entry of :mod:`pushsafe.sim.controllers` (None: the default).
    """
    from .controllers import controller_factory
    from .result import EpisodeConfig

    made = controller_factory(controller, 0.0, EpisodeConfig())()
    if not callable(getattr(made, "abort", None)):
        raise PushsafeError(
            f"guard: the controller {type(made).__name__} has no abort(t): it cannot be "
            "guarded (the interaction controller can); use --guard off",
            param="guard",
        )


def _unit(x: float) -> float:
    """``x`` clamped to ``[0, 1]`` (``np.clip``'s result on a float, NaN kept)."""
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


class GuardWatch:
    """One flight's watch: filtered commands, and the trip (module docstring).

    Parameters
    ----------
    guard
        The level and filter.
    vehicle
        The vehicle flown (its thrust curve and rotors' ceilings make a thrust a command).
    t_max
        The rotors' true ceilings this flight, N (one, or one per rotor).
    dt
        Control period, s.
    t_switch
        The switch to the push, s: the guard watches from then on.
    collective
        Rotor thrusts per newton of collective thrust with no torque (the allocation's
        collective column, one per rotor); None, or a column not positive for every
        rotor: the thrust split evenly.
    """

    def __init__(
        self,
        guard: Guard,
        vehicle: Platform,
        t_max: float | np.ndarray,
        dt: float,
        t_switch: float,
        collective=None,
        yaw=None,
    ) -> None:
        self.guard = guard
        n = vehicle.n_rotors
        self._curve = vehicle.thrust_curve
        self._t_max = np.broadcast_to(np.asarray(t_max, float), (n,)).copy()
        self._t_max_list = self._t_max.tolist()
        # after a trip: each rotor's thrust at the cap's command, N; the collective direction
        cap = desaturation_cap(guard.level)
        self._hi = [float(v) for v in self._t_max * float(self._curve.ratio(cap))]
        a = [1.0 / n] * n if collective is None else [float(v) for v in collective]
        if len(a) != n or not all(math.isfinite(v) for v in a):
            raise PushsafeError(
                f"guard: collective = {collective!r}: one thrust per rotor", param="guard"
            )
        # a layout whose collective column is not positive everywhere: split evenly instead
        self._collective = positive_or_even(a)
        self._t_min = float(vehicle.t_min)
        self._yaw = yaw
        self._a = 1.0 - math.exp(-2.0 * math.pi * guard.filter_hz * dt)
        self._t_switch = float(t_switch)
        #: Each rotor's filtered command (the last period's); None before the first.
        self.filtered: list[float] | None = None
        #: When the guard tripped (s), which rotor (1-based), its filtered command; None before.
        self.t_trip: float | None = None
        self.rotor: int | None = None
        self.command: float | None = None
        #: Largest filtered command seen after the switch (any rotor).
        self.peak = 0.0
        #: After the trip: the most collective thrust given up in one period (N), and in
        #: how many periods some was.
        self.collective_given = 0.0
        self.desaturated_periods = 0
        #: After the trip: the most yaw torque given up in one period, N*m.
        self.yaw_given = 0.0

    def commands(self, thrust: list[float] | np.ndarray) -> np.ndarray:
        """The normalised commands (0..1) the flight controller sends for these thrusts."""
        r = np.clip(np.asarray(thrust, float) / self._t_max, 0.0, 1.0)
        return np.clip(self._curve.command(r), 0.0, 1.0)

    def step(self, t: float, thrust: list[float]) -> bool:
        """Watch one period's commands (thrusts, N) at time ``t``; True the period it trips.

        :meth:`commands` and the filter on plain floats, every period of a guarded flight
        (NumPy on four values cost more than the physics step: the controller's reason,
        :mod:`pushsafe.sim.control`); the same operations, so the same numbers.
        """
        r = [_unit(x / m) for x, m in zip(thrust, self._t_max_list, strict=True)]
        u = [_unit(v) for v in self._curve.command(r).tolist()]
        f = self.filtered
        if f is None:
            self.filtered = f = u
        else:
            a = self._a
            self.filtered = f = [y + a * (v - y) for y, v in zip(f, u, strict=True)]
        if t < self._t_switch or self.t_trip is not None:
            return False
        v = max(f)
        top = f.index(v)  # the first rotor at the largest, as argmax
        self.peak = max(self.peak, v)
        if v > self.guard.level:
            self.t_trip, self.rotor, self.command = float(t), top + 1, v
            return True
        return False

    def desaturate(self, thrust: list[float]) -> list[float]:
        """One period's thrusts (N) after the trip: no rotor above the cap (module docstring).

        :func:`~pushsafe.sim.control.desaturate` at the cap's thrusts: collective first,
        then yaw where the collective has no room; thrusts already within the cap and above
        ``T_min`` are returned as they are.
        """
        out, s, y = desaturate(thrust, self._hi, self._t_min, self._collective, self._yaw)
        if s > 0.0 or y > 0.0:
            self.collective_given = max(self.collective_given, s)
            self.yaw_given = max(self.yaw_given, y)
            self.desaturated_periods += 1
        return out

    def report(self) -> dict[str, Any]:
        """What the judge needs: the level, and the trip (None values when it never tripped)."""
        return {
            "level": self.guard.level,
            "filter_hz": self.guard.filter_hz,
            "backoff_deg_s": self.guard.backoff_deg_s,
            "t_trip": self.t_trip,
            "rotor": self.rotor,
            "command": self.command,
            "peak": self.peak,
            "collective_given": self.collective_given,
            "yaw_given": self.yaw_given,
            "desaturated_periods": self.desaturated_periods,
        }
