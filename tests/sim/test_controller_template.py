"""The controller template (sim/controller_template.py) follows the Controller protocol and
flies: through ``run_episode(controller=...)`` it holds the stand-off point, level, and never
touches the board; at rest its rotors carry the vehicle's weight. A controller is a choice
everywhere: the template flies through ``simulate``, ``campaign`` and the sweep's two paths
by ``--controller`` (the registry's name or an import path)."""

from __future__ import annotations

import json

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


# -- a controller is a choice everywhere (issue 21, item 6) -------------------------------------
TEMPLATE = "pushsafe.sim.controller_template:HoldController"
SHORT = ["--beta", "90", "--phi", "5", "--duration", "6"]


def _json(cli, *argv):
    code, out, err = cli(*argv, "--format", "json")
    assert code == 0, err
    return json.loads(out), err


def test_the_template_flies_through_simulate_by_name_and_by_import_path(cli):
    by_name, _ = _json(cli, "simulate", *SHORT, "--controller", "hold")
    by_path, _ = _json(cli, "simulate", *SHORT, "--controller", TEMPLATE)
    default, _ = _json(cli, "simulate", *SHORT)
    assert by_name["outcome"] == "contact lost" and not by_name["success"]
    for k in ("outcome", "reason", "f_e_measured", "roll_measured_deg", "rotor_thrust_measured"):
        assert by_name[k] == by_path[k], k
    assert default["success"]


def test_a_registered_controller_is_a_name_for_the_commands(cli, monkeypatch):
    from pushsafe.sim import controllers

    made = []

    def make(phi_ref, config):
        made.append((phi_ref, config.t_switch))
        return HoldController(position_bandwidth=1.5)

    entry = controllers.ControllerEntry("soft-hold", make, "a softer hold")
    monkeypatch.setitem(controllers.CONTROLLERS, "soft-hold", entry)
    d, _ = _json(cli, "simulate", *SHORT, "--controller", "soft-hold")
    assert d["outcome"] == "contact lost"
    assert made == [(pytest.approx(np.radians(5)), 2.0)]


def test_campaign_flies_the_controller_asked_for(cli, tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n90,5\n80,5\n")
    d, _ = _json(cli, "campaign", "--cases", cases, "--duration", "6", "--no-render",
                 "--out", tmp_path / "camp", "--controller", "hold")  # fmt: skip
    flown = [c for c in d["cases"] if c["status"].startswith("done")]
    assert len(flown) == 1 and flown[0]["outcome"] == "failed"
    assert "contact lost" in flown[0]["note"]
    assert any(c["status"] == "not run: campaign stopped" for c in d["cases"])


def test_the_sweep_flies_the_template_on_either_path(cli, tmp_path):
    """The batched path has the interaction law only: a sweep asked to batch another
    controller says so and flies it one by one; the rows are those of --no-batch."""
    pytest.importorskip("pyarrow")
    from sweepdata import rows as rows_of

    from pushsafe.sweep import read_episodes

    argv = ["sweep", "--beta", "90", "--phi", "5", "--samples", "2", "--workers", "1",
            "--duration", "6", "--controller", "hold", "--no-progress"]  # fmt: skip
    code, _, err = cli(*argv, "--out", tmp_path / "a")
    assert code == 0, err
    assert "controller 'hold' has no batched form" in err
    code, _, err = cli(*argv, "--no-batch", "--out", tmp_path / "b")
    assert code == 0 and "batched form" not in err, err
    a, b = read_episodes(tmp_path / "a"), read_episodes(tmp_path / "b")
    assert rows_of(a) == rows_of(b)
    assert set(a.column("outcome").to_pylist()) == {EpisodeOutcome.CONTACT_LOST.value}
    options = json.loads((tmp_path / "a" / "sweep.json").read_text())["options"]
    assert options["controller"] == "hold"
    # a sweep of one controller is not resumed with another
    other = [a for a in argv if a not in ("--controller", "hold")]
    code, _, err = cli(*other, "--out", tmp_path / "a", "--resume")
    assert code == 2 and "differs in options" in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("command", [
    ["simulate", "--beta", "90", "--phi", "5"],
    ["campaign", "--no-render"],
    ["sweep", "--samples", "1"],
])  # fmt: skip
def test_an_unknown_controller_is_one_line_naming_the_known_ones(one_line_error, tmp_path, command):
    out = tmp_path / "never"
    one_line_error([*command, "--out", out, "--controller", "pid"],
                   "--controller 'pid': unknown; known: interaction, hold, or MODULE:NAME")  # fmt: skip
    assert not out.exists()


@pytest.mark.parametrize(("extra", "words"), [
    (["--uncertainty", "default"], "the P(failure) estimate flies the interaction controller"),
    (["--truth", "x500-paper"], "--headroom auto measures the interaction controller"),
    (["--backend", "static"], None),
])  # fmt: skip
def test_a_controller_where_it_cannot_fly_is_refused(one_line_error, tmp_path, extra, words):
    out = tmp_path / "never"
    if words is None:
        one_line_error(["sweep", "--controller", "hold", *extra, "--out", out],
                       "only the sim backend flies a controller")  # fmt: skip
    else:
        one_line_error(["campaign", "--controller", "hold", *extra, "--out", out], words)
    assert not out.exists()
