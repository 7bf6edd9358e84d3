"""--explore: learning also finds what the vehicle can do (issue 23 item 4)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from learnsynth import BELIEF, flights, truth

from pushsafe.guard import GuardSettings
from pushsafe.learn import learn
from pushsafe.learn.rehearse import (
    EXPLORE_STEP_DEG,
    Rehearsing,
    critical_end,
    end_known,
    explore_grid,
    explore_score,
)
from pushsafe.learn.result import CasePrediction
from pushsafe.planning import Case, make_plan
from pushsafe.statics import domain
from pushsafe.zones import ModelZones, Zone


def _pred(command, low, high, limit, p):
    return CasePrediction(60, 10, 1, command, low, high, limit, 0.8, 0.04, True, p)


def test_the_grid_is_the_plans_surfaces_every_step_in_the_domain():
    plan = make_plan([Case(30, 5), Case(60, 10)], ModelZones(BELIEF))
    grid = explore_grid(plan)
    assert {c.beta_deg for c in grid} == {30, 60}
    for b in (30, 60):
        phis = sorted(c.phi_deg for c in grid if c.beta_deg == b)
        assert phis[0] == EXPLORE_STEP_DEG and all(
            math.isclose(q - p, EXPLORE_STEP_DEG) for p, q in zip(phis, phis[1:], strict=False)
        )
        assert all(domain(math.radians(b), math.radians(f))[3] for f in phis)
        assert phis[-1] < b


def test_the_score_is_information_per_risk():
    lo_abort = explore_score(_pred(0.70, 0.66, 0.74, 0.96, 0.03), 0.95)
    hi_abort = explore_score(_pred(0.90, 0.86, 0.94, 0.96, 0.03), 0.95)
    assert hi_abort[1] > lo_abort[1]  # nearer the level: more likely to abort
    assert hi_abort[0] < lo_abort[0]  # the same information costs more
    sure = explore_score(_pred(0.70, 0.66, 0.74, 0.96, 0.0), 0.95)
    edge = explore_score(_pred(0.70, 0.66, 0.74, 0.96, 0.04), 0.95)
    assert sure[0] < 1e-6 < edge[0]  # a case sure to hold tells nothing of the end


@pytest.fixture(scope="module")
def known():
    v = truth(1.0, 0.0, 0.0)
    cases = [(90, 5), (80, 10), (60, 5), (60, 10), (30, 5), (60, 15)]
    return learn(flights(v, cases, seed=4), BELIEF, headroom=0.05, seed=1)


def test_the_critical_end_is_where_the_draws_reach_their_limit(known):
    lo, hi = critical_end(known, 60)
    assert 0 < lo <= hi < 60
    # the learned P(failure) is low below the interval and high above it
    below, above = known.predict([Case(60, max(lo - 3, 1)), Case(60, min(hi + 3, 59))])
    assert below.p_failure < 0.5 < above.p_failure
    wide = replace(known, draws=known.draws.copy())
    wide.draws[0] = wide.draws[0] * (1 + 0.05 * (wide.draws[0] - wide.draws[0].mean()) / (
        wide.draws[0].std() or 1))  # fmt: skip
    lo2, hi2 = critical_end(wide, 60)
    assert hi2 - lo2 >= hi - lo  # a wider ceiling posterior: a wider end
    assert end_known(known, 60) == (hi - lo <= 1.0)


def test_explore_is_refused_without_learning_or_a_guard():
    for kw in ({"learn_each": False, "guard": GuardSettings("auto")},
               {"learn_each": True}):  # fmt: skip
        with pytest.raises(ValueError, match="explore"):
            Rehearsing(BELIEF, explore=True, zones=ModelZones(BELIEF), **kw)


@pytest.mark.slow
def test_explore_adds_guarded_cases_the_learned_vehicle_holds(tmp_path, monkeypatch):
    """With every end taken as unknown (the rule's threshold below any width), explore flies
    up to its budget; each added case is one the rule allows."""
    pytest.importorskip("mujoco")
    import pushsafe.learn.rehearse as rh

    monkeypatch.setattr(rh, "EXPLORE_KNOWN_DEG", -1.0)
    from pushsafe.planning import run_campaign
    from pushsafe.sim.executor import SimulationExecutor

    strong = replace(BELIEF, t_max=BELIEF.t_max * 1.1, name="10 % stronger")
    zones = ModelZones(BELIEF)
    plan = make_plan([Case(30, 5), Case(30, 15), Case(60, 10)], zones)
    step = Rehearsing(BELIEF, learn_each=True, headroom=0.05, guard=GuardSettings("auto"),
                      explore=True, explore_max=2, zones=zones)  # fmt: skip
    ex = SimulationExecutor(BELIEF, out=tmp_path, render=False, truth=strong)
    done = run_campaign(plan, ex, steps=(step,))
    reh = step.rehearsal(done)
    added = [c for c in reh.cases if c.added_by == "explore"]
    assert len(added) == 2
    planned = {(c.case.beta_deg, c.case.phi_deg) for c in plan.cases}
    for c in added:
        assert c.flown and c.guard_level is not None and c.outcome != "failed"
        key = (c.case.beta_deg, c.case.phi_deg)
        assert key not in planned or zones.zone_of(*key) is Zone.FAILURE
        assert c.prediction.p_failure <= 0.05
        assert "added by explore" in c.reason and "information per risk" in c.reason
        assert c.to_dict()["added_by"] == "explore"
