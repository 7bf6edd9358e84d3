"""The run-time guard at the rig (``--guard``): every case's abort level and ramp, aborted
records (API, store, exports, learning), and a campaign file of the schema before aborts."""

from __future__ import annotations

import base64
import csv
import io
import json
import math
import sqlite3
import sys
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("uvicorn", reason="the rig console needs pushsafe[rig]")

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/learnsynth.py

import learnsynth as ls  # noqa: E402
from rigserver import call, settled, thread_server  # noqa: E402

from pushsafe.guard import LEVEL_CAP, RAMP_DEG_S, parse_guard  # noqa: E402
from pushsafe.learn import read_flights  # noqa: E402
from pushsafe.outcomes import Outcome  # noqa: E402
from pushsafe.planning import (  # noqa: E402
    Case,
    CaseResult,
    make_plan,
    paper_cases,
    read_outcomes,
)
from pushsafe.planning import record as plan_record  # noqa: E402
from pushsafe.rig import open_console  # noqa: E402
from pushsafe.rig.store import SCHEMA_VERSION, RigStore  # noqa: E402
from pushsafe.zones import ModelZones  # noqa: E402

LEARNS = 180  # s: a learning run (seconds; more on a loaded test machine)
TRUTH = ls.truth(scale=0.85, k=0.3, c=0.008)


def post(base, case, outcome="success", **extra):
    body = {"beta_deg": case["beta_deg"], "phi_deg": case["phi_deg"], "outcome": outcome}
    return call(base, "POST", "/api/outcomes", body | extra, timeout=LEARNS)


@pytest.fixture
def guarded(paper, tmp_path):
    c = open_console(
        paper, paper_cases(), ModelZones(paper), tmp_path / "g.sqlite", port=0, guard="0.93"
    )
    with thread_server(c) as url:
        yield url, c


def test_every_case_carries_the_fixed_level_and_ramp_and_plan_csv_says_so(guarded):
    """Each case to run carries the level, each carries the ramp; a case not run (failure
    zone, outside the domain) has no level, as ``pushsafe plan`` writes it."""
    base, _ = guarded
    s = call(base, "GET", "/api/state")[1]
    assert s["guard"]["on"] and s["guard"]["mode"] == "level" and s["guard"]["level"] == 0.93
    to_run = [c["status"] == "to run" for c in s["cases"]]
    assert any(to_run) and not all(to_run)
    assert {c["guard_level"] for c, t in zip(s["cases"], to_run, strict=True) if t} == {0.93}
    assert {c["guard_level"] for c, t in zip(s["cases"], to_run, strict=True) if not t} == {None}
    assert {c["ramp_deg_s"] for c in s["cases"]} == {RAMP_DEG_S}
    assert s["next"]["guard_text"] == "abort if any motor command > 0.93"
    assert s["next"]["ramp_text"] == "ramp 6 deg/s"
    status, text, headers = call(base, "GET", "/api/plan.csv")
    assert status == 200 and headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == len(s["cases"])
    assert {
        (r["guard_level"], r["ramp_deg_s"]) for r, t in zip(rows, to_run, strict=True) if t
    } == {("0.930", "6")}
    assert {
        (r["guard_level"], r["ramp_deg_s"]) for r, t in zip(rows, to_run, strict=True) if not t
    } == {("", "6")}


def test_an_aborted_case_is_kept_with_its_roll_and_level_and_the_campaign_goes_on(
    guarded, paper, tmp_path
):
    base, console = guarded
    s = call(base, "GET", "/api/state")[1]
    first = s["next"]
    status, s, _ = post(base, first)
    assert status == 201
    second = s["next"]
    reached = second["phi_deg"] / 2
    status, s, _ = post(base, second, "aborted", aborted_at_phi_deg=reached, note="rotor 3 hot")
    assert status == 201, s
    assert not s["stopped"] and s["last"]["outcome"] == "aborted"
    assert s["last"]["aborted_at_phi_deg"] == reached and s["last"]["guard_level"] == 0.93
    row = next(c for c in s["cases"] if (c["beta_deg"], c["phi_deg"]) == (
        second["beta_deg"], second["phi_deg"]))  # fmt: skip
    assert row["status"] == "done: aborted" and row["aborted_at_phi_deg"] == reached
    # the next case is the campaign's (planning.record: an abort does not stop it)
    plan = make_plan(paper_cases(), ModelZones(paper))
    plan = plan_record(plan, Case(first["beta_deg"], first["phi_deg"]), CaseResult(Outcome.SUCCESS))
    plan = plan_record(
        plan, Case(second["beta_deg"], second["phi_deg"]), CaseResult(Outcome.ABORTED)
    )
    want = plan.to_run()[0].case
    assert (s["next"]["beta_deg"], s["next"]["phi_deg"]) == (want.beta_deg, want.phi_deg)
    assert s["next"]["guard_level"] == 0.93

    # the store, and the file itself after a restart
    recs = console.store.records()
    assert [(r.outcome, r.aborted_at_phi_deg, r.guard_level) for r in recs] == [
        (Outcome.SUCCESS, None, 0.93),
        (Outcome.ABORTED, reached, 0.93),
    ]
    # outcomes.csv: read back by plan --outcomes and by pushsafe learn (a manifest)
    status, text, _ = call(base, "GET", "/api/outcomes.csv")
    rows = list(csv.DictReader(io.StringIO(text)))
    assert [(r["outcome"], r["aborted_at_phi_deg"], r["guard_level"]) for r in rows] == [
        ("success", "", "0.93"),
        ("aborted", f"{reached:g}", "0.93"),
    ]
    f = tmp_path / "outcomes.csv"
    f.write_text(text)
    assert read_outcomes(f)[Case(second["beta_deg"], second["phi_deg"])] is Outcome.ABORTED
    flights = read_flights(f)
    assert flights[1].aborted and flights[1].aborted_at_phi_deg == reached
    assert flights[1].guard_level == 0.93 and not flights[0].aborted
    # the learning built from the store passes them on
    fl = console.campaign.learner._flight(console.store, recs[1], None)
    assert fl.aborted and fl.aborted_at_phi_deg == reached and fl.guard_level == 0.93


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        ({"outcome": "aborted"}, "aborted_at_phi_deg: required"),
        ({"outcome": "aborted", "aborted_at_phi_deg": 99}, "aborted_at_phi_deg = 99 deg"),
        ({"outcome": "aborted", "aborted_at_phi_deg": -1}, "aborted_at_phi_deg = -1 deg"),
        ({"outcome": "aborted", "aborted_at_phi_deg": "3"}, "aborted_at_phi_deg = '3'"),
        ({"outcome": "success", "aborted_at_phi_deg": 2}, "aborted_at_phi_deg: only for"),
        ({"outcome": "abort"}, "outcome = 'abort'; allowed: success, failed, aborted"),
    ],
)
def test_bad_aborted_records_are_one_line_400_naming_the_field(guarded, extra, named):
    base, console = guarded
    n = call(base, "GET", "/api/state")[1]["next"]
    status, doc, _ = post(base, n, **extra)
    assert status == 400 and named in doc["error"] and "\n" not in doc["error"], doc
    assert console.store.history() == []


def test_aborted_needs_a_guard(paper, tmp_path):
    c = open_console(paper, paper_cases(), ModelZones(paper), tmp_path / "u.sqlite", port=0)
    with thread_server(c) as base:
        s = call(base, "GET", "/api/state")[1]
        assert not s["guard"]["on"] and {x["guard_level"] for x in s["cases"]} == {None}
        status, doc, _ = post(base, s["next"], "aborted", aborted_at_phi_deg=1)
        assert status == 400 and "--guard" in doc["error"]
        assert c.store.history() == []


def test_auto_levels_come_from_each_cases_learned_prediction(tmp_path):
    """--guard auto: the cap until something is learned; then each case's level from its
    prediction (GuardSettings.level_for, at 0.001, rounded down), and a record keeps the level
    shown for it."""
    c = open_console(
        ls.BELIEF, paper_cases(), ModelZones(ls.BELIEF), tmp_path / "a.sqlite", port=0,
        headroom=0.05, guard="auto",
    )  # fmt: skip
    with thread_server(c) as base:
        s = settled(base)
        # nothing learned yet: the cap on each case to run, no level on a case not run
        assert {x["guard_level"] for x in s["cases"] if x["status"] == "to run"} == {LEVEL_CAP}
        assert {x["guard_level"] for x in s["cases"] if x["status"] != "to run"} == {None}
        first = s["next"]
        b, f = first["beta_deg"], first["phi_deg"]
        assert post(base, first)[0] == 201
        logs = ls.write_flight(tmp_path / "logs", TRUTH, b, f)
        files = [
            {"name": p.name, "data": base64.b64encode(p.read_bytes()).decode()}
            for p in (logs.wrench, logs.attitude, logs.motors)
        ]
        body = {"beta_deg": b, "phi_deg": f, "files": files}
        assert call(base, "POST", "/api/logs", body, timeout=LEARNS)[0] == 201
        s = settled(base)
        st = c.app.state.runs.latest()
        todo = [Case(x["beta_deg"], x["phi_deg"]) for x in s["cases"] if x["outcome"] not in (
            "success", "failed", "aborted")]  # fmt: skip
        preds = c.campaign.learner.predict(st, todo)
        guard = parse_guard("auto")
        levels = {}
        for x in s["cases"]:
            p = preds.get((x["beta_deg"], x["phi_deg"]))
            if x["outcome"] == "success":
                assert x["guard_level"] == LEVEL_CAP  # as it was flown
                continue
            if x["status"] != "to run":
                assert x["guard_level"] is None
                continue
            want = guard.level_for(p.command_high if p else None, p.command_limit if p else None)
            assert x["guard_level"] == math.floor(want * 1000 + 1e-6) / 1000
            assert x["guard_level"] <= want
            levels[(x["beta_deg"], x["phi_deg"])] = x["guard_level"]
        assert min(levels.values()) < LEVEL_CAP  # learned levels, not the cap everywhere
        nxt = s["next"]
        assert nxt["guard_text"] == f"abort if any motor command > {nxt['guard_level']:g}"
        assert post(base, nxt, "aborted", aborted_at_phi_deg=nxt["phi_deg"])[0] == 201
        assert c.store.records()[-1].guard_level == nxt["guard_level"]


#: The campaign file as pushsafe wrote it before aborts (schema 1).
V1_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE records (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    beta_deg REAL NOT NULL,
    phi_deg REAL NOT NULL,
    outcome TEXT NOT NULL CHECK (outcome IN ('success', 'failed')),
    f_measured_n REAL,
    note TEXT NOT NULL DEFAULT '',
    recorded_at TEXT NOT NULL,
    undone_at TEXT
);
CREATE TABLE log_files (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    record_id INTEGER NOT NULL REFERENCES records (id),
    upload INTEGER NOT NULL,
    name TEXT NOT NULL,
    data BLOB NOT NULL,
    uploaded_at TEXT NOT NULL
);
CREATE TABLE predictions (
    record_id INTEGER PRIMARY KEY REFERENCES records (id),
    prediction TEXT NOT NULL
);
"""


def test_a_file_of_the_schema_before_aborts_opens_and_takes_an_abort(paper, tmp_path):
    db = tmp_path / "old.sqlite"
    cases = paper_cases()
    probe = open_console(paper, cases, ModelZones(paper), tmp_path / "probe.sqlite", port=0)
    fingerprint = probe.campaign.fingerprint()
    probe.store.close()
    probe.sock.close()
    plan = make_plan(cases, ModelZones(paper)).to_run()
    (b1, f1), (b2, f2) = [(pc.case.beta_deg, pc.case.phi_deg) for pc in plan[:2]]
    with sqlite3.connect(db) as con:
        con.executescript(V1_SCHEMA)
        meta = {k: json.dumps(v, sort_keys=True) for k, v in fingerprint.items()}
        meta |= {"schema": "1", "created_at": "2024-01-01T00:00:00.000+00:00"}
        con.executemany("INSERT INTO meta VALUES (?, ?)", list(meta.items()))
        t = "2024-01-01T00:00:01.000+00:00"
        con.executemany(
            "INSERT INTO records (beta_deg, phi_deg, outcome, f_measured_n, note, recorded_at, "
            "undone_at) VALUES (?, ?, ?, ?, ?, ?, ?)",
            [
                (b1, f1, "success", 1.5, "kept", t, None),
                (b2, f2, "failed", None, "undone later", t, t),  # undone: history only
            ],
        )
        con.execute(
            "INSERT INTO log_files (record_id, upload, name, data, uploaded_at) "
            "VALUES (1, 1, 'wrench.csv', ?, ?)",
            (b"t,fx\n", t),
        )
        con.execute("INSERT INTO predictions VALUES (1, ?)", ('{"command": 0.5}',))
    c = open_console(paper, cases, ModelZones(paper), db, port=0, guard=0.9)  # migrated as it opens
    try:
        recs = c.store.records()
        assert [(r.id, r.outcome, r.note, r.aborted_at_phi_deg, r.guard_level) for r in recs] == [
            (1, Outcome.SUCCESS, "kept", None, None)
        ]
        hist = c.store.history()
        assert [h["id"] for h in hist] == [1, 2] and hist[1]["undone_at"] == t
        assert c.store.uploads() == {1: 1} and c.store.log_files(1)[0].data == b"t,fx\n"
        assert c.store.predictions() == {1: {"command": 0.5}}
        new = c.store.add(b2, f2, Outcome.ABORTED, aborted_at_phi_deg=f2 / 2, guard_level=0.9)
        assert new.id == 3  # the ids go on after the undone one
    finally:
        c.store.close()
        c.sock.close()
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()[0] == str(
            SCHEMA_VERSION
        )
        sql = con.execute("SELECT sql FROM sqlite_master WHERE name = 'records'").fetchone()[0]
        assert "'aborted'" in sql
        assert [r[0] for r in con.execute("SELECT name FROM sqlite_master")].count(
            "records_v2"
        ) == 0
    again = RigStore(db, fingerprint)  # opens as it is now, nothing more to migrate
    try:
        assert [r.outcome for r in again.records()] == [Outcome.SUCCESS, Outcome.ABORTED]
    finally:
        again.close()


def test_logs_of_an_aborted_push_may_hold_short_of_phi0_not_beyond_the_roll_reached():
    """The mis-filed-upload rule for an abort: its contact roll is at most the roll it reached
    (plus the tolerance), not phi0; a success with the same logs is another case's."""
    from types import SimpleNamespace

    from pushsafe.learn import Flight
    from pushsafe.rig.learning import LogMisfiled, check_case

    def flight(outcome, roll, reached=None):
        w = SimpleNamespace(kind="contact", phi0_deg=roll)
        return Flight(60, 15, outcome, windows=(w,), aborted_at_phi_deg=reached, guard_level=0.9)

    check_case(flight(Outcome.ABORTED, 9.0, reached=9.0))  # held at 9 deg of phi0 = 15
    with pytest.raises(LogMisfiled, match="another case's"):
        check_case(flight(Outcome.SUCCESS, 9.0))
    with pytest.raises(LogMisfiled, match="another case's"):
        check_case(flight(Outcome.ABORTED, 20.0, reached=9.0))  # beyond phi0 and the roll reached
