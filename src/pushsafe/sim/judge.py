"""How a simulated push is judged: every failure rule and threshold in one table.

The *hold window* is the last :attr:`Limits.hold_window` seconds of an episode.
The rules, in the order they are applied (the first that fires names the
outcome; 1-3 are checked after every control period by :func:`stop_code`, the
same function in both runners):

1. ``divergence``: a non-finite state (or the engine's bad-value warning), or
   a runaway, the vehicle farther than ``runaway_distance`` from its start.
   The run stops. A slide off the board is never a divergence.
2. ``crash``: the frame, a propeller or the link touches the board (touch
   sensor above ``touch``). The run stops.
3. ``tip off board``: the tip's centre, within ``board_reach`` of the board's
   plane, is outside its outline (``ScenePhysics.board_half``). The run stops.
4. ``rotor saturation``: after the switch, a rotor command stays outside
   ``[T_min, T_max]`` (the engine clips it) for ``saturation_sustain`` s in a
   row; the reason says whether the attitude was lost (roll error above
   ``attitude_lost_deg``).
   A guarded push (:mod:`pushsafe.sim.guard`) whose guard tripped and no rotor
   saturated is ``aborted`` (after the stops of 1-3, which still name a crash in
   the back-off), with the roll and the filtered command where it stopped, and how
   much collective thrust the back-off gave up to keep every command within its cap;
   the steady-state rules 5-7 do not apply to it (it never held).
5. ``contact lost``: the tip is off the board for more than
   ``contact_gap_share`` of the hold window.
6. ``tip slip``: the tip moves along the board by more than
   ``slip_distance`` in the hold window.
7. ``not settled``: a steady roll bias, ``|mean(roll error)|`` over the hold
   window above ``roll_bias_deg``; or a swing, the roll error's standard
   deviation above ``roll_wobble_deg`` (a quasi-static push does not swing);
   or a drift, the mean velocity over the hold window above
   ``settled_speed``. A zero-mean wobble from gusts or sensor noise about a
   held equilibrium is not a failure.
8. ``success``: none of the above; the quasi-static equilibrium held.

Thresholds (:class:`Limits`, defaults): ``hold_window`` 1.5 s,
``saturation_sustain`` 0.25 s, ``attitude_lost_deg`` 3, ``roll_bias_deg`` 0.5,
``roll_wobble_deg`` 3, ``settled_speed`` 0.02 m/s, ``contact_gap_share`` 0.02,
``slip_distance`` 5 mm, ``runaway_distance`` 5 m, ``touch`` 1e-6 N,
``board_reach`` 0.1 m.

The measured numbers are means over the hold window of what the simulated
sensors and rotors do; nothing is copied from the prediction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._util import longest_run
from ..geometry import quat_to_matrix, tilt_towards_surface
from ..outcomes import EpisodeOutcome
from ..platform import Platform
from ..statics import equilibrium
from .scene import SENSOR_FT, SENSOR_TIP_ON_BOARD, SENSOR_TOUCH_TIP, TIP_RADIUS, Scene

__all__ = [
    "ArrayOps",
    "Limits",
    "Series",
    "Verdict",
    "judge",
    "series_from_log",
    "stop_code",
]


@dataclass(frozen=True)
class Limits:
    """Every threshold of the rules table (module docstring), with its unit.

    Attributes
    ----------
    hold_window : float
        Seconds at the end of an episode over which the steady state is judged.
    saturation_sustain : float
        A command outside the limits this long in a row is a saturation, s
        (about ten motor time constants: a transient peak is not a failure).
    attitude_lost_deg : float
        Roll error that means the attitude is lost, deg.
    roll_bias_deg : float
        Largest ``|mean roll error|`` of a settled hold, deg.
    roll_wobble_deg : float
        Largest standard deviation of the roll error of a settled hold, deg.
    settled_speed : float
        Largest drift (mean velocity over the hold window) of a settled hold, m/s.
    contact_gap_share : float
        Largest share of the hold window the tip may be off the board.
    slip_distance : float
        Largest tip travel along the board in the hold window, m.
    runaway_distance : float
        Distance from the start beyond which the run is a runaway, m.
    touch : float
        Touch force that counts as contact, N.
    board_reach : float
        A tip within this distance of the board's plane but outside its
        outline has slid off the board, m (farther away it is flying).
    """

    hold_window: float = 1.5
    saturation_sustain: float = 0.25
    attitude_lost_deg: float = 3.0
    roll_bias_deg: float = 0.5
    roll_wobble_deg: float = 3.0
    settled_speed: float = 0.02
    contact_gap_share: float = 0.02
    slip_distance: float = 0.005
    runaway_distance: float = 5.0
    touch: float = 1e-6
    board_reach: float = 0.1


#: The default limits.
LIMITS = Limits()

#: Stop codes of :func:`stop_code` (0: keep flying).
STOPS = (
    None,
    EpisodeOutcome.DIVERGENCE,
    EpisodeOutcome.CRASH,
    EpisodeOutcome.TIP_OFF_BOARD,
    EpisodeOutcome.DIVERGENCE,
)


class ArrayOps:
    """:func:`stop_code`'s operations on arrays."""

    isfinite = staticmethod(np.isfinite)
    where = staticmethod(np.where)
    abs = staticmethod(np.abs)


def stop_code(ops, sensors, pos, start, board_half, limits: Limits = LIMITS):
    """The one stop rule of every episode, after each control period.

    Elementwise over arrays (``ops`` is :class:`ArrayOps`): the batched runner
    checks its episodes after each period, the one-by-one runner a block of
    logged periods at a time. ``sensors`` is read column-wise by the caller
    (``sensors[i]`` must give sensor ``i`` of every row, e.g. the transposed
    ``(k, nsensor)`` log), ``pos`` the vehicle position (``pos[0]`` the x of
    every row), ``start`` its initial position. Returns an
    index into :data:`STOPS`: 1 non-finite state, 2 crash, 3 tip off board,
    4 runaway, 0 none (in that priority).
    """
    from .scene import SENSOR_TOUCH_FRAME, SENSOR_TOUCH_LINK

    x, y, z = pos[0], pos[1], pos[2]
    dx, dy, dz = x - start[0], y - start[1], z - start[2]
    r2 = dx * dx + dy * dy + dz * dz
    tx, ty = sensors[SENSOR_TIP_ON_BOARD], sensors[SENSOR_TIP_ON_BOARD + 1]
    tz = sensors[SENSOR_TIP_ON_BOARD + 2]
    th = limits.touch
    crash = (sensors[SENSOR_TOUCH_LINK] > th) | (sensors[SENSOR_TOUCH_FRAME] > th)
    near = tz > -(board_half[2] + limits.board_reach)
    off = near & ((ops.abs(tx) > board_half[0]) | (ops.abs(ty) > board_half[1]))
    finite = ops.isfinite(r2)
    code = ops.where(r2 > limits.runaway_distance**2, 4, 0)
    code = ops.where(off, 3, code)
    code = ops.where(crash, 2, code)
    return ops.where(finite, code, 1)


@dataclass(frozen=True)
class Series:
    """The logged time series of an episode (one row per control step).

    Attributes
    ----------
    time : ndarray, shape (k,)
        s.
    position : ndarray, shape (k, 3)
        Vehicle CoM, m (world).
    quaternion : ndarray, shape (k, 4)
        Attitude (w, x, y, z), body to world.
    velocity : ndarray, shape (k, 3)
        m/s (world).
    omega : ndarray, shape (k, 3)
        Body angular velocity, rad/s.
    roll_deg, roll_reference_deg : ndarray, shape (k,)
        Measured roll (tilt of ``z_B`` towards the surface) and its reference, deg.
    command, thrust : ndarray, shape (k, n)
        Rotor commands before saturation and thrusts the rotors make, N.
    wrench : ndarray, shape (k, 6)
        Tared F/T sensor (force N, torque N*m; board frame, z along n).
    f_e : ndarray, shape (k,)
        Force the board feels along its normal, N.
    contact : ndarray of bool, shape (k,)
        Tip touching the board.
    tip : ndarray, shape (k, 3)
        Tip cylinder centre, m (world).
    """

    time: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    roll_deg: np.ndarray
    roll_reference_deg: np.ndarray
    command: np.ndarray
    thrust: np.ndarray
    wrench: np.ndarray
    f_e: np.ndarray
    contact: np.ndarray
    tip: np.ndarray

    def columns(self) -> list[str]:
        """CSV header names, each with its unit."""
        n = self.thrust.shape[1]
        cols = ["time_s", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"]
        cols += ["vx_m_s", "vy_m_s", "vz_m_s", "wx_rad_s", "wy_rad_s", "wz_rad_s"]
        cols += ["roll_deg", "roll_reference_deg"]
        cols += [f"command{i + 1}_N" for i in range(n)] + [f"thrust{i + 1}_N" for i in range(n)]
        cols += ["ft_fx_N", "ft_fy_N", "ft_fz_N", "ft_tx_Nm", "ft_ty_Nm", "ft_tz_Nm"]
        cols += ["f_e_N", "contact", "tip_x_m", "tip_y_m", "tip_z_m"]
        return cols

    def table(self) -> np.ndarray:
        """All columns as one array, shape ``(k, len(columns()))``."""
        return np.column_stack(
            [
                self.time,
                self.position,
                self.quaternion,
                self.velocity,
                self.omega,
                self.roll_deg,
                self.roll_reference_deg,
                self.command,
                self.thrust,
                self.wrench,
                self.f_e,
                self.contact.astype(float),
                self.tip,
            ]
        )

    def write_csv(self, path) -> None:
        """Write the series as CSV; the header names each column with its unit."""
        np.savetxt(
            path,
            self.table(),
            delimiter=",",
            header=",".join(self.columns()),
            comments="",
            fmt="%.9g",
        )


def series_from_log(
    platform: Platform,
    scene: Scene,
    *,
    states: np.ndarray,
    commands: np.ndarray,
    sensors: np.ndarray,
    refs: np.ndarray,
    tare: np.ndarray,
    nq: int,
    nv: int,
    limits: Limits = LIMITS,
) -> Series:
    """The :class:`Series` of a run from its logged full-physics states and sensors."""
    n = platform.n_rotors
    t = states[:, 0]
    qpos = states[:, 1 : 1 + nq]
    qvel = states[:, 1 + nq : 1 + nq + nv]
    act = states[:, 1 + nq + nv : 1 + nq + nv + n]
    pos, quat = qpos[:, 0:3], qpos[:, 3:7]
    roll = np.degrees(tilt_towards_surface(quat))
    wrench = sensors[:, SENSOR_FT : SENSOR_FT + 6] - tare
    # The sensor reads the force the crane exerts on the board (board frame, z along n):
    # the push the board feels along n is its negative.
    f_e = -wrench[:, 2]
    contact = sensors[:, SENSOR_TOUCH_TIP] > limits.touch
    # tip cylinder centre: joint at b1 on z_B, then along the link (alpha0 from z_B)
    s_spring = qpos[:, 7]
    a = scene.alpha0
    dist = platform.tip_distance - TIP_RADIUS + s_spring
    ly = dist * math.sin(a) - platform.com_offset  # the body origin is the vehicle CoM
    lz = platform.b1 + dist * math.cos(a)
    rot = quat_to_matrix(quat)
    tip = pos + rot[:, :, 1] * ly[:, None] + rot[:, :, 2] * lz[:, None]
    return Series(
        time=t,
        position=pos,
        quaternion=quat,
        velocity=qvel[:, 0:3],
        omega=qvel[:, 3:6],
        roll_deg=roll,
        roll_reference_deg=np.degrees(refs),
        command=commands,
        thrust=act,
        wrench=wrench,
        f_e=f_e,
        contact=contact,
        tip=tip,
    )


@dataclass(frozen=True)
class Verdict:
    """What :func:`judge` decides: the outcome, its reason and the measured numbers."""

    outcome: EpisodeOutcome
    reason: str
    f_e_measured: float | None
    f_e_predicted: float
    roll_measured_deg: float | None
    rotor_thrust_measured: list[float] | None
    rotor_thrust_predicted: list[float]
    rotor_thrust_predicted_paper: list[float]
    saturated_rotors: list[int]
    saturated_rotor_labels: list[str]
    details: dict[str, Any]


def judge(
    platform: Platform,
    scene: Scene,
    s: Series,
    *,
    t_switch: float,
    t_ramp: float,
    duration: float,
    stop: EpisodeOutcome | None,
    beta_deg: float,
    phi_deg: float,
    t_max: float | np.ndarray | None = None,
    limits: Limits = LIMITS,
    guard: dict[str, Any] | None = None,
) -> Verdict:
    """Decide the outcome of a run from its series (the rules table in the module docstring).

    ``scene`` gives the true board normal; ``t_max`` is the true rotor limit
    (default the platform's), N: one for every rotor, or each rotor's own.
    ``guard``: a guarded flight's :meth:`~pushsafe.sim.guard.GuardWatch.report`
    (its level, and when, which rotor and which filtered command tripped it).
    """
    b, f = math.radians(beta_deg), math.radians(phi_deg)
    pred = equilibrium(platform, abs(b), abs(f), "consistent")
    pred_p = equilibrium(platform, abs(b), abs(f), "paper")
    labels = platform.rotor_labels()
    t_hi = platform.t_max if t_max is None else t_max
    if np.ndim(t_hi):
        t_hi = np.asarray(t_hi, float)
        if np.all(t_hi == t_hi[0]):
            t_hi = float(t_hi[0])
    else:
        t_hi = float(t_hi)
    t = s.time
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.008
    hold = t >= (duration - limits.hold_window - 1e-9)
    push = t >= t_switch
    details: dict[str, Any] = {
        "t_max_N": t_hi if isinstance(t_hi, float) else [float(v) for v in t_hi],
        "t_min_N": platform.t_min,
    }
    n = np.array(scene.normal)

    # the impact: the vehicle's speed along the normal when the tip first touches
    first = np.flatnonzero(s.contact)
    details["impact_speed_m_s"] = (
        float(s.velocity[max(int(first[0]) - 1, 0)] @ n) if first.size else None
    )

    # saturation: commands beyond the limits, sustained, after the switch
    tol = 1e-9 * t_hi
    over = (s.command > t_hi + tol) | (s.command < platform.t_min - tol)
    over &= push[:, None]
    need = int(math.ceil(limits.saturation_sustain / dt))
    sat_rotors = [i + 1 for i in range(over.shape[1]) if longest_run(over[:, i])[0] >= need]
    roll_err = s.roll_deg - s.roll_reference_deg
    after_ramp = t >= t_switch + t_ramp
    max_err = float(np.max(np.abs(roll_err[after_ramp]))) if after_ramp.any() else 0.0
    details["roll_error_max_after_ramp_deg"] = max_err
    h = hold if hold.any() else t >= t[-1] - limits.hold_window
    details["max_thrust_share"] = float(np.max(np.mean(s.command[h], axis=0) / t_hi))

    tripped = guard is not None and guard.get("t_trip") is not None
    if guard is not None:
        details["guard_level"] = float(guard["level"])
        details["guard_filter_hz"] = float(guard["filter_hz"])
        details["guard_peak_command"] = float(guard["peak"])
        details["aborted_at_phi_deg"] = None
        if tripped:
            k = int(np.searchsorted(t, guard["t_trip"], side="right"))
            k = min(max(k, 0), len(t) - 1)
            sign = -1.0 if beta_deg < 0 else 1.0
            details.update(
                abort_time_s=float(guard["t_trip"]),
                aborted_at_phi_deg=sign * float(s.roll_deg[k]),
                abort_reference_deg=sign * float(s.roll_reference_deg[k]),
                abort_rotor=int(guard["rotor"]),
                abort_command=float(guard["command"]),
                guard_collective_given_N=float(guard.get("collective_given", 0.0)),
                guard_yaw_given_Nm=float(guard.get("yaw_given", 0.0)),
                guard_desaturated_s=float(guard.get("desaturated_periods", 0) * dt),
                guard_height_lost_m=float(max(0.0, s.position[k, 2] - np.min(s.position[k:, 2]))),
            )
    complete = stop is None and hold.any() and not tripped
    outcome = EpisodeOutcome.SUCCESS
    extra = ""
    if sat_rotors:
        outcome = EpisodeOutcome.ROTOR_SATURATION
        lost = max_err > limits.attitude_lost_deg or stop is not None
        names = ", ".join(labels[i - 1] for i in sat_rotors)
        extra = f"rotors {names}" + (
            f"; attitude lost (roll error up to {max_err:.1f} deg)"
            if lost
            else "; attitude still held"
        )
        if stop is not None:
            extra += f"; then {stop.value}"
        if tripped:
            extra += f"; the guard tripped at t = {guard['t_trip']:.2f} s, too late"
        details["attitude_lost"] = bool(lost)
    elif stop is not None:
        outcome = stop
        extra = f"at t = {t[-1]:.2f} s"
        if tripped:
            extra += f", after the guard's abort at t = {guard['t_trip']:.2f} s"
    elif tripped:
        outcome = EpisodeOutcome.ABORTED
        r = int(guard["rotor"])
        extra = (
            f"at roll {abs(details['aborted_at_phi_deg']):.1f} deg of {abs(phi_deg):g}: rotor "
            f"{labels[r - 1]} command {guard['command']:.4f} > {guard['level']:g}"
        )
        if details["guard_desaturated_s"] > 0.0:
            extra += (
                f"; backing off gave up up to {details['guard_collective_given_N']:.2f} N of "
                f"collective thrust"
                + (
                    f" and up to {details['guard_yaw_given_Nm']:.2f} N*m of yaw torque"
                    if details["guard_yaw_given_Nm"] > 0.0
                    else ""
                )
                + f" for {details['guard_desaturated_s']:.2f} s (height lost "
                f"{100 * details['guard_height_lost_m']:.0f} cm)"
            )
    elif not hold.any():  # pragma: no cover - guarded by EpisodeConfig
        outcome = EpisodeOutcome.NOT_SETTLED

    meas: dict[str, Any] = {"f_e": None, "roll": None, "thrust": None}
    if complete:
        contact_share = 1.0 - float(np.mean(s.contact[hold]))
        tipm = s.tip[hold]
        along = tipm - np.outer(tipm @ n, n)
        slip = float(np.max(np.linalg.norm(along - along[0], axis=1)))
        # drift, not wobble: a gust or sensor noise shakes a held push about its
        # equilibrium; what has not settled is a vehicle still moving on average
        speed = float(np.linalg.norm(np.mean(s.velocity[hold], axis=0)))
        bias = float(abs(np.mean(roll_err[hold])))
        wobble = float(np.std(roll_err[hold]))
        details.update(
            contact_gap_share=contact_share,
            tip_slip_m=slip,
            drift_speed_hold_m_s=speed,
            roll_bias_hold_deg=bias,
            roll_wobble_hold_deg=wobble,
            f_e_std_hold_N=float(np.std(s.f_e[hold])),
            hold_window_s=limits.hold_window,
        )
        meas = {
            "f_e": float(np.mean(s.f_e[hold])),
            "roll": float(np.mean(s.roll_deg[hold])),
            "thrust": [float(v) for v in np.mean(s.thrust[hold], axis=0)],
        }
        if outcome is EpisodeOutcome.SUCCESS:
            if contact_share > limits.contact_gap_share:
                outcome = EpisodeOutcome.CONTACT_LOST
                extra = f"off the board {100 * contact_share:.0f} % of the hold window"
            elif slip > limits.slip_distance:
                outcome = EpisodeOutcome.TIP_SLIP
                extra = f"{1000 * slip:.1f} mm along the board in the hold window"
            elif (
                bias > limits.roll_bias_deg
                or wobble > limits.roll_wobble_deg
                or speed > limits.settled_speed
            ):
                outcome = EpisodeOutcome.NOT_SETTLED
                extra = f"roll bias {bias:.2f} deg, wobble {wobble:.2f} deg, drift {speed:.3f} m/s"
    reason = outcome.message + (f" ({extra})" if extra else "")
    sign = -1.0 if beta_deg < 0 else 1.0
    return Verdict(
        outcome=outcome,
        reason=reason,
        f_e_measured=meas["f_e"],
        f_e_predicted=float(pred.f_e),
        roll_measured_deg=None if meas["roll"] is None else sign * meas["roll"],
        rotor_thrust_measured=meas["thrust"],
        rotor_thrust_predicted=[float(v) for v in pred.thrust],
        rotor_thrust_predicted_paper=[float(v) for v in pred_p.thrust],
        saturated_rotors=sat_rotors,
        saturated_rotor_labels=[labels[i - 1] for i in sat_rotors],
        details=details,
    )
