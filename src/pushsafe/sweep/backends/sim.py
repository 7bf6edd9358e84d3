"""The ``sim`` sweep backend: every sampled episode flown in MuJoCo, many at a time.

Each task ``(beta0, phi0, sample)`` becomes one simulated push of the nominal
platform's scene with the sampled perturbations applied to the *physics*
only; the controller and the mixer keep the nominal platform and the planned
``beta0`` (they do not know). What each quantity does:

* ``mass_scale``: the vehicle body's mass in the model is scaled (its inertia
  is kept: extra mass at the CoM, e.g. payload or a heavier battery);
* ``com_offset_y``, ``com_offset_z``: the vehicle body's CoM (``body_ipos``)
  is moved off the frame origin, where the rotors and the link are attached;
* ``thrust_scale``: every rotor's ``ctrlrange`` upper bound is
  ``T_max * thrust_scale`` (the engine clips there); saturation is judged
  against that true limit;
* ``motor_time_constant``: the rotors' first-order lag (``dynprm``); NaN
  keeps the platform's;
* ``attitude_bias_deg``, ``attitude_noise_deg``: the controller sees the
  attitude rotated about the world ``x`` axis by ``bias + noise_k``, i.e. it
  reads ``roll + bias + noise`` (a fresh noise draw each control step, from
  the episode's random stream). The roll it then holds is ``phi_ref - bias``:
  settledness is judged against that, the bias's effect on the push (forces,
  saturation, slip) is what the sweep measures;
* ``surface_angle_error_deg``: the board is tilted by ``beta0 + error`` about
  the planned contact point (force sensor and slip measured in the true board
  frame); the link stays locked for the planned ``beta0``;
* ``friction``: the sliding friction of tip and board geoms (with
  :data:`NOSLIP_ITERATIONS` noslip iterations, so a loaded tip does not
  creep: see there);
* ``approach_speed``: the vehicle starts ``approach_speed * t_switch``
  behind the stand-off point moving at ``approach_speed`` along the normal,
  and the position controller tracks that constant-velocity reference, so it
  passes the stand-off point (2 cm before the board) at the switch with that
  speed and touches the board at about that speed (the nominal ``pushsafe
  sim`` episode instead stops at the stand-off and creeps in);
* ``gust_std``: a horizontal force on the vehicle body's CoM, piecewise
  constant, redrawn every :data:`GUST_PERIOD` s from ``N(0, gust_std)``
  (``xfrc_applied``; in the batched path it is part of the rollout's control
  vector, so both paths apply it identically). By default along world ``y``
  (in the push plane); ``SimBackend.gust_axes = "xy"`` adds the component
  along the contact line, which the planar statics ignore: with the lever of
  the link it is a yaw moment, and the small yaw authority of a quadrotor
  saturates under gusts of a few tenths of a newton.

Random draws come from :func:`~pushsafe.sweep.core.episode_rng` only, in a
fixed order: the sampled values, the initial position perturbation (3
uniforms, as ``run_episode``), the gusts, the attitude noise. Everything
per episode is drawn up front (:func:`plan_episode`), so both paths fly the
same episode.

Two paths (``SimBackend.batched``):

* one by one: per episode, the scene is compiled and a Python loop steps it
  (``mj_step(m, d, nsub)`` between controller updates) with the scalar
  :class:`~pushsafe.sim.control.InteractionController`, like ``run_episode``;
* batched: one model per distinct ``(beta0, phi0)`` is compiled and copied
  per episode, then ``batch_size`` episodes are stepped together: one
  :func:`mujoco.rollout` call per control period over all of them
  (``nstep`` = physics steps per control period, per-episode models and
  states) and the same control law vectorised over episodes in NumPy
  (:class:`BatchController`).

Both paths zero the solver warm start before each control period (a rollout
call starts from a zero warm start; the state it returns does not carry
it), write the same controls and read the same states, and judge with the
same :func:`~pushsafe.sim.episode.judge`; outcomes and forces agree to the
last bit (the tests check it).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...errors import require
from ...platform import Platform
from ...sim.control import InteractionController
from ...sim.episode import (
    DIVERGENCE_DISTANCE,
    HOLD_WINDOW,
    PERTURBATION,
    SETTLE_TIME,
    TOUCH_THRESHOLD,
    EpisodeConfig,
    EpisodeOutcome,
    _series,
    check_angles,
    judge,
)
from ...sim.scene import (
    BOARD_HALF,
    SENSOR_TOUCH_FRAME,
    SENSOR_TOUCH_LINK,
    SENSOR_TOUCH_TIP,
    TIMESTEP,
    Scene,
    build_scene,
)
from ..core import Task, base_row, iter_tasks_rng
from ..uncertainty import Sample, Uncertainty

#: Seconds each push gets after its roll ramp, to settle and hold (the hold
#: window is the last ``HOLD_WINDOW`` = 1.5 s of it), by default.
SETTLE = SETTLE_TIME
#: Gusts are redrawn this often, s.
GUST_PERIOD = 0.5
#: Episodes stepped together by default in the batched path.
BATCH_SIZE = 64
#: Post-solver friction iterations of the sweep's episodes. MuJoCo's soft
#: contacts creep under a steady tangential load (mm/s here); at nominal the
#: push needs no friction, but a sampled mass or CoM error makes the tip carry
#: some, and creep alone then reads as "tip slip" (1 % more mass: 5 mm in the
#: hold window). With noslip iterations the tip only slips where the
#: friction cone is exceeded. ``pushsafe simulate`` (``sim/scene.py``) does not set it.
NOSLIP_ITERATIONS = 10


# -- what one episode flies ------------------------------------------------------
@dataclass
class EpisodePlan:
    """Everything an episode needs, drawn and computed before it flies."""

    task: Task
    values: Sample
    config: EpisodeConfig
    scene: Scene  # nominal: what the controller plans with
    judge_scene: Scene  # with the true board normal (slip is measured along the board)
    start: np.ndarray  # initial vehicle position, m
    velocity: np.ndarray  # initial vehicle velocity, m/s
    n_ctrl: int
    nsub: int
    dt_c: float
    gust: np.ndarray  # (n_ctrl, 2) world x, y force per control step, N
    att_w: np.ndarray  # (n_ctrl,) quaternion of the attitude error the controller sees
    att_x: np.ndarray
    bias: float  # rad
    t_max_true: float
    noslip_iterations: int = 0


def episode_duration(phi_deg: float, duration: float | None, settle: float) -> EpisodeConfig:
    """The :class:`EpisodeConfig` of a push at ``phi_deg``: approach, ramp, then ``settle`` s.

    ``duration`` (s), when given, is the total instead; it must leave the
    approach, the ramp and the hold window (``EpisodeConfig`` says so).
    """
    base = EpisodeConfig.for_case(phi_deg, None)
    total = duration if duration is not None else base.t_switch + base.t_ramp + settle
    return EpisodeConfig.for_case(phi_deg, total)


def plan_episode(
    platform: Platform,
    scene: Scene,
    task: Task,
    rng: np.random.Generator,
    values: Sample,
    duration: float | None,
    settle: float,
    gust_axes: str = "y",
) -> EpisodePlan:
    """Draw the rest of an episode's randomness (after ``values``) and lay it out."""
    cfg = episode_duration(task.phi_deg, duration, settle)
    nsub = max(1, round(cfg.control_dt / TIMESTEP))
    dt_c = nsub * TIMESTEP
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
    n = np.array(scene.normal)
    va = values.approach_speed
    start = np.array(scene.standoff_position) - va * cfg.t_switch * n + perturb
    beta_true = scene.beta0 + math.radians(values.surface_angle_error_deg)
    n_true = (0.0, math.sin(beta_true), math.cos(beta_true))
    return EpisodePlan(
        task=task,
        values=values,
        config=cfg,
        scene=scene,
        judge_scene=replace(scene, normal=n_true),
        start=start,
        velocity=va * n,
        n_ctrl=n_ctrl,
        nsub=nsub,
        dt_c=dt_c,
        gust=gust,
        att_w=att_w,
        att_x=att_x,
        bias=math.radians(values.attitude_bias_deg),
        t_max_true=platform.t_max * values.thrust_scale,
    )


def perturb_model(base_model, plan: EpisodePlan, platform: Platform):
    """A copy of the nominal compiled scene with the sampled physics applied."""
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
    if v.surface_angle_error_deg != 0.0:
        # the board (and its crane) turned about the contact point, as build_scene places it
        cid = mujoco.mj_name2id(m, obj.mjOBJ_BODY, "crane")
        beta = plan.scene.beta0 + math.radians(v.surface_angle_error_deg)
        n = np.array((0.0, math.sin(beta), math.cos(beta)))
        m.body_pos[cid] = np.array(plan.scene.contact_point) + (2 * BOARD_HALF[2] + 0.06) * n
        m.body_quat[cid] = (math.cos(-beta / 2), math.sin(-beta / 2), 0.0, 0.0)
    m.opt.noslip_iterations = int(plan.noslip_iterations)
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)  # masses changed: refresh the derived constants
    return m


# -- the controller as the episode sees it -------------------------------------------
def seen_inputs(
    plan: EpisodePlan, k: int, t: float, qpos: list[float], qvel: list[float]
) -> tuple[list[float], list[float]]:
    """What the scalar controller is given at control step ``k`` (plain floats).

    The attitude as the biased, noisy estimator reads it; before the switch,
    position and velocity relative to the approach reference.
    """
    aw, ax = float(plan.att_w[k]), float(plan.att_x[k])
    qw, qx, qy, qz = qpos[3], qpos[4], qpos[5], qpos[6]
    q = [
        qpos[0],
        qpos[1],
        qpos[2],
        aw * qw - ax * qx,
        aw * qx + ax * qw,
        aw * qy - ax * qz,
        aw * qz + ax * qy,
    ] + list(qpos[7:])
    v = list(qvel)
    ts = plan.config.t_switch
    if t < ts:
        va = plan.velocity
        lag = ts - t
        q[0] = qpos[0] + va[0] * lag
        q[1] = qpos[1] + va[1] * lag
        q[2] = qpos[2] + va[2] * lag
        v[0] = qvel[0] - va[0]
        v[1] = qvel[1] - va[1]
        v[2] = qvel[2] - va[2]
    return q, v


class BatchController:
    """:class:`~pushsafe.sim.control.InteractionController` over arrays of episodes.

    Built from scalar controllers already ``reset`` (and asked once at ``t =
    0``), it holds their gains and state as arrays of shape ``(N,)`` and runs
    the same law with the same floating-point operations in the same order
    (trigonometry per element with :mod:`math`), so its commands equal the
    scalar controller's bit for bit.
    """

    def __init__(self, controllers: Sequence) -> None:
        c = list(controllers)
        self.scalar = c
        self.n = len(c)

        def arr(f):
            return np.array([f(x) for x in c], float)

        self.kr = [arr(lambda x, i=i: x.kr[i]) for i in range(3)]
        self.kw = [arr(lambda x, i=i: x.kw[i]) for i in range(3)]
        self.kw_contact = arr(lambda x: x.kw_contact)
        self.ki = arr(lambda x: x.ki)
        self.weight = arr(lambda x: x.weight)
        self.i_max = arr(lambda x: x.i_max)
        self.kx = arr(lambda x: x.kx)
        self.kv = arr(lambda x: x.kv)
        self.c_y = arr(lambda x: x.c_y)
        self.dt = arr(lambda x: x.dt)
        self.target = [arr(lambda x, i=i: x.target[i]) for i in range(3)]
        self.t_switch = arr(lambda x: x.t_switch)
        self.t_ramp = arr(lambda x: x.t_ramp)
        self.phi_ref = arr(lambda x: x.phi_ref)
        self.integral = arr(lambda x: x.integral)
        self.blend = arr(lambda x: x.blend)
        self.blend_rate = arr(lambda x: x._blend_rate)
        self.phi_start = arr(lambda x: math.nan if x.phi_start is None else x.phi_start)
        mix = c[0].mix
        self.has_yaw = mix.has_yaw
        self.cols = [np.array(col, float) for col in mix._cols]
        ng = c[0]._n_grid
        self.n_grid = ng
        self.t_grid = np.zeros((self.n, ng + 1))
        self.tau_grid = np.zeros((self.n, ng + 1))
        self.phi_lo = np.zeros(self.n)
        self.phi_step = np.zeros(self.n)
        for i, x in enumerate(c):
            if x.phi_start is not None:
                self._take_grid(i)

    def _take_grid(self, i: int) -> None:
        x = self.scalar[i]
        self.t_grid[i] = x._t_grid
        self.tau_grid[i] = x._tau_grid
        self.phi_lo[i] = x._phi_lo
        self.phi_step[i] = x._phi_step

    def reference_roll(self, t: float) -> np.ndarray:
        u = np.clip((t - self.t_switch) / self.t_ramp, 0.0, 1.0)
        s = u * u * (3.0 - 2.0 * u)
        r = self.phi_start + (self.phi_ref - self.phi_start) * s
        return np.where((t < self.t_switch) | np.isnan(self.phi_start), 0.0, r)

    def _lookup(self, phi: np.ndarray):
        tg, qg = self.t_grid, self.tau_grid
        step = self.phi_step
        safe = np.where(step == 0.0, 1.0, step)
        u = (phi - self.phi_lo) / safe
        i = np.trunc(u)
        f = u - i
        i = i.astype(np.int64)
        last = (step == 0.0) | (i >= self.n_grid)
        first = (~last) & (i < 0)
        ii = np.clip(i, 0, self.n_grid - 1)
        rows = np.arange(self.n)
        t_lo, t_hi = tg[rows, ii], tg[rows, ii + 1]
        q_lo, q_hi = qg[rows, ii], qg[rows, ii + 1]
        th = t_lo * (1.0 - f) + t_hi * f
        qh = q_lo * (1.0 - f) + q_hi * f
        th = np.where(last, tg[:, -1], np.where(first, tg[:, 0], th))
        qh = np.where(last, qg[:, -1], np.where(first, qg[:, 0], qh))
        return th, qh

    def update(
        self,
        t: float,
        qpos: np.ndarray,
        qvel: np.ndarray,
        touch: np.ndarray,
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """Rotor commands ``(N, n)`` from ``qpos (N, 7+)``, ``qvel (N, 6+)``, tip touch ``(N,)``.

        Rows not ``active`` (finished episodes, whose state may be non-finite)
        are computed but never switch phase; their commands are not used.
        """
        with np.errstate(all="ignore"):
            return self._update(t, qpos, qvel, touch, active)

    def _update(self, t, qpos, qvel, touch, active):
        x, y, zz = qpos[:, 0], qpos[:, 1], qpos[:, 2]
        qw, qx, qy, qz = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
        r00 = 1 - 2 * (qy * qy + qz * qz)
        r01 = 2 * (qx * qy - qw * qz)
        r02 = 2 * (qx * qz + qw * qy)
        r10 = 2 * (qx * qy + qw * qz)
        r11 = 1 - 2 * (qx * qx + qz * qz)
        r12 = 2 * (qy * qz - qw * qx)
        r20 = 2 * (qx * qz - qw * qy)
        r21 = 2 * (qy * qz + qw * qx)
        r22 = 1 - 2 * (qx * qx + qy * qy)
        pos = t < self.t_switch
        att = ~pos
        n = self.n
        d = [[np.zeros(n) for _ in range(3)] for _ in range(3)]
        thrust = np.zeros(n)
        tau_contact = np.zeros(n)
        if pos.any():
            tx, ty, tz = self.target
            fx = -self.kx * (x - tx) - self.kv * qvel[:, 0]
            fy = -self.kx * (y - ty) - self.kv * qvel[:, 1]
            fz = -self.kx * (zz - tz) - self.kv * qvel[:, 2] + self.weight
            fn = np.sqrt(fx * fx + fy * fy + fz * fz)
            b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
            b2x, b2y, b2z = 0.0, b3z, -b3y
            nb = np.sqrt(b2y * b2y + b2z * b2z)
            b2y, b2z = b2y / nb, b2z / nb
            b1x = b2y * b3z - b2z * b3y
            b1y = b2z * b3x - b2x * b3z
            b1z = b2x * b3y - b2y * b3x
            dp = ((b1x, b2x, b3x), (b1y, b2y, b3y), (b1z, b2z, b3z))
            for i in range(3):
                for j in range(3):
                    d[i][j] = np.where(pos, dp[i][j], d[i][j])
            thrust = np.where(pos, fx * r02 + fy * r12 + fz * r22, thrust)
        if att.any():
            new = att & np.isnan(self.phi_start)
            if active is not None:
                new &= active
            for i in np.flatnonzero(new):
                sc = self.scalar[i]
                ps = min(max(math.atan2(float(r12[i]), float(r22[i])), 0.0), sc.phi_ref)
                sc.phi_start = ps
                sc._grids(ps)
                self.phi_start[i] = ps
                self._take_grid(i)
            phi = self.reference_roll(t)
            c = np.array([math.cos(v) for v in phi.tolist()])
            s = np.array([math.sin(v) for v in phi.tolist()])
            da = ((1.0, 0.0, 0.0), (0.0, c, s), (0.0, -s, c))
            for i in range(3):
                for j in range(3):
                    d[i][j] = np.where(att, da[i][j], d[i][j])
            th, qh = self._lookup(phi)
            thrust = np.where(att, th, thrust)
            tau_contact = np.where(att, qh, tau_contact)
            touching = np.where(touch > 0.0, 1.0, 0.0)
            self.blend = np.where(
                att, self.blend + (touching - self.blend) * self.blend_rate, self.blend
            )
        rr = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))

        def e(i: int, j: int):
            return d[0][i] * rr[0][j] + d[1][i] * rr[1][j] + d[2][i] * rr[2][j]

        ex = 0.5 * (e(2, 1) - e(1, 2))
        ey = 0.5 * (e(0, 2) - e(2, 0))
        ez = 0.5 * (e(1, 0) - e(0, 1))
        self.integral = np.clip(self.integral + ex * self.dt, -self.i_max, self.i_max)
        kr, kw = self.kr, self.kw
        b = self.blend
        ff = np.where(b > 0.0, (1.0 - b) * self.c_y * thrust + b * tau_contact, self.c_y * thrust)
        kwx = np.where(b > 0.0, kw[0] + b * (self.kw_contact - kw[0]), kw[0])
        mx = -kr[0] * ex - kwx * qvel[:, 3] - self.ki * self.integral + ff
        my = -kr[1] * ey - kw[1] * qvel[:, 4]
        mz = -kr[2] * ez - kw[2] * qvel[:, 5]
        c0, c1, c2 = self.cols[0], self.cols[1], self.cols[2]
        if self.has_yaw:
            c3 = self.cols[3]
            return thrust[:, None] * c0 + mx[:, None] * c1 + my[:, None] * c2 + mz[:, None] * c3
        return thrust[:, None] * c0 + mx[:, None] * c1 + my[:, None] * c2


def seen_inputs_batch(plans, k: int, t: float, qpos: np.ndarray, qvel: np.ndarray, aw, ax, va):
    """:func:`seen_inputs` over arrays (same operations, same order)."""
    q = qpos.copy()
    v = qvel.copy()
    qw, qx, qy, qz = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    q[:, 3] = aw * qw - ax * qx
    q[:, 4] = aw * qx + ax * qw
    q[:, 5] = aw * qy - ax * qz
    q[:, 6] = aw * qz + ax * qy
    ts = np.array([p.config.t_switch for p in plans])
    before = t < ts
    if before.any():
        lag = ts - t
        for i in range(3):
            q[:, i] = np.where(before, qpos[:, i] + va[:, i] * lag, qpos[:, i])
            v[:, i] = np.where(before, qvel[:, i] - va[:, i], qvel[:, i])
    return q, v


# -- running ---------------------------------------------------------------------------
def _mj():
    return require("mujoco", "sim")


def _initial(mujoco, m, d, plan: EpisodePlan, platform: Platform):
    """Reset ``d`` to the episode's start; return the tare and the reset scalar controller."""
    cfg = plan.config
    mujoco.mj_resetData(m, d)
    d.qpos[0:3] = plan.start
    d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    d.qvel[0:3] = plan.velocity
    hover = platform.total_weight / platform.n_rotors
    d.act[:] = hover
    d.ctrl[:] = hover
    mujoco.mj_forward(m, d)
    tare = d.sensordata[0:6].copy()
    ctrl = InteractionController(plan.scene.phi0, cfg.t_switch, cfg.t_ramp)
    ctrl.reset(plan.scene, platform, plan.dt_c)
    q, v = seen_inputs(plan, 0, 0.0, d.qpos.tolist(), d.qvel.tolist())
    u0 = ctrl.update(0.0, q, v, d.sensordata.tolist())
    d.act[:] = np.clip(u0, platform.t_min, plan.t_max_true)
    return tare, ctrl


def _true_platform(platform: Platform, t_max: float) -> Platform:
    """The platform with the sampled thrust limit, for the judge only.

    Not validated (a sampled limit may be too small to hover: that is an outcome).
    """
    p = copy.copy(platform)
    object.__setattr__(p, "t_max", float(t_max))
    return p


def _finish(platform, plan, states, commands, sensors, refs, tare, stop, nq, nv):
    n = platform.n_rotors
    series = _series(platform, plan.judge_scene, states, commands, sensors, refs, tare, nq, nv, n)
    cfg = plan.config
    sim_s = float(states[-1, 0])
    tp = _true_platform(platform, plan.t_max_true)
    ep = judge(
        tp,
        plan.judge_scene,
        series,
        cfg,
        stop,
        plan.task.beta_deg,
        plan.task.phi_deg,
        sim_s,
        0.0,
        0,
    )
    hold = series.time >= (cfg.duration - HOLD_WINDOW - 1e-9)
    if not hold.any():
        hold = series.time >= series.time[-1] - HOLD_WINDOW
    share = float(np.max(np.mean(commands[hold], axis=0)) / plan.t_max_true)
    return {
        "outcome": ep.outcome.value,
        "reason": ep.reason,
        "f_e_measured": math.nan if ep.f_e_measured is None else float(ep.f_e_measured),
        "f_e_predicted": float(ep.f_e_predicted),
        "max_thrust_share": share,
        "roll_measured_deg": math.nan
        if ep.roll_measured_deg is None
        else float(ep.roll_measured_deg),
        "saturated_rotors": ",".join(str(i) for i in ep.saturated_rotors),
        "tip_slip_m": float(ep.details.get("tip_slip_m", math.nan)),
        "contact_gap_share": float(ep.details.get("contact_gap_share", math.nan)),
        "sim_seconds": sim_s,
    }


_BAD_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADCTRL")


def _stopped(sd_link, sd_frame, qp, centre) -> Any:
    """Crash or divergence after a control period (same rule in both paths)."""
    if sd_link > TOUCH_THRESHOLD or sd_frame > TOUCH_THRESHOLD:
        return EpisodeOutcome.CRASH
    x, y, z = qp[0], qp[1], qp[2]
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return EpisodeOutcome.DIVERGENCE
    dx, dy, dz = x - centre[0], y - centre[1], z - centre[2]
    if dx * dx + dy * dy + dz * dz > DIVERGENCE_DISTANCE**2:
        return EpisodeOutcome.DIVERGENCE
    return None


def run_one(platform: Platform, plan: EpisodePlan, base_model=None) -> dict[str, Any]:
    """Fly one planned episode in a plain Python loop (the one-by-one path)."""
    mujoco = _mj()
    if base_model is None:
        base_model = plan.scene.compile()
    m = perturb_model(base_model, plan, platform)
    d = mujoco.MjData(m)
    tare, ctrl = _initial(mujoco, m, d, plan, platform)
    n, nq, nv, nsub = platform.n_rotors, m.nq, m.nv, plan.nsub
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(m, spec)
    states = np.empty((plan.n_ctrl, size))
    commands = np.empty((plan.n_ctrl, n))
    sensors = np.empty((plan.n_ctrl, m.nsensordata))
    refs = np.empty(plan.n_ctrl)
    vid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    bad = [int(getattr(mujoco.mjtWarning, w)) for w in _BAD_WARNINGS]
    centre = plan.scene.contact_position
    stop = None
    k = 0
    for k in range(plan.n_ctrl):
        t = d.time
        q, v = seen_inputs(plan, k, t, d.qpos.tolist(), d.qvel.tolist())
        u = ctrl.update(t, q, v, d.sensordata.tolist())
        d.ctrl[:] = u
        d.xfrc_applied[vid, 0:2] = plan.gust[k]
        commands[k] = u
        refs[k] = ctrl.reference_roll(t) - plan.bias
        d.qacc_warmstart[:] = 0.0
        for w in bad:
            d.warning[w].number = 0
        mujoco.mj_step(m, d, nsub)
        mujoco.mj_getState(m, d, states[k], spec)
        sensors[k] = d.sensordata
        if any(d.warning[w].number > 0 for w in bad):
            stop = EpisodeOutcome.DIVERGENCE
            break
        stop = _stopped(
            sensors[k, SENSOR_TOUCH_LINK], sensors[k, SENSOR_TOUCH_FRAME], d.qpos, centre
        )
        if stop is not None:
            break
    kk = k + 1
    return _finish(
        platform, plan, states[:kk], commands[:kk], sensors[:kk], refs[:kk], tare, stop, nq, nv
    )


def run_batch(
    platform: Platform, plans: Sequence[EpisodePlan], base_models: dict, threads: int = 1
) -> list[dict[str, Any]]:
    """Fly planned episodes together: one rollout call per control period (the batched path)."""
    mujoco = _mj()
    from mujoco import rollout

    plans = list(plans)
    N = len(plans)
    models = [perturb_model(base_models[_key(p)], p, platform) for p in plans]
    m0 = models[0]
    nq, nv, nu, ns = m0.nq, m0.nv, m0.nu, m0.nsensordata
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(m0, spec)
    cspec = int(mujoco.mjtState.mjSTATE_CTRL) | int(mujoco.mjtState.mjSTATE_XFRC_APPLIED)
    ncontrol = mujoco.mj_stateSize(m0, cspec)
    vid = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    nsub = plans[0].nsub
    if any(p.nsub != nsub for p in plans):  # pragma: no cover - one physics step for all
        raise ValueError("a batch needs one control period")
    n_ctrl = np.array([p.n_ctrl for p in plans])
    kmax = int(n_ctrl.max())

    state = np.empty((N, size))
    sens = np.empty((N, ns))
    tares, scalars = [], []
    d = mujoco.MjData(m0)
    for i, (m, p) in enumerate(zip(models, plans, strict=True)):
        tare, ctrl = _initial(mujoco, m, d, p, platform)
        mujoco.mj_getState(m, d, state[i], spec)
        sens[i] = d.sensordata  # what the first update sees, as in the one-by-one path
        tares.append(tare)
        scalars.append(ctrl)
    bc = BatchController(scalars)
    logs_s = np.empty((N, kmax, size))
    logs_c = np.empty((N, kmax, platform.n_rotors))
    logs_d = np.empty((N, kmax, ns))
    logs_r = np.empty((N, kmax))
    stops: list[Any] = [None] * N
    last = n_ctrl.copy()  # number of logged steps per episode
    active = np.ones(N, bool)
    aw_all = np.zeros((N, kmax))
    ax_all = np.zeros((N, kmax))
    for i, p in enumerate(plans):
        aw_all[i, : p.n_ctrl] = p.att_w
        ax_all[i, : p.n_ctrl] = p.att_x
        aw_all[i, p.n_ctrl :] = 1.0
    va = np.array([p.velocity for p in plans])
    bias = np.array([p.bias for p in plans])
    gust = np.zeros((N, kmax, 2))
    for i, p in enumerate(plans):
        gust[i, : p.n_ctrl] = p.gust
    centres = [p.scene.contact_position for p in plans]
    nthread = max(1, int(threads))
    datas = [mujoco.MjData(m0) for _ in range(nthread)]
    control = np.zeros((N, nsub, ncontrol))
    xf = nu + 6 * vid  # offset of the vehicle's xfrc_applied force in the control vector
    h = m0.opt.timestep
    centre = np.array(centres, float)
    with rollout.Rollout(nthread=nthread if nthread > 1 else 0) as ro:
        idx = np.flatnonzero(active)
        sub_models = [models[i] for i in idx]
        s_out = np.empty((idx.size, nsub, size))
        d_out = np.empty((idx.size, nsub, ns))
        for k in range(kmax):
            t = float(state[idx[0], 0])
            qpos = state[:, 1 : 1 + nq]
            qvel = state[:, 1 + nq : 1 + nq + nv]
            q, v = seen_inputs_batch(plans, k, t, qpos, qvel, aw_all[:, k], ax_all[:, k], va)
            u = bc.update(t, q, v, sens[:, SENSOR_TOUCH_TIP], active)
            logs_c[:, k] = u
            logs_r[:, k] = bc.reference_roll(t) - bias
            control[:, :, 0:nu] = u[:, None, :]
            control[:, :, xf : xf + 2] = gust[:, k][:, None, :]
            ro.rollout(
                sub_models,
                datas,
                np.ascontiguousarray(state[idx]),
                np.ascontiguousarray(control[idx]),
                control_spec=cspec,
                nstep=nsub,
                state=s_out,
                sensordata=d_out,
                skip_checks=True,
                chunk_size=max(1, -(-idx.size // nthread)),
            )
            st_new, sd_new = s_out[:, -1], d_out[:, -1]
            state[idx] = st_new
            sens[idx] = sd_new
            logs_s[idx, k] = st_new
            logs_d[idx, k] = sd_new
            # the stop rules of the one-by-one path, over the batch
            p3 = st_new[:, 1:4]
            stall = ~(np.abs(st_new[:, 0] - (t + nsub * h)) <= 1e-9)  # rollout stopped: warning
            crash = (sd_new[:, SENSOR_TOUCH_LINK] > TOUCH_THRESHOLD) | (
                sd_new[:, SENSOR_TOUCH_FRAME] > TOUCH_THRESHOLD
            )
            with np.errstate(invalid="ignore", over="ignore"):
                dist = p3 - centre[idx]
                far = ~np.isfinite(p3).all(axis=1) | (
                    (dist * dist).sum(axis=1) > DIVERGENCE_DISTANCE**2
                )
            end = n_ctrl[idx] <= k + 1
            done = stall | crash | far | end
            if done.any():
                for j in np.flatnonzero(done):
                    i = idx[j]
                    if stall[j] or (far[j] and not crash[j]):
                        stops[i] = EpisodeOutcome.DIVERGENCE
                    elif crash[j]:
                        stops[i] = EpisodeOutcome.CRASH
                    last[i] = k + 1
                    active[i] = False
                idx = np.flatnonzero(active)
                if idx.size == 0:
                    break
                sub_models = [models[i] for i in idx]
                s_out = np.empty((idx.size, nsub, size))
                d_out = np.empty((idx.size, nsub, ns))
    rows = []
    for i, p in enumerate(plans):
        kk = int(last[i])
        rows.append(
            _finish(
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
            )
        )
    return rows


def _key(plan: EpisodePlan) -> tuple[float, float]:
    return (round(plan.task.beta_deg, 9), round(plan.task.phi_deg, 9))


@dataclass(frozen=True)
class SimBackend:
    """Each episode flown in MuJoCo with the sampled perturbations (module docstring).

    Attributes
    ----------
    duration : float or None
        Total simulated seconds per episode; None (default): the approach
        (2 s), the roll ramp (6 deg/s, at least 1 s) and :attr:`settle`.
    settle : float
        Seconds after the ramp to settle and hold (the hold window is the
        last 1.5 s), when ``duration`` is None.
    batched : bool
        Step ``batch_size`` episodes together (rollout + vectorised
        controller); False: one Python loop per episode.
    batch_size : int
        Episodes per rollout batch.
    threads : int
        Rollout threads of the batched path (1: the calling thread). With a
        process per core (the ``local`` scheduler) keep 1.
    gust_axes : str
        World axes the gust acts along: ``"y"`` (default: horizontal in the
        push plane, towards or away from the surface), ``"x"`` (along the
        contact line) or ``"xy"``. Both components are always drawn, so the
        random stream does not depend on this.
    noslip_iterations : int
        MuJoCo's ``noslip_iterations`` for the episodes (default
        :data:`NOSLIP_ITERATIONS`; 0 is the scene's own setting).
    """

    duration: float | None = None
    settle: float = SETTLE
    batched: bool = True
    batch_size: int = BATCH_SIZE
    threads: int = 1
    gust_axes: str = "y"
    noslip_iterations: int = NOSLIP_ITERATIONS
    name: str = "sim"
    default_chunk: int = 64
    columns: tuple[str, ...] = (
        "outcome",
        "reason",
        "f_e_measured",
        "f_e_predicted",
        "max_thrust_share",
        "roll_measured_deg",
        "saturated_rotors",
        "tip_slip_m",
        "contact_gap_share",
        "sim_seconds",
    )

    @classmethod
    def from_settings(
        cls,
        *,
        model: str = "consistent",
        duration: float | None = None,
        batched: bool = True,
        **_ignored,
    ) -> SimBackend:
        """The backend with the CLI's settings (``model`` is the statics' and not used here)."""
        return cls(duration=duration, batched=batched)

    def options(self) -> dict:
        """Settings stored in ``sweep.json`` (``--resume`` refuses a change)."""
        return {
            "duration": self.duration,
            "settle": self.settle,
            "gust_axes": self.gust_axes,
            "noslip_iterations": self.noslip_iterations,
        }

    def check(self, spec) -> None:
        """Every grid point's episode must fit in ``duration`` (approach, ramp, hold)."""
        for f in {f for f in spec.phis_deg if any(0 <= f < b for b in spec.betas_deg)}:
            episode_duration(f, self.duration, self.settle)

    def plans(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> tuple[list[EpisodePlan], list[dict[str, Any]], dict]:
        """Draw every task's episode; the base rows; the compiled nominal scene per grid point."""
        scenes: dict = {}
        plans, rows = [], []
        for task, rng, v in iter_tasks_rng(tasks, seed, uncertainty):
            key = (round(task.beta_deg, 9), round(task.phi_deg, 9))
            if key not in scenes:
                b0, f0 = check_angles(task.beta_deg, task.phi_deg)
                scenes[key] = build_scene(platform, b0, f0)
            plan = plan_episode(
                platform, scenes[key], task, rng, v, self.duration, self.settle, self.gust_axes
            )
            plan.noslip_iterations = self.noslip_iterations
            plans.append(plan)
            rows.append(base_row(task, seed, v, self.name))
        return plans, rows, scenes

    def run(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> list[dict[str, Any]]:
        plans, rows, scenes = self.plans(platform, uncertainty, tasks, seed)
        if self.batched:
            models = {k: s.compile() for k, s in scenes.items()}
            out: list[dict[str, Any]] = []
            size = max(1, int(self.batch_size))
            for i in range(0, len(plans), size):
                out += run_batch(platform, plans[i : i + size], models, self.threads)
        else:
            out = [run_one(platform, p) for p in plans]
        for r, o in zip(rows, out, strict=True):
            r.update(o)
        return rows
