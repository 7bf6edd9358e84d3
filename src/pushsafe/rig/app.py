"""The console's ASGI application (Starlette) and the server that runs it (uvicorn).

Routes:

* ``GET /`` the page (``static/index.html``, ``app.js``, ``style.css``, shipped with pushsafe);
* ``GET /api/state`` the plan, the next case and whether the campaign stopped;
* ``POST /api/outcomes`` record the next case: 201 and the new state; 400 for a
  malformed body, 409 for a case that is not to be run now;
* ``DELETE /api/outcomes/last`` undo the last record: 200 and the new state (409 if none);
* ``GET /api/outcomes.csv`` the records in the ``plan --outcomes`` format.

Safe by default: the server binds to loopback and accepts only loopback
``Host`` headers (no DNS rebinding); writes must be ``application/json`` from
the page's own origin (a foreign web page cannot post to it); a non-loopback
bind needs a token that every write carries in ``X-Pushsafe-Token``.
"""

from __future__ import annotations

import hmac
import ipaddress
import json
import socket
import sqlite3
from importlib import resources
from typing import Any

from ..errors import PushsafeError, require
from .campaign import Campaign, RigConflict, RigInputError, outcomes_csv, parse_record
from .store import RigStore

__all__ = [
    "BODY_MAX",
    "TOKEN_HEADER",
    "TOKEN_MIN",
    "check_bind",
    "create_app",
    "is_loopback",
    "listen",
    "serve",
]

#: Largest request body accepted, bytes.
BODY_MAX = 16_384
#: Shortest token accepted for a non-loopback bind, characters.
TOKEN_MIN = 16
TOKEN_HEADER = "x-pushsafe-token"
LOOPBACK_NAMES = ("localhost",)

_STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/style.css": ("style.css", "text/css; charset=utf-8"),
}
_SECURITY_HEADERS = {
    "content-security-policy": (
        "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
        "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
    ),
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "cache-control": "no-store",
}


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine only."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(host: str, token: str | None) -> None:
    """Refuse a non-loopback bind without a long enough token (one line)."""
    if token is not None and len(token) < TOKEN_MIN:
        raise PushsafeError(
            f"--token: at least {TOKEN_MIN} characters; make one with "
            "python -c 'import secrets; print(secrets.token_urlsafe())'"
        )
    if not is_loopback(host) and token is None:
        raise PushsafeError(
            f"host = {host} is reachable from other machines: give --token (at least "
            f"{TOKEN_MIN} characters) and open the page as http://HOST:PORT/#token=...",
            param="host",
        )


def create_app(campaign: Campaign, store: RigStore, *, token: str | None = None, loopback=True):
    """The Starlette application over a campaign and its store.

    Parameters
    ----------
    campaign, store
        What the console shows and where records go.
    token
        Required on every write when given (``X-Pushsafe-Token`` header).
    loopback
        Accept only loopback ``Host`` headers (the default; set False for a
        non-loopback bind, which then needs ``token``).
    """
    require("starlette", "rig")
    from starlette.applications import Starlette
    from starlette.middleware import Middleware
    from starlette.middleware.trustedhost import TrustedHostMiddleware
    from starlette.requests import Request
    from starlette.responses import JSONResponse, Response
    from starlette.routing import Route

    pages = {
        path: (resources.files("pushsafe.rig").joinpath("static", name).read_bytes(), kind)
        for path, (name, kind) in _STATIC.items()
    }

    def respond(doc: Any, status: int = 200) -> Response:
        body = json.dumps(doc, allow_nan=False).encode()
        return Response(body, status, headers=_SECURITY_HEADERS, media_type="application/json")

    def error(status: int, message: str) -> Response:
        return respond({"error": message}, status)

    def state() -> dict:
        return campaign.state(store.records())

    def refuse_write(request: Request) -> Response | None:
        """Origin, token and content checks every write passes first."""
        origin = request.headers.get("origin")
        if origin is not None and origin.split("://", 1)[-1] != request.headers.get("host"):
            return error(403, f"writes come from the console's own page, not from {origin}")
        if token is not None:
            given = request.headers.get(TOKEN_HEADER, "")
            if not hmac.compare_digest(given.encode(), token.encode()):
                return error(401, "missing or wrong token (open the page with #token=...)")
        return None

    async def page(request: Request) -> Response:
        body, kind = pages[request.url.path]
        return Response(body, headers=_SECURITY_HEADERS, media_type=kind)

    async def get_state(request: Request) -> Response:
        return respond(state())

    async def post_outcome(request: Request) -> Response:
        refused = refuse_write(request)
        if refused is not None:
            return refused
        kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if kind != "application/json":
            return error(400, "the body must be JSON (Content-Type: application/json)")
        raw = await request.body()
        if len(raw) > BODY_MAX:
            return error(400, f"the body has {len(raw)} bytes; at most {BODY_MAX}")
        try:
            doc = json.loads(raw)
        except (ValueError, UnicodeDecodeError):
            return error(400, "the body is not valid JSON")
        try:
            rec = parse_record(doc)
            store.add(
                rec.beta_deg,
                rec.phi_deg,
                rec.outcome,
                rec.f_measured_n,
                rec.note,
                check=lambda records: campaign.check_next(records, rec),
            )
        except RigInputError as exc:
            return error(400, str(exc))
        except RigConflict as exc:
            return error(409, str(exc))
        except sqlite3.Error as exc:  # full disk, file gone: say so, nothing was recorded
            return error(503, f"not recorded: the campaign file cannot be written ({exc})")
        return respond(state(), 201)

    async def undo_last(request: Request) -> Response:
        refused = refuse_write(request)
        if refused is not None:
            return refused
        try:
            undone = store.undo_last()
        except sqlite3.Error as exc:
            return error(503, f"not undone: the campaign file cannot be written ({exc})")
        if undone is None:
            return error(409, "nothing to undo: no outcome is recorded")
        return respond(state())

    async def get_csv(request: Request) -> Response:
        headers = dict(_SECURITY_HEADERS)
        headers["content-disposition"] = 'attachment; filename="outcomes.csv"'
        return Response(outcomes_csv(store.records()), headers=headers, media_type="text/csv")

    async def on_error(request: Request, exc: Exception) -> Response:  # pragma: no cover
        return JSONResponse({"error": f"internal error: {type(exc).__name__}"}, 500)

    routes = [Route(p, page, methods=["GET"]) for p in pages]
    routes += [
        Route("/api/state", get_state, methods=["GET"]),
        Route("/api/outcomes", post_outcome, methods=["POST"]),
        Route("/api/outcomes/last", undo_last, methods=["DELETE"]),
        Route("/api/outcomes.csv", get_csv, methods=["GET"]),
    ]
    middleware = []
    if loopback:
        allowed = ["127.0.0.1", "localhost", "::1", "[::1]"]
        middleware.append(Middleware(TrustedHostMiddleware, allowed_hosts=allowed))
    return Starlette(routes=routes, middleware=middleware, exception_handlers={500: on_error})


def listen(host: str, port: int) -> socket.socket:
    """A listening socket, or one line saying why not (port taken, bad address)."""
    if not 0 <= port <= 65535:
        raise PushsafeError(f"port = {port}: allowed 0 (any free port) to 65535", param="port")
    try:
        info = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(info[0], socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(info[4])
        sock.listen(64)
    except OSError as exc:
        raise PushsafeError(
            f"host = {host}, port {port}: cannot listen ({exc.strerror or exc})", param="host"
        ) from None
    sock.set_inheritable(True)
    return sock


def serve(app, sock: socket.socket) -> None:
    """Run ``app`` with uvicorn on ``sock`` until Ctrl-C."""
    uvicorn = require("uvicorn", "rig")
    config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")
    uvicorn.Server(config).run(sockets=[sock])
