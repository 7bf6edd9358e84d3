"""The rig console: store, plan and stop rule over HTTP, bad input, safety, kill -9 and resume."""

from __future__ import annotations

import http.client
import ipaddress
import os
import socket
import sqlite3
import threading
import time

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("uvicorn", reason="the rig console needs pushsafe[rig]")

from rigserver import RigProcess, call, fill, thread_server  # noqa: E402

from pushsafe.cli import main  # noqa: E402
from pushsafe.errors import PushsafeError  # noqa: E402
from pushsafe.planning import make_plan, paper_cases, read_outcomes  # noqa: E402
from pushsafe.platform import load_platform  # noqa: E402
from pushsafe.rig import open_console  # noqa: E402
from pushsafe.zones import ModelZones, Zone, ZoneSettings, read_zone_table  # noqa: E402

TOKEN = "a-token-of-twenty-chars"


@pytest.fixture
def console(paper, tmp_path):
    return open_console(paper, paper_cases(), ModelZones(paper), tmp_path / "c.sqlite", port=0)


@pytest.fixture
def base(console):
    with thread_server(console) as url:
        yield url


def record(base, case, outcome="success", **extra):
    body = {"beta_deg": case["beta_deg"], "phi_deg": case["phi_deg"], "outcome": outcome}
    body.update(extra)
    return call(base, "POST", "/api/outcomes", body)


def test_state_is_the_plan_with_setpoints(base, paper):
    status, s, headers = call(base, "GET", "/api/state")
    assert status == 200
    assert "default-src 'none'" in headers["content-security-policy"]
    plan = make_plan(paper_cases(), ModelZones(paper))
    assert [(c["beta_deg"], c["phi_deg"]) for c in s["cases"]] == [
        (pc.case.beta_deg, pc.case.phi_deg) for pc in plan.cases
    ]
    for c in s["cases"]:
        assert {"beta_deg", "phi_deg", "zone", "risk", "order", "status", "outcome"} <= set(c)
    first = plan.to_run()[0]
    n = s["next"]
    assert (n["beta_deg"], n["phi_deg"]) == (first.case.beta_deg, first.case.phi_deg)
    assert n["phi_ref_deg"] == n["phi_deg"]
    assert n["alpha_deg"] == pytest.approx(n["beta_deg"] - n["phi_deg"])
    # the set-points balance: rotor thrusts add up to T_sum, and f_e is the design force
    assert sum(n["rotor_thrust_n"]) == pytest.approx(n["t_sum_n"])
    from pushsafe.design import design

    again = design(paper, n["beta_deg"], n["f_e_n"])
    assert again.phi_deg == pytest.approx(n["phi_deg"])
    assert s["stopped"] is False and s["records"] == 0


def test_setpoints_follow_the_consoles_zone_settings(paper, tmp_path):
    """The console's settings reach its set-points and its page: the printed model's rotors."""
    from pushsafe.design import design_at_roll

    zs = ZoneSettings(eta=0.8, model="paper", rotors="outer")
    c = open_console(paper, paper_cases(), zs.zone_source(paper), tmp_path / "z.sqlite",
                     settings=zs, port=0)  # fmt: skip
    with thread_server(c) as url:
        s = call(url, "GET", "/api/state")[1]
    assert s["settings"] == zs.to_dict()
    n = s["next"]
    want = design_at_roll(paper, n["beta_deg"], n["phi_deg"], zs)
    assert n["rotor_thrust_n"] == list(want.rotor_thrust_n)
    assert n["model_zone"] == want.zone.value
    other = design_at_roll(paper, n["beta_deg"], n["phi_deg"])  # the default (consistent) model
    assert n["rotor_thrust_n"] != pytest.approx(list(other.rotor_thrust_n), rel=1e-6)


def test_records_follow_the_plan_and_the_stop_rule(base):
    s = call(base, "GET", "/api/state")[1]
    seen = []
    while s["next"] is not None and s["next"]["zone"] == "safe":
        nxt = s["next"]
        status, s, _ = record(base, nxt, f_measured_n=1.5, note="fine")
        assert status == 201
        seen.append((nxt["beta_deg"], nxt["phi_deg"]))
        # the same case again is stale: 409, nothing written
        again = record(base, nxt)
        assert again[0] == 409 and "not to be run now" in again[1]["error"]
    crit = s["next"]
    assert crit["zone"] == "critical"
    status, s, _ = record(base, crit, outcome="failed", note="rotor 2 saturated")
    assert status == 201 and s["stopped"] is True and s["next"] is None
    by = {(c["beta_deg"], c["phi_deg"]): c for c in s["cases"]}
    assert by[(crit["beta_deg"], crit["phi_deg"])]["outcome"] == "failed"
    riskier = [
        c for c in s["cases"] if c["zone"] == "critical" and c["outcome"] == "not_run_stopped"
    ]
    assert riskier, "the cases after a failed critical case are not run"
    for c in riskier:
        assert c["risk"] >= crit["risk"]
    # a stopped campaign takes no more records
    assert record(base, riskier[0])[0] == 409
    assert len(seen) == s["records"] - 1


def test_undo_restores_the_state_and_keeps_history(base, console):
    s0 = call(base, "GET", "/api/state")[1]
    assert call(base, "DELETE", "/api/outcomes/last")[0] == 409
    s1 = record(base, s0["next"])[1]
    s2 = record(base, s1["next"], outcome="failed")[1]
    assert s2["stopped"]
    status, back, _ = call(base, "DELETE", "/api/outcomes/last")
    assert status == 200 and back["cases"] == s1["cases"] and back["next"] == s1["next"]
    back0 = call(base, "DELETE", "/api/outcomes/last")[1]
    assert back0["cases"] == s0["cases"]
    hist = console.store.history()
    assert len(hist) == 2 and all(h["undone_at"] for h in hist)


@pytest.mark.parametrize(
    "body",
    [
        {"phi_deg": 5, "outcome": "success"},
        {"beta_deg": "90", "phi_deg": 5, "outcome": "success"},
        {"beta_deg": True, "phi_deg": 5, "outcome": "success"},
        {"beta_deg": 90, "phi_deg": 5, "outcome": "maybe"},
        {"beta_deg": 90, "phi_deg": 5, "outcome": "success", "f_measured_n": -1},
        {"beta_deg": 90, "phi_deg": 5, "outcome": "success", "f_measured_n": "3 N"},
        {"beta_deg": 90, "phi_deg": 5, "outcome": "success", "note": "a\nb"},
        {"beta_deg": 90, "phi_deg": 5, "outcome": "success", "note": "x" * 501},
        {"beta_deg": 90, "phi_deg": 5, "outcome": "success", "pilot": "me"},
        [90, 5, "success"],
    ],
)
def test_bad_records_are_400_and_write_nothing(base, console, body):
    status, doc, _ = call(base, "POST", "/api/outcomes", body)
    assert status == 400 and isinstance(doc["error"], str) and doc["error"]
    assert console.store.history() == []


def test_non_json_and_foreign_writes_are_refused(base, console):
    assert call(base, "POST", "/api/outcomes", raw=b"{not json")[0] == 400
    st = call(
        base, "POST", "/api/outcomes", raw=b'{"a": 1}', headers={"Content-Type": "text/plain"}
    )
    assert st[0] == 400 and "application/json" in st[1]["error"]
    s = call(base, "GET", "/api/state")[1]
    body = {
        "beta_deg": s["next"]["beta_deg"],
        "phi_deg": s["next"]["phi_deg"],
        "outcome": "success",
    }
    foreign = call(base, "POST", "/api/outcomes", body, headers={"Origin": "http://evil.example"})
    assert foreign[0] == 403
    assert call(base, "GET", "/api/state", headers={"Host": "evil.example"})[0] == 400
    assert console.store.history() == []


def test_concurrent_records_of_one_case_write_once(base, console):
    nxt = call(base, "GET", "/api/state")[1]["next"]
    codes = []

    def go():
        codes.append(record(base, nxt)[0])

    threads = [threading.Thread(target=go) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(codes) == [201] + [409] * 5
    assert len(console.store.records()) == 1


def test_outcomes_csv_replays_to_the_same_plan(base, paper, tmp_path):
    s = call(base, "GET", "/api/state")[1]
    for _ in range(3):
        s = record(base, s["next"], note='with, a "comma"')[1]
    status, text, headers = call(base, "GET", "/api/outcomes.csv")
    assert status == 200 and headers["content-type"].startswith("text/csv")
    f = tmp_path / "o.csv"
    f.write_text(text)
    plan = make_plan(paper_cases(), ModelZones(paper), read_outcomes(f))
    assert [pc.to_dict()["status"] for pc in plan.cases] == [c["status"] for c in s["cases"]]
    code = main(["plan", "--outcomes", str(f), "--format", "json"])
    assert code == 0


def test_token_guards_every_request(paper, tmp_path):
    with pytest.raises(PushsafeError, match="--token"):
        open_console(paper, paper_cases(), ModelZones(paper), tmp_path / "t.sqlite", host="0.0.0.0")
    with pytest.raises(PushsafeError, match="at least 16"):
        open_console(
            paper, paper_cases(), ModelZones(paper), tmp_path / "t.sqlite", port=0, token="short"
        )
    c = open_console(
        paper, paper_cases(), ModelZones(paper), tmp_path / "t.sqlite", port=0, token=TOKEN
    )
    good = {"X-Pushsafe-Token": TOKEN}
    with thread_server(c) as base:
        # reads need it too: the state and the records (notes included) are the campaign's
        for path in ("/api/state", "/api/outcomes.csv"):
            status, doc, _ = call(base, "GET", path)
            assert status == 401 and "token" in doc["error"]
            assert call(base, "GET", path, headers={"X-Pushsafe-Token": "x" * 20})[0] == 401
        nxt = call(base, "GET", "/api/state", headers=good)[1]["next"]
        assert record(base, nxt)[0] == 401
        body = {"beta_deg": nxt["beta_deg"], "phi_deg": nxt["phi_deg"], "outcome": "success"}
        wrong = call(base, "POST", "/api/outcomes", body, headers={"X-Pushsafe-Token": "x" * 20})
        assert wrong[0] == 401
        ok = call(base, "POST", "/api/outcomes", body | {"note": "secret"}, headers=good)
        assert ok[0] == 201
        assert call(base, "DELETE", "/api/outcomes/last")[0] == 401
        status, text, _ = call(base, "GET", "/api/outcomes.csv", headers=good)
        assert status == 200 and "secret" in text
        # the page itself holds no campaign data: it loads without the token, to ask for it
        for path in ("/", "/app.js", "/style.css"):
            assert call(base, "GET", path)[0] == 200
        assert len(c.store.records()) == 1


def test_off_loopback_any_host_needs_the_token_and_the_link_reaches_it(tmp_path):
    rig = RigProcess("--db", str(tmp_path / "o.sqlite"), "--host", "0.0.0.0", "--token", TOKEN)
    try:
        assert rig.token == TOKEN
        host = rig.url.split("://")[1].rsplit(":", 1)[0]
        if len(rig.lines) > 1:  # no outward address found: the reason is printed
            assert "no outward address" in rig.lines[0] and host == socket.gethostname()
        else:
            assert host != "0.0.0.0" and not ipaddress.ip_address(host).is_loopback
            with socket.socket() as s:  # an address of this machine: it can be bound here
                s.bind((host, 0))
        assert "listening on 0.0.0.0" in rig.lines[-1]
        good = {"X-Pushsafe-Token": TOKEN}
        for path in ("/api/state", "/api/outcomes.csv"):
            for h in ({}, {"Host": "evil.example"}, {"Host": "127.0.0.1"}):
                assert call(rig.url, "GET", path, headers=h)[0] == 401
                assert call(rig.url, "GET", path, headers=h | good)[0] == 200
        nxt = call(rig.url, "GET", "/api/state", headers=good)[1]["next"]
        assert record(rig.url, nxt)[0] == 401
    finally:
        rig.stop()


def test_outward_host(monkeypatch):
    from pushsafe.rig import app

    assert app.outward_host("127.0.0.1") == ("127.0.0.1", None)
    assert app.outward_host("192.0.2.7") == ("192.0.2.7", None)
    addr, note = app.outward_host("0.0.0.0")
    if note is None:
        assert not ipaddress.ip_address(addr).is_loopback
        with socket.socket() as s:
            s.bind((addr, 0))

    # no route out and a host name that resolves to loopback only: the name, and why
    class NoRoute(socket.socket):
        def connect(self, address):
            raise OSError("Network is unreachable")

    loop = [(socket.AF_INET, socket.SOCK_STREAM, 6, "", ("127.0.1.1", 0))]
    monkeypatch.setattr(app.socket, "socket", NoRoute)
    monkeypatch.setattr(app.socket, "getaddrinfo", lambda *a, **k: loop)
    name, why = app.outward_host("0.0.0.0")
    assert name == socket.gethostname() and "no outward address" in why
    monkeypatch.setattr(
        app.socket, "getaddrinfo", lambda *a, **k: loop + [(2, 1, 6, "", ("10.1.2.3", 0))]
    )
    assert app.outward_host("0.0.0.0") == ("10.1.2.3", None)


def test_a_later_case_while_an_earlier_one_is_next_is_409(base, console):
    """The next-case rule: only the plan's next case, not any case still to run."""

    def todo():
        s = call(base, "GET", "/api/state")[1]
        return s, [c for c in s["cases"] if c["status"] == "to run"]

    s, left = todo()
    assert (left[0]["beta_deg"], left[0]["phi_deg"]) == (
        s["next"]["beta_deg"],
        s["next"]["phi_deg"],
    )
    for later in (left[1], left[-1]):
        status, doc, _ = record(base, later)
        assert status == 409 and "the next case is" in doc["error"]
    assert console.store.history() == []
    record(base, left[0])
    record(base, left[1])
    # a page that still shows the third case after another client undid the second
    assert call(base, "DELETE", "/api/outcomes/last")[0] == 200
    status, doc, _ = record(base, left[2])
    assert status == 409 and "the next case is" in doc["error"]
    assert [(r.beta_deg, r.phi_deg) for r in console.store.records()] == [
        (left[0]["beta_deg"], left[0]["phi_deg"])
    ]


@pytest.mark.parametrize(
    "raw",
    [
        b'{"beta_deg": B, "phi_deg": P, "outcome": "success", "note": "\\ud800"}',
        b'{"beta_deg": B, "phi_deg": P, "outcome": "success", "note": "ok \\udfff then"}',
        b'{"beta_deg": B, "phi_deg": P, "outcome": "success", "\\ud800": 1}',
    ],
)
def test_a_lone_surrogate_is_400_not_500(base, console, raw):
    n = call(base, "GET", "/api/state")[1]["next"]
    raw = raw.replace(b"B", str(n["beta_deg"]).encode()).replace(b"P", str(n["phi_deg"]).encode())
    status, doc, _ = call(
        base, "POST", "/api/outcomes", raw=raw, headers={"Content-Type": "application/json"}
    )
    assert status == 400 and "surrogate" in doc["error"]
    assert console.store.history() == []
    # a real character written as a surrogate pair is text, and is kept
    ok = raw.replace(b"\\ud800", b"\\ud83d\\ude00").replace(b"\\udfff", b"\\ud83d\\ude00")
    if b'"note"' in ok:
        status, doc, _ = call(
            base, "POST", "/api/outcomes", raw=ok, headers={"Content-Type": "application/json"}
        )
        assert status == 201 and "\U0001f600" in doc["last"]["note"]


def test_a_db_for_another_campaign_is_refused(paper, tmp_path):
    db = tmp_path / "c.sqlite"
    c = open_console(paper, paper_cases(), ModelZones(paper), db, port=0)
    c.store.close()
    c.sock.close()
    heavier = load_platform("x500-paper")
    from dataclasses import replace

    heavier = replace(heavier, mass=heavier.mass + 0.5)
    with pytest.raises(PushsafeError, match="another platform"):
        open_console(heavier, paper_cases(), ModelZones(heavier), db, port=0)
    with pytest.raises(PushsafeError, match="other cases"):
        open_console(paper, paper_cases()[:5], ModelZones(paper), db, port=0)
    with pytest.raises(PushsafeError, match="other zones"):
        open_console(paper, paper_cases(), read_zone_table("paper"), db, port=0)
    junk = tmp_path / "junk.sqlite"
    junk.write_text("not a database, just text\n" * 10)
    with pytest.raises(PushsafeError, match="not a pushsafe campaign database"):
        open_console(paper, paper_cases(), ModelZones(paper), junk, port=0)
    with pytest.raises(PushsafeError, match="does not exist"):
        open_console(paper, paper_cases(), ModelZones(paper), tmp_path / "no" / "c.sqlite", port=0)


def test_the_file_is_wal_and_records_are_durable(console, base):
    s = call(base, "GET", "/api/state")[1]
    record(base, s["next"])
    with sqlite3.connect(console.store.path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert db.execute("SELECT COUNT(*) FROM records").fetchone()[0] == 1


@pytest.mark.slow
def test_kill_9_loses_no_acknowledged_record_and_restart_resumes(tmp_path):
    db = str(tmp_path / "k.sqlite")
    cases = tmp_path / "many.csv"  # enough safe cases that the client never runs out
    cases.write_text("beta_deg,phi_deg\n" + "".join(f"90,{k / 10:g}\n" for k in range(1, 151)))
    args = ("--db", db, "--cases", str(cases))
    rig = RigProcess(*args)
    try:
        s = call(rig.url, "GET", "/api/state")[1]
        for _ in range(3):
            status, s, _ = record(rig.url, s["next"], f_measured_n=2.0)
            assert status == 201
    finally:
        rig.kill()  # right after the last acknowledgement
    rig = RigProcess(*args)
    ok: list[dict] = []
    try:
        after = call(rig.url, "GET", "/api/state")[1]
        assert after["records"] == 3 and after["last"] == s["last"]
        assert after["cases"] == s["cases"]

        # now kill it while a client records as fast as it can
        def client():
            st = after
            while st["next"] is not None:
                try:
                    status, st, _ = record(rig.url, st["next"])
                except (OSError, http.client.HTTPException):  # killed mid-answer: not acknowledged
                    return
                assert status == 201
                ok.append(st["last"])

        t = threading.Thread(target=client)
        t.start()
        time.sleep(0.5)
        rig.kill()
        t.join(timeout=20)
    finally:
        if rig.proc.poll() is None:
            rig.kill()
    assert ok, "the client recorded nothing before the kill"
    assert 3 + len(ok) < 150, "the kill came after the campaign was over"
    rig = RigProcess(*args)
    try:
        final = call(rig.url, "GET", "/api/state")[1]
        # every acknowledged record survived; at most the one in flight was also committed
        assert 3 + len(ok) <= final["records"] <= 3 + len(ok) + 1
        with sqlite3.connect(db) as con:
            have = {r[0] for r in con.execute("SELECT id FROM records WHERE undone_at IS NULL")}
        assert {r["id"] for r in ok} <= have
    finally:
        rig.stop()


def test_zone_of_next_matches_the_model(base, paper):
    n = call(base, "GET", "/api/state")[1]["next"]
    mz = ModelZones(paper)
    assert Zone(n["zone"]) is mz.zone_of(n["beta_deg"], n["phi_deg"])


def test_a_write_that_cannot_reach_the_file_is_503_not_a_record(console, base):
    nxt = call(base, "GET", "/api/state")[1]["next"]
    console.store._db.close()  # the file becomes unwritable under the running server
    status, doc, _ = record(base, nxt)
    assert status == 503 and doc["error"].startswith("not recorded")
    status, doc, _ = call(base, "DELETE", "/api/outcomes/last")
    assert status == 503 and doc["error"].startswith("not undone")


def test_an_unopenable_db_is_one_line(paper, tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    (d / "c.sqlite").mkdir()  # a folder where the file should be
    with pytest.raises(PushsafeError, match="is a folder"):
        open_console(paper, paper_cases(), ModelZones(paper), d / "c.sqlite", port=0)


def _records_after_restart(paper, db) -> list[tuple[float, float]]:
    c = open_console(paper, paper_cases(), ModelZones(paper), db, port=0)
    try:
        return [(r.beta_deg, r.phi_deg) for r in c.store.records()]
    finally:
        c.store.close()
        c.sock.close()


@pytest.mark.parametrize("how", ["deleted", "replaced"])
def test_a_db_deleted_or_replaced_under_the_server_is_503_not_a_lost_record(paper, tmp_path, how):
    db = tmp_path / "c.sqlite"
    c = open_console(paper, paper_cases(), ModelZones(paper), db, port=0)
    with thread_server(c) as base:
        first = call(base, "GET", "/api/state")[1]["next"]
        status, s, _ = record(base, first, note="before")
        assert status == 201
        if how == "deleted":
            os.remove(db)
        else:  # another file moved over it (a restored copy, say)
            other = tmp_path / "other.sqlite"
            sqlite3.connect(other).close()
            os.replace(other, db)
        status, doc, _ = record(base, s["next"])
        assert status == 503
        assert doc["error"].startswith("not recorded") and str(db) in doc["error"]
        assert f"was {how}" in doc["error"]
        status, doc, _ = call(base, "GET", "/api/state")
        assert status == 503 and str(db) in doc["error"] and f"was {how}" in doc["error"]
        assert call(base, "DELETE", "/api/outcomes/last")[0] == 503
        # what the console holds can still be saved
        status, text, _ = call(base, "GET", "/api/outcomes.csv")
        assert status == 200 and "before" in text
    second = (s["next"]["beta_deg"], s["next"]["phi_deg"])
    assert second not in _records_after_restart(paper, db)


def test_a_full_disk_is_503_naming_it_and_the_record_waits(paper, tmpfs):
    db = tmpfs / "c.sqlite"
    c = open_console(paper, paper_cases(), ModelZones(paper), db, port=0)
    with thread_server(c) as base:
        s = record(base, call(base, "GET", "/api/state")[1]["next"])[1]
        fill(tmpfs)
        for _ in range(2):  # and again: the connection is not left in a failed transaction
            status, doc, _ = record(base, s["next"], note="x" * 400)
            assert status == 503, doc
            assert doc["error"].startswith("not recorded") and str(db) in doc["error"]
            assert "disk holding it is full" in doc["error"]
            assert "no transaction is active" not in doc["error"]
        status, doc, _ = call(base, "DELETE", "/api/outcomes/last")
        assert status == 503 and "full" in doc["error"]
        assert call(base, "GET", "/api/state")[1]["records"] == 1
        (tmpfs / "filler").unlink()
        status, after, _ = record(base, s["next"], note="x" * 400)
        assert status == 201
    assert len(_records_after_restart(paper, db)) == 2 == after["records"]
