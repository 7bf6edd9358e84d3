"""How ``pushsafe rig`` stops as a process: SIGTERM like Ctrl-C, Ctrl-C while it learns from
an upload, ``kill -9`` mid-learn (the next console learns again from the file), and the log
copies a ``kill -9`` leaves (swept at the next start, never a live console's)."""

from __future__ import annotations

import base64
import signal
import sqlite3
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("uvicorn", reason="the rig console needs pushsafe[rig]")

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/learnsynth.py

import learnsynth as ls  # noqa: E402
from rigserver import RigProcess, call, settled  # noqa: E402

TRUTH = ls.truth(scale=0.85, k=0.3, c=0.008)
LEARNS = 180  # s: one request that learns (seconds; more on a loaded test machine)


def copies(tmp: Path) -> list[str]:
    return sorted(p.name for p in tmp.glob("pushsafe-rig-logs-*"))


def record_and_upload(rig: RigProcess, folder: Path, timeout: float = LEARNS):
    """Record the next case (success) and upload its logs; the upload's answer."""
    s = call(rig.url, "GET", "/api/state", timeout=timeout)[1]
    b, f = s["next"]["beta_deg"], s["next"]["phi_deg"]
    body = {"beta_deg": b, "phi_deg": f, "outcome": "success"}
    assert call(rig.url, "POST", "/api/outcomes", body, timeout=timeout)[0] == 201
    logs = ls.write_flight(folder, TRUTH, b, f)
    files = [
        {"name": p.name, "data": base64.b64encode(p.read_bytes()).decode()}
        for p in (logs.wrench, logs.attitude, logs.motors)
    ]
    body = {"beta_deg": b, "phi_deg": f, "files": files}
    return call(rig.url, "POST", "/api/logs", body, timeout=timeout)


def kept(db: Path) -> int:
    with sqlite3.connect(db) as con:
        return con.execute("SELECT COUNT(DISTINCT upload) FROM log_files").fetchone()[0]


def test_sigterm_stops_like_ctrl_c_and_leaves_no_copies(tmp_path):
    """F14: SIGTERM killed the console (rc -15) and left its log copies in the temp folder."""
    tmp, db = tmp_path / "tmp", tmp_path / "c.sqlite"
    tmp.mkdir()
    rig = RigProcess("--db", str(db), tmp=tmp)
    try:
        assert record_and_upload(rig, tmp_path / "logs")[0] == 201
        assert len(copies(tmp)) == 1
    except BaseException:
        rig.kill()
        raise
    rc, err, took = rig.signal(signal.SIGTERM)
    assert rc == 143, (rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0] == (
        f"pushsafe rig: stopped (SIGTERM); every record and upload it acknowledged is in {db}"
    )
    assert copies(tmp) == [] and kept(db) == 1


def test_kill_9_copies_are_swept_at_the_next_start_but_not_a_live_consoles(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    legacy = tmp / "pushsafe-rig-logs-k2j4h5g6"  # an older console's: its owner cannot be told
    legacy.mkdir()
    live = RigProcess("--db", str(tmp_path / "live.sqlite"), tmp=tmp)
    dead = RigProcess("--db", str(tmp_path / "dead.sqlite"), tmp=tmp)
    try:
        assert record_and_upload(live, tmp_path / "a")[0] == 201
        live_copies = set(copies(tmp)) - {legacy.name}
        assert record_and_upload(dead, tmp_path / "b")[0] == 201
        dead_copies = set(copies(tmp)) - live_copies - {legacy.name}
        assert len(live_copies) == len(dead_copies) == 1
        assert str(dead.proc.pid) in next(iter(dead_copies))  # the owner's PID in its name
        dead.kill()  # kill -9: no clean-up
        assert set(copies(tmp)) == live_copies | dead_copies | {legacy.name}
        again = RigProcess("--db", str(tmp_path / "dead.sqlite"), tmp=tmp)  # a restart sweeps
        try:
            assert set(copies(tmp)) == live_copies | {legacy.name}
            s = call(again.url, "GET", "/api/state")[1]
            assert s["records"] == 1 and s["predictions"][0]["uploads"] == 1  # kept in the db
        finally:
            again.stop()
        assert call(live.url, "GET", "/api/state")[0] == 200  # the live console untouched
    finally:
        live.stop()
        if dead.proc.poll() is None:
            dead.kill()
    assert copies(tmp) == [legacy.name]


def upload_case(rig: RigProcess, folder: Path, outcome: str = "success"):
    """Record the next case and upload its logs; ``(case, the upload's answer)``."""
    s = call(rig.url, "GET", "/api/state", timeout=LEARNS)[1]
    b, f = s["next"]["beta_deg"], s["next"]["phi_deg"]
    body = {"beta_deg": b, "phi_deg": f, "outcome": outcome}
    assert call(rig.url, "POST", "/api/outcomes", body, timeout=LEARNS)[0] == 201
    logs = ls.write_flight(folder, TRUTH, b, f)
    files = [
        {"name": p.name, "data": base64.b64encode(p.read_bytes()).decode()}
        for p in (logs.wrench, logs.attitude, logs.motors)
    ]
    body = {"beta_deg": b, "phi_deg": f, "files": files}
    return (b, f), call(rig.url, "POST", "/api/logs", body, timeout=LEARNS)


def test_ctrl_c_while_an_upload_learns_stops_at_once_and_loses_nothing(tmp_path):
    """SIGINT while the console learns from an upload: the console exited only after the
    learning (seconds); now the upload is answered 201 once kept, before the learning (which
    runs in the background: the answer says so), and the process exits at once."""
    tmp, db = tmp_path / "tmp", tmp_path / "c.sqlite"
    tmp.mkdir()
    rig = RigProcess("--db", str(db), "--headroom", "0.05", tmp=tmp)
    try:
        _, (status, doc, _) = upload_case(rig, tmp_path / "logs")
        assert status == 201, doc
        assert doc["learning"]["running"] and kept(db) == 1  # kept; the learning under way
    except BaseException:
        rig.kill()
        raise
    rc, err, took = rig.signal(signal.SIGINT, within=LEARNS)
    assert rc == 130, (rc, err)
    assert took < 2.5, f"took {took:.1f} s to stop"
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith(
        "pushsafe rig: stopped (Ctrl-C)"
    ), err
    assert kept(db) == 1 and copies(tmp) == []


def test_a_record_waiting_on_the_learning_is_503_at_once_when_stopped(tmp_path):
    """A record waits for the learning under way (it is checked against it); SIGTERM then
    answers it 503 at once, saying nothing was recorded, and the console exits 143."""
    tmp, db = tmp_path / "tmp", tmp_path / "c.sqlite"
    tmp.mkdir()
    rig = RigProcess("--db", str(db), "--headroom", "0.05", tmp=tmp)
    answer = {}
    try:
        _, (status, doc, _) = upload_case(rig, tmp_path / "logs")
        assert status == 201 and doc["learning"]["running"], doc
        nxt = doc["next"]  # as the page shows it while learning
        body = {"beta_deg": nxt["beta_deg"], "phi_deg": nxt["phi_deg"], "outcome": "success"}

        def send():
            answer["got"] = call(rig.url, "POST", "/api/outcomes", body, timeout=LEARNS)

        t = threading.Thread(target=send)
        t.start()
        time.sleep(0.2)  # the record is sent (it waits on the learning, about a second)
    except BaseException:
        rig.kill()
        raise
    rc, err, took = rig.signal(signal.SIGTERM, within=LEARNS)
    t.join(timeout=30)
    assert rc == 143, (rc, err)
    assert took < 2.5, f"took {took:.1f} s to stop"
    status, doc, _ = answer["got"]
    with sqlite3.connect(db) as con:
        n = con.execute("SELECT COUNT(*) FROM records").fetchone()[0]
    if status == 201:  # the learning was done before the record came: it is recorded
        assert n == 2
    else:
        assert status == 503 and doc["error"].startswith("not recorded: "), (status, doc)
        assert "stopping" in doc["error"] and n == 1
    assert kept(db) == 1 and copies(tmp) == []


def test_kill_9_mid_learn_loses_no_upload_and_the_restart_learns_from_it(tmp_path):
    """kill -9 while the console learns from an acknowledged upload: the next console lists
    the upload and learns from it (in the background, from the file)."""
    tmp, db = tmp_path / "tmp", tmp_path / "c.sqlite"
    tmp.mkdir()
    rig = RigProcess("--db", str(db), "--headroom", "0.05", tmp=tmp)
    try:
        (b, f), (status, doc, _) = upload_case(rig, tmp_path / "logs")
        assert status == 201 and doc["learning"]["running"], doc
        upload_id = doc["upload"]["id"]
    finally:
        rig.kill()  # kill -9 right after the acknowledgement: mid-learn, nothing flushed
    again = RigProcess("--db", str(db), "--headroom", "0.05", tmp=tmp)
    try:
        s = call(again.url, "GET", "/api/state", timeout=LEARNS)[1]
        p = next(p for p in s["predictions"] if p["flown"])
        assert (p["beta_deg"], p["phi_deg"]) == (b, f)
        assert p["uploads"] == 1 and p["upload_id"] == upload_id  # listed at once
        assert p["logs"] == ["wrench.csv", "attitude.csv", "motors.csv"]
        s = settled(again.url)
        assert s["learned"] is not None and s["learned"]["flights"] == 1
        p = next(p for p in s["predictions"] if p["flown"])
        # learned from the upload's logs: the measured command is the truth's at the case
        assert p["measured_max_command"] == pytest.approx(ls.commands(TRUTH, b, f).max(), abs=0.01)
        q = s["learned"]["max_per_rotor"]
        assert q["low"] <= TRUTH.t_max <= q["high"]
    finally:
        again.stop()
    assert copies(tmp) == []
