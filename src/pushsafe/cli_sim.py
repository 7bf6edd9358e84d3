"""CLI commands for the simulator: ``simulate`` and ``campaign``."""

from __future__ import annotations

import click


def register(cli: click.Group) -> None:
    """Add the commands to the ``pushsafe`` group (none yet)."""
