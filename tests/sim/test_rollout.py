"""The one runner: the batched and the one-by-one paths agree to the last bit.

Episodes are short real pushes of the paper's platform; every check is an
invariant (the same episode flown two ways, the vectorised law against the
scalar one) or a perturbation landing where it is documented.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from sweepdata import WIDE  # noqa: E402

from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.sampling import Task, draw, uncertainty_from_dict  # noqa: E402
from pushsafe.sim.control import BatchInteractionController, InteractionController  # noqa: E402
from pushsafe.sim.episode import EpisodeConfig, check_angles  # noqa: E402
from pushsafe.sim.rollout import perturb_model, plan_episode, run_batch, run_one  # noqa: E402
from pushsafe.sim.scene import build_scene  # noqa: E402

OUTCOMES = {o.value for o in EpisodeOutcome}


def same(a, b) -> bool:
    """Episodes' numbers equal, NaN equal to NaN."""
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            if not (isinstance(y, float) and math.isnan(y)):
                return False
        elif x != y:
            return False
    return True


def plans(platform, uncertainty, tasks, seed, gust_axes="y"):
    """Every task's plan (the sampled values drawn first) and the compiled scene per point."""
    scenes, out = {}, []
    for task, rng, values in draw(tasks, seed, uncertainty):
        key = (round(task.beta_deg, 9), round(task.phi_deg, 9))
        if key not in scenes:
            scenes[key] = build_scene(platform, *check_angles(task.beta_deg, task.phi_deg))
        out.append(
            plan_episode(
                platform,
                scenes[key],
                beta_deg=task.beta_deg,
                phi_deg=task.phi_deg,
                rng=rng,
                values=values,
                config=EpisodeConfig.for_case(task.phi_deg),
                gust_axes=gust_axes,
                seed=seed,
            )
        )
    return out, {k: s.compile() for k, s in scenes.items()}


def numbers(ep) -> dict:
    """An episode's judged numbers and its whole series (wall time left out)."""
    d = ep.to_dict()
    for k in ("wall_seconds", "realtime_factor"):
        d.pop(k)
    d["series"] = ep.series.table().tobytes()
    return d


def fly_both(platform, uncertainty, tasks, seed, *, batch_size=4, gust_axes="y"):
    ps, models = plans(platform, uncertainty, tasks, seed, gust_axes)
    one = [run_one(platform, p, models[p.key]) for p in ps]
    many = []
    for i in range(0, len(ps), batch_size):
        many += run_batch(platform, ps[i : i + batch_size], models)
    return one, many, ps


@pytest.fixture(scope="module")
def wide():
    """Every quantity uncertain, wider than the default (exercises every perturbation)."""
    return uncertainty_from_dict(WIDE)


def test_batched_and_one_by_one_paths_agree(paper, wide):
    """Same task, same episode: outcomes, forces and every logged sample agree to the last bit."""
    tasks = [Task(b, f, s) for b, f in ((60.0, 5.0), (90.0, 10.0), (60.0, 30.0)) for s in (0, 1)]
    for axes in ("y", "xy"):
        # batches of 4: episodes of different length share batches
        one, many, ps = fly_both(paper, wide, tasks, 11, gust_axes=axes)
        assert len(one) == len(many) == len(tasks)
        for a, b in zip(one, many, strict=True):
            assert same(numbers(a), numbers(b)), (a.reason, b.reason)
            assert a.outcome.value in OUTCOMES
    # the sampled values vary: the episodes are not all the same push
    assert len({p.values.mass_scale for p in ps}) == len(tasks)


def test_paths_agree_when_episodes_end_early(paper):
    """A vehicle that cannot hover falls before the switch; its batch mates fly on."""
    weak = uncertainty_from_dict({"thrust_scale": {"dist": "fixed", "value": 0.3}})
    tasks = [Task(60.0, 5.0, 0), Task(60.0, 20.0, 1)]
    one, many, _ = fly_both(paper, weak, tasks, 2, batch_size=64)
    assert all(same(numbers(a), numbers(b)) for a, b in zip(one, many, strict=True))
    assert [e.outcome.value for e in one] == ["divergence", "divergence"]  # a runaway fall
    assert all(e.sim_seconds < 2.0 for e in one)  # stopped in the approach


def test_paths_agree_when_free_flight_desaturates(paper, wide):
    """A weak rotor beyond its ceiling in the approach: both paths take off the same collective."""
    from dataclasses import replace

    weak = replace(paper, rotor_scale=(0.64, 1.0, 1.0, 1.0))
    tasks = [Task(60.0, 5.0, s) for s in (0, 1, 2)]
    one, many, _ = fly_both(weak, wide, tasks, 5, batch_size=2)
    assert all(same(numbers(a), numbers(b)) for a, b in zip(one, many, strict=True))
    assert all(e.details["free_flight_desaturated_s"] > 0.0 for e in one)


def test_batch_controller_equals_scalar_controller(paper):
    """The vectorised law gives the scalar controller's commands, bit for bit."""
    cases = [(60.0, 5.0), (90.0, 10.0), (45.0, 30.0)]
    rng = np.random.default_rng(0)

    def controllers():
        out = []
        for b, f in cases:
            sc = build_scene(paper, math.radians(b), math.radians(f))
            cfg = EpisodeConfig.for_case(f)
            c = InteractionController(math.radians(f), cfg.t_switch, cfg.t_ramp)
            c.reset(sc, paper, 0.008)
            out.append(c)
        return out

    scalar, batch = controllers(), BatchInteractionController(controllers())
    for t in np.arange(0.0, 6.0, 0.008)[::25]:
        qpos = np.zeros((3, 8))
        qpos[:, 0:3] = rng.normal(0, 0.2, (3, 3)) + [0, -1, 1]
        quat = rng.normal(0, 0.05, (3, 4)) + [1, 0, 0, 0]
        qpos[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        qvel = rng.normal(0, 0.3, (3, 7))
        touch = rng.choice([0.0, 3.0], 3)
        want = [
            c.update(
                float(t), qpos[i].tolist(), qvel[i].tolist(), [0] * 6 + [touch[i], 0, 0, 0, 0, 0]
            )
            for i, c in enumerate(scalar)
        ]
        got = batch.update(float(t), qpos, qvel, touch)
        assert np.array_equal(np.array(want), got)
        ref = [c.reference_roll(float(t)) for c in scalar]
        assert np.array_equal(np.array(ref), batch.reference_roll(float(t)))


def test_perturbations_reach_the_model(paper, wide):
    ps, models = plans(paper, wide, [Task(60.0, 10.0, 3)], 5)
    plan = ps[0]
    v = plan.values
    base = next(iter(models.values()))
    m = perturb_model(base, plan)
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    crane = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "crane")
    tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "tip")
    assert m.body_mass[body] == pytest.approx(paper.mass * v.mass_scale)
    assert np.allclose(m.body_ipos[body], [0, v.com_offset_y, v.com_offset_z])
    assert np.allclose(m.actuator_ctrlrange[:, 1], paper.t_max * v.thrust_scale)
    assert np.allclose(m.actuator_dynprm[:, 0], v.motor_time_constant)
    assert m.geom_friction[tip, 0] == v.friction
    beta = math.radians(60.0 + v.surface_angle_error_deg)
    assert np.allclose(m.body_quat[crane], [math.cos(beta / 2), -math.sin(beta / 2), 0, 0])
    spring = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "spring")
    assert m.dof_damping[m.jnt_dofadr[spring]] == v.spring_damping
    assert np.allclose(m.dof_damping[m.body_dofadr[body] : m.body_dofadr[body] + 3], v.drag)
    # the stand-off: the controller's target is the sampled gap in front of the board
    n = np.array(plan.scene.normal)
    assert plan.scene.standoff == v.standoff
    nominal = build_scene(paper, math.radians(60.0), math.radians(10.0))
    shift = np.array(nominal.standoff_position) - np.array(plan.scene.standoff_position)
    assert shift @ n == pytest.approx(v.standoff - nominal.standoff)
    # gusts: along y only by default, piecewise constant over 0.5 s, of the sampled size
    assert (plan.gust[:, 0] == 0).all() and 0 < np.std(plan.gust[:, 1]) < 3 * v.gust_std
    assert len(np.unique(plan.gust[:, 1])) == pytest.approx(plan.config.duration / 0.5, abs=2)
    # the controller still plans with the nominal scene and platform
    assert plan.scene.beta0 == pytest.approx(math.radians(60.0))
    assert base.body_mass[body] == pytest.approx(paper.mass)
    # draws are fixed per task: planning again gives the same episode
    again = plans(paper, wide, [Task(60.0, 10.0, 3)], 5)[0][0]
    assert np.array_equal(again.gust, plan.gust) and np.array_equal(again.att_x, plan.att_x)
