"""An aborted push teaches: a censored observation at the roll it reached (synthetic, no sim).

The flights are outcomes only (successes at easy cases), so that what bounds the ceiling
from above is the abort: "the critical rotor's command with its headroom reached the level
at that roll".
Invariants: an abort pulls the ceiling down; an abort at a smaller roll, or at a higher
level (the command had to go further to reach it), pulls it down more; an abort without its roll or level is not used and says so once.
"""

from __future__ import annotations

import pytest
from learnsynth import BELIEF

from pushsafe.learn import Flight, learn
from pushsafe.outcomes import Outcome

BASE = [(90, 5), (80, 10), (60, 5)]
HEADROOM = 0.05


def _ceiling(extra: list[Flight]):
    ok = [Flight(b, f, Outcome.SUCCESS, "success", None, f"ok {b}, {f}") for b, f in BASE]
    lv = learn(ok + extra, BELIEF, headroom=HEADROOM, seed=2)
    return lv, lv.quantities()["max_per_rotor"]


def _abort(phi_a, level=0.9, case=(60, 15)):
    b, f = case
    return Flight(b, f, Outcome.ABORTED, "aborted", None, f"abort at {phi_a}",
                  aborted_at_phi_deg=phi_a, guard_level=level)  # fmt: skip


@pytest.fixture(scope="module")
def plain():
    return _ceiling([])


def test_an_abort_pulls_the_ceiling_down(plain):
    _, q0 = plain
    _, q = _ceiling([_abort(10.0)])
    assert q.mean < q0.mean
    assert q.high < q0.high


def test_an_earlier_abort_and_a_higher_level_say_the_vehicle_is_weaker():
    _, late = _ceiling([_abort(14.0)])
    _, early = _ceiling([_abort(6.0)])
    assert early.mean < late.mean
    _, high = _ceiling([_abort(10.0, level=0.95)])
    _, low = _ceiling([_abort(10.0, level=0.8)])
    assert high.mean < low.mean


def test_the_method_names_the_censored_term():
    lv, _ = _ceiling([_abort(10.0)])
    assert "abort" in lv.method and "g_k(L)" in lv.method


def test_an_abort_without_its_roll_or_level_is_not_used_and_says_so(plain):
    _, q0 = plain
    for fl, word in ((_abort(None), "roll it reached"), (_abort(8.0, level=None), "level")):
        lv, q = _ceiling([fl])
        notes = [n for n in lv.notes if fl.label in n]
        assert len(notes) == 1 and word in notes[0] and "not used" in notes[0]
        assert q.mean == pytest.approx(q0.mean, rel=1e-9)  # nothing learned from it


def test_an_abort_beyond_the_cases_roll_is_refused_as_misfiled():
    lv, _ = _ceiling([_abort(25.0)])
    assert any("beyond the case" in n for n in lv.notes)
