"""CLI command ``rig``: the campaign console in the browser, stored in SQLite.

Ctrl-C and SIGTERM stop it the same way: the requests in flight are
answered (those waiting on the learning at once, with 503), the campaign
file is closed and the private copies of the logs removed; one line on
stderr, exit code 130 (Ctrl-C) or 143 (SIGTERM, 128 + 15).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

import click

from ._interrupt import interrupted_exits
from ._options import (
    cases_option,
    get_platform,
    load_cases,
    model_options,
    platform_option,
    zone_source,
    zones_option,
)
from .assess import MAX_RISK
from .learn import _headroom

__all__ = ["COMMANDS", "rig"]

#: Exit codes of a console stopped by Ctrl-C and by SIGTERM (128 + the signal's number).
STOPPED_BY = {"Ctrl-C": 130, "SIGTERM": 128 + signal.SIGTERM}


class _Terminated(Exception):
    """SIGTERM arrived: stop as for Ctrl-C."""


@contextlib.contextmanager
def _sigterm_stops() -> Iterator[None]:
    """SIGTERM raises :class:`_Terminated` in the main thread (as Ctrl-C raises
    ``KeyboardInterrupt``), so the console closes its file and removes its log copies."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise _Terminated()

    was = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, was)


@click.command()
@cases_option
@zones_option
@click.option(
    "--db", required=True, metavar="FILE.sqlite", help="Campaign file (resumed if it exists)."
)
@click.option(
    "--uncertainty",
    default=None,
    metavar="FILE.toml|default",
    help="Show each case's simulated P(failure) (static backend, --samples each).",
)
@click.option("--samples", type=int, default=40, show_default=True, help="Episodes per case.")
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to listen on.")
@click.option("--port", type=int, default=8000, show_default=True, help="Port (0: any free one).")
@click.option(
    "--token",
    default=None,
    envvar="PUSHSAFE_RIG_TOKEN",
    help="Secret every API request must carry (needed off loopback; or $PUSHSAFE_RIG_TOKEN).",
)
@click.option(
    "--headroom",
    "headroom_text",
    default=None,
    metavar="auto|H",
    help="Learn from the logs uploaded in the page: control headroom, share of T_max, "
    "measured in the simulator per case and cached (auto) or given. Without it logs are "
    "kept but nothing is learned.",
)
@click.option(
    "--max-risk",
    type=float,
    default=MAX_RISK,
    show_default=True,
    help="With --headroom: a case whose learned P(failure) exceeds this is not run "
    f"(as plan --learned: {MAX_RISK:g} x 15 cases expects under one failure).",
)
@click.option(
    "--guard",
    "guard_text",
    default="off",
    show_default=True,
    metavar="LEVEL|auto|off",
    help="Fly guarded pushes: abort if any motor command exceeds LEVEL (normalised, e.g. "
    "0.93), or a level per case from its learned prediction (auto; the cap without one). "
    "Every case shows its level, and a case may be recorded aborted with the roll reached.",
)
@platform_option
@model_options
def rig(
    cases_spec, zones_spec, db, uncertainty, samples, host, port, token, headroom_text,
    max_risk, guard_text, platform_spec, zone_settings,
):  # fmt: skip
    """A campaign console in the browser: plan, next case, set-points, record, undo.

    Every record is committed to --db before the page is answered; restart on
    the same --db to resume. After a record, the page takes that case's log files
    (kept in --db); with --headroom it learns from them and holds back a case whose
    P(failure) exceeds --max-risk; the learning runs in the background and the page
    says so. With --guard every case shows its abort level and ramp, and a case may
    be recorded aborted with the roll it reached. Binds to loopback unless --host and
    --token say otherwise; with a token every API request carries it. For --host
    0.0.0.0 the printed link names this machine's outward address. Ctrl-C or SIGTERM
    stops it at once (exit code 130 or 143), even while it learns.
    """
    from ..errors import PushsafeError
    from ..guard import parse_guard
    from ..rig import open_console

    try:
        guard = parse_guard(guard_text)
    except PushsafeError as exc:
        raise click.BadParameter(str(exc).removeprefix("guard = "), param_hint="--guard") from None
    platform = get_platform(platform_spec)
    console = None
    try:
        with _sigterm_stops():
            with interrupted_exits("nothing recorded"):  # Ctrl-C during the P(failure) estimate
                cases = load_cases(cases_spec)
                headroom = None
                if headroom_text is not None:
                    # measured per case in the simulator (cached), given as (beta, phi) pairs
                    pairs = [(c.beta_deg, c.phi_deg) for c in cases]
                    headroom = _headroom(headroom_text, platform, pairs, show=True)
                console = open_console(
                    platform,
                    cases,
                    zone_source(platform, zones_spec, zone_settings),
                    db,
                    settings=zone_settings,
                    uncertainty=uncertainty,
                    samples=samples,
                    host=host,
                    port=port,
                    token=token,
                    headroom=headroom,
                    max_risk=max_risk,
                    guard=guard,
                )
            n = len(console.store.records())
            where = "" if console.address == console.host else f"listening on {host}; "
            if console.address_note:
                click.echo(f"pushsafe rig: {console.address_note}")
            click.echo(
                f"pushsafe rig: {console.link}  ({where}campaign file {db}: {n} records; "
                "Ctrl-C stops)"
            )
            console.serve()
    except (KeyboardInterrupt, _Terminated) as stop:
        how = "SIGTERM" if isinstance(stop, _Terminated) else "Ctrl-C"
        kept = (
            f"every record and upload it acknowledged is in {db}"
            if console is not None
            else "nothing served"
        )
        click.echo(f"pushsafe rig: stopped ({how}); {kept}", err=True)
        raise click.exceptions.Exit(STOPPED_BY[how]) from None


COMMANDS = [rig]
