"""How ``pushsafe rig`` stops as a process: SIGTERM like Ctrl-C, Ctrl-C while an upload is
learning, and the log copies a ``kill -9`` leaves (swept at the next start, never a live
console's)."""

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
from rigserver import RigProcess, call  # noqa: E402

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


def test_ctrl_c_while_an_upload_learns_stops_at_once_and_loses_nothing(tmp_path):
    """SIGINT during the learning after an upload: the console exited only after the learning
    (seconds) and answered 201; now the upload, kept before the learning, is answered 503
    saying so, and the process exits at once."""
    tmp, db = tmp_path / "tmp", tmp_path / "c.sqlite"
    tmp.mkdir()
    rig = RigProcess("--db", str(db), "--headroom", "0.05", tmp=tmp)
    answer = {}
    try:
        s = call(rig.url, "GET", "/api/state", timeout=LEARNS)[1]
        first = s["next"]
        b, f = first["beta_deg"], first["phi_deg"]
        body = {"beta_deg": b, "phi_deg": f, "outcome": "success"}
        assert call(rig.url, "POST", "/api/outcomes", body, timeout=LEARNS)[0] == 201
        logs = ls.write_flight(tmp_path / "logs", TRUTH, b, f)
        files = [
            {"name": p.name, "data": base64.b64encode(p.read_bytes()).decode()}
            for p in (logs.wrench, logs.attitude, logs.motors)
        ]

        def send():
            body = {"beta_deg": b, "phi_deg": f, "files": files}
            answer["got"] = call(rig.url, "POST", "/api/logs", body, timeout=LEARNS)

        t = threading.Thread(target=send)
        t.start()
        deadline = time.monotonic() + LEARNS
        while kept(db) == 0:  # committed: the learning from it starts now (seconds)
            assert time.monotonic() < deadline and t.is_alive()
            time.sleep(0.02)
        time.sleep(0.3)
    except BaseException:
        rig.kill()
        raise
    rc, err, took = rig.signal(signal.SIGINT, within=LEARNS)
    t.join(timeout=30)
    assert rc == 130, (rc, err)
    assert took < 2.5, f"took {took:.1f} s to stop"
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith(
        "pushsafe rig: stopped (Ctrl-C)"
    ), err
    status, doc, _ = answer["got"]
    assert status == 503, (status, doc)  # answered mid-learn, not after it
    assert "are kept in" in doc["error"] and "stopping" in doc["error"], doc
    assert kept(db) == 1 and copies(tmp) == []
