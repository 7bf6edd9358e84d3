"""A campaign console for the person at the rig, in the browser, that loses nothing.

:func:`open_console` checks everything (cases, zones, the ``--db`` file, the
bind address and token) before anything listens; :meth:`Console.serve` then
runs the page and its JSON API with uvicorn until Ctrl-C.

* :mod:`.store`: the SQLite file (WAL, one committed transaction per record);
* :mod:`.campaign`: plan, stop rule, set-points and record checks;
* :mod:`.learning`: the uploaded logs, the learned vehicle and its predictions, learned
  in the background (one run at a time, the newest state wins);
* :mod:`.app`: the Starlette application and the server.

Needs ``pip install 'pushsafe[rig]'`` (Starlette and uvicorn).
"""

from __future__ import annotations

import socket
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import PushsafeError
from ..guard import parse_guard
from ..planning import Case
from ..platform import Platform
from ..zones import ZoneSettings, ZoneSource, zone_settings
from .app import check_bind, create_app, is_loopback, listen, outward_host, serve
from .campaign import Campaign
from .learning import RigLearner, sweep_stale_copies
from .store import RigStore

__all__ = ["Campaign", "Console", "RigStore", "create_app", "open_console"]


@dataclass
class Console:
    """A console ready to serve: the app, its store and the listening socket.

    Attributes
    ----------
    host : str
        The address it listens on (``0.0.0.0``: every interface).
    address : str
        The address another machine opens the page by (see
        :func:`~pushsafe.rig.app.outward_host`); ``host`` itself unless that
        is a wildcard.
    address_note : str or None
        Why ``address`` may not work from another machine (``None``: found).
    """

    campaign: Campaign
    store: RigStore
    app: object
    sock: socket.socket
    host: str
    token: str | None
    address: str = ""
    address_note: str | None = None

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    @property
    def url(self) -> str:
        """``http://ADDRESS:PORT/``: the page, by an address that reaches it."""
        host = self.address or self.host
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}/"

    @property
    def link(self) -> str:
        """:attr:`url` with ``#token=...`` where a token guards the console.

        The token travels in the fragment, which a browser never sends: the
        page keeps it for the tab and sends it as a header.
        """
        return self.url + (f"#token={self.token}" if self.token else "")

    def serve(self) -> None:
        """Serve until Ctrl-C or SIGTERM; the store is closed and the log copies removed
        afterwards (Ctrl-C raises ``KeyboardInterrupt`` then; what SIGTERM does is the
        caller's handler's: ``pushsafe rig`` stops as for Ctrl-C, exit code 143)."""
        try:
            serve(self.app, self.sock)
        finally:
            self.close()

    def close(self) -> None:
        """Stop the learning, close the store and remove the learner's private copies of the
        logs (a learning run still under way is abandoned: the file keeps what it learns from,
        and the next console learns again)."""
        runs = getattr(getattr(self.app, "state", None), "runs", None)
        if runs is not None:
            runs.stop()
        self.store.close()
        if self.campaign.learner is not None:
            self.campaign.learner.close()


def open_console(
    platform: Platform,
    cases: Sequence[Case],
    zones: ZoneSource,
    db: str | Path,
    *,
    settings: ZoneSettings | None = None,
    uncertainty: str | Path | None = None,
    samples: int | None = None,
    host: str = "127.0.0.1",
    port: int = 8000,
    token: str | None = None,
    headroom=None,
    max_risk: float = 0.05,
    seed: int = 0,
    guard=None,
) -> Console:
    """Check the inputs, open (or create) the campaign file and bind the socket.

    Parameters
    ----------
    platform, cases, zones
        The campaign.
    db
        SQLite file of the records; resumed when it exists (and refused if it
        was made for another platform, other cases or other zones).
    settings
        Settings of the set-point model (default :class:`~pushsafe.zones.ZoneSettings`).
    uncertainty
        Uncertainty TOML: P(failure) of each case (static backend, ``samples``
        per case) is shown beside the plan. ``None``: not shown.
    host, port
        Where to listen (loopback by default; ``port = 0`` picks a free one).
    token
        Required for a non-loopback ``host``; every API request (reads
        included) then carries it.
    headroom
        A :class:`~pushsafe.learn.Headroom` or one number (share of ``T_max``):
        the console learns from the uploaded logs and outcomes, shows its
        predictions and does not run a case whose predicted P(failure)
        exceeds ``max_risk``. ``None``: uploaded logs are kept, nothing is learned.
    max_risk
        See ``headroom``.
    seed
        The learning sampler's seed.
    guard
        The run-time guard (:func:`pushsafe.guard.parse_guard`: ``"off"``, ``"auto"``, a
        level in ``(0, 1)`` or :class:`~pushsafe.guard.GuardSettings`; None: off). With
        one, every case carries its abort level and a case may be recorded ``aborted``.

    Raises
    ------
    PushsafeError
        One line for any input that cannot be used; nothing listens then.
    """
    check_bind(host, token)
    if not (isinstance(max_risk, (int, float)) and 0.0 <= max_risk <= 1.0):
        raise PushsafeError(f"max_risk = {max_risk!r}: must be in [0, 1]", param="max_risk")
    if headroom is not None and not hasattr(headroom, "at"):
        from ..learn import Headroom

        headroom = Headroom.given(float(headroom))
    settings = zone_settings(settings)
    guard = parse_guard(guard)
    sweep_stale_copies()  # the log copies of consoles killed before (kill -9, power cut)
    campaign = Campaign(platform, list(cases), zones, settings)
    campaign.learner = RigLearner(platform, headroom, settings.model, seed)
    campaign.max_risk = max_risk
    campaign.guard = guard
    campaign.plan([])  # the cases and zones work before a file is made
    if uncertainty is not None:
        campaign.with_failure_probability(uncertainty, samples)
    sock = listen(host, port)  # before the file: a port in use leaves no new file behind
    try:
        store = RigStore(db, campaign.fingerprint())
    except BaseException:
        sock.close()
        campaign.learner.close()
        raise
    try:
        campaign.plan(store.records())
        app = create_app(campaign, store, token=token, loopback=is_loopback(host))
        if app.state.runs is not None:  # learned again from the file, in the background
            app.state.runs.request()
    except BaseException:
        store.close()
        sock.close()
        campaign.learner.close()
        raise
    address, note = outward_host(host)
    return Console(campaign, store, app, sock, host, token, address, note)
