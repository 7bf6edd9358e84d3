"""The one episode runner: an :class:`EpisodePlan` flown one by one or many at a time.

Every simulated push (``pushsafe simulate``, a campaign case, a sweep
episode) is an :class:`EpisodePlan`: the case, its sampled physical values
(:class:`~pushsafe.sampling.Sample`; nominal for ``simulate``), the
initial state, the gusts and the attitude-estimation error the controller
sees, drawn up front from one random stream in a fixed order (the sampled
values first, by the caller; then the initial position perturbation, 3
uniforms; the gusts; the attitude noise). :func:`run_one` flies it in a
Python loop with the plan's controller; :func:`run_batch` flies many together
(one :func:`mujoco.rollout` call per control period, the law vectorised by
:class:`~pushsafe.sim.control.BatchInteractionController`). Both use the same
initial state (:func:`initial_state`), the same stop rule
(:func:`~pushsafe.sim.judge.stop_code`), the same series and judge, and agree
to the last bit (the tests check it). The result they return
(:class:`~pushsafe.sim.result.Episode`) is defined below this module, and the
nominal run that calls them (:func:`pushsafe.sim.episode.run_episode`) above
it: imports go one way.

The paper's procedure (Sec. IV-A): the vehicle starts
:data:`APPROACH_DISTANCE` behind the stand-off point, hovering level at rest;
the position controller flies it to the stand-off point, ``standoff`` in
front of the board; at ``t_switch`` the controller switches to attitude
control with the roll reference (ramped) and the locked joint, and the tilted
thrust carries the vehicle into contact. No approach speed is imposed: the
impact speed is a result (``details["impact_speed_m_s"]``). Before the switch the
runner stands in for the flight controller's allocation: a rotor asked for more than its
ceiling gets collective thrust taken off, the torques kept, then yaw where collective
cannot do it (:func:`~pushsafe.sim.control.desaturate`,
``details["free_flight_desaturated_s"]``); from the switch on the commands reach the
engine as asked (it clips them, and the judge reads them).

What each sampled quantity does to the physics (the controller keeps the
nominal platform and the planned ``beta0``; it does not know):

* ``mass_scale``: the vehicle body's mass is scaled (inertia kept);
* ``com_offset_y``, ``com_offset_z``: the vehicle body's CoM is moved off the
  frame origin, where the rotors and the link are attached;
* ``thrust_scale``: every rotor's ``ctrlrange`` upper bound is ``T_max *
  thrust_scale``; saturation is judged against that true limit;
* ``motor_time_constant``: the rotors' lag (NaN keeps the platform's);
* ``attitude_bias_deg``, ``attitude_noise_deg``: the controller reads ``roll +
  bias + noise`` (a fresh noise draw each control step); the roll it holds is
  ``phi_ref - bias``, and settledness is judged against that;
* ``surface_angle_error_deg``: the board is turned about the contact point;
* ``friction``: sliding friction of tip and board;
* ``standoff``: the gap at the stand-off point, m;
* ``drag``: the vehicle's linear drag, N*s/m;
* ``spring_damping``: damping of the spring behind the tip, N*s/m;
* ``gust_std``: a horizontal force on the vehicle, piecewise constant,
  redrawn every :data:`GUST_PERIOD` s from ``N(0, gust_std)``, along world
  ``y`` by default (``gust_axes="xy"`` adds the contact-line component).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import PushsafeError, require
from ..outcomes import EpisodeOutcome
from ..platform import Platform
from ..sampling import Sample
from .control import (
    BatchInteractionController,
    Controller,
    InteractionController,
    collective_direction,
    desaturate,
    desaturate_batch,
    yaw_axis,
)
from .controllers import ControllerEntry, controller_factory
from .guard import Guard, GuardWatch
from .judge import (
    LIMITS,
    STOPS,
    ArrayOps,
    Limits,
    judge,
    series_from_log,
    stop_code,
)
from .result import Episode, EpisodeConfig
from .scene import SENSOR_TOUCH_TIP, Scene, crane_pose

__all__ = [
    "EpisodePlan",
    "initial_state",
    "judge_run",
    "perturb_model",
    "plan_episode",
    "run_batch",
    "run_one",
    "seen_attitude",
    "seen_attitude_batch",
]

#: Gusts are redrawn this often, s.
GUST_PERIOD = 0.5
#: Largest initial position perturbation (uniform, each axis), m.
PERTURBATION = 0.002
#: The vehicle starts this far behind the stand-off point (along -n), m.
APPROACH_DISTANCE = 0.1

_BAD_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADCTRL")


@dataclass
class EpisodePlan:
    """Everything one episode needs, drawn and computed before it flies.

    Attributes
    ----------
    beta_deg, phi_deg : float
        The case, deg (signed as asked; the scene is the magnitudes').
    values : Sample
        The physical values of this episode.
    config : EpisodeConfig
        Timing.
    scene : Scene
        What the controller plans with (nominal board, the sampled stand-off).
    judge_scene : Scene
        The same with the true board normal (slip is measured along the board).
    start : ndarray
        Initial vehicle position, m (world).
    n_ctrl, nsub : int
        Control periods, physics steps per control period.
    dt_c : float
        Control period, s.
    gust : ndarray, shape (n_ctrl, 2)
        World x, y force on the vehicle per control step, N.
    att_w, att_x : ndarray, shape (n_ctrl,)
        Quaternion of the attitude error the controller sees (about world x).
    bias : float
        Attitude bias, rad.
    t_max_true : float or ndarray
        The true rotor limit, N.
    controller : callable
        Returns a fresh :class:`~pushsafe.sim.control.Controller`.
    seed : int
        Seed of the episode's random stream.
    limits : Limits
        The judge's thresholds.
    guard : Guard or None
        The run-time guard (:mod:`pushsafe.sim.guard`); None: the paper's procedure.
    """

    beta_deg: float
    phi_deg: float
    values: Sample
    config: EpisodeConfig
    scene: Scene
    judge_scene: Scene
    start: np.ndarray
    n_ctrl: int
    nsub: int
    dt_c: float
    gust: np.ndarray
    att_w: np.ndarray
    att_x: np.ndarray
    bias: float
    t_max_true: float | np.ndarray
    controller: Callable[[], Controller]
    seed: int = 0
    limits: Limits = LIMITS
    guard: Guard | None = None

    @property
    def key(self) -> tuple[float, float]:
        """The compiled model this plan flies: one per ``(|beta|, |phi|)``."""
        return (round(abs(self.beta_deg), 9), round(abs(self.phi_deg), 9))


def plan_episode(
    platform: Platform,
    scene: Scene,
    *,
    beta_deg: float,
    phi_deg: float,
    rng: np.random.Generator,
    values: Sample,
    config: EpisodeConfig,
    gust_axes: str = "y",
    controller: str | ControllerEntry | Callable[[], Controller] | None = None,
    seed: int = 0,
    limits: Limits = LIMITS,
    guard: Guard | None = None,
) -> EpisodePlan:
    """Draw the rest of an episode's randomness (after ``values``) and lay it out.

    ``scene`` is the nominal scene of the case; ``controller`` is a name or an entry
    of the registry (:mod:`pushsafe.sim.controllers`; default ``interaction``, the
    paper's :class:`~pushsafe.sim.control.InteractionController`) or a factory
    called once per flight; ``guard`` the run-time guard (None: unguarded). The guard
    draws nothing: a guarded plan has the random stream of the unguarded one.
    """
    cfg = config
    nsub = max(1, round(cfg.control_dt / scene.physics.timestep))
    dt_c = nsub * scene.physics.timestep
    n_ctrl = int(round(cfg.duration / dt_c))
    # fixed order of draws: perturbation, gusts, attitude noise
    perturb = rng.uniform(-PERTURBATION, PERTURBATION, 3)
    n_gust = int(math.ceil(cfg.duration / GUST_PERIOD)) + 1
    gusts = values.gust_std * rng.standard_normal((n_gust, 2))
    noise = values.attitude_noise_deg * rng.standard_normal(n_ctrl)
    k = np.arange(n_ctrl)
    gust = gusts[np.minimum((k * dt_c / GUST_PERIOD + 1e-9).astype(int), n_gust - 1)]
    if "x" not in gust_axes:
        gust[:, 0] = 0.0
    if "y" not in gust_axes:
        gust[:, 1] = 0.0
    delta = np.radians(values.attitude_bias_deg + noise)
    # the controller sees Rx(-delta) R: its roll reads roll + delta
    att_w = np.array([math.cos(0.5 * x) for x in delta])
    att_x = np.array([-math.sin(0.5 * x) for x in delta])
    sc = scene.with_standoff(values.standoff)
    n = np.array(sc.normal)
    start = np.array(sc.standoff_position) - APPROACH_DISTANCE * n + perturb
    beta_true = sc.beta0 + math.radians(values.surface_angle_error_deg)
    n_true = (0.0, math.sin(beta_true), math.cos(beta_true))
    controller = controller_factory(controller, sc.phi0, cfg)
    return EpisodePlan(
        beta_deg=beta_deg,
        phi_deg=phi_deg,
        values=values,
        config=cfg,
        scene=sc,
        judge_scene=replace(sc, normal=n_true),
        start=start,
        n_ctrl=n_ctrl,
        nsub=nsub,
        dt_c=dt_c,
        gust=gust,
        att_w=att_w,
        att_x=att_x,
        bias=math.radians(values.attitude_bias_deg),
        t_max_true=(
            platform.t_max * values.thrust_scale
            if platform.rotor_scale is None
            else platform.rotor_t_max * values.thrust_scale  # each rotor's own ceiling
        ),
        controller=controller,
        seed=seed,
        limits=limits,
        guard=guard,
    )


def perturb_model(base_model, plan: EpisodePlan):
    """A copy of the nominal compiled scene with the plan's sampled physics applied."""
    mujoco = require("mujoco", "sim")
    v = plan.values
    m = copy.copy(base_model)
    obj = mujoco.mjtObj
    vid = mujoco.mj_name2id(m, obj.mjOBJ_BODY, "vehicle")
    m.body_mass[vid] = m.body_mass[vid] * v.mass_scale
    m.body_ipos[vid] = (0.0, v.com_offset_y, v.com_offset_z)
    m.actuator_ctrlrange[:, 1] = plan.t_max_true
    if math.isfinite(v.motor_time_constant):
        m.actuator_dynprm[:, 0] = v.motor_time_constant
    for g in ("tip", "board"):
        m.geom_friction[mujoco.mj_name2id(m, obj.mjOBJ_GEOM, g), 0] = v.friction
    j = int(m.body_dofadr[vid])
    m.dof_damping[j : j + 3] = v.drag
    spring = mujoco.mj_name2id(m, obj.mjOBJ_JOINT, "spring")
    m.dof_damping[int(m.jnt_dofadr[spring])] = v.spring_damping
    if v.surface_angle_error_deg != 0.0:
        # the board (and its crane) turned about the contact point
        cid = mujoco.mj_name2id(m, obj.mjOBJ_BODY, "crane")
        beta = plan.scene.beta0 + math.radians(v.surface_angle_error_deg)
        pos, quat = crane_pose(plan.scene.contact_point, beta, plan.scene.physics.board_half)
        m.body_pos[cid] = pos
        m.body_quat[cid] = quat
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)  # masses changed: refresh the derived constants
    return m


def seen_attitude(plan: EpisodePlan, k: int, qpos: list[float]) -> list[float]:
    """``qpos`` with the attitude as the biased, noisy estimator reads it (plain floats)."""
    aw, ax = float(plan.att_w[k]), float(plan.att_x[k])
    qw, qx, qy, qz = qpos[3], qpos[4], qpos[5], qpos[6]
    q = list(qpos)
    q[3] = aw * qw - ax * qx
    q[4] = aw * qx + ax * qw
    q[5] = aw * qy - ax * qz
    q[6] = aw * qz + ax * qy
    return q


def seen_attitude_batch(qpos: np.ndarray, aw: np.ndarray, ax: np.ndarray) -> np.ndarray:
    """:func:`seen_attitude` over arrays (same operations, same order)."""
    q = qpos.copy()
    qw, qx, qy, qz = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    q[:, 3] = aw * qw - ax * qx
    q[:, 4] = aw * qx + ax * qw
    q[:, 5] = aw * qy - ax * qz
    q[:, 6] = aw * qz + ax * qy
    return q


def initial_state(mujoco, m, d, plan: EpisodePlan, platform: Platform, belief=None):
    """Reset ``d`` to the plan's start, in trim; return the F/T tare and the reset controller.

    The vehicle hovers level at rest at :attr:`EpisodePlan.start`; the
    controller is asked once at ``t = 0`` and the rotors start at that command.
    ``belief``: the ``(scene, platform)`` the controller is reset with, the
    vehicle as believed (default the plan's scene and ``platform``).
    """
    mujoco.mj_resetData(m, d)
    d.qpos[0:3] = plan.start
    d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    hover = platform.total_weight / platform.n_rotors
    d.act[:] = hover
    d.ctrl[:] = hover
    mujoco.mj_forward(m, d)
    tare = d.sensordata[0:6].copy()  # the board's own weight, as a zeroed F/T sensor
    ctrl = plan.controller()
    ctrl.reset(*(belief or (plan.scene, platform)), plan.dt_c)
    q = seen_attitude(plan, 0, d.qpos.tolist())
    u0 = ctrl.update(0.0, q, d.qvel.tolist(), d.sensordata.tolist())
    d.act[:] = np.clip(u0, platform.t_min, plan.t_max_true)
    return tare, ctrl


def _mj():
    return require("mujoco", "sim")


def _episode(
    platform,
    plan,
    states,
    commands,
    sensors,
    refs,
    tare,
    stop,
    nq,
    nv,
    wall,
    guard=None,
    desaturated=0,
) -> Episode:
    lim = plan.limits
    series = series_from_log(
        platform,
        plan.judge_scene,
        states=states,
        commands=commands,
        sensors=sensors,
        refs=refs,
        tare=tare,
        nq=nq,
        nv=nv,
        limits=lim,
    )
    cfg = plan.config
    v = judge_run(platform, plan, series, stop, guard)
    sim_s = float(states[-1, 0])
    return Episode(
        outcome=v.outcome,
        reason=v.reason
        + (
            f" (on the approach a rotor was at its ceiling for {desaturated * plan.dt_c:.2f} s: "
            "collective thrust given up to keep the attitude)"
            if desaturated
            else ""
        ),
        beta_deg=plan.beta_deg,
        phi_deg=plan.phi_deg,
        f_e_measured=v.f_e_measured,
        f_e_predicted=v.f_e_predicted,
        roll_measured_deg=v.roll_measured_deg,
        roll_reference_deg=plan.phi_deg,
        rotor_thrust_measured=v.rotor_thrust_measured,
        rotor_thrust_predicted=v.rotor_thrust_predicted,
        rotor_thrust_predicted_paper=v.rotor_thrust_predicted_paper,
        saturated_rotors=v.saturated_rotors,
        saturated_rotor_labels=v.saturated_rotor_labels,
        sim_seconds=sim_s,
        wall_seconds=wall,
        realtime_factor=sim_s / wall if wall > 0 else math.inf,
        seed=plan.seed,
        platform_name=platform.name,
        series=series,
        details=v.details
        | {
            "standoff_m": plan.scene.standoff,
            "duration_s": cfg.duration,
            "free_flight_desaturated_s": desaturated * plan.dt_c,
        },
        scene_xml=plan.scene.xml,
        final_qpos=states[-1, 1 : 1 + nq].copy(),
    )


def judge_run(platform, plan: EpisodePlan, series, stop, guard=None):
    """The judge of :mod:`pushsafe.sim.judge` with the plan's timing, true limit and limits.

    ``guard``: the watch's :meth:`~pushsafe.sim.guard.GuardWatch.report` of a guarded flight.
    """
    cfg = plan.config
    return judge(
        platform,
        plan.judge_scene,
        series,
        t_switch=cfg.t_switch,
        t_ramp=cfg.t_ramp,
        duration=cfg.duration,
        stop=stop,
        beta_deg=plan.beta_deg,
        phi_deg=plan.phi_deg,
        t_max=plan.t_max_true,
        limits=plan.limits,
        guard=guard,
    )


def run_one(platform: Platform, plan: EpisodePlan, base_model=None, *, belief=None) -> Episode:
    """Fly one planned episode in a plain Python loop; the judged :class:`Episode`.

    ``platform`` is the one the scene was built for (mirrored for a negative ``beta``);
    ``belief`` is what the controller is told (:func:`initial_state`).
    Each control period: the controller on plain floats, one ``mj_step`` of
    ``nsub`` physics steps, the state (with the command) and the sensors logged
    into preallocated arrays. The stop rule runs on blocks of 64 logged periods
    at once, so a run is flown up to 63 periods past its stop and cut back to
    it (same series, same outcome). A controller with ``reference_rolls(t)``
    (:class:`~pushsafe.sim.control.InteractionController`) gives the logged roll
    references in one call after the flight. ``wall_seconds`` is the loop's time.
    """
    mujoco = _mj()
    if base_model is None:
        base_model = plan.scene.compile()
    m = perturb_model(base_model, plan)
    d = mujoco.MjData(m)
    tare, ctrl = initial_state(mujoco, m, d, plan, platform, belief)
    # the flight controller's allocation (free flight's and the guard's desaturation): the
    # platform's the controller is told
    told = platform if belief is None else belief[1]
    along, yaw = collective_direction(told), yaw_axis(told)
    watch = abort = None
    if plan.guard is not None:
        abort = getattr(ctrl, "abort", None)
        if not callable(abort):
            raise PushsafeError(
                f"guard: the controller {type(ctrl).__name__} has no abort(t): it cannot be "
                "guarded (the interaction controller can)",
                param="guard",
            )
        watch = GuardWatch(
            plan.guard, platform, plan.t_max_true, plan.dt_c, plan.config.t_switch,
            collective=along, yaw=yaw,
        )  # fmt: skip
        backoff = plan.guard.backoff_deg_s
    nq, nv, nsub = m.nq, m.nv, plan.nsub
    # free flight (before the switch): the allocation trades collective for attitude at the
    # rotors' ceilings (desaturate), as the flight controller's does
    t_sw, lo = plan.config.t_switch, platform.t_min
    hi = np.broadcast_to(np.asarray(plan.t_max_true, float), (platform.n_rotors,)).tolist()
    desat = np.zeros(plan.n_ctrl, bool)  # the periods it gave collective or yaw up
    st = mujoco.mjtState
    # the logged state: time, qpos, qvel, act (the leading columns of mjSTATE_FULLPHYSICS),
    # then the period's command, which the step leaves in d.ctrl
    spec = int(st.mjSTATE_TIME) | int(st.mjSTATE_QPOS) | int(st.mjSTATE_QVEL) | int(st.mjSTATE_ACT)
    size = mujoco.mj_stateSize(m, spec)
    spec |= int(st.mjSTATE_CTRL)
    states = np.empty((plan.n_ctrl, mujoco.mj_stateSize(m, spec)))
    commands = states[:, size:]
    sensors = np.empty((plan.n_ctrl, m.nsensordata))
    refs = np.empty(plan.n_ctrl)
    vid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    bad = [int(getattr(mujoco.mjtWarning, w)) for w in _BAD_WARNINGS]
    # the references of the whole log in one call after the flight where the controller can
    # (InteractionController.reference_rolls), else one call per period
    rolls = getattr(ctrl, "reference_rolls", None)
    ref = None if rolls is not None else getattr(ctrl, "reference_roll", None)
    phi0 = plan.scene.phi0
    start, half, lim = tuple(plan.start), plan.scene.physics.board_half, plan.limits
    qpos, qvel, sdat, xfrc = d.qpos, d.qvel, d.sensordata, d.xfrc_applied
    dctrl, warnings = d.ctrl, [d.warning[w] for w in bad]
    # the four counters are adjacent in mjtWarning: one view reads them all
    bad_count = d.warning.number[min(bad) : max(bad) + 1].tolist
    no_warm = d.qacc_warmstart.fill
    get_state, step, update = mujoco.mj_getState, mujoco.mj_step, ctrl.update
    aw, ax, bias = plan.att_w.tolist(), plan.att_x.tolist(), plan.bias
    gust = plan.gust.tolist()
    qp, qv, sd = qpos.tolist(), qvel.tolist(), sdat.tolist()
    for w in warnings:  # a warning ends the run, so they are reset once
        w.number = 0
    # The stop rule runs on blocks of logged periods (vectorised), not after each one: the
    # run ends at the first period it flags, and the periods flown after it are dropped, so
    # the series and the outcome are those of a check after every period.
    block = 64
    last = plan.n_ctrl - 1
    check = min(block - 1, last)
    k0 = 0
    kk = plan.n_ctrl
    g_now = None
    stop = None
    t = t0 = d.time
    wall0 = time.perf_counter()
    for k in range(plan.n_ctrl):
        # the attitude as the estimator reads it (seen_attitude, inlined)
        a, b = aw[k], ax[k]
        qw, qx, qy, qz = qp[3], qp[4], qp[5], qp[6]
        qp[3], qp[4], qp[5], qp[6] = (
            a * qw - b * qx,
            a * qx + b * qw,
            a * qy - b * qz,
            a * qz + b * qy,
        )
        u = update(t, qp, qv, sd)
        if t < t_sw:
            u, given, yaw_given = desaturate(u, hi, lo, along, yaw)
            if given > 0.0 or yaw_given > 0.0:
                desat[k] = True
        if watch is not None:
            if watch.step(t, u):
                abort(t, backoff)
            if watch.t_trip is not None:  # from the trip on: no rotor above the cap
                u = watch.desaturate(u)
        dctrl[:] = u
        if gust[k] != g_now:  # piecewise constant: written when it changes
            g_now = gust[k]
            xfrc[vid, 0:2] = g_now
        if ref is not None:
            refs[k] = ref(t) - bias
        no_warm(0.0)  # as a rollout call starts: no warm start carried
        step(m, d, nsub)
        t = d.time
        get_state(m, d, states[k], spec)
        sensors[k] = sdat
        qp, qv, sd = qpos.tolist(), qvel.tolist(), sdat.tolist()
        diverged = any(bad_count())
        if k == check or diverged:
            k1 = k + 1
            with np.errstate(invalid="ignore", over="ignore"):
                code = stop_code(ArrayOps, sensors[k0:k1].T, states[k0:k1, 1:4].T, start, half, lim)
            hit = np.flatnonzero(code[:-1] if diverged else code)
            if hit.size:  # the first period the rule flags ends the run
                stop = STOPS[int(code[hit[0]])]
                kk = k0 + int(hit[0]) + 1
                break
            if diverged:  # the warning's period is kept, as the engine left it
                stop = EpisodeOutcome.DIVERGENCE
                kk = k1
                break
            k0, check = k1, min(k1 + block - 1, last)
    if rolls is not None:  # the periods' start times: t0, then each logged end but the last
        refs[:kk] = rolls(np.concatenate(([t0], states[: kk - 1, 0]))) - bias
    elif ref is None:
        refs[:kk] = phi0 - bias
    wall = time.perf_counter() - wall0
    return _episode(
        platform,
        plan,
        states[:kk],
        commands[:kk],
        sensors[:kk],
        refs[:kk],
        tare,
        stop,
        nq,
        nv,
        wall,
        None if watch is None else watch.report(),
        int(desat[:kk].sum()),
    )


def run_batch(
    platform: Platform, plans: Sequence[EpisodePlan], base_models: dict, *, threads: int = 1
) -> list[Episode]:
    """Fly planned episodes together: one rollout call per control period (the batched path).

    Every plan must use the default interaction controller (its law is
    vectorised) and share the control period and the switch time.
    """
    mujoco = _mj()
    from mujoco import rollout

    plans = list(plans)
    N = len(plans)
    if any(p.beta_deg < 0 for p in plans):
        raise PushsafeError("a batch flies magnitudes only", param="beta")
    if any(p.guard is not None for p in plans):
        raise PushsafeError("a guarded push flies one by one (run_one)", param="guard")
    models = [perturb_model(base_models[p.key], p) for p in plans]
    m0 = models[0]
    nq, nv, nu, ns = m0.nq, m0.nv, m0.nu, m0.nsensordata
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(m0, spec)
    cspec = int(mujoco.mjtState.mjSTATE_CTRL) | int(mujoco.mjtState.mjSTATE_XFRC_APPLIED)
    ncontrol = mujoco.mj_stateSize(m0, cspec)
    vid = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    nsub = plans[0].nsub
    if any(p.nsub != nsub for p in plans):
        raise PushsafeError("a batch needs one control period", param="control_dt")
    n_ctrl = np.array([p.n_ctrl for p in plans])
    kmax = int(n_ctrl.max())

    state = np.empty((N, size))
    sens = np.empty((N, ns))
    tares, scalars = [], []
    d = mujoco.MjData(m0)
    for i, (m, p) in enumerate(zip(models, plans, strict=True)):
        tare, ctrl = initial_state(mujoco, m, d, p, platform)
        if not isinstance(ctrl, InteractionController):
            raise PushsafeError("the batched path flies the interaction controller only")
        mujoco.mj_getState(m, d, state[i], spec)
        sens[i] = d.sensordata  # what the first update sees, as in the one-by-one path
        tares.append(tare)
        scalars.append(ctrl)
    bc = BatchInteractionController(scalars)
    t_sw, lo = plans[0].config.t_switch, platform.t_min
    if any(p.config.t_switch != t_sw for p in plans):
        raise PushsafeError("a batch needs one switch time", param="t_switch")
    hi_all = np.array(
        [np.broadcast_to(np.asarray(p.t_max_true, float), (platform.n_rotors,)) for p in plans]
    )
    along, yaw = np.array(collective_direction(platform)), yaw_axis(platform)
    desat = np.zeros((N, kmax), bool)
    logs_s = np.empty((N, kmax, size))
    logs_c = np.empty((N, kmax, platform.n_rotors))
    logs_d = np.empty((N, kmax, ns))
    logs_r = np.empty((N, kmax))
    stops: list[Any] = [None] * N
    last = n_ctrl.copy()
    active = np.ones(N, bool)
    aw_all = np.ones((N, kmax))
    ax_all = np.zeros((N, kmax))
    gust = np.zeros((N, kmax, 2))
    for i, p in enumerate(plans):
        aw_all[i, : p.n_ctrl] = p.att_w
        ax_all[i, : p.n_ctrl] = p.att_x
        gust[i, : p.n_ctrl] = p.gust
    bias = np.array([p.bias for p in plans])
    starts = np.array([p.start for p in plans], float)
    half = plans[0].scene.physics.board_half
    lim = plans[0].limits
    nthread = max(1, int(threads))
    datas = [mujoco.MjData(m0) for _ in range(nthread)]
    control = np.zeros((N, nsub, ncontrol))
    xf = nu + 6 * vid  # offset of the vehicle's xfrc_applied force in the control vector
    h = m0.opt.timestep
    with rollout.Rollout(nthread=nthread if nthread > 1 else 0) as ro:
        idx = np.flatnonzero(active)
        every = slice(None)  # all episodes still flying: views, no copies
        sel: Any = every
        sub_models = models
        s_out = np.empty((N, nsub, size))
        d_out = np.empty((N, nsub, ns))
        starts_t = starts.T.copy()
        for k in range(kmax):
            t = float(state[idx[0], 0])
            qpos = state[:, 1 : 1 + nq]
            qvel = state[:, 1 + nq : 1 + nq + nv]
            q = seen_attitude_batch(qpos, aw_all[:, k], ax_all[:, k])
            u = bc.update(t, q, qvel, sens[:, SENSOR_TOUCH_TIP], active)
            if t < t_sw:  # free flight: as run_one
                u, given, yaw_given = desaturate_batch(u, hi_all, lo, along, yaw)
                desat[:, k] = (given > 0.0) | (yaw_given > 0.0)
            logs_c[:, k] = u
            logs_r[:, k] = bc.reference_roll(t) - bias
            control[:, :, 0:nu] = u[:, None, :]
            control[:, :, xf : xf + 2] = gust[:, k][:, None, :]
            ro.rollout(
                sub_models,
                datas,
                state if sel is every else np.ascontiguousarray(state[sel]),
                control if sel is every else np.ascontiguousarray(control[sel]),
                control_spec=cspec,
                nstep=nsub,
                state=s_out,
                sensordata=d_out,
                skip_checks=True,
                chunk_size=max(1, -(-idx.size // nthread)),
            )
            st_new, sd_new = s_out[:, -1], d_out[:, -1]
            state[sel] = st_new
            sens[sel] = sd_new
            logs_s[sel, k] = st_new
            logs_d[sel, k] = sd_new
            stall = ~(np.abs(st_new[:, 0] - (t + nsub * h)) <= 1e-9)  # rollout stopped: warning
            with np.errstate(invalid="ignore", over="ignore"):
                code = stop_code(ArrayOps, sd_new.T, st_new[:, 1:4].T, starts_t[:, sel], half, lim)
            code = np.where(stall, 1, code)
            done = (code != 0) | (n_ctrl[idx] <= k + 1)
            if done.any():
                for j in np.flatnonzero(done):
                    i = idx[j]
                    stops[i] = STOPS[int(code[j])]
                    last[i] = k + 1
                    active[i] = False
                idx = np.flatnonzero(active)
                if idx.size == 0:
                    break
                sel = idx
                sub_models = [models[i] for i in idx]
                s_out = np.empty((idx.size, nsub, size))
                d_out = np.empty((idx.size, nsub, ns))
    out = []
    for i, p in enumerate(plans):
        kk = int(last[i])
        out.append(
            _episode(
                platform,
                p,
                logs_s[i, :kk],
                logs_c[i, :kk],
                logs_d[i, :kk],
                logs_r[i, :kk],
                tares[i],
                stops[i],
                nq,
                nv,
                0.0,
                None,
                int(desat[i, :kk].sum()),
            )
        )
    return out
