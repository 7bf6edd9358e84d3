"""Helpers for the rig tests: a real uvicorn server in a thread or a subprocess, HTTP calls."""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from contextlib import contextmanager


def call(
    base: str,
    method: str,
    path: str,
    body=None,
    headers=None,
    raw: bytes | None = None,
    timeout: float = 10,
):
    """``(status, parsed JSON or text, headers)`` of one request (``timeout`` s; a request
    that learns takes seconds)."""
    h = {"Accept": "application/json"}
    data = raw
    if body is not None:
        data = json.dumps(body).encode()
        h["Content-Type"] = "application/json"
    h.update(headers or {})
    req = urllib.request.Request(base + path, data=data, method=method, headers=h)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            status, text, hdrs = r.status, r.read().decode(), r.headers
    except urllib.error.HTTPError as e:
        status, text, hdrs = e.code, e.read().decode(), e.headers
    if "json" in (hdrs.get("content-type") or ""):
        return status, json.loads(text), hdrs
    return status, text, hdrs


def settled(base: str, headers=None, within: float = 180) -> dict:
    """The state once the console's background learning has caught up with its file
    (``learning.running`` false): read again until then, for at most ``within`` s."""
    deadline = time.monotonic() + within
    while True:
        status, doc, _ = call(base, "GET", "/api/state", headers=headers, timeout=within)
        assert status == 200, (status, doc)
        if not doc["learning"].get("running"):
            return doc
        if time.monotonic() > deadline:
            raise AssertionError(f"still learning after {within:g} s: {doc['learning']}")
        time.sleep(0.05)


@contextmanager
def thread_server(console):
    """Serve a :class:`pushsafe.rig.Console` with uvicorn in a thread; yields the base URL."""
    import uvicorn

    config = uvicorn.Config(console.app, log_level="warning", access_log=False, lifespan="off")
    server = uvicorn.Server(config)
    t = threading.Thread(target=server.run, kwargs={"sockets": [console.sock]}, daemon=True)
    t.start()
    deadline = time.monotonic() + 20
    while not server.started:
        if time.monotonic() > deadline or not t.is_alive():
            raise RuntimeError("the rig server did not start")
        time.sleep(0.02)
    try:
        yield console.url.rstrip("/")
    finally:
        server.should_exit = True
        t.join(timeout=10)
        console.close()


class RigProcess:
    """``pushsafe rig`` in a subprocess on a free port (loopback unless ``--host`` says).

    ``lines`` are what it printed on start (the link last), ``link`` the
    printed link, ``url`` the link without its ``#token=...`` and ``token``
    that token (``None`` without one). ``tmp``: its temporary folder
    (``$TMPDIR``), the caller's to remove where given; ``env``: more of its
    environment.
    """

    def __init__(self, *args: str, tmp=None, env=None) -> None:
        # its temporary files go to a folder of its own, removed when it ends (kill -9 included)
        self.own_tmp = tmp is None
        self.tmp = tempfile.mkdtemp(prefix="pushsafe-test-rig-") if tmp is None else str(tmp)
        env = dict(os.environ, PYTHONUNBUFFERED="1", TMPDIR=self.tmp, **(env or {}))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "pushsafe", "rig", "--port", "0", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.lines = []
        while len(self.lines) < 5 and "http://" not in "".join(self.lines[-1:]):
            self.lines.append(self.proc.stdout.readline().rstrip("\n"))
        line = self.lines[-1]
        if "http://" not in line:
            self.proc.kill()
            raise RuntimeError(f"rig did not start: {self.lines!r} {self.proc.stderr.read()!r}")
        self.link = line.split()[2]
        self.url, _, frag = self.link.partition("#")
        self.url = self.url.rstrip("/")
        self.token = frag.removeprefix("token=") or None
        self.headers = {"X-Pushsafe-Token": self.token} if self.token else {}
        deadline = time.monotonic() + 20
        while True:
            try:
                if call(self.url, "GET", "/api/state", headers=self.headers)[0] == 200:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                self.kill()
                raise RuntimeError("rig did not answer")
            time.sleep(0.05)

    def kill(self) -> None:
        """``kill -9``: no shutdown, no flush, nothing."""
        self.proc.kill()
        self.proc.wait(timeout=10)
        self.proc.stdout.close()
        self.proc.stderr.close()
        if self.own_tmp:
            shutil.rmtree(self.tmp, ignore_errors=True)

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:  # pragma: no cover
            self.proc.kill()
            self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()
        if self.own_tmp:
            shutil.rmtree(self.tmp, ignore_errors=True)

    def signal(self, sig: int, within: float = 10) -> tuple[int, str, float]:
        """Send ``sig``; ``(exit code, stderr, seconds it took to exit)``."""
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout=within)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            rc = None
        took = time.monotonic() - t0
        err = self.proc.stderr.read()
        self.proc.stdout.close()
        self.proc.stderr.close()
        if self.own_tmp:
            shutil.rmtree(self.tmp, ignore_errors=True)
        return rc, err, took


def fill(folder) -> None:
    """Write a file that takes every free byte of ``folder``'s disk (a full disk)."""
    with open(folder / "filler", "wb", buffering=0) as fh:
        try:
            while fh.write(b"x" * 65536):
                pass
        except OSError as exc:
            if exc.errno != errno.ENOSPC:
                raise
