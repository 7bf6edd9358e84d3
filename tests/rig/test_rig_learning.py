"""Logs at the rig: upload, keep in the db (kill -9 safe), learn, predict before flying, hold back."""

from __future__ import annotations

import base64
import sqlite3
import sys
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("uvicorn", reason="the rig console needs pushsafe[rig]")

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/learnsynth.py

import learnsynth as ls  # noqa: E402
from logsynth import damaged  # noqa: E402
from rigserver import RigProcess, call, settled, thread_server  # noqa: E402

from pushsafe.planning import Status, paper_cases  # noqa: E402
from pushsafe.rig import app as rig_app  # noqa: E402
from pushsafe.rig import open_console  # noqa: E402
from pushsafe.zones import ModelZones  # noqa: E402

TOKEN = "a-token-of-twenty-chars"
LEARNS = 180  # s: one request that learns (a few seconds; more on a loaded test machine)
TRUTH = ls.truth(scale=0.85, k=0.3, c=0.008)


def files_of(folder: Path, vehicle, beta, phi, seed=0) -> list[dict]:
    logs = ls.write_flight(folder, vehicle, beta, phi, seed=seed)
    return [
        {"name": p.name, "data": base64.b64encode(p.read_bytes()).decode()}
        for p in (logs.wrench, logs.attitude, logs.motors)
    ]


def record(base, case, outcome="success", headers=None, **extra):
    body = {"beta_deg": case["beta_deg"], "phi_deg": case["phi_deg"], "outcome": outcome}
    return call(base, "POST", "/api/outcomes", body | extra, headers=headers, timeout=LEARNS)


def upload(base, beta, phi, files, headers=None):
    body = {"beta_deg": beta, "phi_deg": phi, "files": files}
    return call(base, "POST", "/api/logs", body, headers=headers, timeout=LEARNS)


def row(state, beta, phi):
    return next(p for p in state["predictions"] if (p["beta_deg"], p["phi_deg"]) == (beta, phi))


def test_upload_learns_predicts_before_flying_holds_back_and_survives_kill_9(tmp_path):
    db = tmp_path / "c.sqlite"
    rig = RigProcess("--db", str(db), "--headroom", "0.05", "--token", TOKEN)
    h = rig.headers
    try:
        s = call(rig.url, "GET", "/api/state", headers=h)[1]
        assert s["learning"]["on"] and s["learned"] is None  # nothing flown: nothing learned
        first = s["next"]
        b1, f1 = first["beta_deg"], first["phi_deg"]
        files = files_of(tmp_path / "one", TRUTH, b1, f1)
        # logs before the outcome: 409; without the token: 401; nothing kept either way
        assert upload(rig.url, b1, f1, files, h)[0] == 409
        assert upload(rig.url, b1, f1, files)[0] == 401
        status, s, _ = record(rig.url, first, headers=h)
        assert status == 201 and row(s, b1, f1)["predicted_max_command"] is None
        status, s, _ = upload(rig.url, b1, f1, files, h)
        assert status == 201, s
        # acknowledged before it is learned from: the answer says the learning runs
        assert s["learning"]["running"] and s["learning"]["learning_from"] == 1
        assert row(s, b1, f1)["uploads"] == 1 and row(s, b1, f1)["measured_max_command"] is None
        s = settled(rig.url, h)  # then the update
        assert s["learned"]["flights"] == 1
        flown = row(s, b1, f1)
        assert flown["logs"] == ["wrench.csv", "attitude.csv", "motors.csv"]
        # measured: the largest rotor's command of the truth at the case (logged with noise)
        assert flown["measured_max_command"] == pytest.approx(
            ls.commands(TRUTH, b1, f1).max(), abs=0.01
        )
        # the learned ceiling's interval holds the truth's and is narrower than the prior's
        q = s["learned"]["max_per_rotor"]
        assert q["low"] <= TRUTH.t_max <= q["high"]
        assert q["high"] - q["low"] < 0.5 * (ls.BELIEF.t_max * 0.55)
        # the next case obeys the rule: held back exactly where P(failure) > --max-risk
        limit = s["learning"]["max_risk"]
        by_case = {(c["beta_deg"], c["phi_deg"]): c for c in s["cases"]}
        held = 0
        for p in s["predictions"]:
            if p["flown"] or p["p_saturation"] is None:
                continue
            c = by_case[(p["beta_deg"], p["phi_deg"])]
            if c["status"] == Status.NOT_RUN_PREDICTED.value:
                held += 1
                assert p["p_saturation"] > limit and "P(failure)" in c["note"]
            elif c["status"] == Status.TO_RUN.value:
                assert p["p_saturation"] <= limit
        assert held >= 1  # a ceiling of 85 % holds some case back (a real test of the rule)
        nxt = s["next"]
        assert by_case[(nxt["beta_deg"], nxt["phi_deg"])]["status"] == Status.TO_RUN.value
        shown = row(s, nxt["beta_deg"], nxt["phi_deg"])  # the prediction before it flies
        held_case = next(c for c in s["cases"] if c["status"] == Status.NOT_RUN_PREDICTED.value)
        status, doc, _ = record(rig.url, held_case, headers=h)
        assert status == 409 and "not to be run now" in doc["error"]

        status, s, _ = record(rig.url, nxt, headers=h)
        assert status == 201
        s = settled(rig.url, h)
        kept = row(s, nxt["beta_deg"], nxt["phi_deg"])
        for k in ("predicted_max_command", "p_saturation"):
            assert kept[k] == pytest.approx(shown[k], rel=1e-6, abs=1e-9)
        assert kept["predicted_max_command_low"] <= kept["predicted_max_command"]
        # the prediction is the truth's command within a few hundredths (no log of it yet)
        truth_u = ls.commands(TRUTH, nxt["beta_deg"], nxt["phi_deg"]).max()
        assert kept["predicted_max_command"] == pytest.approx(truth_u, abs=0.03)
        learned = s["learned"]
    finally:
        rig.kill()  # kill -9: nothing flushed

    # the files are in the db itself, byte for byte
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT name, data FROM log_files ORDER BY id").fetchall()
    assert [(n, bytes(d)) for n, d in rows] == [
        (f["name"], base64.b64decode(f["data"])) for f in files
    ]
    rig = RigProcess("--db", str(db), "--headroom", "0.05", "--token", TOKEN)
    try:
        s = settled(rig.url, rig.headers)  # learned again from the file, in the background
        assert s["records"] == 2
        assert row(s, b1, f1)["logs"] == ["wrench.csv", "attitude.csv", "motors.csv"]
        again = row(s, nxt["beta_deg"], nxt["phi_deg"])
        assert again["predicted_max_command"] == kept["predicted_max_command"]
        # same records, logs and seed: the same posterior after the restart
        assert s["learned"]["max_per_rotor"]["mean"] == pytest.approx(
            learned["max_per_rotor"]["mean"], rel=1e-9
        )
    finally:
        rig.stop()


@pytest.fixture
def console(paper, tmp_path):
    return open_console(paper, paper_cases(), ModelZones(paper), tmp_path / "c.sqlite", port=0)


@pytest.fixture
def base(console):
    with thread_server(console) as url:
        yield url


def test_bad_uploads_are_refused_naming_the_file_and_keep_nothing(base, console, tmp_path):
    s = call(base, "GET", "/api/state")[1]
    assert not s["learning"]["on"] and "--headroom" in s["learning"]["why"]
    first = s["next"]
    b, f = first["beta_deg"], first["phi_deg"]
    assert record(base, first)[0] == 201
    good = files_of(tmp_path / "g", TRUTH, b, f)
    broken = [{"name": "wrench.csv", "data": base64.b64encode(b"when,what\n1,2\n").decode()}]
    cases = [
        (broken + good[1:], "wrench.csv"),
        ([{"name": "../wrench.csv", "data": good[0]["data"]}], "file name"),
        ([{"name": "notes.txt", "data": good[0]["data"]}], "notes.txt"),
        ([{"name": "wrench.csv", "data": "@@not base64@@"}], "wrench.csv"),
        ([{"name": "wrench.csv", "data": ""}], "wrench.csv"),
        (good + good[:1], "twice"),
        ([], "files"),
    ]
    for files, named in cases:
        status, doc, _ = upload(base, b, f, files)
        assert status == 400, (named, doc)
        assert named in doc["error"] and console.store.uploads() == {}
    assert upload(base, 30, 10, good)[0] == 409  # a case not recorded
    # over the stated limit: 413, read no further
    was = rig_app.UPLOAD_MAX
    rig_app.UPLOAD_MAX = 1000
    try:
        status, doc, _ = upload(base, b, f, good)
    finally:
        rig_app.UPLOAD_MAX = was
    assert status == 413 and "MiB" in doc["error"] and console.store.uploads() == {}
    # learning off: the logs are still kept, read and measured; nothing runs in the background
    status, s, _ = upload(base, b, f, good)
    assert status == 201 and row(s, b, f)["logs"] == [g["name"] for g in good]
    assert s["learning"]["running"] is False and console.app.state.runs is None
    assert len(console.store.uploads()) == 1 and s["learned"] is None
    # a later upload of the same case supersedes it; both stay in the file
    status, s, _ = upload(base, b, f, good[:2])
    assert status == 201 and row(s, b, f)["logs"] == ["wrench.csv", "attitude.csv"]
    assert len(console.store.log_files(1)) == 3 and len(console.store.log_files(2)) == 2


def test_a_cut_off_ulog_is_refused_without_offering_a_library_switch(base, shared, tmp_path):
    """A ULog cut off in a message (a crash often ends one so) is refused naming the file and
    why; the page offers no ``allow_damaged=True``, which it cannot do (the CLI's message
    names its flag instead)."""
    cut = damaged(tmp_path, shared / "data" / "ulog" / "sample_px4_events.ulg", "truncated")
    s = call(base, "GET", "/api/state")[1]
    first = s["next"]
    b, f = first["beta_deg"], first["phi_deg"]
    assert record(base, first)[0] == 201
    files = [{"name": "flight.ulg", "data": base64.b64encode(cut.read_bytes()).decode()}]
    status, doc, _ = upload(base, b, f, files)
    assert status == 400, doc
    err = doc["error"]
    assert "flight.ulg" in err and "cut off" in err and "\n" not in err, err
    assert "=True" not in err and "allow_damaged" not in err, err


def test_private_copies_of_the_logs_exist_only_while_needed(paper, tmp_path, monkeypatch):
    """No temporary folder for a console that takes no upload; the one an upload made is
    removed when the console closes (the campaign file keeps the logs)."""
    import tempfile

    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    left = lambda: sorted(p.name for p in scratch.glob("pushsafe-rig-logs-*"))  # noqa: E731
    idle = open_console(paper, paper_cases(), ModelZones(paper), tmp_path / "a.sqlite", port=0)
    with thread_server(idle) as url:
        assert call(url, "GET", "/api/state")[0] == 200
        assert left() == []
    c = open_console(paper, paper_cases(), ModelZones(paper), tmp_path / "b.sqlite", port=0)
    with thread_server(c) as url:
        first = call(url, "GET", "/api/state")[1]["next"]
        b, f = first["beta_deg"], first["phi_deg"]
        assert record(url, first)[0] == 201
        assert upload(url, b, f, files_of(tmp_path / "g", TRUTH, b, f))[0] == 201
        assert len(left()) == 1
    assert left() == []  # closed with the server


class _Predictions:
    """A campaign file's stored predictions only (what the learner reads for its check)."""

    def __init__(self, preds):
        self.preds = preds

    def predictions(self):
        return self.preds


def test_the_rig_judges_its_learning_by_what_it_predicted_before_each_flight():
    """Each record's kept prediction against its measured command: the prequential check;
    measured commands far above the predictions make it fail, widen the intervals and hold
    back what lies beyond the measured commands."""
    from pushsafe.learn import Headroom
    from pushsafe.outcomes import Outcome
    from pushsafe.rig.learning import RigLearner
    from pushsafe.rig.store import Record

    cases = [(90, 5), (80, 5), (60, 5), (90, 10), (80, 10)]
    flights = ls.flights(TRUTH, cases, seed=2)
    records = [
        Record(i + 1, b, f, Outcome.SUCCESS, None, "", "now") for i, (b, f) in enumerate(cases)
    ]
    learner = RigLearner(ls.BELIEF, Headroom.given(0.05))
    plain = learner._learn((), records, flights)
    assert plain.vehicle.fit().kind == "in-sample"
    preds = {p: q for p, q in zip(range(1, 6), plain.vehicle.predict(cases), strict=True)}

    def kept(shift):
        out = {}
        for rid, p in preds.items():
            d = p.to_dict()
            for k in ("command", "command_low", "command_high"):
                d[k] -= shift
            out[rid] = d
        return out

    good = learner._learn((), records, flights, _Predictions(kept(0.0))).vehicle.fit()
    assert good.kind == "prequential" and good.ok and good.windows == 5
    bad_state = learner._learn((), records, flights, _Predictions(kept(0.1)))
    bad = bad_state.vehicle.fit()
    assert bad.kind == "prequential" and not bad.ok and bad.statistic == 5
    (wide,) = bad_state.vehicle.predict([(60, 10)])
    (narrow,) = plain.vehicle.predict([(60, 10)])
    assert wide.command_high - wide.command_low > narrow.command_high - narrow.command_low
    far = bad_state.vehicle.predict(list(paper_cases()))
    assert any(p.beyond_measured for p in far if p.command is not None)


def test_an_upload_is_answered_before_it_is_learned_from_and_the_newest_state_wins(
    tmp_path, monkeypatch
):
    """The learning runs in the background: with it held (it waits on an event), an upload is
    answered 201 (learning.running true) and the state says it is learning; two uploads while
    a run is under way make one more run, of the file as it is then (the newest wins: the
    state in between is never learned). A record waits for that run, then is checked."""
    import threading

    from pushsafe.rig.learning import RigLearner

    gate = threading.Event()
    learned = []  # the keys learned, in order
    real = RigLearner._learn

    def held(self, key, *args, **kwargs):
        learned.append(key)
        assert gate.wait(LEARNS), "the test never let the learning go"
        return real(self, key, *args, **kwargs)

    monkeypatch.setattr(RigLearner, "_learn", held)
    c = open_console(
        ls.BELIEF, paper_cases(), ModelZones(ls.BELIEF), tmp_path / "c.sqlite", port=0,
        headroom=0.05,
    )  # fmt: skip
    with thread_server(c) as base:
        s = settled(base)  # nothing flown: learned at once (no run of the sampler)
        assert learned == [] and s["learning"]["running"] is False
        first = s["next"]
        b, f = first["beta_deg"], first["phi_deg"]
        status, s, _ = record(base, first)
        assert status == 201 and s["learning"]["running"]  # the record's run: held
        files = files_of(tmp_path / "one", TRUTH, b, f)
        status, s, _ = upload(base, b, f, files)
        assert status == 201, s  # answered while the learning is held: not in the request
        assert s["learning"]["running"] and s["learning"]["learning_from"] == 1
        assert s["learned"] is None and s["learning"]["why"] == "learning from 1 flown case(s)…"
        assert row(s, b, f)["uploads"] == 1 and s["upload"]["used"]
        status, s, _ = upload(base, b, f, files[:2])  # a second upload: supersedes the first
        assert status == 201 and s["learning"]["running"]
        s = call(base, "GET", "/api/state")[1]
        assert s["learning"]["running"] and s["learned"] is None  # still held
        nxt = s["next"]

        answer = {}

        def send():
            answer["got"] = record(base, nxt)

        t = threading.Thread(target=send)
        t.start()  # waits for the learning (held), then is checked against it
        gate.set()
        t.join(LEARNS)
        s = settled(base)
    # the record's run (no upload yet), then one run of the file with the second upload
    # (uploads 1 and 2 came during the first run: upload 1's state was never learned)
    assert [k[0][3] for k in learned[:2]] == [None, 2]
    assert answer["got"][0] in (201, 409), answer  # 409: the learning held that case back
    if answer["got"][0] == 201:  # and one run after the second record
        assert s["records"] == 2 and len(learned) == 3 and len(learned[2]) == 2
    else:
        assert "not to be run now" in answer["got"][1]["error"] and s["records"] == 1
        assert len(learned) == 2
