"""The assessment's result objects, called as a library (the CLI only prints them)."""

from __future__ import annotations

import csv
import errno
import io
import math

import numpy as np
import pytest

from pushsafe import OutputError, PushsafeError
from pushsafe.assessment import assess, assess_point, zones_for
from pushsafe.statics import equilibrium
from pushsafe.zones import TableRow, TableZones, Zone, ZoneSettings, classify, integer_degree_zones


def test_zone_settings_check_themselves_and_name_the_parameter():
    for kwargs, param in (
        ({"eta": 0.95}, "eta"),
        ({"model": "x"}, "model"),
        ({"rotors": "x"}, "rotors"),
    ):
        with pytest.raises(PushsafeError) as info:
            ZoneSettings(**kwargs)
        assert info.value.param == param


def test_zones_csv_and_json_are_the_same_intervals(paper):
    res = zones_for(paper, [10, 45, 90])
    rows = list(csv.DictReader(io.StringIO(res.to_csv())))
    doc = res.to_dict()
    from_json = [
        (z["beta_deg"], name, lo, hi)
        for z in doc["zones"]
        for name in ("safe", "critical", "failure")
        for lo, hi in z[name]
    ]
    from_csv = [
        (float(r["beta_deg"]), r["zone"], float(r["phi_from_deg"]), float(r["phi_to_deg"]))
        for r in rows
    ]
    a, b = sorted(from_csv), sorted(from_json)
    assert [r[:2] for r in a] == [r[:2] for r in b]
    assert np.allclose([r[2:] for r in a], [r[2:] for r in b], atol=1e-9, rtol=0)
    for z in doc["zones"]:  # the intervals tile [0, beta0)
        ivs = sorted(iv for name in ("safe", "critical", "failure") for iv in z[name])
        assert ivs[0][0] == 0 and ivs[-1][1] == pytest.approx(z["beta_deg"])
        assert all(a[1] == pytest.approx(b[0]) for a, b in zip(ivs, ivs[1:], strict=False))


def test_table_columns_match_the_zone_map_at_integer_degrees(paper):
    res = zones_for(paper, [30, 60])
    for zi in res.zones:
        runs = integer_degree_zones(zi)
        b = math.degrees(zi.beta0)
        phis = np.arange(0, math.ceil(b))
        phis = phis[phis < b]
        codes = classify(paper, np.full(phis.shape, zi.beta0), np.radians(phis))
        for zone, code in ((Zone.SAFE, 0), (Zone.CRITICAL, 1), (Zone.FAILURE, 2)):
            listed = {d for lo, hi in runs[zone] for d in range(lo, hi + 1)}
            assert listed == {int(p) for p, c in zip(phis, codes, strict=True) if c == code}


def test_differences_are_empty_words_for_a_table_made_from_the_model(paper):
    res = zones_for(paper, [30, 60, 90])
    rows = []
    for zi in res.zones:
        runs = integer_degree_zones(zi)
        safe, crit = runs[Zone.SAFE], runs[Zone.CRITICAL]
        rows.append(TableRow(math.degrees(zi.beta0), 0, safe[-1][1], crit[0][0], crit[-1][1]))
    own = zones_for(paper, [30, 60, 90], table=TableZones(rows=tuple(rows), source="own"))
    assert all(line.endswith("agrees with Table 1") for line in own.differences())


def test_the_papers_table1_is_stated_as_different(paper):
    a = assess(paper)
    assert a.zones.table is not None  # the paper's platform gets Table 1 beside it
    diffs = a.zones.differences()
    assert len(diffs) == 5 and any("agrees" not in d for d in diffs)
    assert "does not follow from its printed parameters" in a.to_table()


def test_point_agrees_with_the_model_and_mirrors(paper):
    pt = assess_point(paper, 60, 10)
    eq = equilibrium(paper, math.radians(60), math.radians(10))
    assert pt.f_e_n == pytest.approx(float(eq.f_e)) and pt.t_sum_n == pytest.approx(float(eq.t_sum))
    assert sum(pt.rotor_thrust_n) == pytest.approx(pt.t_sum_n, rel=1e-12)
    assert pt.risk == pytest.approx(10 / pt.phi_u_deg)
    mirror = assess_point(paper, -60, -10)
    assert mirror.f_e_n == pytest.approx(pt.f_e_n) and mirror.zone is pt.zone
    assert sorted(mirror.rotor_thrust_n) == pytest.approx(sorted(pt.rotor_thrust_n))
    assert mirror.to_dict()["alpha_deg"] == -50


def test_write_is_all_or_nothing(paper, tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "zones.json").write_text("old\n")
    from pushsafe.viz import model as viz

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device", str(out / "fig_zones.png"))

    monkeypatch.setattr(viz, "zones_figure", full)
    with pytest.raises(OutputError, match="No space left"):
        assess(paper).write(out)
    assert sorted(p.name for p in out.iterdir()) == ["zones.json"]
    assert (out / "zones.json").read_text() == "old\n"


def test_write_lists_what_it_wrote(paper, tmp_path):
    written = assess(paper).write(tmp_path / "o", figures=False)
    assert [p.name for p in written] == ["plan.csv", "report.html", "zones.csv", "zones.json"]
    assert all(p.is_file() for p in written)
