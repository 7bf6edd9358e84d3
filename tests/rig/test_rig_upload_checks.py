"""What an upload must be to be kept: every file read by its reader, the logs the named case's,
and the page told where they went and which of a case's uploads is used."""

from __future__ import annotations

import base64
import os
import sqlite3
import sys
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("uvicorn", reason="the rig console needs pushsafe[rig]")

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/learnsynth.py

import learnsynth as ls  # noqa: E402
from rigserver import call, thread_server  # noqa: E402

from pushsafe.planning import Case  # noqa: E402
from pushsafe.rig import open_console  # noqa: E402
from pushsafe.rig.learning import roll_tolerance  # noqa: E402
from pushsafe.zones import ModelZones  # noqa: E402

TRUTH = ls.truth(scale=0.85, k=0.3, c=0.008)
#: three cases in the paper's order: two at phi0 = 5 deg, one at 10 deg
CASES = [Case(90, 5), Case(80, 5), Case(90, 10)]


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


def files_of(folder: Path, beta, phi, seed=0) -> list[dict]:
    logs = ls.write_flight(folder, TRUTH, beta, phi, seed=seed)
    return [{"name": p.name, "data": b64(p.read_bytes())} for p in (logs.wrench, logs.attitude,
                                                                    logs.motors)]  # fmt: skip


def record(base, beta, phi):
    body = {"beta_deg": beta, "phi_deg": phi, "outcome": "success"}
    status, doc, _ = call(base, "POST", "/api/outcomes", body)
    assert status == 201, doc
    return doc


def upload(base, beta, phi, files):
    return call(base, "POST", "/api/logs", {"beta_deg": beta, "phi_deg": phi, "files": files})


def kept_rows(db) -> list[tuple]:
    with sqlite3.connect(db) as con:
        return con.execute("SELECT record_id, upload, name FROM log_files ORDER BY id").fetchall()


@pytest.fixture
def console(paper, tmp_path):
    return open_console(paper, CASES, ModelZones(paper), tmp_path / "c.sqlite", port=0)


@pytest.fixture
def base(console):
    with thread_server(console) as url:
        yield url


def test_a_file_no_reader_can_parse_is_400_naming_it_and_nothing_is_kept(base, console, tmp_path):
    """F5: a lone wrench.csv of random bytes was never read (no attitude: no windows) and kept."""
    record(base, 90, 5)
    noise = os.urandom(5000)
    good = files_of(tmp_path / "g", 90, 5)
    for files, named in (
        ([{"name": "wrench.csv", "data": b64(noise)}], "wrench.csv"),
        ([{"name": "attitude.csv", "data": b64(noise)}], "attitude.csv"),
        ([{"name": "motors.csv", "data": b64(noise)}], "motors.csv"),
        ([{"name": "flight.ulg", "data": b64(noise)}], "flight.ulg"),
        ([{"name": "episode.mcap", "data": b64(noise)}], "episode.mcap"),
        ([good[0], {"name": "motors.csv", "data": b64(noise)}], "motors.csv"),  # wrench fine
        ([{"name": "attitude.csv", "data": b64(b"time_s,qw\n0,1\n")}], "attitude.csv"),
    ):
        status, doc, _ = upload(base, 90, 5, files)
        assert status == 400, (named, doc)
        line = doc["error"]
        assert named in line and "\n" not in line and "pushsafe-rig-logs" not in line, line
    assert console.store.uploads() == {} and kept_rows(console.store.path) == []
    # a lone wrench record that reads is a usable log: kept (its outcome alone is learned from)
    status, doc, _ = upload(base, 90, 5, good[:1])
    assert status == 201, doc
    assert [n for _, _, n in kept_rows(console.store.path)] == ["wrench.csv"]


def test_logs_of_another_case_are_409_naming_the_case_and_the_roll(base, console, tmp_path):
    """F2, the server's side: logs whose roll in contact is far from the case's phi0 are
    another case's (a page that kept its old choice filed them so); nothing is kept."""
    for c in CASES:
        record(base, c.beta_deg, c.phi_deg)
    five = files_of(tmp_path / "five", 90, 5)
    status, doc, _ = upload(base, 90, 10, five)
    assert status == 409, doc
    line = doc["error"]
    assert "case (90, 10)" in line and "phi0 = 10 deg" in line and "5.0 deg" in line, line
    assert "(90, 5), (80, 5)" in line and "max(3 deg, 20 % of phi0)" in line, line
    assert kept_rows(console.store.path) == []
    # the same logs for a case at their roll are kept (the roll cannot tell beta)
    assert upload(base, 90, 5, five)[0] == 201
    assert upload(base, 90, 10, files_of(tmp_path / "ten", 90, 10))[0] == 201
    # a flight that holds its case is within a few tenths: the rule's margin
    assert roll_tolerance(5) == roll_tolerance(15) == 3.0 and roll_tolerance(30) == 6.0


def test_the_answer_says_where_an_upload_went_and_which_is_used(base, console, tmp_path):
    record(base, 90, 5)
    status, doc, _ = upload(base, 90, 5, files_of(tmp_path / "a", 90, 5))
    assert status == 201
    assert doc["upload"] == {
        "id": 1, "record_id": 1, "beta_deg": 90.0, "phi_deg": 5.0,
        "files": ["wrench.csv", "attitude.csv", "motors.csv"],
        "of_case": 1, "uploads_of_case": 1, "used": True,
    }  # fmt: skip
    record(base, 80, 5)
    second = files_of(tmp_path / "b", 90, 5, seed=1)[:2]
    status, doc, _ = upload(base, 90, 5, second)
    assert status == 201
    u = doc["upload"]
    assert (u["id"], u["record_id"], u["of_case"], u["uploads_of_case"], u["used"]) == (
        2, 1, 2, 2, True
    )  # fmt: skip
    rows = {(p["beta_deg"], p["phi_deg"]): p for p in doc["predictions"] if p["flown"]}
    assert rows[(90, 5)]["uploads"] == 2 and rows[(90, 5)]["upload_used"] == 2
    assert rows[(90, 5)]["upload_id"] == 2 and rows[(90, 5)]["logs"] == ["wrench.csv",
                                                                          "attitude.csv"]  # fmt: skip
    assert rows[(80, 5)]["uploads"] == 0 and rows[(80, 5)]["upload_used"] is None
    assert console.store.upload_history() == {1: [1, 2]}
