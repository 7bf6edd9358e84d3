"""Flying a vehicle that is not what the controller believes, and rehearsing a campaign on it.

* ``run_truth_episode(belief, belief)`` is ``run_episode(belief)`` to the bit, and an
  executor without a truth writes what it always wrote (no logs);
* with a truth, the controller is reset with the belief while the rotors clip at the
  truth's ceiling, and the logged commands are the truth's statics through its curve;
* :func:`rehearse` records each case's prediction before the case flies: the first is
  the prior's, the next the posterior of the flights before it (no simulator: a
  scripted executor).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from pushsafe.learn import learn
from pushsafe.learn.model import prior_vehicle
from pushsafe.learn.rehearse import flight_of, rehearse
from pushsafe.planning import Case, CaseResult, Outcome, Status, make_plan
from pushsafe.platform import ThrustCurve, load_platform
from pushsafe.zones import ModelZones

BELIEF = load_platform("x500-paper")
CASES = [Case(80, 15), Case(60, 10), Case(60, 15), Case(30, 5)]


class Scripted:
    """Reports the outcomes it is given, in the order asked; remembers the order."""

    def __init__(self, outcomes):
        self.outcomes, self.asked = outcomes, []

    def result(self, case):
        o = self.outcomes[(case.beta_deg, case.phi_deg)]
        return CaseResult(o, reason="rotor saturation" if o is Outcome.FAILED else "success")

    def execute(self, pc):
        self.asked.append(pc.case)
        return self.result(pc.case)


def test_predictions_are_made_before_each_case_flies():
    plan = make_plan(CASES, ModelZones(BELIEF))
    ex = Scripted({(c.beta_deg, c.phi_deg): Outcome.SUCCESS for c in CASES})
    # the prior alone rates (80, 15) at P 0.058: a limit of 0.1 lets the rehearsal begin
    reh = rehearse(plan, ex, BELIEF, learn_each=True, headroom=0.05, seed=3, max_risk=0.1)
    assert len(ex.asked) >= 2
    assert {c.case for c in reh.cases if c.flown} == set(ex.asked)
    # the first case's prediction is the prior's (made of every case still to run, as then)
    order = [pc.case for pc in plan.to_run()]
    first = ex.asked[0]
    prior = prior_vehicle(BELIEF, headroom=0.05, seed=3).predict(order)[order.index(first)]
    row = next(c for c in reh.cases if c.case == first)
    assert row.prediction == prior
    # the second case's prediction is the posterior of the first flight alone
    second = ex.asked[1]
    fl = flight_of(plan.find(first.beta_deg, first.phi_deg), ex.result(first), None)
    rest = [c for c in order if c != first]
    post = learn([fl], BELIEF, headroom=0.05, seed=3).predict(rest)[rest.index(second)]
    row2 = next(c for c in reh.cases if c.case == second)
    assert row2.prediction == post
    assert post.p_failure != prior.p_failure or post.command != prior.command
    assert reh.history[0].flights == () and len(reh.history[1].flights) == 1
    assert len(reh.update_seconds) == len(ex.asked)


def test_a_failure_stops_the_rehearsal_and_nothing_after_it_flies():
    plan = make_plan(CASES, ModelZones(BELIEF))
    order = [pc.case for pc in plan.to_run()]
    outcomes = {(c.beta_deg, c.phi_deg): Outcome.SUCCESS for c in CASES}
    outcomes[(order[0].beta_deg, order[0].phi_deg)] = Outcome.FAILED
    ex = Scripted(outcomes)
    reh = rehearse(plan, ex, BELIEF, learn_each=False, headroom=0.05)
    assert ex.asked == [order[0]]
    assert [c.flown for c in reh.cases].count(True) == 1
    assert all(pc.status is not Status.TO_RUN for pc in reh.plan.cases), (
        "a case left to run after the failure"
    )
    # without learning every prediction is the prior's
    prior = prior_vehicle(BELIEF, headroom=0.05).predict(order)
    for c, p in zip(order, prior, strict=True):
        assert next(r for r in reh.cases if r.case == c).prediction == p


def test_learn_each_checks_max_risk_before_any_flight():
    from pushsafe.errors import PushsafeError

    ex = Scripted({})
    with pytest.raises(PushsafeError, match="max_risk"):
        rehearse(make_plan(CASES, ModelZones(BELIEF)), ex, BELIEF, learn_each=True, max_risk=2.0)
    assert ex.asked == []


# -- in the simulator -----------------------------------------------------------
mujoco = pytest.importorskip("mujoco")


def test_truth_equal_to_belief_is_the_plain_episode_bit_for_bit():
    from pushsafe.sim.episode import run_episode
    from pushsafe.sim.executor import run_truth_episode

    a = run_episode(BELIEF, 60, 10)
    b = run_truth_episode(BELIEF, BELIEF, 60, 10)
    assert a.outcome == b.outcome
    for name in ("time", "thrust", "wrench", "quaternion"):
        assert np.array_equal(np.asarray(getattr(a.series, name)), getattr(b.series, name)), name


def test_executor_without_truth_writes_what_it_always_wrote(tmp_path):
    from pushsafe.sim.episode import run_episode
    from pushsafe.sim.executor import SimulationExecutor

    plan = make_plan([Case(60, 10)], ModelZones(BELIEF))
    ex = SimulationExecutor(BELIEF, None, 0, tmp_path, render=False)
    res = ex.execute(plan.to_run()[0])
    folder = tmp_path / "case-01_beta60_phi10"
    assert sorted(p.name for p in folder.iterdir()) == [
        "episode.json",
        "plots.png",
        "timeseries.csv",
    ]
    ref = run_episode(BELIEF, 60, 10)
    assert np.array_equal(ex.episodes[0].series.thrust, ref.series.thrust)
    assert res.details["rotor_thrust_measured"] == ref.to_dict()["rotor_thrust_measured"]


def test_truth_flies_while_the_controller_believes_the_belief(tmp_path, monkeypatch):
    """Controller reset with the belief; rotors clip at the truth's ceiling; the logged
    commands are the truth's statics through the truth's curve."""
    from pushsafe.sim import control
    from pushsafe.sim.executor import SimulationExecutor
    from pushsafe.statics import equilibrium

    truth = replace(
        BELIEF, t_max=0.85 * BELIEF.t_max, thrust_curve=ThrustCurve(0.3), com_offset=0.005
    )
    told = []
    orig = control.InteractionController.reset

    def spy(self, scene, platform, dt):
        told.append((scene, platform))
        return orig(self, scene, platform, dt)

    monkeypatch.setattr(control.InteractionController, "reset", spy)
    plan = make_plan([Case(80, 15)], ModelZones(BELIEF))
    ex = SimulationExecutor(BELIEF, None, 0, tmp_path, render=False, truth=truth)
    res = ex.execute(plan.to_run()[0])
    assert res.outcome is Outcome.SUCCESS
    ((scene, platform),) = told
    assert platform is BELIEF  # the controller is told the belief ...
    ep = ex.episodes[0]
    assert scene.beta0 == pytest.approx(math.radians(80)) and ep.platform_name == truth.name
    # ... the rotors are the truth's: they never exceed its ceiling
    assert float(np.max(ep.series.thrust)) <= truth.t_max + 1e-9
    folder = tmp_path / "case-01_beta80_phi15"
    for name in ("wrench.csv", "attitude.csv", "motors.csv"):
        assert (folder / name).is_file()
    log = np.loadtxt(folder / "motors.csv", delimiter=",", skiprows=1)
    hold = log[:, 0] > log[-1, 0] - 1.0  # the last second: the push held
    logged = np.median(log[hold, 1:], axis=0)
    expect = truth.command(equilibrium(truth, math.radians(80), math.radians(15)).thrust)
    assert np.max(np.abs(logged - expect)) < 0.02
    # the belief would have logged much less at the largest rotor
    assert np.max(expect) - np.max(BELIEF.command(
        equilibrium(BELIEF, math.radians(80), math.radians(15)).thrust
    )) > 0.1  # fmt: skip


def _study():
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "reality_gap.py"
    spec = importlib.util.spec_from_file_location("reality_gap", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, mod)  # its dataclasses look their module up
    spec.loader.exec_module(sys.modules[spec.name])
    mod = sys.modules[spec.name]
    return path, mod


def test_study_truths_are_drawn_from_the_stated_ranges_and_seeded():
    """Every quantity the platform file can say, and the ones the learner does not model."""
    _, study = _study()
    a, b = study.draw_truths(50, 7), study.draw_truths(50, 7)
    assert [t for _, t in a] == [t for _, t in b]
    assert [t for _, t in a] != [t for _, t in study.draw_truths(50, 8)]
    tables = weak = 0
    for d, t in a:
        assert 0.75 <= d["ceiling"] <= 1.15
        assert t.t_max == pytest.approx(d["ceiling"] * BELIEF.t_max)
        assert all(0.80 <= x <= 1.03 for x in t.rotor_scale)
        weak += min(t.rotor_scale) < 0.97
        tables += type(t.thrust_curve).__name__ == "ThrustTable"
        assert 0 <= t.sag <= 0.25 and 90 <= t.battery_s <= 300
        assert all(0 <= x for x in t.simulation.log_noise)
        assert t.simulation.log_noise[0] <= 0.005 and t.simulation.log_noise[1] <= 0.3
        assert -0.015 <= t.com_offset <= 0.015
        assert 0.95 * BELIEF.mass <= t.mass <= 1.05 * BELIEF.mass
        arms = [
            np.hypot(r.px, r.py) / np.hypot(q.px, q.py)
            for r, q in zip(t.rotors, BELIEF.rotors, strict=True)
        ]
        assert sum(abs(x - 1) > 1e-12 for x in arms) <= 1 and all(0.96 <= x <= 1.04 for x in arms)
    assert 10 <= weak <= 40 and 10 <= tables <= 40  # about half each


@pytest.mark.slow
def test_study_quick_runs_and_its_counts_add_up():
    import re
    import subprocess
    import sys

    path, _ = _study()
    res = subprocess.run(
        [sys.executable, str(path), "--quick"], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr
    rows = [ln for ln in res.stdout.splitlines() if re.match(r"\s+\d+\s+\d\.\d{3}\s", ln)]
    assert len(rows) == 1
    for ln in rows:
        right = ln.split("|")
        allowed = int(right[0].split()[-1])
        a_flown, a_sat = map(int, right[1].split())
        b_flown, b_sat, inside, fit = right[2].split()
        b_flown, b_sat = int(b_flown), int(b_sat)
        got, checked = map(int, inside.split("/"))
        c_flown, c_sat, c_abt = map(int, right[3].split())
        d_flown, d_sat, d_abt, d_known = map(int, right[4].split())
        assert 0 <= allowed
        assert a_sat <= a_flown and b_sat <= b_flown and got <= checked <= b_flown
        assert c_sat + c_abt <= c_flown and d_sat + d_abt <= d_flown
        assert d_flown >= c_flown  # exploring flies the plan first, then more
        assert fit in ("holds", "misfit")
    assert "one learning update: median" in res.stdout
    assert "learning with the guard" in res.stdout and "aborted" in res.stdout
    assert "the guard's own risk for the belief: P(saturation despite the guard" in res.stdout
