"""Controllers of the simulated push: the :class:`Controller` interface and the paper's law.

The default :class:`InteractionController` follows the paper's Sec. IV-A:

1. *approach*: a geometric SE(3) position controller (Lee, Leok and
   McClamroch, CDC 2010) flies the vehicle CoM to the stand-off point in
   front of the surface, yaw 0;
2. *push*: attitude control only. The roll reference is ramped (smoothstep)
   from the roll at the switch to ``phi_ref`` while the total thrust is the
   feed-forward ``T_sum(beta0, phi_r(t))`` from the statics. The net force
   in free flight is then ``f_e n``: the vehicle moves along the normal into
   contact and settles where the contact force is ``f_e``.

Both phases use the same geometric attitude law ``M = -k_R e_R - k_W W -
k_I int(e_R) + tau_ff`` (integral on roll only: pitch and yaw are held by
the contact's friction once the tip touches, and an integrator there would
wind up against it). The roll feed-forward ``tau_ff = c_y T`` is the moment
of the thrust about the CoM of vehicle and link (the allocation is built
about the vehicle CoM; the body turns about the common one). By default the
controller is never told the statics' roll torque: the integral term finds
what holding ``phi_ref`` in contact takes, so the steady state is the
simulated physics' own. (``feedforward="consistent"`` or ``"paper"`` adds the
statics' ``tau_x`` or twice it once the tip touches; the steady state is the
same, only the transient changes.) Once the tip touches (its touch sensor),
the roll-rate gain is raised, blended over ``Gains.contact_blend``: in
contact the body pivots about the tip, a pendulum some 40 times heavier in
roll than the free vehicle, which the free-flight gain leaves lightly damped.
The wrench is turned into rotor commands by the platform's allocation
(:class:`Mixer`); the engine clips every command to ``[T_min, T_max]``.

Everything in the control step is plain float arithmetic: a NumPy call on a
3-vector costs more than the whole law (see ``NOTES.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import PushsafeError
from ..platform import Platform
from ..statics import Allocator, contact_force, roll_torque
from .scene import SENSOR_TOUCH_TIP, Scene


@runtime_checkable
class Controller(Protocol):
    """A controller of the simulated vehicle.

    The episode calls :meth:`reset` once, then :meth:`update` at the control
    rate. Inputs are plain Python floats (lists): the vehicle CoM position
    ``qpos[0:3]`` (m, world), its attitude quaternion ``qpos[3:7]`` (w, x, y,
    z, body to world), the CoM velocity ``qvel[0:3]`` (m/s, world) and the
    body angular velocity ``qvel[3:6]`` (rad/s, body frame), and the sensor
    readings (force/torque of the board mount, N and N*m in the board frame,
    then the touch sensors of tip, link and frame, N).
    """

    def reset(self, scene: Scene, platform: Platform, control_dt: float) -> None:
        """Prepare for an episode in ``scene`` at the control period ``control_dt`` (s)."""
        ...

    def update(
        self, t: float, qpos: list[float], qvel: list[float], sensors: list[float]
    ) -> list[float]:
        """Rotor thrust commands, N, in the platform's rotor order (before saturation)."""
        ...


@dataclass(frozen=True)
class Gains:
    """Controller tuning, as bandwidths (scaled by the scene's inertia and mass).

    Attributes
    ----------
    attitude_bandwidth : float
        Natural frequency of the attitude loop in free flight, rad/s.
    attitude_damping : float
        Damping ratio of the attitude loop in free flight.
    yaw_factor : float
        Yaw bandwidth as a share of ``attitude_bandwidth`` (yaw authority
        of a multirotor is small).
    roll_integral : float
        Integral rate of the roll loop, 1/s (``k_I = k_R * roll_integral``).
    integral_limit : float
        Largest roll integral torque, N*m per N of hover thrust.
    position_bandwidth : float
        Natural frequency of the position loop, rad/s.
    position_damping : float
        Damping ratio of the position loop.
    contact_blend : float
        Time constant with which the roll feed-forward and the roll-rate gain
        move between their free-flight and in-contact values as the tip
        touches or leaves, s.
    contact_damping : float
        Damping ratio of the roll loop in contact, where the body pivots about
        the tip (``Scene.pivot_inertia``); sets the in-contact roll-rate gain.
    """

    attitude_bandwidth: float = 14.0
    attitude_damping: float = 1.3
    yaw_factor: float = 0.35
    roll_integral: float = 1.0
    integral_limit: float = 0.05
    position_bandwidth: float = 3.0
    position_damping: float = 1.0
    contact_blend: float = 0.1
    contact_damping: float = 0.8


class Mixer:
    """Body wrench ``[T, tau_x, tau_y, tau_z]`` to rotor thrusts by the platform's allocation.

    A square allocation (quadrotor) is inverted; otherwise the minimum-norm
    pseudo-inverse is used (a fixed linear map, cheap enough for every
    control step). With every ``km`` zero there is no yaw row and ``tau_z``
    is ignored.
    """

    def __init__(self, platform: Platform) -> None:
        p = Allocator(platform).pinv
        self.n = platform.n_rotors
        self.has_yaw = p.shape[1] == 4
        self._cols = [tuple(float(v) for v in p[:, j]) for j in range(p.shape[1])]

    def __call__(self, t: float, tx: float, ty: float, tz: float) -> list[float]:
        c0, c1, c2 = self._cols[0], self._cols[1], self._cols[2]
        if self.has_yaw:
            c3 = self._cols[3]
            return [t * c0[i] + tx * c1[i] + ty * c2[i] + tz * c3[i] for i in range(self.n)]
        return [t * c0[i] + tx * c1[i] + ty * c2[i] for i in range(self.n)]


def smoothstep(u: float) -> float:
    """``3u^2 - 2u^3`` on ``[0, 1]``, clamped outside."""
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


class InteractionController:
    """The paper's interaction control: position control to a stand-off, then attitude control.

    Parameters
    ----------
    phi_ref : float
        Roll reference of the push, rad (magnitude).
    t_switch : float
        Time of the switch from position to attitude control, s.
    t_ramp : float
        Duration of the roll-reference ramp, s.
    gains : Gains
        Tuning.
    feedforward : {"none", "consistent", "paper"}
        The in-contact roll feed-forward: none (default: the integral term
        alone finds the torque), the statics' ``tau_x``, or twice it (what
        the printed per-rotor formula allocates). The steady state does not
        depend on it; the transient does.
    """

    FEEDFORWARDS = ("none", "consistent", "paper")

    def __init__(
        self,
        phi_ref: float,
        t_switch: float = 2.0,
        t_ramp: float = 1.5,
        gains: Gains = Gains(),
        feedforward: str = "none",
    ) -> None:
        if feedforward not in self.FEEDFORWARDS:
            raise PushsafeError(
                f"feedforward {feedforward!r} is unknown; allowed: {', '.join(self.FEEDFORWARDS)}"
            )
        self.feedforward = feedforward
        self.phi_ref = float(phi_ref)
        self.t_switch = float(t_switch)
        self.t_ramp = float(t_ramp)
        self.gains = gains

    # -- setup ------------------------------------------------------------
    def reset(self, scene: Scene, platform: Platform, control_dt: float) -> None:
        g = self.gains
        jx, jy, jz = scene.system_inertia
        w, z = g.attitude_bandwidth, g.attitude_damping
        wz = w * g.yaw_factor
        self.kr = (jx * w * w, jy * w * w, jz * wz * wz)
        self.kw = (2 * z * w * jx, 2 * z * w * jy, 2 * z * wz * jz)
        # in contact the body pivots about the tip: same stiffness, but the
        # roll-rate gain is raised to damp that (much heavier) pendulum
        self.kw_contact = max(
            self.kw[0], 2 * g.contact_damping * math.sqrt(self.kr[0] * scene.pivot_inertia)
        )
        self.ki = self.kr[0] * g.roll_integral
        self.mass = platform.mass + platform.m_e + (scene.tip_mass if platform.m_e <= 0 else 0.0)
        self.weight = self.mass * platform.g
        self.i_max = g.integral_limit * self.weight / self.ki
        wp = g.position_bandwidth
        self.kx = self.mass * wp * wp
        self.kv = 2 * g.position_damping * wp * self.mass
        self.c_y = scene.system_com[1]
        self.dt = control_dt
        self.target = scene.standoff_position
        self.mix = Mixer(platform)
        self.beta0 = scene.beta0
        self.integral = 0.0
        self.blend = 0.0
        self._blend_rate = min(1.0, control_dt / g.contact_blend)
        self.phi_start: float | None = None
        # Feed-forwards along the ramp from the statics, vectorised once at the
        # switch on a fine grid of phi and interpolated in the loop.
        self._n_grid = 400
        self._platform = platform
        #: Phase log: ``"position"`` or ``"attitude"``.
        self.phase = "position"

    def _grids(self, phi0: float) -> None:
        phis = np.linspace(phi0, self.phi_ref, self._n_grid + 1)
        _, t_sum = contact_force(self._platform, self.beta0, phis)
        if self.feedforward == "none":  # keep the free-flight feed-forward in contact
            tau = self.c_y * t_sum
        else:
            k = 2.0 if self.feedforward == "paper" else 1.0
            tau = k * roll_torque(self._platform, self.beta0, phis)
        self._phi_lo = phi0
        self._phi_step = (self.phi_ref - phi0) / self._n_grid
        self._t_grid = [float(v) for v in t_sum]
        self._tau_grid = [float(v) for v in tau]

    def _lookup(self, phi: float) -> tuple[float, float]:
        tg, qg = self._t_grid, self._tau_grid
        if self._phi_step == 0.0:
            return tg[-1], qg[-1]
        u = (phi - self._phi_lo) / self._phi_step
        i = int(u)
        if i >= self._n_grid:
            return tg[-1], qg[-1]
        if i < 0:
            return tg[0], qg[0]
        f = u - i
        return tg[i] * (1.0 - f) + tg[i + 1] * f, qg[i] * (1.0 - f) + qg[i + 1] * f

    def reference_roll(self, t: float) -> float:
        """Roll reference at time ``t``, rad (0 before the switch: hover)."""
        if t < self.t_switch or self.phi_start is None:
            return 0.0
        s = smoothstep((t - self.t_switch) / self.t_ramp) if self.t_ramp > 0 else 1.0
        return self.phi_start + (self.phi_ref - self.phi_start) * s

    # -- control step -------------------------------------------------------
    def update(
        self, t: float, qpos: list[float], qvel: list[float], sensors: list[float]
    ) -> list[float]:
        x, y, zz, qw, qx, qy, qz = qpos[0], qpos[1], qpos[2], qpos[3], qpos[4], qpos[5], qpos[6]
        # rotation matrix (body to world)
        r00 = 1 - 2 * (qy * qy + qz * qz)
        r01 = 2 * (qx * qy - qw * qz)
        r02 = 2 * (qx * qz + qw * qy)
        r10 = 2 * (qx * qy + qw * qz)
        r11 = 1 - 2 * (qx * qx + qz * qz)
        r12 = 2 * (qy * qz - qw * qx)
        r20 = 2 * (qx * qz - qw * qy)
        r21 = 2 * (qy * qz + qw * qx)
        r22 = 1 - 2 * (qx * qx + qy * qy)

        if t < self.t_switch:
            tx, ty, tz = self.target
            fx = -self.kx * (x - tx) - self.kv * qvel[0]
            fy = -self.kx * (y - ty) - self.kv * qvel[1]
            fz = -self.kx * (zz - tz) - self.kv * qvel[2] + self.weight
            fn = math.sqrt(fx * fx + fy * fy + fz * fz)
            b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
            # b2 = b3 x b1c with b1c = (1, 0, 0)
            b2x, b2y, b2z = 0.0, b3z, -b3y
            nb = math.sqrt(b2y * b2y + b2z * b2z)
            b2y, b2z = b2y / nb, b2z / nb
            # b1 = b2 x b3
            b1x = b2y * b3z - b2z * b3y
            b1y = b2z * b3x - b2x * b3z
            b1z = b2x * b3y - b2y * b3x
            d = ((b1x, b2x, b3x), (b1y, b2y, b3y), (b1z, b2z, b3z))
            thrust = fx * r02 + fy * r12 + fz * r22
            tau_contact = 0.0
        else:
            self.phase = "attitude"
            if self.phi_start is None:
                # the ramp starts from the roll at the switch, kept in [0, phi_ref]
                self.phi_start = min(max(math.atan2(r12, r22), 0.0), self.phi_ref)
                self._grids(self.phi_start)
            phi = self.reference_roll(t)
            c, s = math.cos(phi), math.sin(phi)
            d = ((1.0, 0.0, 0.0), (0.0, c, s), (0.0, -s, c))
            thrust, tau_contact = self._lookup(phi)
            touching = 1.0 if sensors[SENSOR_TOUCH_TIP] > 0.0 else 0.0
            self.blend += (touching - self.blend) * self._blend_rate

        # E = Rd^T R ; e_R = 0.5 vee(E - E^T)
        rr = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))

        def e(i: int, j: int) -> float:
            return d[0][i] * rr[0][j] + d[1][i] * rr[1][j] + d[2][i] * rr[2][j]

        ex = 0.5 * (e(2, 1) - e(1, 2))
        ey = 0.5 * (e(0, 2) - e(2, 0))
        ez = 0.5 * (e(1, 0) - e(0, 1))
        self.integral += ex * self.dt
        if self.integral > self.i_max:
            self.integral = self.i_max
        elif self.integral < -self.i_max:
            self.integral = -self.i_max
        kr, kw = self.kr, self.kw
        b = self.blend
        if b > 0.0:
            ff = (1.0 - b) * self.c_y * thrust + b * tau_contact
            kwx = kw[0] + b * (self.kw_contact - kw[0])
        else:
            ff = self.c_y * thrust
            kwx = kw[0]
        mx = -kr[0] * ex - kwx * qvel[3] - self.ki * self.integral + ff
        my = -kr[1] * ey - kw[1] * qvel[4]
        mz = -kr[2] * ez - kw[2] * qvel[5]
        return self.mix(thrust, mx, my, mz)
