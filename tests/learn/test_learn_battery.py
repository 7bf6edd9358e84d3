"""The battery's state where the records carry it (issue 22, item 2), and the guard's aborts.

A flight at charge ``c`` meets the ceiling ``thrust_scale (1 - sag (1 - c))``; ``sag`` is
learned where some flight carries its charge, and nothing changes where none does.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import learnsynth as ls
import numpy as np
import pytest

from pushsafe.learn import Flight, LearnedVehicle, learn, read_flights
from pushsafe.learn.flights import flight_charges
from pushsafe.learn.report import platform_toml
from pushsafe.outcomes import Outcome
from pushsafe.platform import ThrustCurve

SAG, SCALE, K, COM = 0.15, 0.9, 0.25, 0.004
CASES = [(90, 5), (80, 10), (60, 10), (90, 10), (80, 5), (60, 5)]
CHARGES = [1.0, 0.85, 0.7, 0.55, 0.4, 0.25]


def _on_battery(charge: float):
    """The truth as a battery at ``charge`` leaves it."""
    return ls.truth(SCALE * (1 - SAG * (1 - charge)), K, COM)


@pytest.fixture(scope="module")
def charged():
    """Six flights of one truth, each on a battery less charged than the one before."""
    rng = np.random.default_rng(5)
    out = []
    for (b, f), c in zip(CASES, CHARGES, strict=True):
        w = ls.windows(_on_battery(c), b, f, rng)
        out.append(Flight(b, f, Outcome.SUCCESS, "", None, f"({b}, {f})", w, charge=c))
    return out


@pytest.fixture(scope="module")
def learned(charged):
    return learn(charged, ls.BELIEF, headroom=0.05)


def test_sag_and_the_full_battery_s_ceiling_are_learned(learned):
    q = learned.quantities()
    assert q["sag"].low <= SAG <= q["sag"].high, q["sag"]
    assert q["sag"].told == "learned"
    full = SCALE * ls.BELIEF.t_max
    assert q["max_per_rotor"].low <= full <= q["max_per_rotor"].high, q["max_per_rotor"]
    assert "1 - sag (1 - charge)" in learned.method
    assert learned.charge == pytest.approx(0.25)


def test_without_the_charges_the_model_is_as_before_and_misses_the_full_battery(charged, learned):
    bare = learn([replace(f, charge=None) for f in charged], ls.BELIEF, headroom=0.05)
    assert "sag" not in bare.quantities()
    assert bare.prior.term("sag").fixed and bare.charge is None
    assert "sag" not in bare.to_table() and "battery" not in bare.method
    q = bare.quantities()["max_per_rotor"]
    assert not q.low <= SCALE * ls.BELIEF.t_max <= q.high  # the sag went into the noise
    assert bare.quantities()["window_thrust"].mean > 3 * learned.quantities()["window_thrust"].mean


def test_predictions_are_for_the_lowest_charge_flown_unless_told(learned):
    low, full = learned.predict([(60, 15)])[0], learned.predict([(60, 15)], charge=1.0)[0]
    assert low.command > full.command + 0.05  # 15 % sag at a quarter charge: 11 % less ceiling
    assert low.p_failure > full.p_failure
    truth_low = ls.commands(_on_battery(0.25), 60, 15)
    assert low.command_low <= truth_low[low.rotor - 1] <= low.command_high
    table = learned.to_table([low])
    assert (
        "predicted for a flight at charge 0.25 (the lowest flown), where every ceiling is" in table
    )
    assert "at charge 1.00 (as asked)" in learned.to_table([full])
    with pytest.raises(ValueError, match="charge = 1.5"):
        learned.predict([(60, 15)], charge=1.5)


def test_the_charge_survives_write_and_load(learned, tmp_path):
    learned.write(tmp_path / "out", learned.predict([(60, 15)]), figure=False)
    back = LearnedVehicle.load(tmp_path / "out")
    assert back.charge == learned.charge
    assert [f.charge for f in back.flights] == CHARGES
    assert back.predict([(60, 15)])[0].p_failure == pytest.approx(
        learned.predict([(60, 15)])[0].p_failure, rel=1e-12
    )


def test_a_flight_is_taken_at_the_middle_of_its_charge():
    """The record holds the charge at the start; a battery's next flight tells what one used."""

    def fl(c, battery):
        return Flight(60, 10, Outcome.SUCCESS, charge=c, battery=battery)

    got, how = flight_charges(
        [fl(1.0, "1"), fl(0.8, "1"), fl(0.7, "1"), fl(1.0, "2"), fl(None, "2")]
    )
    assert np.allclose(got[:4], [0.9, 0.75, 0.625, 0.925])  # the last ones: half the median 0.15
    assert math.isnan(got[4])
    assert "median 0.150" in how
    alone, how = flight_charges([fl(0.6, None), fl(0.4, None)])
    assert np.allclose(alone, [0.6, 0.4]) and "charge it started with" in how


def test_a_manifest_carries_charge_and_battery(tmp_path, one_line_error):
    m = tmp_path / "f.csv"
    m.write_text("beta_deg,phi_deg,outcome,battery,charge\n90,5,success,A,0.9\n80,5,success,,\n")
    a, b = read_flights(m)
    assert (a.charge, a.battery, b.charge, b.battery) == (0.9, "A", None, None)
    m.write_text("beta_deg,phi_deg,outcome,charge\n90,5,success,1.5\n")
    one_line_error(["learn", m, "--headroom", "0.05"], "row 1", "charge = '1.5'", "[0, 1]")
    m.write_text("beta_deg,phi_deg,outcome,charge\n90,5,success,-0.2\n")
    one_line_error(["learn", m, "--headroom", "0.05"], "row 1", "charge = '-0.2'")
    m.write_text("beta_deg,phi_deg,outcome\n90,5,success\n")
    one_line_error(["learn", m, "--headroom", "0.05", "--charge", "2"], "--charge 2", "[0, 1]")
    one_line_error(
        ["learn", m, "--headroom", "0.05", "--charge", "1"], "--charge 1", "no flight carries"
    )


def test_an_abort_is_a_censored_observation_and_survives_a_reload(tmp_path):
    """The guard stopped (60, 15) at 12 deg where a rotor's command with its headroom reached
    0.8: the ceiling is lower than a success there says; without the roll, one note."""
    m = tmp_path / "aborted.csv"
    rows = "".join(f"{b},{f},success,,\n" for b, f in [(90, 5), (80, 10), (60, 5)])
    m.write_text(
        "beta_deg,phi_deg,outcome,aborted_at_phi_deg,guard_level\n"
        + rows
        + "60,15,aborted,12,0.8\n30,10,aborted,,0.8\n"
    )
    flights = read_flights(m)
    lv = learn(flights, ls.BELIEF, headroom=0.05)
    ok = learn(
        [*flights[:3], replace(flights[3], outcome=Outcome.SUCCESS)], ls.BELIEF, headroom=0.05
    )
    a, s = lv.quantities()["max_per_rotor"], ok.quantities()["max_per_rotor"]
    assert a.mean < s.mean - 0.5 and a.high < s.high - 0.5, (a, s)  # 8.47 vs 9.16 N here
    (note,) = [n for n in lv.notes if "abort" in n]
    assert "row 5: aborted, the roll it reached is not recorded" in note
    assert "4 outcome(s)" in lv.method
    lv.write(tmp_path / "out", figure=False)
    back = LearnedVehicle.load(tmp_path / "out").flights[3]
    assert (back.outcome, back.aborted_at_phi_deg, back.guard_level) == (Outcome.ABORTED, 12, 0.8)


# -- in the simulator ----------------------------------------------------------------------
@pytest.mark.slow
def test_a_simulated_campaign_with_sag_is_learned(tmp_path, cli):
    """``campaign --truth`` of a vehicle whose batteries sag (15 % from full to empty, 50 s
    each: seven flights on two batteries), then ``learn`` of its folder: the learned sag and
    the full battery's ceiling hold the truth's."""
    pytest.importorskip("mujoco")
    truth = replace(ls.BELIEF, thrust_curve=ThrustCurve(0.3), com_offset=0.005)
    spec = tmp_path / "truth.toml"
    spec.write_text(
        platform_toml(truth).replace("[thrust]\n", "[thrust]\nsag = 0.15\nbattery_s = 50\n")
    )
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n90,5\n80,5\n60,5\n90,10\n80,10\n60,10\n30,5\n")
    out = tmp_path / "camp"
    rc, _, err = cli("campaign", "--cases", cases, "--truth", spec, "--out", out, "--no-render",
                     "--headroom", "0.05")  # fmt: skip
    assert rc == 0, err
    rows = list(csv.DictReader((out / "campaign.csv").open()))
    charges = [float(r["charge"]) for r in rows if r["charge"]]
    assert len(charges) == 7 and {r["battery"] for r in rows if r["battery"]} == {"1", "2"}
    lv = learn(read_flights(out), ls.BELIEF, headroom=0.05)
    q = lv.quantities()
    assert q["sag"].low <= 0.15 <= q["sag"].high, q["sag"]
    assert q["max_per_rotor"].low <= truth.t_max <= q["max_per_rotor"].high, q["max_per_rotor"]
    assert q["thrust_curve"].low <= 0.3 <= q["thrust_curve"].high, q["thrust_curve"]
