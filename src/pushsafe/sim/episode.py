"""One simulated push: approach, contact and hold, its outcome and its time series.

:func:`run_episode` builds the scene, flies the controller at the control
rate (the engine steps ``control_substeps`` physics steps between two
controller updates with ``mj_step(..., nstep=k)``), logs into preallocated
arrays and then judges the run with vectorised NumPy (:func:`judge`).

Outcome rules (constants below; the *hold window* is the last
:data:`HOLD_WINDOW` seconds):

* ``divergence``: a non-finite state, or the vehicle more than
  :data:`DIVERGENCE_DISTANCE` (in the push plane) from where it started. The run stops.
* ``crash``: the frame, a propeller or the link touches the board. The run stops.
* ``rotor saturation``: after the switch to attitude control, a rotor's
  command stays outside ``[T_min, T_max]`` (the engine clips it) for
  :data:`SATURATION_SUSTAIN` seconds in a row, before any crash or divergence.
  The rotors are named in platform order; the result says whether the
  attitude was lost (roll error above :data:`ATTITUDE_LOST_DEG`).
* ``contact lost``: the tip is off the board for more than
  :data:`CONTACT_GAP_SHARE` of the hold window.
* ``tip slip``: the tip moves along the board by more than :data:`SLIP_DISTANCE`
  during the hold window.
* ``not settled``: the mean roll error in the hold window is above
  :data:`ROLL_TOLERANCE_DEG` or the vehicle still drifts (its mean velocity
  over the hold window) faster than :data:`SETTLED_SPEED`; a zero-mean wobble
  from gusts or sensor noise about a held equilibrium is not a failure.
* ``success``: none of the above: the quasi-static equilibrium held.

The measured numbers are means over the hold window of what the simulated
sensors and rotors do; nothing is copied from the prediction.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._util import atomic_write, json_ready, longest_run
from ..errors import PushsafeError, require
from ..geometry import quat_to_matrix, tilt_towards_surface
from ..outcomes import EpisodeOutcome
from ..platform import Platform
from ..statics import equilibrium
from .control import Controller, InteractionController
from .scene import (
    SENSOR_FT,
    SENSOR_TOUCH_FRAME,
    SENSOR_TOUCH_LINK,
    SENSOR_TOUCH_TIP,
    TIP_RADIUS,
    Scene,
    build_scene,
)

#: Seconds at the end of an episode over which the steady state is judged.
HOLD_WINDOW = 1.5
#: Controller period, s (the physics runs at :data:`pushsafe.sim.scene.TIMESTEP`).
CONTROL_DT = 0.008
#: A command outside the limits this long in a row is a saturation, s.
SATURATION_SUSTAIN = 0.25
#: Roll error that means the attitude is lost, deg.
ATTITUDE_LOST_DEG = 3.0
#: Largest mean roll error of a settled hold, deg.
ROLL_TOLERANCE_DEG = 0.5
#: Largest drift (mean velocity over the hold window) of a settled hold, m/s.
SETTLED_SPEED = 0.02
#: Largest share of the hold window the tip may be off the board.
CONTACT_GAP_SHARE = 0.02
#: Largest tip travel along the board in the hold window, m.
SLIP_DISTANCE = 0.005
#: Distance from the contact pose beyond which the run has diverged, m.
DIVERGENCE_DISTANCE = 5.0
#: Touch force that counts as contact, N.
TOUCH_THRESHOLD = 1e-6
#: Largest initial position perturbation (uniform, each axis), m.
PERTURBATION = 0.002
#: Roll-reference ramp rate, deg/s, and shortest ramp, s.
RAMP_RATE = 6.0
MIN_RAMP = 1.0
#: Time after the ramp to settle and hold, s (default episodes).
SETTLE_TIME = 6.0
#: Longest episode accepted, s (the logs are preallocated: an hour is 1.8 M steps).
MAX_DURATION = 3600.0
#: The vehicle starts this far behind the stand-off point (along -n), m.
APPROACH_DISTANCE = 0.1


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
                f"--duration {self.duration:g}: must be >= {need:g} s (approach "
                f"{self.t_switch:g} s + ramp {self.t_ramp:g} s + hold {HOLD_WINDOW:g} s)"
            )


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

    def write_csv(self, path: str | Path) -> None:
        """Write the series as CSV; the header names each column with its unit."""
        np.savetxt(
            path,
            self.table(),
            delimiter=",",
            header=",".join(self.columns()),
            comments="",
            fmt="%.9g",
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

    The folder must exist. Returns the names of the files written and,
    under ``"render"``, why no scene image was made (``None`` if it was).
    """
    from .render import render_scene

    out = Path(out)
    files = {
        "episode": "episode.json",
        "timeseries": "timeseries.csv",
        "plots": "plots.png",
    }
    ep.series.write_csv(out / files["timeseries"])
    ep.plot(out / files["plots"])
    why = "not requested"
    if render and ep.final_qpos is not None and ep.scene_xml:
        why = render_scene(ep.scene_xml, ep.final_qpos, out / "scene.png")
        if why is None:
            files["scene"] = "scene.png"
    d = ep.to_dict()
    d["files"] = files
    atomic_write(out / files["episode"], json.dumps(json_ready(d), indent=2, allow_nan=False))
    return {"files": files, "render": why}


# -- running ------------------------------------------------------------------
@dataclass
class Simulation:
    """A compiled scene ready to run: model, data and the indices the loop uses."""

    scene: Scene
    model: Any
    data: Any

    @classmethod
    def build(cls, platform: Platform, beta0: float, phi0: float) -> Simulation:
        mujoco = require("mujoco", "sim")
        scene = build_scene(platform, beta0, phi0)
        model = scene.compile()
        return cls(scene, model, mujoco.MjData(model))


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


def run_episode(
    platform: Platform,
    beta_deg: float,
    phi_deg: float,
    config: EpisodeConfig | None = None,
    seed: int = 0,
    controller: Controller | None = None,
    simulation: Simulation | None = None,
) -> Episode:
    """Fly one push and judge it.

    Parameters
    ----------
    platform
        The vehicle (mirrored pushes are flown as their mirror image).
    beta_deg, phi_deg
        Surface orientation and roll reference, deg (one sign).
    config
        Timing (default :meth:`EpisodeConfig.for_case`).
    seed
        Seed of the initial position perturbation (uniform,
        +-:data:`PERTURBATION` m per axis). Same seed, same numbers.
    controller
        Default :class:`~pushsafe.sim.control.InteractionController`. Its
        first command (asked once at ``t = 0`` before the run) sets the
        rotors' initial thrust, so the run starts in trim. A controller
        without a ``reference_roll(t)`` method is judged against the roll
        the link is locked for.
    simulation
        A prebuilt :class:`Simulation` of this case (to render it afterwards).

    Raises
    ------
    DomainError
        If ``(beta, phi)`` lies outside the statics' domain.
    """
    mujoco = require("mujoco", "sim")
    cfg = config or EpisodeConfig.for_case(phi_deg)
    beta0, phi0 = check_angles(beta_deg, phi_deg)
    if beta_deg < 0:
        platform = platform.mirrored()
    sim = simulation or Simulation.build(platform, beta0, phi0)
    scene, m, d = sim.scene, sim.model, sim.data
    ctrl = controller or InteractionController(phi0, cfg.t_switch, cfg.t_ramp)

    nsub = max(1, round(cfg.control_dt / m.opt.timestep))
    dt_c = nsub * m.opt.timestep
    n_ctrl = int(round(cfg.duration / dt_c))
    n = platform.n_rotors

    # initial state: behind the stand-off point, hovering, perturbed by the seed
    rng = np.random.default_rng(seed)
    mujoco.mj_resetData(m, d)
    start = np.array(scene.standoff_position) - APPROACH_DISTANCE * np.array(scene.normal)
    start += rng.uniform(-PERTURBATION, PERTURBATION, 3)
    d.qpos[0:3] = start
    d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    hover = platform.total_weight / n
    d.act[:] = hover
    d.ctrl[:] = hover
    mujoco.mj_forward(m, d)
    tare = d.sensordata[0:6].copy()  # the board's own weight, as a zeroed F/T sensor
    ctrl.reset(scene, platform, dt_c)
    # start in trim: the rotors already make what the controller asks for at t = 0
    u0 = ctrl.update(0.0, d.qpos.tolist(), d.qvel.tolist(), d.sensordata.tolist())
    d.act[:] = np.clip(u0, platform.t_min, platform.t_max)

    nq, nv = m.nq, m.nv
    spec = (
        mujoco.mjtState.mjSTATE_TIME
        | mujoco.mjtState.mjSTATE_QPOS
        | mujoco.mjtState.mjSTATE_QVEL
        | mujoco.mjtState.mjSTATE_ACT
    )
    size = mujoco.mj_stateSize(m, spec)
    states = np.empty((n_ctrl, size))
    commands = np.empty((n_ctrl, n))
    sensors = np.empty((n_ctrl, m.nsensordata))
    refs = np.empty(n_ctrl)
    get_state, step = mujoco.mj_getState, mujoco.mj_step
    stop = None
    qpos, qvel, sdat, dctrl = d.qpos, d.qvel, d.sensordata, d.ctrl
    ref = getattr(ctrl, "reference_roll", None)
    i_link, i_frame = SENSOR_TOUCH_LINK, SENSOR_TOUCH_FRAME
    wall0 = time.perf_counter()
    k = 0
    for k in range(n_ctrl):
        qp = qpos.tolist()
        sd = sdat.tolist()
        u = ctrl.update(d.time, qp, qvel.tolist(), sd)
        dctrl[:] = u
        commands[k] = u
        refs[k] = ref(d.time) if ref is not None else phi0
        step(m, d, nsub)
        get_state(m, d, states[k], spec)
        sensors[k] = sdat
        if sd[i_link] > TOUCH_THRESHOLD or sd[i_frame] > TOUCH_THRESHOLD:
            stop = EpisodeOutcome.CRASH
            break
        z = qp[2]
        if not (math.isfinite(z) and math.isfinite(qp[1]) and math.isfinite(qp[0])):
            stop = EpisodeOutcome.DIVERGENCE
            break
        if (qp[1] - start[1]) ** 2 + (z - start[2]) ** 2 > DIVERGENCE_DISTANCE**2:
            stop = EpisodeOutcome.DIVERGENCE
            break
    wall = time.perf_counter() - wall0
    bad = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL)
    if stop is None and any(d.warning[int(w)].number > 0 for w in bad):
        stop = EpisodeOutcome.DIVERGENCE  # the engine met a non-finite value
    kk = k + 1
    states, commands, sensors, refs = states[:kk], commands[:kk], sensors[:kk], refs[:kk]
    series = _series(platform, scene, states, commands, sensors, refs, tare, nq, nv, n)
    sim_s = float(d.time)
    ep = judge(platform, scene, series, cfg, stop, beta_deg, phi_deg, sim_s, wall, seed)
    return replace(ep, scene_xml=scene.xml, final_qpos=states[-1, 1 : 1 + nq].copy())


def _series(platform, scene, states, commands, sensors, refs, tare, nq, nv, n) -> Series:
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
    contact = sensors[:, SENSOR_TOUCH_TIP] > TOUCH_THRESHOLD
    # tip cylinder centre: joint at b1 on z_B, then along the link (alpha0 from z_B)
    s_spring = qpos[:, 7]
    a = scene.alpha0
    dist = platform.tip_distance - TIP_RADIUS + s_spring
    ly = dist * math.sin(a)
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


def judge(
    platform: Platform,
    scene: Scene,
    s: Series,
    cfg: EpisodeConfig,
    stop: EpisodeOutcome | None,
    beta_deg: float,
    phi_deg: float,
    sim_s: float,
    wall: float,
    seed: int,
) -> Episode:
    """Decide the outcome of a run from its series (rules in the module docstring)."""
    b, f = math.radians(beta_deg), math.radians(phi_deg)
    pred = equilibrium(platform, abs(b), abs(f), "consistent")
    pred_p = equilibrium(platform, abs(b), abs(f), "paper")
    labels = platform.rotor_labels()
    t = s.time
    dt = float(t[1] - t[0]) if len(t) > 1 else cfg.control_dt
    hold = t >= (cfg.duration - HOLD_WINDOW - 1e-9)
    push = t >= cfg.t_switch
    details: dict[str, Any] = {"t_max_N": platform.t_max, "t_min_N": platform.t_min}

    # saturation: commands beyond the limits, sustained, after the switch
    tol = 1e-9 * platform.t_max
    over = (s.command > platform.t_max + tol) | (s.command < platform.t_min - tol)
    over &= push[:, None]
    need = int(math.ceil(SATURATION_SUSTAIN / dt))
    sat_rotors: list[int] = []
    first_sat_end = None
    for i in range(over.shape[1]):
        run, end = longest_run(over[:, i])
        if run >= need:
            sat_rotors.append(i + 1)
            first_sat_end = end if first_sat_end is None else min(first_sat_end, end)
    roll_err = s.roll_deg - s.roll_reference_deg
    after_ramp = t >= cfg.t_switch + cfg.t_ramp
    max_err = float(np.max(np.abs(roll_err[after_ramp]))) if after_ramp.any() else 0.0
    details["roll_error_max_after_ramp_deg"] = max_err

    complete = stop is None and hold.any()
    outcome = EpisodeOutcome.SUCCESS
    reason_extra = ""
    if sat_rotors:
        outcome = EpisodeOutcome.ROTOR_SATURATION
        lost = max_err > ATTITUDE_LOST_DEG or stop is not None
        names = ", ".join(labels[i - 1] for i in sat_rotors)
        reason_extra = f"rotors {names}" + (
            f"; attitude lost (roll error up to {max_err:.1f} deg)"
            if lost
            else "; attitude still held"
        )
        if stop is not None:
            reason_extra += f"; then {stop.value}"
        details["attitude_lost"] = bool(lost)
    elif stop is not None:
        outcome = stop
        reason_extra = f"at t = {t[-1]:.2f} s"
    elif not hold.any():  # pragma: no cover - guarded by EpisodeConfig
        outcome = EpisodeOutcome.NOT_SETTLED

    h = hold if complete else np.zeros_like(hold)
    meas: dict[str, Any] = {"f_e": None, "roll": None, "thrust": None}
    if complete:
        contact_share = 1.0 - float(np.mean(s.contact[h]))
        n = np.array(scene.normal)
        tipm = s.tip[h]
        along = tipm - np.outer(tipm @ n, n)
        slip = float(np.max(np.linalg.norm(along - along[0], axis=1)))
        # drift, not wobble: a gust or sensor noise shakes a held push about its
        # equilibrium; what has not settled is a vehicle still moving on average
        speed = float(np.linalg.norm(np.mean(s.velocity[h], axis=0)))
        mean_err = float(np.mean(np.abs(roll_err[h])))
        details.update(
            contact_gap_share=contact_share,
            tip_slip_m=slip,
            drift_speed_hold_m_s=speed,
            roll_error_mean_hold_deg=mean_err,
            f_e_std_hold_N=float(np.std(s.f_e[h])),
            hold_window_s=HOLD_WINDOW,
        )
        meas = {
            "f_e": float(np.mean(s.f_e[h])),
            "roll": float(np.mean(s.roll_deg[h])),
            "thrust": [float(v) for v in np.mean(s.thrust[h], axis=0)],
        }
        if outcome is EpisodeOutcome.SUCCESS:
            if contact_share > CONTACT_GAP_SHARE:
                outcome = EpisodeOutcome.CONTACT_LOST
                reason_extra = f"off the board {100 * contact_share:.0f} % of the hold window"
            elif slip > SLIP_DISTANCE:
                outcome = EpisodeOutcome.TIP_SLIP
                reason_extra = f"{1000 * slip:.1f} mm along the board in the hold window"
            elif mean_err > ROLL_TOLERANCE_DEG or speed > SETTLED_SPEED:
                outcome = EpisodeOutcome.NOT_SETTLED
                reason_extra = f"mean roll error {mean_err:.2f} deg, drift {speed:.3f} m/s"
    reason = outcome.message + (f" ({reason_extra})" if reason_extra else "")
    sign = -1.0 if beta_deg < 0 else 1.0
    return Episode(
        outcome=outcome,
        reason=reason,
        beta_deg=beta_deg,
        phi_deg=phi_deg,
        f_e_measured=meas["f_e"],
        f_e_predicted=float(pred.f_e),
        roll_measured_deg=None if meas["roll"] is None else sign * meas["roll"],
        roll_reference_deg=phi_deg,
        rotor_thrust_measured=meas["thrust"],
        rotor_thrust_predicted=[float(v) for v in pred.thrust],
        rotor_thrust_predicted_paper=[float(v) for v in pred_p.thrust],
        saturated_rotors=sat_rotors,
        saturated_rotor_labels=[labels[i - 1] for i in sat_rotors],
        sim_seconds=sim_s,
        wall_seconds=wall,
        realtime_factor=sim_s / wall if wall > 0 else math.inf,
        seed=seed,
        platform_name=platform.name,
        series=s,
        details=details,
    )
