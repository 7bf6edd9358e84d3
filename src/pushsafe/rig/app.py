"""The console's ASGI application (Starlette) and the server that runs it (uvicorn).

Routes:

* ``GET /`` the page (``static/index.html``; every file of ``static/`` is served
  by its name: ``/app.js``, ``/style.css``, ...), shipped with pushsafe;
* ``GET /api/state`` the plan, the next case and whether the campaign stopped;
* ``POST /api/outcomes`` record the next case (``outcome`` success, failed or, with a
  guard, aborted with ``aborted_at_phi_deg``; the record keeps the case's abort level):
  201 and the new state; 400 for a malformed body, 409 for a case that is not to be run now;
* ``DELETE /api/outcomes/last`` undo the last record: 200 and the new state (409 if none);
* ``GET /api/outcomes.csv`` the records in the ``plan --outcomes`` format (with the
  ``aborted_at_phi_deg`` of an aborted case and the ``guard_level`` each was flown with);
* ``GET /api/plan.csv`` the plan as ``pushsafe plan`` writes it (``guard_level`` and
  ``ramp_deg_s`` columns included);
* ``POST /api/logs`` the log files of a recorded case (JSON: ``beta_deg``,
  ``phi_deg`` and ``files``, a list of ``{"name", "data"}`` with the bytes in
  base64; names as ``pushsafe learn`` sorts them: ``*wrench*.csv``,
  ``*attitude*.csv``, ``*motors*.csv``, a ``.ulg``, a ``.bag`` / ``.mcap``):
  201 and the new state at once, ``learning.running`` true (the learning from
  the upload runs in the background), with ``upload`` saying where the
  files went (the case, the upload's number, which of the case's uploads it
  is; the latest is the one used); 413 for a body over :data:`UPLOAD_MAX`
  bytes, 400 for a file no log reader can parse (every file is read at
  upload, naming the file), 409 for a case with no record and for logs that
  are evidently another case's (their roll in contact further than
  :func:`~.learning.roll_tolerance` from the case's ``phi0``). The files
  are kept in the ``--db`` file in one committed transaction, or not at all.

The learning runs in the background (:class:`~.learning.LearningRuns`, one run at a
time, the newest state wins): every answer carries the latest state learned, with
``learning.running`` true while a run of the records and uploads now is under way; a
record waits for that run (it is checked against the learning of every record and
upload before it). Work of a request that may take seconds runs in daemon threads
(:class:`Background`): when the console stops (Ctrl-C, SIGTERM), a request
waiting on it is answered 503 at once, saying what was kept, and the
process does not wait for the learning to end.

Every ``/api/`` answer is 503, naming the ``--db`` file and the cause, when
the file cannot keep a record (deleted or replaced under the server, full
disk, read-only, I/O error): nothing is acknowledged that is not in the file.
The records so far stay readable in ``/api/outcomes.csv``.

Safe by default: the server binds to loopback and accepts only loopback
``Host`` headers (no DNS rebinding); writes must be ``application/json`` from
the page's own origin (a foreign web page cannot post to it). With a token
(required for a non-loopback bind) every ``/api/`` request carries it in
``X-Pushsafe-Token``, reads included, whatever the ``Host``; the page's
static files hold no campaign data and are served without it, so a tab opened
without the token can ask for it.
"""

from __future__ import annotations

import asyncio
import base64
import binascii
import hmac
import ipaddress
import itertools
import json
import queue
import signal
import socket
import threading
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import PushsafeError, require
from ..planning import Case
from .campaign import Campaign, RigConflict, RigInputError, _number, outcomes_csv, parse_record
from .learning import (
    LearningRuns,
    LearningStopped,
    LogCopyFailed,
    LogMisfiled,
    LogRefused,
    check_case,
    check_log_name,
)
from .store import RigStore, RigStoreUnavailable

__all__ = [
    "BODY_MAX",
    "GRACE_S",
    "Background",
    "ConsoleStopping",
    "UPLOAD_FILES",
    "UPLOAD_MAX",
    "TOKEN_HEADER",
    "TOKEN_MIN",
    "check_bind",
    "create_app",
    "is_loopback",
    "listen",
    "outward_host",
    "serve",
]

#: Largest request body accepted, bytes.
BODY_MAX = 16_384
#: Largest ``POST /api/logs`` body, bytes (the files' bytes in base64 are 4/3 of them:
#: about 24 MiB of log files; a 10 min PX4 ULog at default rates is a few MiB).
UPLOAD_MAX = 32 * 1024 * 1024
#: Most files in one upload.
UPLOAD_FILES = 8
#: Shortest token accepted for a non-loopback bind, characters.
TOKEN_MIN = 16
TOKEN_HEADER = "x-pushsafe-token"
LOOPBACK_NAMES = ("localhost",)
#: Longest a stopping console waits for its requests to be answered, s (those waiting on
#: the learning are answered at once: :class:`Background`).
GRACE_S = 3.0

#: "the latest state learned" (a snapshot of None is "nothing learned yet")
_LATEST = object()

#: media type of each kind of file in ``static/`` (other files are not served)
_MEDIA = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
}
#: a destination for a UDP ``connect`` that finds the outward interface (TEST-NET-2,
#: RFC 5737); a UDP connect only picks the route, it sends nothing
_PROBE = {socket.AF_INET: "198.51.100.1", socket.AF_INET6: "2001:db8::1"}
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


def outward_host(host: str) -> tuple[str, str | None]:
    """The address other machines reach a server bound to ``host`` by, and why if unsure.

    A specific address is itself. For a wildcard bind (``0.0.0.0``, ``::``)
    it is the address of the interface this machine's default route leaves
    by (a UDP ``connect``, which sends nothing), else a non-loopback address
    of its host name, else the host name itself, with the reason as the
    second value (``None`` when the address was found).
    """
    bare = host.strip("[]")
    try:
        wildcard = ipaddress.ip_address(bare).is_unspecified
    except ValueError:
        wildcard = bare == ""
    if not wildcard:
        return bare, None
    families = [socket.AF_INET] if ":" not in bare else [socket.AF_INET6, socket.AF_INET]
    for fam in families:
        try:
            with socket.socket(fam, socket.SOCK_DGRAM) as probe:
                probe.connect((_PROBE[fam], 9))
                addr = probe.getsockname()[0]
        except OSError:
            continue
        if not is_loopback(addr) and not ipaddress.ip_address(addr).is_unspecified:
            return addr, None
    name = socket.gethostname()
    try:
        infos = socket.getaddrinfo(name, None, type=socket.SOCK_STREAM)
    except OSError:
        infos = []
    for fam, *_, sockaddr in infos:
        if fam in families and not is_loopback(sockaddr[0]):
            return sockaddr[0], None
    return name, (
        f"no outward address found (no default route, and host name {name!r} resolves to "
        "loopback only): the link names the host; use this machine's address if it fails"
    )


class ConsoleStopping(Exception):
    """The console is stopping: the work a request waited on is abandoned (HTTP 503)."""


class Background:
    """Daemon threads for the work of the requests that may take seconds (the learning).

    A request awaits :meth:`run`; once :meth:`stop` is called (the server
    is shutting down), every such wait raises :class:`ConsoleStopping` at
    once and new ones are refused, while the threads are left to end or to
    die with the process: they are daemon threads, which the interpreter does
    not wait for at exit. At most ``limit`` threads run; more calls queue.
    """

    def __init__(self, limit: int = 16) -> None:
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._workers = 0
        self._idle = 0
        self._limit = limit
        self._pending: set[asyncio.Future] = set()
        self._on_stop: list[Callable[[], None]] = []
        self.stopping = False

    def on_stop(self, func: Callable[[], None]) -> None:
        """Call ``func()`` when :meth:`stop` is (the learning runs stop with the requests)."""
        self._on_stop.append(func)

    def _work(self) -> None:
        while True:
            with self._lock:
                self._idle += 1
            job = self._jobs.get()
            with self._lock:
                self._idle -= 1
            job()

    async def run(self, func: Callable[..., Any], *args: Any) -> Any:
        """``func(*args)`` in a daemon thread; its result, its exception or
        :class:`ConsoleStopping`."""
        if self.stopping:
            raise ConsoleStopping()
        loop = asyncio.get_running_loop()
        fut = loop.create_future()

        def settle(out: Any, exc: BaseException | None) -> None:
            if fut.done():  # answered already (the console is stopping)
                return
            if exc is None:
                fut.set_result(out)
            else:
                fut.set_exception(exc)

        def job() -> None:
            try:
                out, exc = func(*args), None
            except BaseException as e:  # handed to the request that waits
                out, exc = None, e
            try:
                loop.call_soon_threadsafe(settle, out, exc)
            except RuntimeError:  # the loop is closed: nobody waits any more
                pass

        with self._lock:
            start = self._idle == 0 and self._workers < self._limit
            if start:
                self._workers += 1
        self._jobs.put(job)
        if start:
            threading.Thread(target=self._work, name="pushsafe-rig-work", daemon=True).start()
        self._pending.add(fut)
        try:
            return await fut
        finally:
            self._pending.discard(fut)

    def stop(self) -> None:
        """From now on every wait raises :class:`ConsoleStopping` (call it in the loop)."""
        self.stopping = True
        for func in self._on_stop:
            func()
        for fut in list(self._pending):
            if not fut.done():
                fut.set_exception(ConsoleStopping())


def _text_problem(doc: Any, where: str = "the body") -> str | None:
    """Where ``doc`` holds a string that is not text (a lone surrogate, ``"\\ud800"``)."""
    if isinstance(doc, str):
        try:
            doc.encode("utf-8")
        except UnicodeEncodeError:
            return where
        return None
    if isinstance(doc, dict):
        for key, value in doc.items():
            name = key if isinstance(key, str) and _text_problem(key) is None else None
            if name is None:
                return "a field name"
            found = _text_problem(value, name)
            if found:
                return found
    if isinstance(doc, list):
        for i, value in enumerate(doc):
            found = _text_problem(value, f"{where}[{i}]")
            if found:
                return found
    return None


def _static_pages() -> dict[str, tuple[bytes, str]]:
    """``path -> (body, media type)`` of every servable file in ``static/``; ``/`` is the page."""
    folder = resources.files("pushsafe.rig").joinpath("static")
    pages = {}
    for f in folder.iterdir():
        kind = _MEDIA.get(Path(f.name).suffix)
        if kind is not None and f.is_file():
            pages[f"/{f.name}"] = (f.read_bytes(), kind)
    pages["/"] = pages["/index.html"]
    return pages


def create_app(campaign: Campaign, store: RigStore, *, token: str | None = None, loopback=True):
    """The Starlette application over a campaign and its store.

    Parameters
    ----------
    campaign, store
        What the console shows and where records go.
    token
        Required on every ``/api/`` request when given (``X-Pushsafe-Token``
        header), reads included.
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

    pages = _static_pages()

    def respond(doc: Any, status: int = 200) -> Response:
        body = json.dumps(doc, allow_nan=False).encode()
        return Response(body, status, headers=_SECURITY_HEADERS, media_type="application/json")

    def error(status: int, message: str) -> Response:
        return respond({"error": message}, status)

    learner = campaign.learner
    trials = itertools.count(1)
    background = Background()
    runs = LearningRuns(learner, store) if campaign.learning_on else None
    if runs is not None:
        background.on_stop(runs.stop)

    def stopping(done: str = "") -> Response:
        """503 for a request whose work was abandoned because the console stops."""
        return error(
            503,
            f"{done}the console is stopping (Ctrl-C or SIGTERM at the rig): restart pushsafe "
            "rig on the same --db and reload the page",
        )

    def learned_now(snapshot=_LATEST) -> tuple[Any, bool]:
        """``(learned state shown, whether a run of the file now is under way)``: the latest
        state (or ``snapshot``, taken before a change), and a run asked for where none is."""
        if runs is None:
            return None, False
        learned = runs.latest() if snapshot is _LATEST else snapshot
        running = learned is None or learned.key != runs.key_now()
        if running and snapshot is _LATEST:
            runs.request(if_idle=True)  # the first read after a start, say
        return learned, running

    def state_now(snapshot=_LATEST) -> dict:
        records = store.records()
        learned, running = learned_now(snapshot)
        doc = campaign.state(
            records,
            learned,
            store.predictions(),
            store.log_names(),
            store.upload_history(),
            running=running,
        )
        doc["learning"]["upload_max_bytes"] = UPLOAD_MAX
        return doc

    async def state(snapshot=_LATEST) -> dict:
        return await background.run(state_now, snapshot)

    def changed() -> None:
        """The file changed: learn from it in the background."""
        if runs is not None:
            runs.request()

    def refuse(request: Request, write: bool) -> Response | None:
        """The checks every API request passes first: origin (writes), then the token."""
        origin = request.headers.get("origin")
        foreign = origin is not None and origin.split("://", 1)[-1] != request.headers.get("host")
        if write and foreign:
            return error(403, f"writes come from the console's own page, not from {origin}")
        if token is not None:
            given = request.headers.get(TOKEN_HEADER, "")
            if not hmac.compare_digest(given.encode(), token.encode()):
                return error(
                    401,
                    "missing or wrong token: open the link pushsafe rig printed (...#token=...) "
                    "or paste the token into the page",
                )
        return None

    def api(handler, *, write: bool = False):
        """``handler`` behind the checks of :func:`refuse`."""

        async def endpoint(request: Request) -> Response:
            refused = refuse(request, write)
            if refused is not None:
                return refused
            return await handler(request)

        return endpoint

    async def page(request: Request) -> Response:
        body, kind = pages[request.url.path]
        return Response(body, headers=_SECURITY_HEADERS, media_type=kind)

    async def get_state(request: Request) -> Response:
        try:
            store.check_file()
            return respond(await state())
        except RigStoreUnavailable as exc:
            return error(503, str(exc))
        except ConsoleStopping:
            return stopping()

    def not_json(request: Request) -> Response | None:
        """400 unless the request says its body is JSON."""
        kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if kind != "application/json":
            return error(400, "the body must be JSON (Content-Type: application/json)")
        return None

    def json_doc(raw: bytes) -> tuple[Any, Response | None]:
        """The body's JSON document, or the 400 that refuses it (not JSON, or not text)."""
        try:
            doc = json.loads(raw)
        except (ValueError, UnicodeDecodeError):
            return None, error(400, "the body is not valid JSON")
        where = _text_problem(doc)
        if where is not None:
            return None, error(
                400, f"{where} holds a lone surrogate (such as \\ud800), which is not text"
            )
        return doc, None

    async def post_outcome(request: Request) -> Response:
        if (refused := not_json(request)) is not None:
            return refused
        raw = await request.body()
        if len(raw) > BODY_MAX:
            return error(400, f"the body has {len(raw)} bytes; at most {BODY_MAX}")
        doc, refused = json_doc(raw)
        if refused is not None:
            return refused
        try:
            rec = parse_record(doc, campaign.guard)
            # the state before it flew, learned from every record and upload so far (waited
            # for if a run is under way): the next case and its abort level are its, and its
            # prediction is kept with the record
            before = None if runs is None else await background.run(runs.current)
            nxt = campaign.check_next(store.records(), rec, before)
            store.add(
                rec.beta_deg,
                rec.phi_deg,
                rec.outcome,
                rec.f_measured_n,
                rec.note,
                check=lambda records: campaign.check_next(records, rec, before),
                prediction=campaign.prediction_for(before, rec.beta_deg, rec.phi_deg),
                aborted_at_phi_deg=rec.aborted_at_phi_deg,
                guard_level=nxt.guard_level,
            )
        except RigInputError as exc:
            return error(400, str(exc))
        except RigConflict as exc:
            return error(409, str(exc))
        except RigStoreUnavailable as exc:  # nothing was recorded: say why
            return error(503, f"not recorded: {exc}")
        except (ConsoleStopping, LearningStopped):
            return stopping("not recorded: ")
        changed()
        try:
            return respond(await state(), 201)
        except ConsoleStopping:
            done = f"case ({rec.beta_deg:g}, {rec.phi_deg:g}) is recorded in {store.path}; "
            return stopping(done)

    async def read_capped(request: Request, limit: int) -> bytes | None:
        """The body, or None once it passes ``limit`` bytes (not read further)."""
        chunks, n = [], 0
        async for chunk in request.stream():
            n += len(chunk)
            if n > limit:
                return None
            chunks.append(chunk)
        return b"".join(chunks)

    def too_large() -> Response:
        return error(
            413,
            f"the upload is over {UPLOAD_MAX // (1024 * 1024)} MiB (base64 included; about "
            f"{UPLOAD_MAX * 3 // 4 // (1024 * 1024)} MiB of log files): upload fewer or "
            "shorter logs",
        )

    async def post_logs(request: Request) -> Response:
        if (refused := not_json(request)) is not None:
            return refused
        length = request.headers.get("content-length", "")
        if length.isdigit() and int(length) > UPLOAD_MAX:
            return too_large()
        raw = await read_capped(request, UPLOAD_MAX)
        if raw is None:
            return too_large()
        doc, refused = json_doc(raw)
        if refused is not None:
            return refused
        try:
            beta, phi, files = _parse_logs(doc)
        except (RigInputError, LogRefused) as exc:
            return error(400, str(exc))
        try:
            records = store.records()
        except RigStoreUnavailable as exc:
            return error(503, f"not kept: {exc}")
        rec = next(
            (r for r in reversed(records) if Case(r.beta_deg, r.phi_deg).same_as(Case(beta, phi))),
            None,
        )
        if rec is None:
            return error(
                409,
                f"case ({beta:g}, {phi:g}) has no recorded outcome: record how it ended first, "
                "then upload its logs",
            )
        try:
            flight = await background.run(learner.read_upload, rec, files, f"trial-{next(trials)}")
            check_case(flight, [r for r in records if r.id != rec.id])
        except LogRefused as exc:
            return error(400, f"not kept: {exc}")
        except LogMisfiled as exc:
            return error(409, f"not kept: {exc}")
        except LogCopyFailed as exc:
            return error(503, str(exc))
        except ConsoleStopping:
            return stopping("not kept: ")

        def still_there(now):
            if all(r.id != rec.id for r in now):
                raise RigConflict(
                    f"case ({beta:g}, {phi:g}): its record was undone meanwhile; not kept"
                )

        # what was learned before this upload: the answer shows it, learning.running true
        snapshot = runs.latest() if runs is not None else None
        try:
            upload = store.add_logs(rec.id, files, check=still_there)
        except RigConflict as exc:
            return error(409, str(exc))
        except RigStoreUnavailable as exc:
            return error(503, f"not kept: {exc}")
        learner.remember(upload, flight)
        changed()  # learned from in the background; the answer does not wait for it
        kept = f"the logs of case ({beta:g}, {phi:g}) are kept in {store.path} (upload {upload}); "
        try:
            doc = await state(snapshot)
            ups = store.upload_history().get(rec.id, [])
        except ConsoleStopping:
            return stopping(kept + "nothing was learned from them yet: ")
        except RigStoreUnavailable as exc:
            return error(503, f"{kept}but the state cannot be read now: {exc}")
        doc["upload"] = {
            "id": upload,
            "record_id": rec.id,
            "beta_deg": rec.beta_deg,
            "phi_deg": rec.phi_deg,
            "files": [name for name, _ in files],
            "of_case": ups.index(upload) + 1 if upload in ups else None,
            "uploads_of_case": len(ups),
            "used": bool(ups) and ups[-1] == upload,
        }
        return respond(doc, 201)

    async def undo_last(request: Request) -> Response:
        try:
            undone = store.undo_last()
        except RigStoreUnavailable as exc:
            return error(503, f"not undone: {exc}")
        if undone is None:
            return error(409, "nothing to undo: no outcome is recorded")
        changed()
        try:
            return respond(await state())
        except ConsoleStopping:
            return stopping(f"case ({undone.beta_deg:g}, {undone.phi_deg:g}) is undone; ")

    async def get_csv(request: Request) -> Response:
        # served even when the file is gone: the open connection still holds the records
        headers = dict(_SECURITY_HEADERS)
        headers["content-disposition"] = 'attachment; filename="outcomes.csv"'
        return Response(outcomes_csv(store.records()), headers=headers, media_type="text/csv")

    def plan_now() -> str:
        learned, _ = learned_now()
        return campaign.plan(store.records(), learned).to_csv()

    async def get_plan_csv(request: Request) -> Response:
        headers = dict(_SECURITY_HEADERS)
        headers["content-disposition"] = 'attachment; filename="plan.csv"'
        try:
            text = await background.run(plan_now)
        except RigStoreUnavailable as exc:
            return error(503, str(exc))
        except ConsoleStopping:
            return stopping()
        return Response(text, headers=headers, media_type="text/csv")

    async def on_error(request: Request, exc: Exception) -> Response:  # pragma: no cover
        return JSONResponse({"error": f"internal error: {type(exc).__name__}"}, 500)

    routes = [Route(p, page, methods=["GET"]) for p in pages]
    routes += [
        Route("/api/state", api(get_state), methods=["GET"]),
        Route("/api/outcomes", api(post_outcome, write=True), methods=["POST"]),
        Route("/api/outcomes/last", api(undo_last, write=True), methods=["DELETE"]),
        Route("/api/outcomes.csv", api(get_csv), methods=["GET"]),
        Route("/api/plan.csv", api(get_plan_csv), methods=["GET"]),
        Route("/api/logs", api(post_logs, write=True), methods=["POST"]),
    ]
    middleware = []
    if loopback:
        allowed = ["127.0.0.1", "localhost", "::1", "[::1]"]
        middleware.append(Middleware(TrustedHostMiddleware, allowed_hosts=allowed))
    app = Starlette(routes=routes, middleware=middleware, exception_handlers={500: on_error})
    app.state.background = background  # serve() stops it first when the server shuts down
    app.state.runs = runs  # the learning in the background (None: learning is off)
    return app


def _parse_logs(doc: Any) -> tuple[float, float, list[tuple[str, bytes]]]:
    """Check a ``POST /api/logs`` body: the case and its files (names checked, base64 decoded)."""
    if not isinstance(doc, dict):
        raise RigInputError("the body must be a JSON object")
    extra = sorted(set(doc) - {"beta_deg", "phi_deg", "files"})
    if extra:
        raise RigInputError(f"unknown field {extra[0]!r}; allowed: beta_deg, phi_deg, files")
    beta, phi = abs(_number(doc, "beta_deg")), abs(_number(doc, "phi_deg"))
    files = doc.get("files")
    if not isinstance(files, list) or not 1 <= len(files) <= UPLOAD_FILES:
        raise RigInputError(f"files: a list of 1 to {UPLOAD_FILES} {{name, data}} objects")
    out, seen = [], set()
    for i, f in enumerate(files):
        if not isinstance(f, dict) or set(f) != {"name", "data"}:
            raise RigInputError(f"files[{i}]: an object with name and data (base64)")
        name = check_log_name(f["name"])
        if name in seen:
            raise RigInputError(f"files: {name} is given twice")
        seen.add(name)
        if not isinstance(f["data"], str):
            raise RigInputError(f"{name}: data must be the file's bytes in base64")
        try:
            data = base64.b64decode(f["data"], validate=True)
        except (binascii.Error, ValueError):
            raise RigInputError(f"{name}: data is not valid base64") from None
        if not data:
            raise LogRefused(f"{name}: the file is empty")
        out.append((name, data))
    return beta, phi, out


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
    """Run ``app`` with uvicorn on ``sock`` until Ctrl-C or SIGTERM.

    When it stops, the requests waiting on the learning are answered 503 at
    once (:class:`Background`), the others within :data:`GRACE_S`; then
    uvicorn raises the signal again (Ctrl-C: ``KeyboardInterrupt``).
    """
    uvicorn = require("uvicorn", "rig")
    background = getattr(getattr(app, "state", None), "background", None)

    class Server(uvicorn.Server):
        async def shutdown(self, sockets=None) -> None:
            if background is not None:
                background.stop()
            await super().shutdown(sockets=sockets)

    config = uvicorn.Config(
        app,
        log_level="warning",
        access_log=False,
        lifespan="off",
        timeout_graceful_shutdown=GRACE_S,
    )
    server = Server(config)
    server.run(sockets=[sock])
    # uvicorn raises a captured signal again once the handlers it found are back. A console
    # started with SIGINT ignored (a background job of a script: `pushsafe rig &`) is still
    # stopped by uvicorn's own handler, but that raise then meets the ignored disposition and
    # the run returned normally, exit code 0 and no word: it is a Ctrl-C stop like any other
    captured = getattr(server, "_captured_signals", ())
    if signal.SIGINT in captured:
        raise KeyboardInterrupt
    if signal.SIGTERM in captured and threading.current_thread() is threading.main_thread():
        signal.raise_signal(signal.SIGTERM)
