"""The MuJoCo simulator: scene, agreement with the statics, outcomes, determinism (the commands: tests/cli/test_sim_cli.py).

Checks are invariants and agreement with :mod:`pushsafe.statics`, never
stored numbers. One episode costs well under a second of wall time.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.planning import Case, CaseResult, Executor, Outcome, make_plan  # noqa: E402
from pushsafe.platform import load_platform, platform_from_dict  # noqa: E402
from pushsafe.sim.control import Controller, InteractionController, Mixer  # noqa: E402
from pushsafe.sim.episode import EpisodeConfig, run_episode  # noqa: E402
from pushsafe.sim.executor import SimulationExecutor  # noqa: E402
from pushsafe.sim.scene import (  # noqa: E402
    SENSOR_FT,
    SENSOR_TOUCH_FRAME,
    SENSOR_TOUCH_LINK,
    SENSOR_TOUCH_TIP,
    build_scene,
)
from pushsafe.statics import Allocator, equilibrium  # noqa: E402
from pushsafe.zones import ModelZones, zone_intervals  # noqa: E402

PAPER_SAFE = [(90, 5), (90, 10), (80, 5), (80, 10), (60, 5)]


@pytest.fixture(scope="module")
def paper():
    return load_platform("x500-paper")


def hexarotor():
    a = 0.3
    rotors = [
        {
            "px": a * math.cos(k * math.pi / 3 + math.pi / 6),
            "py": a * math.sin(k * math.pi / 3 + math.pi / 6),
            "km": 0.016 * (-1) ** k,
        }
        for k in range(6)
    ]
    return platform_from_dict(
        {
            "name": "hexa",
            "vehicle": {"mass": 3.0, "rotors": rotors},
            "manipulator": {"mass": 0.15, "b1": 0.1, "b2": 0.5},
            "thrust": {"hover_ratio": 0.5},
        }
    )


def random_platform(seed: int):
    """A plausible random quadrotor (inertia scaled from the X500 with mass and size)."""
    r = np.random.default_rng(seed)
    mass, m_e, arm = r.uniform(1.2, 3.5), r.uniform(0.03, 0.3), r.uniform(0.15, 0.35)
    scale = mass / 2.1 * (arm / 0.266) ** 2
    return platform_from_dict(
        {
            "name": f"random-{seed}",
            "g": 9.81,
            "vehicle": {"mass": mass, "lever_arm": arm},
            "manipulator": {"mass": m_e, "b1": r.uniform(0.05, 0.15), "b2": r.uniform(0.3, 0.7)},
            "thrust": {"hover_ratio": r.uniform(0.4, 0.6)},
            "simulation": {
                "inertia": [0.0217 * scale, 0.0217 * scale, 0.040 * scale],
                "motor_time_constant": r.uniform(0.02, 0.05),
            },
        }
    )


# -- scene ----------------------------------------------------------------------
@pytest.mark.parametrize("make", [lambda: load_platform("x500-paper"), hexarotor])
def test_scene_has_one_thrust_actuator_per_rotor(make):
    p = make()
    scene = build_scene(p, math.radians(80), math.radians(10))
    m = scene.compile()
    assert m.nu == p.n_rotors
    for i, r in enumerate(p.rotors):
        assert m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_SITE
        np.testing.assert_allclose(m.actuator_gear[i], [0, 0, 1, 0, 0, r.km])
        np.testing.assert_allclose(m.actuator_ctrlrange[i], [p.t_min, p.t_max])
        assert m.actuator_ctrllimited[i]
        assert m.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_FILTEREXACT
        assert m.actuator_dynprm[i][0] == pytest.approx(p.simulation.motor_time_constant)
        site = m.site(f"rotor{i}")
        np.testing.assert_allclose(site.pos[:2], [r.px, r.py])
    # vehicle + link + tip carry exactly the platform's masses
    vehicle = m.body("vehicle").id
    assert m.body_mass[vehicle] == pytest.approx(p.mass)
    np.testing.assert_allclose(m.body_inertia[vehicle], p.simulation.inertia)
    assert m.body_subtreemass[vehicle] == pytest.approx(p.mass + p.m_e, abs=1e-5)
    # 6-axis F/T sensor behind the board, on a body fixed to the crane
    assert m.sensor("ft_force").type == mujoco.mjtSensor.mjSENS_FORCE
    assert m.sensor("ft_torque").type == mujoco.mjtSensor.mjSENS_TORQUE
    assert m.body_parentid[m.body("board").id] == m.body("crane").id
    # the documented sensordata layout
    assert m.sensor("ft_force").adr[0] == SENSOR_FT
    assert m.sensor("touch_tip").adr[0] == SENSOR_TOUCH_TIP
    assert m.sensor("touch_link").adr[0] == SENSOR_TOUCH_LINK
    assert m.sensor("touch_frame").adr[0] == SENSOR_TOUCH_FRAME


def test_scene_geometry_tip_touches_contact_point_at_phi0(paper):
    """With the vehicle at the contact pose the link is along n and its CoM is at b2."""
    beta0, phi0 = math.radians(60), math.radians(15)
    scene = build_scene(paper, beta0, phi0)
    m = scene.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    n = np.array(scene.normal)
    tip = d.geom_xpos[m.geom("tip").id]
    front = tip + 0.02 * n  # cylinder radius
    np.testing.assert_allclose(front, scene.contact_point, atol=1e-9)
    link_axis = d.xmat[m.body("link").id].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(link_axis, n, atol=1e-12)
    # CoM of link and tip together at b2 from the joint along the link
    ids = [m.body("link").id, m.body("tip").id]
    com = sum(m.body_mass[i] * d.xipos[i] for i in ids) / sum(m.body_mass[i] for i in ids)
    joint = d.xpos[m.body("link").id]
    assert np.dot(com - joint, n) == pytest.approx(paper.b2, abs=1e-9)
    # cylinder axis perpendicular to the push plane (world x)
    cyl = d.geom_xmat[m.geom("tip").id].reshape(3, 3)[:, 2]
    assert abs(abs(cyl[0]) - 1) < 1e-9


def test_mixer_is_the_platform_allocation(paper):
    mix = Mixer(paper)
    w = [22.0, 0.3, -0.05, 0.01]
    t = np.array(mix(*w))
    np.testing.assert_allclose(Allocator(paper).matrix @ t, w, atol=1e-12)


def test_default_controller_satisfies_protocol():
    assert isinstance(InteractionController(0.1), Controller)


# -- agreement with the statics (issue item 6) -----------------------------------------
def _assert_agrees(platform, beta_deg, phi_deg, ep):
    assert ep.outcome is EpisodeOutcome.SUCCESS, ep.reason
    pred = equilibrium(platform, math.radians(beta_deg), math.radians(phi_deg), "consistent")
    assert ep.f_e_measured == pytest.approx(float(pred.f_e), rel=0.02, abs=0.05)
    np.testing.assert_allclose(ep.rotor_thrust_measured, pred.thrust, rtol=0.02)
    assert abs(ep.roll_measured_deg - phi_deg) < 0.2
    assert ep.saturated_rotors == []


@pytest.mark.parametrize("beta_deg,phi_deg", PAPER_SAFE)
def test_paper_safe_cases_match_the_statics(paper, beta_deg, phi_deg):
    ep = run_episode(paper, beta_deg, phi_deg)
    _assert_agrees(paper, beta_deg, phi_deg, ep)


@pytest.mark.parametrize("beta_deg,phi_deg", [(90, 5), (80, 5), (60, 5)])
def test_simulator_sides_with_the_consistent_formula(paper, beta_deg, phi_deg):
    """The printed formula's roll term is twice what the simulated rotors make."""
    ep = run_episode(paper, beta_deg, phi_deg)
    meas = np.array(ep.rotor_thrust_measured)
    cons = np.array(ep.rotor_thrust_predicted)
    printed = np.array(ep.rotor_thrust_predicted_paper)
    assert np.max(np.abs(meas - cons)) < 0.25 * np.max(np.abs(meas - printed))


@pytest.mark.parametrize("feedforward", ["consistent", "paper"])
def test_steady_state_does_not_depend_on_the_feedforward(paper, feedforward):
    """Told the printed formula's torque (or the statics'), the rotors still settle on
    the consistent allocation: the integral term finds what the physics needs."""
    cfg = EpisodeConfig.for_case(5)
    ctrl = InteractionController(math.radians(5), cfg.t_switch, cfg.t_ramp, feedforward=feedforward)
    ep = run_episode(paper, 90, 5, cfg, controller=ctrl)
    _assert_agrees(paper, 90, 5, ep)


def test_unknown_feedforward_is_refused():
    with pytest.raises(ValueError, match="feedforward = 'x'"):
        InteractionController(0.1, feedforward="x")


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_platforms_match_the_statics(seed):
    p = random_platform(seed)
    beta_deg = 60 + 15 * (seed % 3)
    zi = zone_intervals(p, math.radians(beta_deg))
    lo, hi = zi.safe[0]
    phi_deg = round(math.degrees(lo + 0.6 * (hi - lo)), 2)
    ep = run_episode(p, beta_deg, phi_deg)
    _assert_agrees(p, beta_deg, phi_deg, ep)


def test_hexarotor_push_settles_at_the_statics_force():
    """Six rotors: f_e and roll follow the statics; the mixer's (min-norm) thrusts balance."""
    p = hexarotor()
    ep = run_episode(p, 80, 8)
    assert ep.outcome is EpisodeOutcome.SUCCESS, ep.reason
    pred = equilibrium(p, math.radians(80), math.radians(8))
    assert ep.f_e_measured == pytest.approx(float(pred.f_e), rel=0.02, abs=0.05)
    assert abs(ep.roll_measured_deg - 8) < 0.2
    assert sum(ep.rotor_thrust_measured) == pytest.approx(float(pred.t_sum), rel=0.01)


def test_failure_zone_ends_in_saturation_naming_rotors(paper):
    ep = run_episode(paper, 60, 30)
    assert ep.outcome is EpisodeOutcome.ROTOR_SATURATION
    assert ep.saturated_rotors, ep.reason
    labels = paper.rotor_labels()
    assert ep.saturated_rotor_labels == [labels[i - 1] for i in ep.saturated_rotors]
    for lab in ep.saturated_rotor_labels:
        assert lab in ep.reason
    # saturation is hard: the rotors never leave [T_min, T_max], the commands do
    assert ep.series.thrust.max() <= paper.t_max + 1e-9
    assert ep.series.thrust.min() >= paper.t_min - 1e-9
    assert ep.series.command.max() > paper.t_max
    # the statics said so: some rotor must exceed T_max there
    pred = equilibrium(paper, math.radians(60), math.radians(30))
    assert np.max(pred.thrust) > paper.t_max
    json.dumps(ep.to_dict(), allow_nan=False)


def test_rotor_thrust_is_the_first_order_lag_of_the_clipped_command(paper):
    ep = run_episode(paper, 60, 30)
    s = ep.series
    dt = float(s.time[1] - s.time[0])
    a = math.exp(-dt / paper.simulation.motor_time_constant)
    target = np.clip(s.command[1:], paper.t_min, paper.t_max)
    expected = a * s.thrust[:-1] + (1 - a) * target
    np.testing.assert_allclose(s.thrust[1:], expected, atol=1e-9)


def test_same_seed_same_numbers_other_seed_other_numbers(paper):
    cfg = EpisodeConfig.for_case(5, duration=5.0)
    a = run_episode(paper, 80, 5, cfg, seed=7)
    b = run_episode(paper, 80, 5, cfg, seed=7)
    c = run_episode(paper, 80, 5, cfg, seed=8)
    np.testing.assert_array_equal(a.series.table(), b.series.table())
    da, db = a.to_dict(), b.to_dict()
    for k in ("wall_seconds", "realtime_factor"):
        da.pop(k), db.pop(k)
    assert da == db
    assert not np.array_equal(a.series.position, c.series.position)


def test_force_sensor_reads_the_contact_force(paper):
    """The tared F/T reading along n equals the contact forces MuJoCo puts on the board."""
    ep = run_episode(paper, 80, 10)
    assert ep.series.contact[-1]
    sc = build_scene(paper, math.radians(80), math.radians(10))
    m = sc.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = ep.final_qpos  # the episode's end, in contact (any state shows the invariant)
    d.act[:] = ep.series.thrust[-1]
    mujoco.mj_forward(m, d)
    empty = mujoco.MjData(m)
    empty.qpos[:] = d.qpos
    empty.qpos[1] -= 1.0  # the vehicle well away from the board
    mujoco.mj_forward(m, empty)
    assert empty.ncon == 0
    n = np.array(sc.normal)
    board = m.geom("board").id
    pushed = 0.0
    for i in range(d.ncon):
        con = d.contact[i]
        if board not in (con.geom1, con.geom2):
            continue
        f = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, f)
        world = con.frame.reshape(3, 3).T @ f[:3]
        pushed += abs(float(world @ n))
    sensor_n = -(d.sensordata[2] - empty.sensordata[2])  # board frame z is n
    assert pushed > 0
    assert sensor_n == pytest.approx(pushed, rel=1e-6)


class _Hover:
    """A user controller: hover thrust on every rotor, nothing else."""

    def reset(self, scene, platform, control_dt):
        self.u = [platform.total_weight / platform.n_rotors] * platform.n_rotors

    def update(self, t, qpos, qvel, sensors):
        return self.u


def test_a_plugged_in_controller_is_flown_and_judged(paper):
    """Open-loop hover commands: the link's weight tips the vehicle over; no success."""
    ep = run_episode(paper, 90, 5, EpisodeConfig.for_case(5, 5.0), controller=_Hover())
    assert ep.outcome in (EpisodeOutcome.CRASH, EpisodeOutcome.DIVERGENCE)
    np.testing.assert_allclose(ep.series.command, paper.total_weight / 4)


def test_never_touching_is_contact_lost(paper):
    """Asked for zero roll, the vehicle hovers at the stand-off point, off the board."""
    cfg = EpisodeConfig.for_case(5, 5.0)
    ctrl = InteractionController(0.0, cfg.t_switch, cfg.t_ramp)
    ep = run_episode(paper, 90, 5, cfg, controller=ctrl)
    assert ep.outcome is EpisodeOutcome.CONTACT_LOST
    assert not ep.series.contact.any()


def test_propellers_touching_the_board_is_a_crash():
    """A link shorter than the propellers' reach: the frame meets the board first."""
    p = platform_from_dict(
        {
            "name": "short link",
            "vehicle": {"mass": 2.1, "lever_arm": 0.266},
            "manipulator": {"mass": 0.1, "b1": 0.113, "b2": 0.1},
            "thrust": {"max_per_rotor": 8.8},
            "simulation": {"tip_distance": 0.15},
        }
    )
    ep = run_episode(p, 90, 5)
    assert ep.outcome is EpisodeOutcome.CRASH
    assert ep.sim_seconds < 1.0  # the run stops there
    json.dumps(ep.to_dict(), allow_nan=False)


def test_mirrored_push_is_the_mirror_image(paper):
    cfg = EpisodeConfig.for_case(10, 6.0)
    a = run_episode(paper, 80, 10, cfg)
    b = run_episode(paper, -80, -10, cfg)
    assert b.f_e_measured == pytest.approx(a.f_e_measured, rel=1e-6)
    assert b.roll_measured_deg == pytest.approx(-a.roll_measured_deg, rel=1e-6)


def test_bad_config_names_the_input():
    with pytest.raises(ValueError, match="duration = -1") as info:
        EpisodeConfig(duration=-1)
    assert info.value.param == "duration"  # the library speaks parameters; the CLI maps them


# -- executor and CLI -------------------------------------------------------------------
def test_executor_implements_the_protocol(paper, tmp_path):
    ex = SimulationExecutor(paper, duration=6.0, out=tmp_path, render=False)
    assert isinstance(ex, Executor)
    plan = make_plan([Case(90, 5)], ModelZones(paper))
    res = ex.execute(plan.to_run()[0])
    assert isinstance(res, CaseResult)
    assert res.outcome is Outcome.SUCCESS
    assert res.reason == "success"
    assert (Path(res.details["folder"]) / "episode.json").is_file()


def _gl_works() -> bool:
    """Whether MuJoCo can make an offscreen renderer here (asked in a fresh interpreter)."""
    import subprocess
    import sys

    code = (
        "import mujoco\n"
        'm = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><geom size="1"/>'
        "</worldbody></mujoco>')\n"
        "mujoco.Renderer(m, 8, 8).close()\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120)
    return res.returncode == 0


def test_rendering_never_fails_the_episode(paper, tmp_path, monkeypatch):
    """An image exactly where a headless GL backend works, else a reason; never an exception."""
    from pushsafe.sim import render
    from pushsafe.sim.render import render_scene

    ep = run_episode(paper, 80, 10, EpisodeConfig.for_case(10, 6.0))
    path = tmp_path / "scene.png"
    why = render_scene(ep.scene_xml, ep.final_qpos, path, width=160, height=120)
    if _gl_works():  # the oracle is independent of render_scene
        assert why is None
        import matplotlib.image

        assert matplotlib.image.imread(path).shape[:2] == (120, 160)
    else:
        assert isinstance(why, str) and why and not path.exists()

    # and where no backend works (forced here), a reason and no file: the episode is unharmed
    def broken(*a, **k):
        raise RuntimeError("no OpenGL context")

    monkeypatch.setattr(render, "_render", broken)
    monkeypatch.setattr(
        render.subprocess,
        "run",
        lambda *a, **k: render.subprocess.CompletedProcess(a, 1, "", "GLError: none"),
    )
    monkeypatch.setenv("MUJOCO_GL", "egl")
    other = tmp_path / "none.png"
    why = render_scene(ep.scene_xml, ep.final_qpos, other, width=160, height=120)
    assert "no OpenGL context" in why and "GLError" in why and not other.exists()
