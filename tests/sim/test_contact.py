"""The contact physics of the scene, measured: penetration, restitution, the spring's role.

An impact test: no gravity, rotors off, the vehicle at its contact attitude a
few millimetres in front of the board, moving at 0.3 m/s along the normal.
Restitution is the largest rebound speed of the vehicle along the normal over
the incoming speed; penetration is the deepest contact distance.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.sampling import QUANTITIES, Sample  # noqa: E402
from pushsafe.sim.episode import EpisodeConfig, run_episode  # noqa: E402
from pushsafe.sim.scene import PHYSICS, STANDOFF, build_scene  # noqa: E402


def impact(platform, physics, speed=0.3, beta=90.0, phi=10.0):
    """(restitution, deepest penetration in m) of a free impact on the board."""
    sc = build_scene(
        platform, math.radians(beta), math.radians(phi), physics=replace(physics, drag=0.0)
    )
    m = sc.compile()
    m.opt.gravity[:] = 0.0
    m.actuator_ctrlrange[:, 0] = 0.0
    d = mujoco.MjData(m)
    n = np.array(sc.normal)
    d.qpos[0:3] = np.array(sc.contact_position) - 0.003 * n
    d.qpos[3:7] = (math.cos(-math.radians(phi) / 2), math.sin(-math.radians(phi) / 2), 0, 0)
    d.qvel[0:3] = speed * n
    d.act[:] = 0.0
    d.ctrl[:] = 0.0
    pen, rebound = 0.0, 0.0
    while d.time < 0.4:
        mujoco.mj_step(m, d)
        for c in d.contact[: d.ncon]:
            pen = max(pen, -float(c.dist))
        rebound = min(rebound, float(d.qvel[0:3] @ n))
    return -rebound / speed, pen


def test_wood_contact_is_stiff_and_the_spring_sets_the_restitution(paper):
    e, pen = impact(paper, PHYSICS)
    # the board barely gives (wood: ~1 mm at most at 0.3 m/s), the tip's spring absorbs the rest
    assert 0.0 < pen < 0.002
    # a damped spring returns part of the energy, not all of it
    assert 0.1 < e < 0.8


def test_more_spring_damping_lowers_the_restitution(paper):
    es = [impact(paper, replace(PHYSICS, tip_damping=c))[0] for c in (5.0, 20.0, 35.0, 70.0)]
    assert all(a > b for a, b in zip(es, es[1:], strict=False)), es


def build_scene_default_standoff() -> float:
    from pushsafe.platform import load_platform

    return build_scene(load_platform("x500-paper"), 1.0, 0.1).standoff


def test_sample_nominals_are_the_scene_physics():
    """The sweep's nominal values are the scene's defaults (one source of truth)."""
    nom = Sample.nominal()
    assert nom.friction == PHYSICS.friction
    assert nom.drag == PHYSICS.drag
    assert nom.spring_damping == PHYSICS.tip_damping
    assert nom.standoff == STANDOFF == build_scene_default_standoff()
    assert set(QUANTITIES) == set(nom.as_dict())


def test_a_tip_sliding_off_a_small_board_is_its_own_outcome(paper):
    """On a board smaller than the tip's drift, the episode ends as tip off board."""
    from pushsafe.sim import rollout
    from pushsafe.sim.episode import nominal_plan

    plan, p = nominal_plan(paper, 90.0, 5.0, EpisodeConfig.for_case(5.0))
    small = replace(PHYSICS, board_half=(0.02, 0.02, 0.012))
    sc = build_scene(p, plan.scene.beta0, plan.scene.phi0, physics=small)
    plan.scene = sc.with_standoff(plan.scene.standoff)
    plan.judge_scene = plan.scene
    # a steady push along the board's slope drives the tip over the edge
    plan.gust[:, 1] = 0.0
    plan.gust[:, 0] = 3.0
    ep = rollout.run_one(p, plan)
    assert ep.outcome is EpisodeOutcome.TIP_OFF_BOARD, ep.reason
    assert ep.outcome is not EpisodeOutcome.DIVERGENCE


def test_impact_speed_is_reported_and_grows_with_the_standoff(paper):
    near = run_episode(paper, 90.0, 10.0, standoff=0.02)
    far = run_episode(paper, 90.0, 10.0, standoff=0.15)
    assert 0 < near.details["impact_speed_m_s"] < far.details["impact_speed_m_s"]


def test_the_roll_rule_separates_a_steady_bias_from_a_zero_mean_wobble(paper):
    """Same held push: a 1 deg zero-mean wobble is a success, a 1 deg steady bias is not."""
    from pushsafe.sim.judge import judge

    cfg = EpisodeConfig.for_case(10.0)
    ep = run_episode(paper, 90.0, 10.0, cfg)
    assert ep.outcome is EpisodeOutcome.SUCCESS
    s = ep.series
    sc = build_scene(paper, math.radians(90.0), math.radians(10.0))
    wobble = np.sin(2 * np.pi * 3.0 * s.time)  # 3 Hz, 1 deg, zero mean over the window
    kw = dict(t_switch=cfg.t_switch, t_ramp=cfg.t_ramp, duration=cfg.duration, stop=None)
    kw |= dict(beta_deg=90.0, phi_deg=10.0)
    shaken = judge(paper, sc, replace(s, roll_deg=s.roll_deg + wobble), **kw)
    biased = judge(paper, sc, replace(s, roll_deg=s.roll_deg + 1.0), **kw)
    assert shaken.outcome is EpisodeOutcome.SUCCESS, shaken.reason
    assert biased.outcome is EpisodeOutcome.NOT_SETTLED and "bias" in biased.reason


def test_a_model_mujoco_refuses_is_one_line(paper):
    sc = build_scene(paper, math.radians(90.0), math.radians(10.0))
    bad = replace(sc, xml=sc.xml.replace("<worldbody>", "<worldbody><geom type='nope'/>"))
    with pytest.raises(ValueError, match="MuJoCo refuses") as info:
        bad.compile()
    assert "\n" not in str(info.value)
