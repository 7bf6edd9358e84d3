"""Ctrl-C while a command flies episodes: one line, exit code 130, workers stopped."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import click

from ..sweep.runner import SweepInterrupted

__all__ = ["interrupted_exits"]


@contextlib.contextmanager
def interrupted_exits(written: str = "nothing written") -> Iterator[None]:
    """Turn :class:`~pushsafe.sweep.runner.SweepInterrupted` into one line and exit 130.

    The runner has stopped its workers already; ``written`` says what the
    command leaves behind (``"nothing written"`` by default).
    """
    try:
        yield
    except SweepInterrupted as stop:
        ctx = click.get_current_context(silent=True)
        where = ctx.command_path if ctx is not None else "pushsafe"
        kept = f"kept in {stop.out}" if stop.out is not None else written
        click.echo(
            f"{where}: interrupted: {stop.stored} of {stop.total} episodes finished; {kept}",
            err=True,
        )
        raise click.exceptions.Exit(130) from None
