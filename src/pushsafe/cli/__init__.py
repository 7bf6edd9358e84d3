"""The ``pushsafe`` command line: a thin layer over the library.

One module per command group (``assess``, ``sim``, ``logs``, ``sweep``, ...),
each defining its click commands at module level and listing them in
``COMMANDS``; shared options live in :mod:`pushsafe.cli._options`. Angles are
degrees here and radians inside. Every error is one line on stderr and exit
code 2.
"""

from __future__ import annotations

import click

from .. import __version__
from ..errors import PushsafeError
from . import assess, logs, sim, sweep

__all__ = ["cli", "main"]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="pushsafe")
def cli() -> None:
    """Will every rotor stay within its limit when this multirotor pushes on a tilted surface?

    Start with `pushsafe assess` (the paper's platform unless --platform is given).
    """


for _module in (assess, sim, logs, sweep):
    for _command in _module.COMMANDS:
        cli.add_command(_command)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 for any user error).

    Parameters
    ----------
    argv
        Arguments without the program name; ``None`` reads ``sys.argv``.
    """
    try:
        rv = cli.main(args=argv, prog_name="pushsafe", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.exceptions.Abort:
        click.echo("pushsafe: aborted", err=True)
        return 130
    except click.exceptions.NoArgsIsHelpError as exc:  # `pushsafe`, `pushsafe identify`
        click.echo(exc.ctx.get_help())
        return 0
    except click.ClickException as exc:
        ctx = getattr(exc, "ctx", None)
        where = ctx.command_path if ctx is not None else "pushsafe"
        click.echo(f"{where}: error: {exc.format_message()}", err=True)
        return 2
    except PushsafeError as exc:
        click.echo(f"pushsafe: error: {exc}", err=True)
        return 2
    except BrokenPipeError:  # pragma: no cover - `pushsafe ... | head`
        return 0
    return rv if isinstance(rv, int) else 0
