"""Flights that the statics cannot take: mis-filed (the logs' roll is another case's) or
outside the model's domain. Each gets one note and adds nothing (issue 24, item 2)."""

from __future__ import annotations

import csv
import json

import learnsynth as ls
import numpy as np
import pytest

from pushsafe.learn import Flight, Window, learn, read_flights
from pushsafe.learn.forward import flight_unused, roll_tolerance
from pushsafe.outcomes import Outcome


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    """Two flights filed as flown, one with the logs of (60, 5) filed under (60, 15), one
    with the logs of (60, 10) filed under (10, 15) (outside the domain), and an outcome of
    (10, 20) without logs."""
    root = tmp_path_factory.mktemp("filing")
    tr = ls.truth()
    for name, (b, f) in {"b80_f10": (80, 10), "b60_f10": (60, 10), "b60_f5": (60, 5)}.items():
        ls.write_flight(root / name, tr, b, f, seed=b + f)
    good = [(80, 10, "success", "b80_f10"), (60, 10, "success", "b60_f10")]
    bad = [(60, 15, "success", "b60_f5"), (10, 15, "success", "b60_f10"), (10, 20, "failed", "")]

    def write(name, rows):
        path = root / name
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["beta_deg", "phi_deg", "outcome", "logs"])
            w.writerows(rows)
        return path

    return write("all.csv", good + bad), write("good.csv", good)


def test_a_misfiled_or_out_of_domain_flight_gets_one_note_and_adds_nothing(manifest):
    every, good = manifest
    lv = learn(read_flights(every), ls.BELIEF, headroom=0.05)
    ref = learn(read_flights(good), ls.BELIEF, headroom=0.05)
    assert np.array_equal(lv.draws, ref.draws)  # neither windows nor outcomes were used
    about = {
        c: [n for n in lv.notes if f"case {c}" in n] for c in ("(60, 15)", "(10, 15)", "(10, 20)")
    }
    assert all(len(v) == 1 for v in about.values()), about
    (mis,) = about["(60, 15)"]
    assert "row 3: case (60, 15): the logs' roll 5.0 deg" in mis
    assert mis.endswith(
        "is not the case's 15 deg: filed under the wrong case? its windows and outcome are not used"
    )
    (out,) = about["(10, 15)"]
    assert "outside the model's domain (phi0 15 deg is not below beta0 10 deg)" in out
    assert "its windows and outcome are not used" in out
    # nothing else speaks of these flights' outcomes, and nothing says they were used
    table = lv.to_table()
    assert "(10, 20) failed: not used (see the notes)" in table
    assert "its outcome alone is used" not in table.split("(10, 20)")[1].splitlines()[0]
    assert "a failed flight's contact" not in table
    assert table.count("filed under the wrong case") == 1
    assert table.count("outside the model's domain (") == 2
    fits = [w for w in lv.window_fits() if w.flight in (2, 3)]
    assert fits and not any(w.used for w in fits)
    assert {w.why for w in fits} == {"its flight, see the notes"}


def test_the_cli_says_it_once(manifest, cli):
    every, _ = manifest
    rc, out, err = cli("learn", every, "--headroom", "0.05", "--format", "json")
    assert rc == 0, err
    notes = json.loads(out)["notes"]
    assert sum("filed under the wrong case" in n for n in notes) == 1
    assert sum("outside the model's domain" in n for n in notes) == 2


def _flight(outcome, roll, phi=15.0, kind="contact"):
    u = tuple(ls.commands(ls.BELIEF, 60, 10))
    return Flight(60, phi, outcome, "", None, "f", (Window(kind, 0.0, 1.0, roll, 5.0, u, 100),))


def test_the_rule_is_the_rigs_and_a_push_stopped_on_the_way_is_not_misfiled():
    assert roll_tolerance(5) == 3.0 and roll_tolerance(15) == 3.0 and roll_tolerance(30) == 6.0
    ok, bad = Outcome.SUCCESS, Outcome.FAILED
    assert flight_unused(_flight(ok, 17.9)) == ""
    assert "the logs' roll 18.5 deg" in flight_unused(_flight(ok, 18.5))
    assert "the logs' roll 11.5 deg" in flight_unused(_flight(ok, 11.5))
    assert flight_unused(_flight(ok, 35.0, phi=30.0)) == ""
    # a push that failed or was aborted on the way holds contact below its roll: not misfiled
    assert flight_unused(_flight(bad, 7.0)) == ""
    assert flight_unused(_flight(Outcome.ABORTED, 9.0)) == ""
    assert "filed under the wrong case" in flight_unused(_flight(bad, 19.0))
    # a hover window cannot tell
    assert flight_unused(_flight(ok, 0.3, kind="hover")) == ""
