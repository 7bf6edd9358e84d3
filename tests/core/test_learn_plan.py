"""planning.hold_back: the cases a learned vehicle predicts too risky are not run."""

from __future__ import annotations

import pytest

from pushsafe.errors import PushsafeError
from pushsafe.planning import (
    Case,
    CaseResult,
    Outcome,
    Status,
    hold_back,
    make_plan,
    paper_cases,
    record,
)
from pushsafe.zones import ModelZones


@pytest.fixture(scope="module")
def plan(paper):
    return make_plan(paper_cases(), ModelZones(paper))


def _risks(plan, high):
    """P(failure) 0.01 for every case to run, ``high`` for the cases in ``high``."""
    return {pc.case: (0.5 if pc.case in high else 0.01) for pc in plan.to_run()}


def test_risky_cases_are_held_back_and_the_rest_keep_their_order(plan):
    todo = plan.to_run()
    high = {todo[2].case, todo[5].case}
    held = hold_back(plan, _risks(plan, high), 0.05, "test")
    for pc in held.cases:
        before = plan.find(pc.case.beta_deg, pc.case.phi_deg)
        if pc.case in high:
            assert pc.status is Status.NOT_RUN_PREDICTED and pc.order is None
            assert "0.500 > 0.05 (test)" in pc.note and pc.outcome_token == "not_run_predicted"
        else:
            assert pc.status is before.status and pc.order == before.order
    assert [c.case for c in held.to_run()] == [c.case for c in todo if c.case not in high]


def test_the_limit_is_inclusive_and_checked(plan):
    todo = plan.to_run()
    at = {pc.case: 0.05 for pc in todo}
    assert hold_back(plan, at, 0.05).to_run() == todo
    assert hold_back(plan, at, 0.049).to_run() == []
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(PushsafeError) as exc:
            hold_back(plan, at, bad)
        assert exc.value.param == "max_risk"


def test_done_cases_stay_and_the_stop_rule_still_holds(plan):
    todo = plan.to_run()
    done = record(plan, todo[0].case, CaseResult(Outcome.SUCCESS))
    risks = {pc.case: 0.9 for pc in todo}  # even a done case predicted risky stays done
    risks[todo[4].case] = 0.01
    risks[todo[6].case] = 0.01
    held = hold_back(done, risks, 0.05)
    assert held.find(todo[0].case.beta_deg, todo[0].case.phi_deg).status is Status.DONE
    assert [c.case for c in held.to_run()] == [todo[4].case, todo[6].case]
    stopped = record(held, todo[4].case, CaseResult(Outcome.FAILED, "rotor saturation"))
    after = stopped.find(todo[6].case.beta_deg, todo[6].case.phi_deg)
    assert after.status is Status.NOT_RUN_STOPPED
    kept = stopped.find(todo[5].case.beta_deg, todo[5].case.phi_deg)
    assert kept.status is Status.NOT_RUN_PREDICTED


def test_a_case_without_a_prediction_is_left_alone(plan):
    todo = plan.to_run()
    held = hold_back(plan, {todo[0].case: 0.9, Case(1.0, 0.5): 0.9}, 0.05)
    assert [c.case for c in held.to_run()] == [c.case for c in todo[1:]]
