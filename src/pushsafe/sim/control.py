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
(:class:`Mixer`); the engine clips every command to ``[T_min, T_max]``. In free
flight (before the switch) the runner first passes the thrusts through
:func:`desaturate` at the rotors' ceilings, as a flight controller's allocation trades
collective thrust for attitude (:mod:`pushsafe.sim.rollout`).

The law is written once (:func:`interaction_law`) over a small namespace of
operations: :class:`InteractionController` runs it on plain floats (a NumPy
call on a 3-vector costs more than the whole law: about 40 us per call, measured
on this project's machine) and
:class:`BatchInteractionController` on arrays of episodes, with the same
floating-point operations in the same order, so the two agree bit for bit
(``tests/sim/test_rollout.py`` checks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import PushsafeError
from ..geometry import rotation_entries
from ..guard import BACKOFF_DEG_S
from ..platform import Platform
from ..statics import Allocator, contact_force, roll_torque
from .scene import SENSOR_TOUCH_TIP, Scene

__all__ = [
    "BatchInteractionController",
    "Controller",
    "FeedforwardTable",
    "Gains",
    "InteractionController",
    "InteractionGains",
    "Mixer",
    "collective_direction",
    "positive_or_even",
    "desaturate",
    "desaturate_batch",
    "interaction_law",
    "smoothstep",
    "yaw_axis",
]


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
        Largest roll integral torque, N*m per N of hover thrust. 0.1: enough
        to hold the roll reference against the roll torque of a few percent
        mass error carried by the tip's friction (at 0.05 a 3.5 % heavier
        vehicle settled 1.4 deg off its reference at (90, 15) with the
        integrator clamped).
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
    integral_limit: float = 0.1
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
        self._rows = tuple(zip(*self._cols, strict=True))  # one tuple per rotor

    @property
    def collective(self) -> tuple[float, ...]:
        """Rotor thrusts per newton of collective thrust with no torque (the first column)."""
        return self._cols[0]

    def __call__(self, t: float, tx: float, ty: float, tz: float) -> list[float]:
        if self.has_yaw:
            return [t * a + tx * b + ty * c + tz * e for a, b, c, e in self._rows]
        return [t * a + tx * b + ty * c for a, b, c in self._rows]


def desaturate(
    thrust: list[float],
    hi: list[float],
    lo: float,
    collective: list[float],
    yaw: tuple[list[float], list[float]] | None = None,
) -> tuple[list[float], float, float]:
    """Trade collective thrust, then yaw, for roll and pitch: no rotor above ``hi`` (N).

    First takes ``s`` N of collective off, ``thrust - s * collective`` along the
    allocation's collective direction (rotor thrusts per newton of collective, every one
    positive), the smallest ``s`` that brings every rotor to its ``hi``, limited so no
    rotor goes below ``lo``. Where that is not enough (the room to ``lo`` ran out, or a
    rotor was asked for less than ``lo``) and ``yaw`` is given (:func:`yaw_axis`: the
    allocation's yaw row and column), it then gives up a share ``lam`` of the thrusts' yaw
    torque ``tau_z``, ``thrust - lam * tau_z * yaw_column``: for each rotor out of range,
    the multiple ``k`` of that move that brings it onto its bound; ``lam = min(k) + max(k)``
    (each taken with 0), which balances rotors pulled the two ways, as PX4's desaturation
    gain does, limited to ``[0, 1]`` (yaw only reduced, never turned round). Roll and pitch
    torques are always kept.
    Returns the thrusts, ``s`` and the yaw torque given up, ``|lam * tau_z|`` (N*m); the
    thrusts as given, 0.0 and 0.0 when nothing needed doing.

    This is a flight controller's order: PX4's allocation trades collective thrust for
    attitude by default ("trade altitude (z-thrust) for attitude automatically", its
    description of ``MC_REDUCE_THRUST``; with ``MC_AIRMODE`` 0, the default, collective is
    only reduced, never raised), and its sequential desaturation treats yaw as the axis of
    lowest priority (``ControlAllocationSequentialDesaturation``: the axes are desaturated
    from the lowest priority up). Here collective goes before yaw: the push's yaw torque is
    kept while lowering the thrust can keep it.

    >>> desaturate([5.0, 7.0, 5.0, 3.0], [6.0] * 4, 0.0, [0.25] * 4)
    ([4.0, 6.0, 4.0, 2.0], 4.0, 0.0)
    >>> out, s, y = desaturate([9.0, 0.0, 9.0, 0.0], [8.0] * 4, 0.0, [0.25] * 4,
    ...                        ([1.0, -1.0, 1.0, -1.0], [0.25, -0.25, 0.25, -0.25]))
    >>> out, s, y  # no room for collective: 4 of the 18 N*m of yaw torque given up
    ([8.0, 1.0, 8.0, 1.0], 0.0, 4.0)
    """
    s = 0.0
    for t, h, a in zip(thrust, hi, collective, strict=True):
        if t > h:
            s = max(s, (t - h) / a)
    out = thrust
    if s > 0.0:
        room = min((t - lo) / a for t, a in zip(thrust, collective, strict=True))
        s = min(s, max(room, 0.0))
        if s > 0.0:
            out = [t - s * a for t, a in zip(thrust, collective, strict=True)]
        else:
            s = 0.0
    if yaw is None:
        return out, s, 0.0
    row, col = yaw
    tz = 0.0
    for r, x in zip(row, out, strict=True):
        tz = tz + r * x
    k_min = k_max = 0.0  # the multiples of d that bring each rotor out of range onto its bound
    for x, h, c in zip(out, hi, col, strict=True):
        d = -tz * c
        if d == 0.0:
            continue
        if x < lo:
            k = (lo - x) / d
            k_min, k_max = min(k_min, k), max(k_max, k)
        if x > h:
            k = (h - x) / d
            k_min, k_max = min(k_min, k), max(k_max, k)
    lam = k_min + k_max  # balanced between the two sides, as PX4's desaturation gain
    if lam <= 0.0:
        return out, s, 0.0
    lam = min(lam, 1.0)
    return [x + lam * (-tz * c) for x, c in zip(out, col, strict=True)], s, abs(lam * tz)


def desaturate_batch(
    thrust: np.ndarray,
    hi: np.ndarray,
    lo: float,
    collective: np.ndarray,
    yaw: tuple[list[float], list[float]] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`desaturate` on many episodes' thrusts at once (rows), the same operations.

    ``thrust`` and ``hi`` are ``(N, n_rotors)``, ``collective`` ``(n_rotors,)``; returns the
    thrusts and each row's ``s`` and yaw torque given up. Rows with nothing to do come back
    as they are.
    """
    over = np.where(thrust > hi, (thrust - hi) / collective, 0.0)
    s = over.max(axis=1)
    room = ((thrust - lo) / collective).min(axis=1)
    s = np.minimum(s, np.maximum(room, 0.0))
    s = np.where(s > 0.0, s, 0.0)
    out = np.where((s > 0.0)[:, None], thrust - s[:, None] * collective, thrust)
    zero = np.zeros(thrust.shape[0])
    if yaw is None:
        return out, s, zero
    row, col = yaw
    tz = zero
    for i, r in enumerate(row):  # summed in the scalar's order
        tz = tz + r * out[:, i]
    k_min = k_max = zero
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, c in enumerate(col):
            d = -tz * c
            x, h = out[:, i], hi[:, i]
            k = np.where((d != 0.0) & (x < lo), (lo - x) / d, 0.0)
            k_min, k_max = np.minimum(k_min, k), np.maximum(k_max, k)
            k = np.where((d != 0.0) & (x > h), (h - x) / d, 0.0)
            k_min, k_max = np.minimum(k_min, k), np.maximum(k_max, k)
    lam = k_min + k_max
    lam = np.where(lam > 0.0, np.minimum(lam, 1.0), 0.0)
    moved = np.column_stack([out[:, i] + lam * (-tz * c) for i, c in enumerate(col)])
    out = np.where((lam > 0.0)[:, None], moved, out)
    return out, s, np.where(lam > 0.0, np.abs(lam * tz), 0.0)


def yaw_axis(platform: Platform) -> tuple[list[float], list[float]] | None:
    """The allocation's yaw row (N*m of ``tau_z`` per N of each rotor) and yaw column (rotor
    thrusts per N*m of ``tau_z``), for :func:`desaturate`; None for a layout without yaw
    authority (every ``km`` zero)."""
    alloc = Allocator(platform)
    if alloc.pinv.shape[1] < 4:
        return None
    return [float(v) for v in alloc.matrix[3]], [float(v) for v in alloc.pinv[:, 3]]


def collective_direction(platform: Platform) -> list[float]:
    """The allocation's collective column (rotor thrusts per newton of collective, no torque).

    A layout whose column is not positive for every rotor gets the thrust split evenly (a
    collective that lowers some rotor cannot desaturate it).
    """
    return positive_or_even([float(v) for v in Allocator(platform).pinv[:, 0]])


def positive_or_even(collective: list[float]) -> list[float]:
    """``collective`` where every rotor's share is positive, else the thrust split evenly."""
    n = len(collective)
    return collective if min(collective) > 0.0 else [1.0 / n] * n


def smoothstep(u: float) -> float:
    """``3u^2 - 2u^3`` on ``[0, 1]``, clamped outside."""
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


@dataclass(frozen=True)
class InteractionGains:
    """The numbers the interaction law uses, computed from the scene and the platform.

    Attributes
    ----------
    kr, kw : tuple of float
        Attitude stiffness (N*m/rad) and rate gains (N*m*s/rad), roll, pitch, yaw.
    kw_contact : float
        Roll-rate gain in contact, N*m*s/rad.
    ki : float
        Roll integral gain, N*m/(rad*s).
    i_max : float
        Largest roll integral, rad*s.
    mass, weight : float
        Nominal mass of vehicle, link and tip, kg, and its weight, N.
    kx, kv : float
        Position and velocity gains, N/m and N*s/m.
    c_y : float
        CoM offset of vehicle plus link along body ``y``, m (roll feed-forward).
    dt : float
        Control period, s.
    target : tuple of float
        Stand-off point, m (world).
    blend_rate : float
        Share of the way the contact blend moves per control step.
    """

    kr: tuple[float, float, float]
    kw: tuple[float, float, float]
    kw_contact: float
    ki: float
    i_max: float
    mass: float
    weight: float
    kx: float
    kv: float
    c_y: float
    dt: float
    target: tuple[float, float, float]
    blend_rate: float

    @classmethod
    def from_scene(
        cls, scene: Scene, platform: Platform, control_dt: float, gains: Gains
    ) -> InteractionGains:
        """Gains from bandwidths (:class:`Gains`) and the scene's inertia and mass."""
        g = gains
        jx, jy, jz = scene.system_inertia
        w, z = g.attitude_bandwidth, g.attitude_damping
        wz = w * g.yaw_factor
        kr = (jx * w * w, jy * w * w, jz * wz * wz)
        kw = (2 * z * w * jx, 2 * z * w * jy, 2 * z * wz * jz)
        # in contact the body pivots about the tip: same stiffness, but the
        # roll-rate gain is raised to damp that (much heavier) pendulum
        kw_contact = max(kw[0], 2 * g.contact_damping * math.sqrt(kr[0] * scene.pivot_inertia))
        ki = kr[0] * g.roll_integral
        mass = platform.mass + platform.m_e + (scene.tip_mass if platform.m_e <= 0 else 0.0)
        weight = mass * platform.g
        wp = g.position_bandwidth
        return cls(
            kr=kr,
            kw=kw,
            kw_contact=kw_contact,
            ki=ki,
            i_max=g.integral_limit * weight / ki,
            mass=mass,
            weight=weight,
            kx=mass * wp * wp,
            kv=2 * g.position_damping * wp * mass,
            c_y=scene.system_com[1],
            dt=control_dt,
            target=tuple(scene.standoff_position),
            blend_rate=min(1.0, control_dt / g.contact_blend),
        )


#: Shortest back-off after a guard's abort, s.
BACKOFF_MIN_S = 0.3
#: Seconds level after the back-off before the position controller takes the vehicle back.
LEVEL_HOLD = 0.25
#: After the back-off the position controller holds the vehicle where it is, this far off
#: the surface (along its normal), m: a small step, so no large command.
LEAVE_DISTANCE = 0.05

#: The back-off's reference never lies more than this above the roll the vehicle reads, rad:
#: where the roll falls below it by more (the contact rolls the vehicle back faster than the
#: back-off, or lets it go), the back-off starts again from that roll, as at the abort
#: (:meth:`InteractionController.abort`), so the attitude loop is not asked to roll the
#: vehicle back up towards the surface. 2.5 times the shipped default's attitude noise (0.2
#: deg, std), so that noise alone does not restart it.
BACKOFF_FOLLOW = math.radians(0.5)

#: Points of the feed-forward table along the roll ramp.
FEEDFORWARD_POINTS = 400


@dataclass(frozen=True)
class FeedforwardTable:
    """Total thrust and in-contact roll torque along the ramp, from the statics.

    Built once at the switch on :data:`FEEDFORWARD_POINTS` intervals of roll
    from ``phi_lo`` to ``phi_ref`` and linearly interpolated in the loop.
    """

    phi_lo: float
    phi_step: float
    thrust: tuple[float, ...]
    torque: tuple[float, ...]

    @classmethod
    def build(
        cls,
        platform: Platform,
        beta0: float,
        phi_lo: float,
        phi_ref: float,
        *,
        c_y: float,
        feedforward: str,
    ) -> FeedforwardTable:
        n = FEEDFORWARD_POINTS
        phis = np.linspace(phi_lo, phi_ref, n + 1)
        _, t_sum = contact_force(platform, beta0, phis)
        if feedforward == "none":  # keep the free-flight feed-forward in contact
            tau = c_y * t_sum
        else:
            k = 2.0 if feedforward == "paper" else 1.0
            tau = k * roll_torque(platform, beta0, phis)
        return cls(
            phi_lo,
            (phi_ref - phi_lo) / n,
            tuple(float(v) for v in t_sum),
            tuple(float(v) for v in tau),
        )

    def lookup(self, phi: float) -> tuple[float, float]:
        """``(T_sum, tau)`` at roll ``phi`` (rad), clamped to the table."""
        tg, qg = self.thrust, self.torque
        if self.phi_step == 0.0:
            return tg[-1], qg[-1]
        u = (phi - self.phi_lo) / self.phi_step
        i = int(u)
        if i >= FEEDFORWARD_POINTS:
            return tg[-1], qg[-1]
        if i < 0:
            return tg[0], qg[0]
        f = u - i
        return tg[i] * (1.0 - f) + tg[i + 1] * f, qg[i] * (1.0 - f) + qg[i + 1] * f


class _Scalar:
    """The law's operations on floats."""

    sqrt = staticmethod(math.sqrt)
    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def clip(x, lo, hi):
        return lo if x < lo else (hi if x > hi else x)


class _Array:
    """The law's operations on arrays (trigonometry per element with :mod:`math`)."""

    sqrt = staticmethod(np.sqrt)
    where = staticmethod(np.where)
    clip = staticmethod(np.clip)

    @staticmethod
    def cos(v):
        return np.array([math.cos(x) for x in v.tolist()])

    @staticmethod
    def sin(v):
        return np.array([math.sin(x) for x in v.tolist()])


def interaction_law(ops, c, t: float, pos, quat, vel, omega, touch):
    """One step of the interaction law: body wrench ``(T, M_x, M_y, M_z)``.

    Written once for floats (:class:`InteractionController`) and arrays
    (:class:`BatchInteractionController`); ``ops`` supplies the few operations
    that differ, ``c`` the gains and the state (``integral``, ``blend``), and
    its methods ``start_ramp(r12, r22)`` (the roll at the switch),
    ``reference_roll(t)`` and ``lookup(phi)``. ``t`` is one time for every
    episode (a batch shares its clock and its switch time).
    """
    g = c.g
    x, y, zz = pos
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(*quat)
    if t < c.t_switch or c.leaving:
        tx, ty, tz = c.leave_target if c.leaving else g.target
        fx = -g.kx * (x - tx) - g.kv * vel[0]
        fy = -g.kx * (y - ty) - g.kv * vel[1]
        fz = -g.kx * (zz - tz) - g.kv * vel[2] + g.weight
        fn = ops.sqrt(fx * fx + fy * fy + fz * fz)
        b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
        # b2 = b3 x b1c with b1c = (1, 0, 0)
        b2x, b2y, b2z = 0.0, b3z, -b3y
        nb = ops.sqrt(b2y * b2y + b2z * b2z)
        b2y, b2z = b2y / nb, b2z / nb
        # b1 = b2 x b3
        b1x = b2y * b3z - b2z * b3y
        b1y = b2z * b3x - b2x * b3z
        b1z = b2x * b3y - b2y * b3x
        # E = Rd^T R with Rd = [b1 b2 b3]: e_ij = (column i of Rd) . (column j of R)
        e21 = b3x * r01 + b3y * r11 + b3z * r21
        e12 = b2x * r02 + b2y * r12 + b2z * r22
        e02 = b1x * r02 + b1y * r12 + b1z * r22
        e20 = b3x * r00 + b3y * r10 + b3z * r20
        e10 = b2x * r00 + b2y * r10 + b2z * r20
        e01 = b1x * r01 + b1y * r11 + b1z * r21
        thrust = fx * r02 + fy * r12 + fz * r22
        tau_contact = 0.0
        attitude = False
    else:
        c.start_ramp(r12, r22)
        phi = c.reference_roll(t)
        co, si = ops.cos(phi), ops.sin(phi)
        # E = Rd^T R with Rd = Rx(phi) (rows (1, 0, 0), (0, co, si), (0, -si, co)); its
        # products by 1 are exact and those by 0 only add a signed zero, so they are left out
        e21 = si * r11 + co * r21
        e12 = co * r12 - si * r22
        e02 = r02
        e20 = si * r10 + co * r20
        e10 = co * r10 - si * r20
        e01 = r01
        thrust, tau_contact = c.lookup(phi)
        touching = ops.where(touch > 0.0, 1.0, 0.0)
        c.blend = c.blend + (touching - c.blend) * g.blend_rate
        attitude = True

    # e_R = 0.5 vee(E - E^T)
    ex = 0.5 * (e21 - e12)
    ey = 0.5 * (e02 - e20)
    ez = 0.5 * (e10 - e01)
    c.integral = ops.clip(c.integral + ex * g.dt, -g.i_max, g.i_max)
    kr, kw = g.kr, g.kw
    if attitude:
        b = c.blend
        ff = ops.where(b > 0.0, (1.0 - b) * g.c_y * thrust + b * tau_contact, g.c_y * thrust)
        kwx = ops.where(b > 0.0, kw[0] + b * (g.kw_contact - kw[0]), kw[0])
    else:
        ff = g.c_y * thrust
        kwx = kw[0]
    mx = -kr[0] * ex - kwx * omega[0] - g.ki * c.integral + ff
    my = -kr[1] * ey - kw[1] * omega[1]
    mz = -kr[2] * ez - kw[2] * omega[2]
    return thrust, mx, my, mz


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
                f"feedforward = {feedforward!r}: unknown; allowed: {', '.join(self.FEEDFORWARDS)}",
                param="feedforward",
            )
        self.feedforward = feedforward
        self.phi_ref = float(phi_ref)
        self.t_switch = float(t_switch)
        self.t_ramp = float(t_ramp)
        self.gains = gains

    def reset(self, scene: Scene, platform: Platform, control_dt: float) -> None:
        self.g = InteractionGains.from_scene(scene, platform, control_dt, self.gains)
        self.mix = Mixer(platform)
        self.beta0 = scene.beta0
        self._platform = platform
        self.integral = 0.0
        self.blend = 0.0
        self.phi_start: float | None = None
        self.table: FeedforwardTable | None = None
        self._ff_phi, self._ff = math.nan, (math.nan, math.nan)
        #: Phase log: ``"position"``, ``"attitude"``, then, after a guard's abort,
        #: ``"back-off"`` and ``"leave"``.
        self.phase = "position"
        #: After :meth:`abort`: when, from which roll reference (rad), for how long.
        self.t_abort: float | None = None
        self.phi_abort = 0.0
        self.t_back = 0.0
        #: The back-off's ramp now: when it (last) started, from which roll (rad).
        self.t_back0 = math.inf
        self.phi_back = 0.0
        #: The reference of each period of the back-off, by its time (rad).
        self._back_refs: dict[float, float] = {}
        #: Back at the stand-off under position control (after the back-off).
        self.leaving = False
        self._q_seen: list[float] | None = None
        self._normal = tuple(scene.normal)
        #: Where the position controller holds the vehicle after a back-off.
        self.leave_target = tuple(self.g.target)

    def abort(self, t: float, backoff_deg_s: float = BACKOFF_DEG_S) -> None:
        """The guard's abort at time ``t``: stop tilting and back off (:mod:`pushsafe.guard`).

        The roll reference goes from where it is back to 0 at ``backoff_deg_s``
        (smoothstep, at least :data:`BACKOFF_MIN_S` long), and the roll integral (the
        torque the contact needed, found in the push) shrinks with it in proportion;
        :data:`LEVEL_HOLD` s after it is level the position controller holds the vehicle
        where it is, :data:`LEAVE_DISTANCE` off the surface. A second call changes nothing.
        While it backs off, the reference never lies more than :data:`BACKOFF_FOLLOW` above
        the roll read: where the roll falls further below it, the back-off starts again from
        that roll (:meth:`update`), and the integral shrinks with it; the references used are
        kept, so :meth:`reference_rolls` logs what was flown.
        """
        if self.t_abort is not None:
            return
        # stop tilting: from the roll it reads now (the reference leads it on the ramp)
        q = self._q_seen
        r = rotation_entries(*q) if q is not None else None
        phi_now = math.atan2(r[5], r[8]) if r is not None else self.reference_roll(t)
        self.phi_abort = min(max(phi_now, 0.0), self.reference_roll(t))
        self._i_abort = self.integral
        self.t_abort = float(t)
        self._backoff_deg_s = backoff_deg_s
        self._start_back(float(t), self.phi_abort)
        self._back_refs[self.t_abort] = self.phi_abort  # logged from the abort's period on
        self.phase = "back-off"

    def _start_back(self, t: float, phi: float) -> None:
        """The back-off's ramp from roll ``phi`` (rad) at time ``t`` to level."""
        self.t_back0, self.phi_back = t, phi
        if phi <= 0.0 and t > self.t_abort:  # level already: the back-off is over
            self.t_back = 0.0
            return
        self.t_back = max(BACKOFF_MIN_S, math.degrees(abs(phi)) / self._backoff_deg_s)

    def start_ramp(self, r12: float, r22: float) -> None:
        """At the first attitude step: the ramp starts from the roll now, kept in [0, phi_ref]."""
        if self.phi_start is None:
            self.phase = "attitude"
            self.phi_start = min(max(math.atan2(r12, r22), 0.0), self.phi_ref)
            self.table = FeedforwardTable.build(
                self._platform,
                self.beta0,
                self.phi_start,
                self.phi_ref,
                c_y=self.g.c_y,
                feedforward=self.feedforward,
            )

    def lookup(self, phi: float) -> tuple[float, float]:
        if phi != self._ff_phi:  # after the ramp the roll holds: one look-up, then kept
            self._ff_phi, self._ff = phi, self.table.lookup(phi)
        return self._ff

    def reference_roll(self, t: float) -> float:
        """Roll reference at time ``t``, rad (0 before the switch: hover)."""
        ps = self.phi_start
        if t < self.t_switch or ps is None:
            return 0.0
        ta = self.t_abort
        if ta is not None and t >= ta:  # the back-off: from the roll at the abort to level
            tb = self.t_back0
            if t < tb:  # before the back-off last started again: what was flown then
                return self._back_refs.get(t, self.phi_back)
            if self.t_back <= 0.0:
                return self.phi_back
            u = (t - tb) / self.t_back
            u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
            return self.phi_back * (1.0 - u * u * (3.0 - 2.0 * u))
        u = (t - self.t_switch) / self.t_ramp
        u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)  # _Scalar.clip, inlined
        return ps + (self.phi_ref - ps) * (u * u * (3.0 - 2.0 * u))

    def reference_rolls(self, t: np.ndarray) -> np.ndarray:
        """:meth:`reference_roll` at many times at once, the same operations per element.

        After a flight the ramp's start is known, so the runner asks for the
        references of the whole log in one call instead of once per period (a
        subclass that changes :meth:`reference_roll` must change this too).
        """
        t = np.asarray(t, float)
        ps = self.phi_start
        if ps is None:
            return np.zeros(t.shape)
        if self.t_abort is not None:  # an aborted push: per element, the same function
            return np.array([self.reference_roll(x) for x in t.tolist()], float)
        u = np.clip((t - self.t_switch) / self.t_ramp, 0.0, 1.0)
        r = ps + (self.phi_ref - ps) * (u * u * (3.0 - 2.0 * u))
        return np.where(t < self.t_switch, 0.0, r)

    def update(
        self, t: float, qpos: list[float], qvel: list[float], sensors: list[float]
    ) -> list[float]:
        self._q_seen = qpos[3:7]
        ta = self.t_abort
        if ta is not None and not self.leaving:
            if t > ta:  # never above the roll read by more than BACKOFF_FOLLOW (abort)
                r = rotation_entries(*qpos[3:7])
                phi_now = math.atan2(r[5], r[8])  # as start_ramp and abort read it
                ref = self.reference_roll(t)
                if ref > 0.0 and phi_now + BACKOFF_FOLLOW < ref:
                    self._start_back(t, max(phi_now + BACKOFF_FOLLOW, 0.0))
            self._back_refs[t] = self.reference_roll(t)
            if t >= self.t_back0 + self.t_back + LEVEL_HOLD:
                self.leaving = True
                self.phase = "leave"
                n = self._normal  # hold where it is, LEAVE_DISTANCE off the surface
                self.leave_target = tuple(float(qpos[i]) - LEAVE_DISTANCE * n[i] for i in range(3))
            elif self.phi_abort > 0.0:  # the contact's roll torque goes with the push
                self.integral = self._i_abort * max(0.0, self.reference_roll(t) / self.phi_abort)
        w = interaction_law(
            _Scalar,
            self,
            t,
            qpos[0:3],
            qpos[3:7],
            qvel[0:3],
            qvel[3:6],
            sensors[SENSOR_TOUCH_TIP],
        )
        return self.mix(*w)


class BatchInteractionController:
    """:class:`InteractionController` over arrays of episodes, by the same :func:`interaction_law`.

    Built from scalar controllers already ``reset``; holds their gains and
    state as arrays of shape ``(N,)``. Every episode of a batch must share
    ``t_switch`` (one clock).
    """

    def __init__(self, controllers) -> None:
        c = list(controllers)
        self.scalar = c
        self.n = len(c)
        ts = {x.t_switch for x in c}
        if len(ts) != 1:
            raise PushsafeError("a batch needs one switch time", param="t_switch")
        self.t_switch = c[0].t_switch

        def arr(f):
            return np.array([f(x.g) for x in c], float)

        G = InteractionGains
        self.g = G(
            kr=tuple(arr(lambda g, i=i: g.kr[i]) for i in range(3)),
            kw=tuple(arr(lambda g, i=i: g.kw[i]) for i in range(3)),
            target=tuple(arr(lambda g, i=i: g.target[i]) for i in range(3)),
            **{
                k: arr(lambda g, k=k: getattr(g, k))
                for k in (
                    "kw_contact",
                    "ki",
                    "i_max",
                    "mass",
                    "weight",
                    "kx",
                    "kv",
                    "c_y",
                    "dt",
                    "blend_rate",
                )
            },
        )
        self.t_ramp = np.array([x.t_ramp for x in c], float)
        self.phi_ref = np.array([x.phi_ref for x in c], float)
        self.integral = np.array([x.integral for x in c], float)
        self.blend = np.array([x.blend for x in c], float)
        self.phi_start = np.array([math.nan if x.phi_start is None else x.phi_start for x in c])
        ng = FEEDFORWARD_POINTS
        self.t_grid = np.zeros((self.n, ng + 1))
        self.tau_grid = np.zeros((self.n, ng + 1))
        self.phi_lo = np.zeros(self.n)
        self.phi_step = np.zeros(self.n)
        for i, x in enumerate(c):
            if x.phi_start is not None:
                self._take(i)
        mix = c[0].mix
        self.has_yaw = mix.has_yaw
        self.cols = [np.array(col, float) for col in mix._cols]
        self.active: np.ndarray | None = None
        #: A batch is never guarded (the guard flies one by one): never leaving.
        self.leaving = False
        self.leave_target = self.g.target

    def _take(self, i: int) -> None:
        tb = self.scalar[i].table
        self.t_grid[i] = tb.thrust
        self.tau_grid[i] = tb.torque
        self.phi_lo[i] = tb.phi_lo
        self.phi_step[i] = tb.phi_step

    def start_ramp(self, r12, r22) -> None:
        new = np.isnan(self.phi_start)
        if self.active is not None:
            new &= self.active
        for i in np.flatnonzero(new):
            sc = self.scalar[i]
            sc.start_ramp(float(r12[i]), float(r22[i]))
            self.phi_start[i] = sc.phi_start
            self._take(i)

    def reference_roll(self, t: float) -> np.ndarray:
        u = np.clip((t - self.t_switch) / self.t_ramp, 0.0, 1.0)
        r = self.phi_start + (self.phi_ref - self.phi_start) * (u * u * (3.0 - 2.0 * u))
        return np.where((t < self.t_switch) | np.isnan(self.phi_start), 0.0, r)

    def lookup(self, phi: np.ndarray):
        tg, qg = self.t_grid, self.tau_grid
        step = self.phi_step
        safe = np.where(step == 0.0, 1.0, step)
        u = (phi - self.phi_lo) / safe
        i = np.trunc(u)
        f = u - i
        i = i.astype(np.int64)
        ng = FEEDFORWARD_POINTS
        last = (step == 0.0) | (i >= ng)
        first = (~last) & (i < 0)
        ii = np.clip(i, 0, ng - 1)
        rows = np.arange(self.n)
        th = tg[rows, ii] * (1.0 - f) + tg[rows, ii + 1] * f
        qh = qg[rows, ii] * (1.0 - f) + qg[rows, ii + 1] * f
        th = np.where(last, tg[:, -1], np.where(first, tg[:, 0], th))
        qh = np.where(last, qg[:, -1], np.where(first, qg[:, 0], qh))
        return th, qh

    def update(self, t: float, qpos, qvel, touch, active=None) -> np.ndarray:
        """Rotor commands ``(N, n)`` from ``qpos (N, 7+)``, ``qvel (N, 6+)``, tip touch ``(N,)``.

        Rows not ``active`` (finished episodes, whose state may be non-finite)
        never start their ramp; their commands are not used.
        """
        self.active = active
        with np.errstate(all="ignore"):
            th, mx, my, mz = interaction_law(
                _Array,
                self,
                t,
                qpos[:, 0:3].T,
                qpos[:, 3:7].T,
                qvel[:, 0:3].T,
                qvel[:, 3:6].T,
                touch,
            )
        c0, c1, c2 = self.cols[0], self.cols[1], self.cols[2]
        if t < self.t_switch:
            th = np.broadcast_to(th, (self.n,))
        out = th[:, None] * c0 + mx[:, None] * c1 + my[:, None] * c2
        if self.has_yaw:
            out = out + mz[:, None] * self.cols[3]
        return out
