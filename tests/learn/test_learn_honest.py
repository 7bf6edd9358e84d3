"""Learning when the vehicle is not the model: per-rotor ceilings, the fit check, the step rule.

Synthetic flights (no simulator): the statics' commands of a known vehicle, through its
curve, with the noise of :mod:`learnsynth`; one rotor weaker than the others, or a curve
outside the quadratic family.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from learnsynth import BELIEF, truth

from pushsafe.learn import (
    Flight,
    Window,
    beyond_measured,
    default_prior,
    learn,
    load_prior,
    prequential_fit,
)
from pushsafe.learn.prior import PriorError
from pushsafe.learn.result import CasePrediction
from pushsafe.outcomes import Outcome
from pushsafe.planning import Case, Status, hold_back, make_plan, paper_cases
from pushsafe.statics import contact_force, equilibrium
from pushsafe.zones import ModelZones

CASES = [(90, 5), (80, 5), (60, 5), (30, 5), (90, 10), (80, 10), (60, 10), (90, 15), (80, 15)]


def _flights(vehicle, cases, scale=(1, 1, 1, 1), seed=1, noise=0.002):
    """A hover and a contact window per case; rotor i's ceiling is ``scale[i]`` of T_max."""
    rng = np.random.default_rng(seed)
    out = []
    for b, f in cases:
        ws = []
        for kind, bb, ff in (("hover", b - f, 0.0), ("contact", b, f)):
            t = equilibrium(vehicle, math.radians(bb), math.radians(ff)).thrust
            u = np.asarray(vehicle.thrust_curve.command(t / (vehicle.t_max * np.array(scale))))
            u = u + rng.normal(0, noise) + rng.normal(0, noise, 4)
            fe = None if kind == "hover" else float(contact_force(vehicle, *map(math.radians, (bb, ff)))[0])
            ws.append(Window(kind, 0.0, 1.0, ff, fe, tuple(float(x) for x in u), 100))
        out.append(Flight(b, f, Outcome.SUCCESS, "", None, f"synthetic ({b}, {f})", tuple(ws)))
    return out


@pytest.fixture(scope="module")
def weak():
    """Rotor 2 at 85 % of the others' ceiling (they at the belief's)."""
    return learn(_flights(truth(1.0, 0.3, 0.0), CASES, scale=(1, 0.85, 1, 1)), BELIEF, headroom=0.06)


def test_each_rotor_s_ceiling_is_learned_and_the_weak_one_found(weak):
    q = weak.quantities()
    t0 = BELIEF.t_max
    for i, want in enumerate((1.0, 0.85, 1.0, 1.0), start=1):
        v = q[f"max_rotor_{i}"]
        assert v.low <= want * t0 <= v.high, (i, v)
    assert q["max_rotor_2"].high < q["max_rotor_1"].low  # told apart
    assert q["rotor_spread"].told != "fixed"


def test_the_weak_rotor_is_the_critical_one_where_it_carries_the_most(weak):
    """At a wall the outer rotors carry the push; the weak rotor (2, outer) limits first."""
    labels = BELIEF.rotor_labels()
    (p,) = weak.predict([(90, 20)])
    assert labels[p.rotor - 1].startswith("2")
    (same,) = learn(_flights(truth(1.0, 0.3, 0.0), CASES), BELIEF, headroom=0.06).predict([(90, 20)])
    assert p.p_failure > same.p_failure and p.command > same.command


def test_model_error_is_learned_with_a_real_vehicle_s_reason():
    term = default_prior(BELIEF).term("model_error")
    assert not term.fixed and "simulator" not in term.reason
    assert "model_error" in default_prior(BELIEF).free


def test_a_prior_range_message_says_whether_zero_is_allowed(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('[model_error]\ndist = "fixed"\nvalue = -0.1\n')
    with pytest.raises(PriorError, match=r"allowed \[0, 1\] 1"):
        load_prior(f, BELIEF)
    f.write_text('[command_noise]\ndist = "fixed"\nvalue = 0\n')
    with pytest.raises(PriorError, match=r"allowed \(1e-06, 1\] 1"):
        load_prior(f, BELIEF)


def _pred(b, f, cmd, lo, hi):
    return CasePrediction(b, f, 1, cmd, lo, hi, 0.95, 0.8, 0.05, True, 0.01)


def test_the_prequential_check_flags_measured_commands_beyond_their_intervals():
    inside = [(_pred(90, 5 + i, 0.7, 0.68, 0.72), 0.7 + 0.005 * (-1) ** i) for i in range(10)]
    assert prequential_fit(inside).ok
    # the example: 4 of 10 above the 95 % upper bound
    above = inside[:6] + [(_pred(60, 5 + i, 0.8, 0.77, 0.83), 0.88) for i in range(4)]
    fit = prequential_fit(above)
    assert not fit.ok and fit.statistic == 4 and fit.threshold == 3
    assert fit.widen > 1 and "DOES NOT HOLD" in fit.describe()
    assert fit.worst[0]["rotors"][0]["measured"] == 0.88


def test_while_the_logs_do_not_fit_nothing_beyond_the_measured_commands_flies(weak):
    bad = prequential_fit(
        [(_pred(90, 5 + i, 0.6, 0.58, 0.62), 0.7) for i in range(5)], largest_measured=0.7
    )
    lv = weak.with_fit(bad)
    cases = [c.case for c in make_plan(paper_cases(), ModelZones(BELIEF)).cases]
    preds = lv.predict(cases)
    far = [p for p in preds if p.command is not None and p.command > 0.75 + 1e-9]
    near = [p for p in preds if p.command is not None and p.command < 0.75 - 1e-9]
    assert far and near
    assert all(p.beyond_measured for p in far) and not any(p.beyond_measured for p in near)
    held = beyond_measured(lv, preds)
    plan = hold_back(make_plan(paper_cases(), ModelZones(BELIEF)), {}, 1.0, "test", held=held)
    for pc in plan.cases:
        if pc.case in held and pc.status is Status.NOT_RUN_PREDICTED:
            assert "do not fit" in pc.note and "0.700 + 0.05" in pc.note
    assert any(pc.status is Status.NOT_RUN_PREDICTED for pc in plan.cases)
    # the same predictions with the fit holding: nothing is held for the step
    assert not any(p.beyond_measured for p in weak.predict(cases))


def test_the_widened_intervals_are_wider(weak):
    bad = prequential_fit([(_pred(90, 5 + i, 0.6, 0.58, 0.62), 0.7) for i in range(5)])
    (a,) = weak.predict([(60, 10)])
    (b,) = weak.with_fit(bad).predict([(60, 10)])
    assert (b.command_high - b.command_low) > 1.5 * (a.command_high - a.command_low)


def test_without_windows_the_posterior_stays_the_prior():
    lv = learn([Flight(90, 5, Outcome.SUCCESS, "", None, "x")], BELIEF, headroom=0.06)
    q = lv.quantities()
    assert q["thrust_curve"].told == "not told" and q["rotor_spread"].told == "not told"
    assert "sequential Monte Carlo" in lv.method


def test_an_earlier_learned_folder_without_rotor_factors_still_loads(tmp_path, weak):
    from pushsafe.learn import LearnedVehicle

    out = tmp_path / "l"
    weak.write(out, figure=False)
    post = out / "posterior.csv"
    rows = post.read_text().splitlines()
    keep = [r for r in rows if r.startswith("#")] + [
        ",".join(r.split(",")[:7]) for r in rows if not r.startswith("#")
    ]
    post.write_text("\n".join(keep) + "\n")
    import json

    doc = json.loads((out / "learn.json").read_text())
    for k in list(doc["prior"]["quantities"]):
        if k == "rotor_spread" or k.startswith("rotor_"):
            del doc["prior"]["quantities"][k]
    (out / "learn.json").write_text(json.dumps(doc))
    old = LearnedVehicle.load(out)
    q = old.quantities()
    assert q["max_rotor_1"].mean == pytest.approx(q["max_per_rotor"].mean)
    assert old.predict([Case(60, 10)])[0].p_failure is not None
