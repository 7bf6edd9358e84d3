"""The guard's rules (pushsafe.guard) and what plans do with them: every stated rule tested."""

from __future__ import annotations

import math

import pytest

from pushsafe.estimates import FailureEstimate
from pushsafe.guard import (
    AUTO_ALLOWANCE,
    BACKOFF_DEG_S,
    FILTER_HZ,
    GUARD_MARGIN,
    LEVEL_CAP,
    RAMP_DEG_S,
    GuardSettings,
    auto_level,
    parse_guard,
    ramp_seconds,
)
from pushsafe.outcomes import EpisodeOutcome, Outcome
from pushsafe.planning import (
    Case,
    CaseResult,
    Status,
    guard_levels,
    hold_back,
    make_plan,
    paper_cases,
    read_outcomes,
    record,
)
from pushsafe.platform import load_platform
from pushsafe.zones import ModelZones


@pytest.fixture(scope="module")
def plan():
    return make_plan(paper_cases(), ModelZones(load_platform()))


def test_parse_guard_takes_off_auto_and_a_level():
    assert parse_guard("off").on is False
    assert parse_guard(None).mode == "off"
    assert parse_guard(" AUTO ").mode == "auto"
    g = parse_guard("0.93")
    assert g.mode == "level" and g.level == 0.93 and g.level_for(0.1, 0.9) == 0.93
    for bad in ("0", "1", "1.5", "-0.2", "nan", "maybe", ""):
        with pytest.raises(ValueError, match="guard"):
            parse_guard(bad)


def test_auto_level_is_the_stated_rule_and_never_above_the_cap():
    assert LEVEL_CAP == pytest.approx(1.0 - GUARD_MARGIN)
    # room in command units is 1 - command_limit
    assert auto_level(0.70, 0.96) == pytest.approx(0.70 + 0.04 + AUTO_ALLOWANCE)
    assert auto_level(0.70, None) == pytest.approx(0.70 + AUTO_ALLOWANCE)
    assert auto_level(0.93, 0.95) == LEVEL_CAP  # marginal: the cap
    assert auto_level(None) == LEVEL_CAP  # no prediction: the cap
    assert auto_level(math.nan) == LEVEL_CAP
    lo, hi = auto_level(0.6, 0.95), auto_level(0.7, 0.95)
    assert lo < hi  # a higher predicted command gets a higher level, up to the cap
    assert GuardSettings("auto").level_for(0.6, 0.95) == lo
    assert GuardSettings().level_for(0.6, 0.95) is None


def test_the_description_states_the_numbers_it_flies_with():
    text = GuardSettings("level", 0.9).describe()
    for v in (0.9, FILTER_HZ, RAMP_DEG_S, BACKOFF_DEG_S):
        assert f"{v:g}" in text
    assert f"{LEVEL_CAP:g}" in GuardSettings("auto").describe()


def test_ramp_seconds_is_the_simulators_timing():
    from pushsafe.sim.result import EpisodeConfig

    for phi in (3.0, 10.0, 27.0):
        assert EpisodeConfig.for_case(phi).t_ramp == ramp_seconds(phi)


def test_an_abort_is_recorded_and_does_not_stop_the_campaign(plan):
    first = plan.to_run()[0]
    p = record(plan, first.case, CaseResult(Outcome.ABORTED, "aborted at roll 3.0 deg"))
    done = p.find(first.case.beta_deg, first.case.phi_deg)
    assert done.status is Status.DONE and done.outcome is Outcome.ABORTED
    assert "aborted at roll" in done.note
    assert len(p.to_run()) == len(plan.to_run()) - 1  # nothing stopped
    q = record(plan, first.case, CaseResult(Outcome.FAILED, "rotor saturation"))
    assert q.to_run() == []  # a failure does stop it


def test_the_flown_level_is_kept_with_the_record(plan):
    first = plan.to_run()[0]
    p = record(plan, first.case, CaseResult(Outcome.ABORTED, "x", {"guard_level": 0.91}))
    assert p.find(first.case.beta_deg, first.case.phi_deg).guard_level == 0.91


def test_guard_levels_set_cases_to_run_only_and_the_csv_carries_them(plan):
    first = plan.to_run()[0]
    p = record(plan, first.case, CaseResult(Outcome.SUCCESS, "ok"))
    g = guard_levels(p, {pc.case: 0.9 for pc in p.cases})
    for pc in g.cases:
        assert pc.guard_level == (0.9 if pc.status is Status.TO_RUN else None)
    head, *rows = g.to_csv().splitlines()
    cols = head.split(",")
    assert cols[-3:] == ["guard_level", "ramp_deg_s", "added_by"]
    lv = [r.split(",")[cols.index("guard_level")] for r in rows]
    assert lv.count("0.900") == len(g.to_run())
    assert "abort >" in g.to_table()


def test_hold_back_lets_a_marginal_case_fly_guarded_only_within_max_risk(plan):
    c = plan.to_run()[-1].case
    g = guard_levels(plan, {c: 0.95})
    kept = hold_back(g, {c: 0.2}, 0.05, "test", guarded={c: 0.03})
    pc = kept.find(c.beta_deg, c.phi_deg)
    assert pc.status is Status.TO_RUN
    assert "flown guarded" in pc.note and "0.030 <= 0.05" in pc.note and "0.95" in pc.note
    held = hold_back(g, {c: 0.2}, 0.05, "test", guarded={c: 0.08})
    pc = held.find(c.beta_deg, c.phi_deg)
    assert pc.status is Status.NOT_RUN_PREDICTED and "guarded 0.080 > 0.05" in pc.note
    # unguarded, the guarded risk cannot let it fly
    plain = hold_back(plan, {c: 0.2}, 0.05, "test", guarded={c: 0.0})
    assert plain.find(c.beta_deg, c.phi_deg).status is Status.NOT_RUN_PREDICTED


def test_outcome_files_take_aborted(tmp_path):
    f = tmp_path / "o.csv"
    f.write_text("beta_deg,phi_deg,outcome\n60,10,aborted\n90,5,success\n")
    got = read_outcomes(f)
    assert got[Case(60, 10)] is Outcome.ABORTED
    f.write_text("beta_deg,phi_deg,outcome\n60,10,stopped\n")
    with pytest.raises(ValueError, match="success, failed, aborted"):
        read_outcomes(f)


def test_an_aborted_episode_is_no_failure_in_the_estimate():
    rows = [{"outcome": o, "sample": i} for i, o in enumerate(
        ["success", "aborted", "aborted", "rotor saturation"]
    )]  # fmt: skip
    e = FailureEstimate.from_rows(60, 10, rows, backend="sim", uncertainty="u", seed=0,
                                  model="consistent")  # fmt: skip
    assert (e.failures, e.samples, e.aborts) == (1, 4, 2)
    assert EpisodeOutcome.ABORTED.to_outcome() is Outcome.ABORTED
    assert not EpisodeOutcome.ABORTED.ok
