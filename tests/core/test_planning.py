"""Planning: the paper's campaign, the stop rule, executors."""

from __future__ import annotations

import csv

import pytest

from pushsafe.errors import InputFileError
from pushsafe.planning import (
    Case,
    Executor,
    Outcome,
    PromptExecutor,
    RecordedExecutor,
    Status,
    make_plan,
    paper_cases,
    read_cases,
    read_outcomes,
    run_campaign,
)
from pushsafe.zones import ModelZones, Zone, read_zone_table


def read_experiments(shared):
    lines = (shared / "data" / "paper" / "experiments.csv").read_text().splitlines()
    return list(csv.DictReader(ln for ln in lines if not ln.startswith("#")))


def test_plan_reproduces_the_papers_campaign(shared):
    table = read_zone_table(shared / "data" / "paper" / "table1.csv")
    plan = make_plan(paper_cases(), table, {Case(60, 15): Outcome.FAILED})
    expected = read_experiments(shared)
    assert len(plan.cases) == len(expected) == 15
    safe_orders = set()
    for row in expected:
        pc = plan.find(float(row["beta_deg"]), float(row["phi_deg"]))
        assert pc.zone.value == row["zone"]
        got_risk = "" if pc.risk is None else f"{pc.risk:.3f}"
        assert got_risk == row["risk"]
        if row["order"] == "1-5":
            safe_orders.add(pc.order)
        elif row["order"]:
            assert pc.order == int(row["order"])
        else:
            assert pc.order is None
        if row["outcome"].startswith("not_run"):
            assert pc.outcome_token == row["outcome"]
        elif row["outcome"] == "failed":
            assert pc.outcome is Outcome.FAILED
    assert safe_orders == {1, 2, 3, 4, 5}


def test_critical_cases_run_by_increasing_risk(paper):
    plan = make_plan(paper_cases(), ModelZones(paper))
    order = plan.to_run()
    zones = [pc.zone for pc in order]
    assert zones == sorted(zones, key=lambda z: z is Zone.CRITICAL)  # safe first
    risks = [pc.risk for pc in order if pc.zone is Zone.CRITICAL]
    assert risks == sorted(risks) and all(0 < r <= 1 for r in risks)
    assert [pc.order for pc in order] == list(range(1, len(order) + 1))
    for pc in plan.cases:
        if pc.zone in (Zone.FAILURE, Zone.OUT_OF_DOMAIN):
            assert pc.order is None and pc.status is not Status.TO_RUN


def test_campaign_stops_at_first_failure(paper):
    plan = make_plan(paper_cases(), ModelZones(paper))
    crit = [pc for pc in plan.to_run() if pc.zone is Zone.CRITICAL]
    failing = crit[1].case
    outcomes = {pc.case: Outcome.SUCCESS for pc in plan.to_run()}
    outcomes[failing] = Outcome.FAILED
    calls = []

    def on_result(pc, _plan):
        calls.append(pc.case)

    ex = RecordedExecutor(outcomes)
    assert isinstance(ex, Executor)
    done = run_campaign(plan, ex, on_result)
    assert calls[-1] == failing
    assert len(calls) == [pc.case for pc in plan.to_run()].index(failing) + 1
    for pc in done.cases:
        if pc.case in calls:
            assert pc.status is Status.DONE
        elif pc.zone in (Zone.SAFE, Zone.CRITICAL):
            assert pc.status is Status.NOT_RUN_STOPPED and "stopped after" in pc.note
    assert done.to_run() == []


def test_a_failed_safe_case_stops_the_riskier_ones(paper):
    plan = make_plan(paper_cases(), ModelZones(paper))
    first = plan.to_run()[0]
    assert first.zone is Zone.SAFE
    done = make_plan(paper_cases(), ModelZones(paper), {first.case: Outcome.FAILED})
    assert done.find(first.case.beta_deg, first.case.phi_deg).status is Status.DONE
    assert done.to_run() == []
    stopped = [pc for pc in done.cases if pc.status is Status.NOT_RUN_STOPPED]
    assert len(stopped) == len(plan.to_run()) - 1


def test_prompt_executor_asks_until_it_understands(paper):
    plan = make_plan([Case(90, 5)], ModelZones(paper))
    answers = iter(["maybe", "f"])
    prompts = []

    def ask(text):
        prompts.append(text)
        return next(answers)

    done = run_campaign(plan, PromptExecutor(ask))
    assert done.cases[0].outcome is Outcome.FAILED and len(prompts) == 2
    assert "beta0 = 90" in prompts[0]


def test_steps_hold_back_and_see_every_case_in_the_one_loop(paper):
    """run_campaign's steps: ``before`` may hold a case back (for that choice only, asked
    again from the recorded plan next time), ``after`` sees each result recorded, in the
    order given; a failure ends the loop."""
    from pushsafe.planning import CampaignStep, hold_back

    plan = make_plan(paper_cases(), ModelZones(paper))
    order = [pc.case for pc in plan.to_run()]
    held = order[1]
    seen = []

    class Hold(CampaignStep):
        def __init__(self):
            self.asked = []

        def before(self, plan):
            self.asked.append(len(plan.to_run()))
            return hold_back(plan, {held: 1.0}, 0.5, "a test")

    class Note(CampaignStep):
        def __init__(self, name):
            self.name = name

        def after(self, case, result, plan):
            assert plan.find(case.case.beta_deg, case.case.phi_deg).status is Status.DONE
            seen.append((self.name, case.case))

    outcomes = {c: Outcome.SUCCESS for c in order}
    outcomes[order[3]] = Outcome.FAILED
    hold = Hold()
    done = run_campaign(plan, RecordedExecutor(outcomes), steps=[hold, Note("a"), Note("b")])
    flown = [order[0], order[2], order[3]]
    assert seen == [(n, c) for c in flown for n in ("a", "b")]
    # before was asked from the recorded plan each time: the held case still to run there
    assert hold.asked == [len(order) - k for k in range(3)]
    pc = done.find(held.beta_deg, held.phi_deg)
    assert pc.status is Status.NOT_RUN_PREDICTED and "a test" in pc.note
    assert done.to_run() == [] and done.find(order[4].beta_deg, order[4].phi_deg).status is (
        Status.NOT_RUN_STOPPED
    )
    # without steps: the plain loop, every case flown up to the failure
    plain = run_campaign(plan, RecordedExecutor(outcomes))
    assert plain.find(held.beta_deg, held.phi_deg).status is Status.DONE


def test_outcomes_must_name_runnable_cases(paper):
    with pytest.raises(InputFileError, match="not in the plan"):
        make_plan(paper_cases(), ModelZones(paper), {Case(45, 5): Outcome.SUCCESS})
    with pytest.raises(InputFileError, match="failure zone"):
        make_plan(paper_cases(), ModelZones(paper), {Case(30, 15): Outcome.SUCCESS})


def test_outputs_have_the_required_columns(paper):
    plan = make_plan(paper_cases(), ModelZones(paper))
    rows = list(csv.DictReader(plan.to_csv().splitlines()))
    assert {"beta_deg", "phi_deg", "zone", "risk", "order", "status"} <= set(rows[0])
    assert len(rows) == 15
    assert plan.to_dict()["cases"][0].keys() >= {
        "beta_deg",
        "phi_deg",
        "zone",
        "risk",
        "order",
        "status",
    }


def test_read_cases_and_outcomes(tmp_path):
    c = tmp_path / "c.csv"
    c.write_text("# cases\nbeta_deg,phi_deg\n-60,-5\n90,10\n")
    assert read_cases(c) == [Case(60, 5), Case(90, 10)]
    o = tmp_path / "o.csv"
    o.write_text("beta_deg,phi_deg,outcome\n60,5,success\n")
    assert read_outcomes(o) == {Case(60, 5): Outcome.SUCCESS}
    o.write_text("beta_deg,phi_deg,outcome\n60,5,crashed\n")
    with pytest.raises(InputFileError, match="allowed: success, failed"):
        read_outcomes(o)
    c.write_text("beta_deg,phi_deg\n-60,10\n")
    with pytest.raises(InputFileError, match="same sign"):
        read_cases(c)
    c.write_bytes("\ufeffbeta_deg,phi_deg\n60,5\n".encode())  # spreadsheet BOM
    assert read_cases(c) == [Case(60, 5)]
    o.write_text("beta_deg,phi_deg,outcome\n60,5,success\n60,5,failed\n")
    with pytest.raises(InputFileError, match="both success and failed"):
        read_outcomes(o)
    c.write_text("beta,phi\n1,2\n")
    with pytest.raises(InputFileError, match="needs the columns"):
        read_cases(c)
    with pytest.raises(InputFileError, match="cannot be read"):
        read_cases(tmp_path / "missing.csv")


def test_a_repeated_case_is_refused_with_its_rows(tmp_path):
    from pushsafe.planning import read_cases

    p = tmp_path / "cases.csv"
    p.write_text("\ufeffbeta_deg,phi_deg\n60,10\n90,5\n60,10\n")  # BOM from a spreadsheet
    with pytest.raises(InputFileError, match=r"row 3: \(60, 10\) repeats row 1"):
        read_cases(p)


# -- the order rules, on a zone table written here (no simulation) ------------------------------
TABLE = """beta_deg,safe_from_deg,safe_to_deg,critical_from_deg,critical_to_deg
40,0,19,20,29
80,0,9,10,19
"""


def test_safe_cases_run_least_loaded_first_then_critical_by_lambda(tmp_path):
    """Load = phi0 over the safe zone's end; lambda = phi0 over the critical zone's end.

    Safe: (80, 2) ~0.2, (40, 5) ~0.26, (40, 15) ~0.77, (80, 9) ~0.9-1: not the order of phi0,
    nor of beta0, nor the input order. Critical: (40, 21) ~0.72, (40, 25) ~0.86, (80, 18) ~0.92.
    """
    (tmp_path / "t.csv").write_text(TABLE)
    zones = read_zone_table(tmp_path / "t.csv")
    cases = [Case(b, f) for b, f in [(80, 18), (80, 9), (40, 15), (40, 25), (80, 2), (40, 21)]]
    cases.append(Case(40, 5))
    plan = make_plan(cases, zones)
    got = [(pc.case.beta_deg, pc.case.phi_deg) for pc in plan.to_run()]
    assert got == [(80, 2), (40, 5), (40, 15), (80, 9), (40, 21), (40, 25), (80, 18)]
    assert [pc.order for pc in plan.to_run()] == list(range(1, 8))


def test_outcomes_are_applied_in_plan_order_whatever_their_order_in_the_file(tmp_path):
    (tmp_path / "t.csv").write_text(TABLE)
    zones = read_zone_table(tmp_path / "t.csv")
    cases = [Case(80, 2), Case(40, 5), Case(40, 15), Case(80, 9), Case(40, 21), Case(80, 18)]
    recorded = {Case(40, 21): Outcome.FAILED, Case(80, 2): Outcome.SUCCESS}
    forward = make_plan(cases, zones, recorded)
    backward = make_plan(cases, zones, dict(reversed(recorded.items())))
    assert forward.to_csv() == backward.to_csv()
    by = {pc.case: pc for pc in forward.cases}
    assert by[Case(80, 2)].status is Status.DONE
    assert by[Case(40, 5)].status is Status.TO_RUN  # a gap: not yet recorded, still to run
    assert by[Case(80, 18)].status is Status.NOT_RUN_STOPPED
    # a case after the failure is refused, whether it is listed before or after the failure
    late = {Case(40, 21): Outcome.FAILED, Case(80, 18): Outcome.SUCCESS}
    for outcomes in (late, dict(reversed(late.items()))):
        with pytest.raises(InputFileError, match=r"\(80, 18\): not to be flown.*\(40, 21\)"):
            make_plan(cases, zones, outcomes)


def test_the_example_outcomes_give_the_papers_campaign():
    """examples/outcomes.csv (the README's `plan --outcomes` example): ten flights, then stop."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "outcomes.csv"
    outcomes = read_outcomes(example)
    assert len(outcomes) == 10 and list(outcomes.values()).count(Outcome.FAILED) == 1
    plan = make_plan(paper_cases(), read_zone_table("paper"), outcomes)
    done = [pc for pc in plan.cases if pc.status is Status.DONE]
    assert len(done) == 10 and plan.to_run() == []
    assert plan.find(30, 10).status is Status.NOT_RUN_STOPPED  # the one case the stop rule held
