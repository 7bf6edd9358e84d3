"""The simulator with a CoM offset and a thrust curve agrees with the statics (issue 15, item 1).

Invariants only: the simulated rotors against :func:`pushsafe.statics.equilibrium`
of the same platform, the compiled scene's CoM against its rotor hubs, and the
exported commands against the thrust curve.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from pushsafe.cli import main  # noqa: E402
from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.platform import load_platform  # noqa: E402
from pushsafe.sim.episode import run_episode  # noqa: E402
from pushsafe.sim.scene import build_scene  # noqa: E402
from pushsafe.statics import equilibrium  # noqa: E402

#: Three standard deviations of the default uncertainty's com_offset_y.
OFFSET = 0.015


@pytest.fixture(scope="module")
def paper():
    return load_platform("x500-paper")


@pytest.mark.parametrize(
    ("offset", "beta_deg", "phi_deg"),
    [(OFFSET, 90, 5), (OFFSET, -80, -5), (-OFFSET, 60, 5)],
)
def test_a_push_with_a_com_offset_settles_on_the_statics(paper, offset, beta_deg, phi_deg):
    """Median rotor thrusts in the quasi-static hold match the statics of the offset vehicle.

    The tolerances are those of the simulator's agreement tests (tests/sim/test_sim.py).
    """
    p = replace(paper, com_offset=offset)
    b, f = math.radians(beta_deg), math.radians(phi_deg)
    pred = equilibrium(p, b, f)
    ignored = equilibrium(paper, b, f)
    # the offset matters more than the tolerance: a simulator ignoring it would fail
    assert np.max(np.abs(np.asarray(ignored.thrust) / pred.thrust - 1)) > 0.04
    ep = run_episode(p, beta_deg, phi_deg)
    assert ep.outcome is EpisodeOutcome.SUCCESS, ep.reason
    np.testing.assert_allclose(ep.rotor_thrust_measured, pred.thrust, rtol=0.02)
    assert ep.f_e_measured == pytest.approx(float(pred.f_e), rel=0.02, abs=0.05)
    assert abs(ep.roll_measured_deg - phi_deg) < 0.2


def test_the_scene_puts_the_com_off_the_frame_centre(paper):
    """MuJoCo's vehicle CoM sits ``com_offset`` along body y from the hubs' centre,
    and the joint ``b1`` above that centre (the paper's layout is centred)."""
    p = replace(paper, com_offset=-0.02)
    m = mujoco.MjModel.from_xml_string(build_scene(p, math.radians(60), math.radians(10)).xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    rot = d.xmat[body].reshape(3, 3)
    hubs = np.array(
        [d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"rotor{i}")] for i in range(4)]
    )
    centre = hubs.mean(axis=0)
    com_in_body = rot.T @ (d.xipos[body] - centre)
    np.testing.assert_allclose(com_in_body, [0.0, p.com_offset, 0.0], atol=1e-12)
    link = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link")
    np.testing.assert_allclose(rot.T @ (d.xpos[link] - centre), [0.0, 0.0, p.b1], atol=1e-12)


def test_exported_commands_follow_the_thrust_curve(tmp_path, capsys):
    """motors.csv holds the commands a log would: the curve's inverse of thrust / T_max."""
    path = tmp_path / "curved.toml"
    path.write_text(
        'name = "curved"\ng = 9.8\n[vehicle]\nmass = 2.1\nlever_arm = 0.266\ncom_offset = 0.01\n'
        "[manipulator]\nmass = 0.1\nb1 = 0.113\nb2 = 0.593\n"
        "[thrust]\nmax_per_rotor = 8.8\ncurve = 0.4\n"
    )
    p = load_platform(path)
    out = tmp_path / "ep"
    argv = ["simulate", "--beta", "60", "--phi", "5", "--platform", str(path)]
    code = main([*argv, "--out", str(out), "--no-render", "--export", "csv"])
    assert code == 0, capsys.readouterr().err
    with (out / "motors.csv").open() as fh:
        u = np.array([[float(x) for x in row[1:]] for row in list(csv.reader(fh))[1:]])
    ts = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    thrust = np.column_stack([ts[f"thrust{i + 1}_N"] for i in range(4)])
    np.testing.assert_allclose(p.thrust_at(u), thrust, rtol=1e-8, atol=1e-9)
    busy = thrust > 3.0
    # a convex curve needs a larger command than the proportional reading
    assert np.all(u[busy] > thrust[busy] / p.t_max + 0.04)
