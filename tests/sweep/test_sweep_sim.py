"""The simulator sweep backend: both paths agree, perturbations land, sweeps are reproducible.

Episodes are short real pushes of the paper's platform (a few hundredths of
a second of wall time each); every check is an invariant (same result two
ways) or a physical expectation at a point far from any boundary.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pyarrow")

from pushsafe.cli import main  # noqa: E402
from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.sim.control import BatchInteractionController, InteractionController  # noqa: E402
from pushsafe.sim.episode import EpisodeConfig, run_episode  # noqa: E402
from pushsafe.sim.rollout import perturb_model  # noqa: E402
from pushsafe.sim.scene import build_scene  # noqa: E402
from pushsafe.sweep.backends.sim import SimBackend  # noqa: E402
from pushsafe.sweep.core import SweepSpec, Task, read_episodes, run_sweep  # noqa: E402
from pushsafe.sweep.uncertainty import (  # noqa: E402
    Uncertainty,
    load_uncertainty,
    uncertainty_from_dict,
)

OUTCOMES = {o.value for o in EpisodeOutcome}


def same(a, b) -> bool:
    """Rows equal, NaN equal to NaN."""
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


def rows_of(table):
    return [
        {k: ("nan" if isinstance(v, float) and v != v else v) for k, v in r.items()}
        for r in table.to_pylist()
    ]


@pytest.fixture(scope="module")
def unc():
    return load_uncertainty()


@pytest.fixture(scope="module")
def wide():
    """Every quantity uncertain, wider than the default (exercises every perturbation)."""
    return uncertainty_from_dict(
        {
            "mass_scale": {"dist": "truncnorm", "mean": 1.0, "std": 0.03, "low": 0.9, "high": 1.1},
            "com_offset_y": {"dist": "uniform", "low": -0.02, "high": 0.02},
            "com_offset_z": {"dist": "uniform", "low": -0.02, "high": 0.02},
            "thrust_scale": {"dist": "uniform", "low": 0.85, "high": 1.0},
            "motor_time_constant": {"dist": "uniform", "low": 0.02, "high": 0.06},
            "attitude_bias_deg": {"dist": "uniform", "low": -2.0, "high": 2.0},
            "attitude_noise_deg": {"dist": "fixed", "value": 0.5},
            "surface_angle_error_deg": {"dist": "uniform", "low": -4.0, "high": 4.0},
            "friction": {"dist": "uniform", "low": 0.6, "high": 1.5},
            "standoff": {"dist": "uniform", "low": 0.02, "high": 0.2},
            "drag": {"dist": "uniform", "low": 0.0, "high": 1.5},
            "spring_damping": {"dist": "uniform", "low": 5.0, "high": 100.0},
            "gust_std": {"dist": "fixed", "value": 0.5},
        }
    )


def test_batched_and_one_by_one_paths_agree(paper, wide):
    """Same task, same episode: outcomes and forces agree to the last bit."""
    tasks = [Task(b, f, s) for b, f in ((60.0, 5.0), (90.0, 10.0), (60.0, 30.0)) for s in (0, 1)]
    for axes in ("y", "xy"):
        one = SimBackend(batched=False, gust_axes=axes).run(paper, wide, tasks, 11)
        # a batch smaller than the chunk, so episodes of different length share batches
        many = SimBackend(batched=True, batch_size=4, gust_axes=axes).run(paper, wide, tasks, 11)
        assert len(one) == len(many) == len(tasks)
        for a, b in zip(one, many, strict=True):
            assert same(a, b), (a, b)
            assert a["outcome"] in OUTCOMES and a["backend"] == "sim"
    # the sampled values vary: the episodes are not all the same push
    assert len({r["mass_scale"] for r in one}) == len(tasks)


def test_paths_agree_when_episodes_end_early(paper):
    """A vehicle that cannot hover falls before the switch; its batch mates fly on."""
    weak = uncertainty_from_dict({"thrust_scale": {"dist": "fixed", "value": 0.3}})
    tasks = [Task(60.0, 5.0, 0), Task(60.0, 20.0, 1)]
    one = SimBackend(batched=False).run(paper, weak, tasks, 2)
    many = SimBackend().run(paper, weak, tasks, 2)
    assert all(same(a, b) for a, b in zip(one, many, strict=True))
    assert [r["outcome"] for r in one] == ["divergence", "divergence"]  # a runaway fall
    assert all(r["sim_seconds"] < 2.0 for r in one)  # stopped in the approach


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
    be = SimBackend()
    plans, _, scenes = be.plans(paper, wide, [Task(60.0, 10.0, 3)], 5)
    plan = plans[0]
    v = plan.values
    base = next(iter(scenes.values())).compile()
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
    again = be.plans(paper, wide, [Task(60.0, 10.0, 3)], 5)[0][0]
    assert np.array_equal(again.gust, plan.gust) and np.array_equal(again.att_x, plan.att_x)


def test_empty_uncertainty_sweep_episode_is_simulate(paper):
    """Sample 0 of a sweep with nothing uncertain is `pushsafe simulate` at the same seed."""
    for b, f in ((90.0, 10.0), (60.0, 15.0)):
        for batched in (True, False):
            row = SimBackend(batched=batched).run(paper, Uncertainty(), [Task(b, f, 0)], 3)[0]
            ep = run_episode(paper, b, f, seed=3)
            assert row["outcome"] == ep.outcome.value
            assert row["f_e_measured"] == ep.f_e_measured
            assert row["roll_measured_deg"] == ep.roll_measured_deg
            assert row["impact_speed_m_s"] == ep.details["impact_speed_m_s"]


def test_nominal_pushes_succeed_in_the_safe_zone_and_saturate_beyond(paper):
    rows = SimBackend().run(paper, Uncertainty(), [Task(60.0, 5.0, 0), Task(60.0, 30.0, 0)], 0)
    safe, far = rows
    assert safe["outcome"] == "success", safe["reason"]
    assert safe["f_e_measured"] == pytest.approx(safe["f_e_predicted"], rel=0.05)
    assert safe["max_thrust_share"] < 1
    assert far["outcome"] == "rotor saturation", far["reason"]
    assert far["saturated_rotors"] and far["max_thrust_share"] > 1


def spec(paper, unc, backend: SimBackend) -> SweepSpec:
    return SweepSpec(
        betas_deg=(60.0, 90.0),
        phis_deg=(5.0,),
        samples=2,
        seed=4,
        backend="sim",
        platform=paper.to_dict(),
        uncertainty=unc.to_dict(),
        options={"settle": backend.settle},
    )


SHORT = SimBackend(settle=2.0)  # short pushes: only the bookkeeping is under test here


def test_sim_sweep_same_rows_for_any_scheduler(paper, unc, tmp_path):
    sp = spec(paper, unc, SHORT)
    tables = []
    for i, (sched, workers, chunk) in enumerate(
        [("local", 1, 4), ("local", 2, 1), ("dask-local", 2, 3)]
    ):
        run_sweep(
            sp,
            paper,
            unc,
            SHORT,
            tmp_path / f"s{i}",
            scheduler=sched,
            workers=workers,
            chunk_size=chunk,
        )
        tables.append(rows_of(read_episodes(tmp_path / f"s{i}")))
    assert len(tables[0]) == 4
    assert tables[0] == tables[1] == tables[2]
    # and the one-by-one path writes the same rows
    slow = SimBackend(settle=SHORT.settle, batched=False)
    run_sweep(sp, paper, unc, slow, tmp_path / "one", workers=1, chunk_size=4)
    assert rows_of(read_episodes(tmp_path / "one")) == tables[0]


@dataclass(frozen=True)
class Interrupted:
    """A sim backend that dies on its second chunk (an interrupted sweep)."""

    inner: SimBackend
    name: str = "sim"

    def run(self, platform, uncertainty, tasks, seed):
        if any(t.beta_deg == 90.0 for t in tasks):
            raise KeyboardInterrupt
        return self.inner.run(platform, uncertainty, tasks, seed)


def test_sim_sweep_resumes_after_an_interruption(paper, unc, tmp_path):
    sp = spec(paper, unc, SHORT)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sp, paper, unc, Interrupted(SHORT), out, workers=1, chunk_size=2)
    assert read_episodes(out).num_rows == 2  # the finished chunk was kept
    run = run_sweep(sp, paper, unc, SHORT, out, workers=1, resume=True, chunk_size=2)
    assert (run.ran, run.skipped) == (2, 2)
    run_sweep(sp, paper, unc, SHORT, tmp_path / "whole", workers=1, chunk_size=4)
    assert rows_of(read_episodes(out)) == rows_of(read_episodes(tmp_path / "whole"))


def test_sweep_cli_default_backend_is_the_simulator(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "--beta", "60", "--phi", "5", "--samples", "2", "--workers", "1"]
    assert main([*argv, "--out", str(out)]) == 0
    assert "P(failure) inside the safe zone" in capsys.readouterr().out
    t = read_episodes(out)
    cols = set(t.column_names)
    assert {"outcome", "reason", "f_e_measured", "f_e_predicted", "max_thrust_share"} <= cols
    assert {"roll_measured_deg", "saturated_rotors", "friction", "gust_std"} <= cols
    assert set(t.column("backend").to_pylist()) == {"sim"}
    assert set(t.column("outcome").to_pylist()) <= OUTCOMES
    assert (out / "report.md").exists() and "backend: sim" in (out / "report.md").read_text()


def test_sweep_cli_refuses_a_too_short_duration_and_a_missing_mujoco(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", "--beta", "60", "--phi", "0:30:10", "--samples", "1"]
    assert main([*argv, "--duration", "4"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--duration 4" in err
    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "pushsafe[sim]" in err
    assert not (tmp_path / "pushsafe-sweep").exists()
