"""CLI command ``rig``: the campaign console in the browser, stored in SQLite."""

from __future__ import annotations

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

__all__ = ["COMMANDS", "rig"]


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
@platform_option
@model_options
def rig(
    cases_spec, zones_spec, db, uncertainty, samples, host, port, token, platform_spec, eta,
    model, criterion,
):  # fmt: skip
    """A campaign console in the browser: plan, next case, set-points, record, undo.

    Every record is committed to --db before the page is answered; restart on
    the same --db to resume. Binds to loopback unless --host and --token say otherwise;
    with a token every API request carries it. For --host 0.0.0.0 the printed link
    names this machine's outward address.
    """
    from ..rig import open_console

    platform = get_platform(platform_spec)
    with interrupted_exits("nothing recorded"):  # Ctrl-C during the P(failure) estimate
        console = open_console(
            platform,
            load_cases(cases_spec),
            zone_source(platform, zones_spec, eta, model, criterion),
            db,
            eta=eta,
            model=model,
            criterion=criterion,
            uncertainty=uncertainty,
            samples=samples,
            host=host,
            port=port,
            token=token,
        )
    n = len(console.store.records())
    where = "" if console.address == console.host else f"listening on {host}; "
    if console.address_note:
        click.echo(f"pushsafe rig: {console.address_note}")
    click.echo(
        f"pushsafe rig: {console.link}  ({where}campaign file {db}: {n} records; Ctrl-C stops)"
    )
    console.serve()


COMMANDS = [rig]
