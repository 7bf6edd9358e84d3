"""CLI command ``rig``: the campaign console in the browser, stored in SQLite."""

from __future__ import annotations

import click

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
    help="Secret every write must carry (needed off loopback; or $PUSHSAFE_RIG_TOKEN).",
)
@platform_option
@model_options
def rig(
    cases_spec, zones_spec, db, uncertainty, samples, host, port, token, platform_spec, eta,
    model, criterion,
):  # fmt: skip
    """A campaign console in the browser: plan, next case, set-points, record, undo.

    Every record is committed to --db before the page is answered; restart on
    the same --db to resume. Binds to loopback unless --host and --token say otherwise.
    """
    from ..rig import open_console

    platform = get_platform(platform_spec)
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
    link = console.url + (f"#token={token}" if token else "")
    n = len(console.store.records())
    click.echo(f"pushsafe rig: {link}  (campaign file {db}: {n} records; Ctrl-C stops)")
    console.serve()


COMMANDS = [rig]
