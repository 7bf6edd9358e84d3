"""The controller template (sim/controller_template.py) follows the Controller protocol and
flies: through ``run_episode(controller=...)`` it holds the stand-off point, level, and never
touches the board; at rest its rotors carry the vehicle's weight."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the simulator extra (pushsafe[sim]) is not installed")

from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.sim.control import Controller  # noqa: E402
from pushsafe.sim.controller_template import HoldController  # noqa: E402
from pushsafe.sim.episode import EpisodeConfig, check_angles, run_episode  # noqa: E402
from pushsafe.sim.scene import build_scene  # noqa: E402


def test_the_template_is_a_controller():
    assert isinstance(HoldController(), Controller)


@pytest.mark.parametrize(("beta", "phi"), [(90.0, 5.0), (30.0, 5.0)])
def test_the_template_holds_the_standoff_point_without_touching(paper, beta, phi):
    cfg = EpisodeConfig.for_case(phi, 6.0)
    ep = run_episode(paper, beta, phi, cfg, controller=HoldController())
    scene = build_scene(paper, *check_angles(beta, phi))
    s = ep.series
    # it never pushes: off the board all along, judged "contact lost"
    assert ep.outcome is EpisodeOutcome.CONTACT_LOST
    assert not s.contact.any()
    # once there, the CoM stays nearer the stand-off point than the gap to the board ...
    gap = np.linalg.norm(s.position - np.asarray(scene.standoff_position), axis=1)
    assert gap[s.time > cfg.t_switch].max() < scene.standoff
    assert gap[-1] < 0.1 * scene.standoff  # ... and ends on it
    # at rest the rotors carry the weight of vehicle and link (force balance)
    last = s.time > cfg.duration - 1.0
    assert s.thrust[last].sum(axis=1).mean() == pytest.approx(paper.total_weight, rel=0.01)
