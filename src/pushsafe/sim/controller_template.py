"""A controller to copy: the :class:`~pushsafe.sim.control.Controller` protocol, filled in.

:class:`HoldController` flies the vehicle to the scene's stand-off point and holds it there,
level, without ever touching the board: a PID position loop around a PID attitude loop on
small angles, its wrench turned into rotor thrusts by the platform's allocation
(:class:`~pushsafe.sim.control.Mixer`). It is not the paper's push (that
is :class:`~pushsafe.sim.control.InteractionController`); it shows what a controller receives
and returns, in a form short enough to read at once::

    from pushsafe.sim.controller_template import HoldController
    from pushsafe.sim.episode import run_episode

    ep = run_episode(platform, 90, 5, controller=HoldController())
    ep.outcome  # contact lost: it never pushes

What the episode asks of a controller:

* ``reset(scene, platform, control_dt)`` once before the run: the scene's geometry
  (:class:`~pushsafe.sim.scene.Scene`: stand-off point, surface normal, inertia), the
  vehicle and the control period, s;
* ``update(t, qpos, qvel, sensors)`` every ``control_dt``: plain lists of floats (units in
  :class:`~pushsafe.sim.control.Controller`); returns one thrust command per rotor, N, in the
  platform's rotor order. The engine clips each to ``[T_min, T_max]`` and the rotors follow
  with their time constant. The first call, at ``t = 0``, sets the rotors' initial thrust.
* optionally ``reference_roll(t)`` (rad): the roll the judge compares the held roll with;
  without it, the roll the link is locked for.

This one is registered as ``hold`` (:data:`pushsafe.sim.controllers.CONTROLLERS`), so every
command flies it by name, ``pushsafe simulate --beta 90 --phi 5 --controller hold``, as
``campaign`` and ``sweep`` do; a copy of it is flown by its import path,
``--controller mypackage.mycontrol:MyController`` (a class whose call with no arguments makes
a controller), or by name once it has a
:class:`~pushsafe.sim.controllers.ControllerEntry`. In the library it is flown by
:func:`pushsafe.sim.episode.run_episode` (``controller=`` an instance or a name) and by
:func:`pushsafe.sim.rollout.run_one` (an :class:`~pushsafe.sim.rollout.EpisodePlan` built with
``controller=`` a name or a factory). The batched path (:func:`~pushsafe.sim.rollout.run_batch`)
has the interaction law only: a sweep of any other controller flies its episodes one by one.
"""

from __future__ import annotations

import math

from ..platform import Platform
from .control import Mixer
from .scene import Scene

__all__ = ["HoldController"]


class HoldController:
    """Hold the stand-off point, level (see the module docstring).

    Parameters
    ----------
    position_bandwidth : float
        Natural frequency of the position loop, rad/s.
    attitude_bandwidth : float
        Natural frequency of the attitude loop, rad/s (well above the position loop's and
        below the rotors' own, ``1 / motor_time_constant``).
    """

    def __init__(self, position_bandwidth: float = 2.0, attitude_bandwidth: float = 10.0):
        self.wp = float(position_bandwidth)
        self.wa = float(attitude_bandwidth)

    def reset(self, scene: Scene, platform: Platform, control_dt: float) -> None:
        self.mix = Mixer(platform)
        self.mass = platform.total_weight / platform.g  # vehicle and link, kg
        self.g = platform.g
        self.inertia = scene.system_inertia  # kg*m^2, about the common CoM
        self.target = scene.standoff_position  # m, world
        self.dt = control_dt
        self.integral = [0.0, 0.0, 0.0]  # of the position error, m*s
        self.tilt_integral = [0.0, 0.0]  # of the roll and pitch errors, rad*s

    def update(
        self, t: float, qpos: list[float], qvel: list[float], sensors: list[float]
    ) -> list[float]:
        # position loop (PID, three poles at -wp): the force the vehicle should make, N (world)
        e = [qpos[i] - self.target[i] for i in range(3)]
        self.integral = [self.integral[i] + e[i] * self.dt for i in range(3)]
        kp, kd, ki = 3.0 * self.wp**2, 3.0 * self.wp, self.wp**3
        acc = [-kp * e[i] - kd * qvel[i] - ki * self.integral[i] for i in range(3)]
        f = [self.mass * acc[0], self.mass * acc[1], self.mass * (self.g + acc[2])]

        # attitude: roll, pitch, yaw (ZYX) of the body-to-world quaternion (w, x, y, z)
        w, x, y, z = qpos[3:7]
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        # the tilt that points the thrust along f (small angles, yaw held at 0)
        norm = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
        roll_d = math.asin(max(-0.5, min(0.5, -f[1] / norm)))
        pitch_d = math.atan2(f[0], f[2])
        # thrust: f along the body z axis (third column of R)
        bz = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
        thrust = f[0] * bz[0] + f[1] * bz[1] + f[2] * bz[2]

        # attitude loop: PD on the angle errors and body rates qvel[3:6]; the integral on roll
        # and pitch takes up the torque of the link's weight about the vehicle's CoM (the
        # centre of the allocation), which would otherwise tilt the hover
        kr, kw = self.wa**2, 2.0 * self.wa
        errors = (roll - roll_d, pitch - pitch_d, yaw)
        for i in range(2):
            self.tilt_integral[i] += errors[i] * self.dt
        tau = [self.inertia[i] * (-kr * errors[i] - kw * qvel[3 + i]) for i in range(3)]
        for i in range(2):
            tau[i] -= self.inertia[i] * kr * self.tilt_integral[i]
        return self.mix(thrust, *tau)
