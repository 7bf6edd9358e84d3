"""The rig's token rule, exactly: only the whole token opens the API.

README: "With a token every API request carries it, reads included, whatever the ``Host``".
A header that is present but empty, or holds a proper prefix of the token (its first
character, its first 16, all but its last), or the token with more after it, must get 401
like a wrong token; only the token itself gets through. The requests are sent with
``http.client`` so that an empty header really goes on the wire (the test checks what the
server received).
"""

from __future__ import annotations

import http.client
import json
from urllib.parse import urlsplit

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("uvicorn", reason="the rig console needs pushsafe[rig]")

from rigserver import thread_server  # noqa: E402

from pushsafe.planning import paper_cases  # noqa: E402
from pushsafe.rig import open_console  # noqa: E402
from pushsafe.rig.app import TOKEN_HEADER, TOKEN_MIN  # noqa: E402
from pushsafe.zones import ModelZones  # noqa: E402

TOKEN = "Zq7-rig-token-of-32-characters-x"


def send(base: str, method: str, path: str, token: str | None, body: dict | None = None):
    """``(status, parsed body)`` of one request whose token header is exactly ``token``
    (``None``: no such header at all)."""
    url = urlsplit(base)
    conn = http.client.HTTPConnection(url.hostname, url.port, timeout=20)
    try:
        conn.putrequest(method, path)
        if token is not None:
            conn.putheader("X-Pushsafe-Token", token)
        data = b""
        if body is not None:
            data = json.dumps(body).encode()
            conn.putheader("Content-Type", "application/json")
        conn.putheader("Content-Length", str(len(data)))
        conn.endheaders(data)
        r = conn.getresponse()
        text = r.read().decode()
        kind = r.getheader("content-type") or ""
        return r.status, (json.loads(text) if "json" in kind else text)
    finally:
        conn.close()


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    from pushsafe import paper_platform

    p = paper_platform()
    db = tmp_path_factory.mktemp("token") / "t.sqlite"
    console = open_console(p, paper_cases(), ModelZones(p), db, port=0, token=TOKEN)
    with thread_server(console) as base:
        yield base, console


def not_the_token() -> list[tuple[str, str]]:
    assert len(TOKEN) > TOKEN_MIN + 2
    return [
        ("empty", ""),
        ("first character", TOKEN[:1]),
        (f"first {TOKEN_MIN} characters", TOKEN[:TOKEN_MIN]),
        ("all but the last character", TOKEN[:-1]),
        ("the token and one more character", TOKEN + "x"),
        ("the token in another case", TOKEN.swapcase()),
    ]


def test_the_server_sees_an_empty_header_as_empty_not_absent():
    """The empty-header case below is a real one: the header arrives, with no value."""
    import socket
    import threading
    import time

    import uvicorn
    from starlette.requests import Request

    seen = {}

    async def app(scope, receive, send_):
        seen.update(Request(scope).headers)
        await send_({"type": "http.response.start", "status": 204, "headers": []})
        await send_({"type": "http.response.body", "body": b""})

    config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")
    server = uvicorn.Server(config)
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    t = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    t.start()
    try:
        deadline = time.monotonic() + 20
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.02)
        port = sock.getsockname()[1]
        assert send(f"http://127.0.0.1:{port}", "GET", "/", "")[0] == 204
    finally:
        server.should_exit = True
        t.join(timeout=10)
        sock.close()
    assert seen.get(TOKEN_HEADER) == ""


@pytest.mark.parametrize("path", ["/api/state", "/api/outcomes.csv"])
def test_reads_need_the_whole_token(served, path):
    base, _ = served
    assert send(base, "GET", path, TOKEN)[0] == 200
    for what, given in [("absent", None), *not_the_token()]:
        status, doc = send(base, "GET", path, given)
        assert status == 401, f"{what} token header ({given!r}) read {path}: {status}"
        assert "token" in doc["error"]


def test_writes_need_the_whole_token_and_nothing_is_recorded_without_it(served):
    base, console = served
    status, state = send(base, "GET", "/api/state", TOKEN)
    assert status == 200
    nxt = state["next"]
    body = {"beta_deg": nxt["beta_deg"], "phi_deg": nxt["phi_deg"], "outcome": "success"}
    before = len(console.store.records())
    for what, given in [("absent", None), *not_the_token()]:
        status, _ = send(base, "POST", "/api/outcomes", given, body)
        assert status == 401, f"{what} token header ({given!r}) recorded an outcome: {status}"
        assert send(base, "DELETE", "/api/outcomes/last", given)[0] == 401, what
    assert len(console.store.records()) == before
    status, _ = send(base, "POST", "/api/outcomes", TOKEN, body)
    assert status == 201
    assert len(console.store.records()) == before + 1
    assert send(base, "DELETE", "/api/outcomes/last", TOKEN)[0] == 200
