"""The ``pushsafe`` command line: a thin layer over the library.

One module per command group (``assess``, ``sim``, ``logs``, ``sweep``, ...),
each defining its click commands at module level and listing them in
``COMMANDS``; shared options live in :mod:`pushsafe.cli._options`. Angles are
degrees here and radians inside. Every error is one line on stderr and exit
code 2.
"""

from __future__ import annotations

import errno
import functools
import os
import re
import sys

import click

from .._version import __version__
from ..errors import SWITCH, PushsafeError
from . import assess, calibrate, design, learn, logs, optimize, rig, sim, sweep

__all__ = ["cli", "flag_for", "main", "with_flag", "with_switches"]


class _Group(click.Group):
    """The ``pushsafe`` group: the command list shows each command's whole first sentence
    (wrapped), not click's 45-character cut."""

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = []
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is not None and not cmd.hidden:
                rows.append((name, cmd.get_short_help_str(limit=300)))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="pushsafe")
def cli() -> None:
    """Will every rotor stay within its limit when this multirotor pushes on a tilted surface?

    Start with `pushsafe assess` (the paper's platform unless --platform is given).
    """


def flag_for(ctx: click.Context | None, param: str) -> str:
    """The command-line option of the library parameter ``param`` in this command.

    Matches an option's destination (``platform_spec``) or its name
    (``--platform`` for ``platform``); otherwise ``--`` + the name with dashes.
    """
    if ctx is not None:
        for p in ctx.command.params:
            names = {p.name} | {o.lstrip("-").replace("-", "_") for o in p.opts}
            if param in names and isinstance(p, click.Option):
                return max(p.opts, key=len)
            if param in names:  # an argument: its metavar
                return p.human_readable_name
    return "--" + param.replace("_", "-")


def with_flag(message: str, param: str, flag: str) -> str:
    """``message`` speaking of ``flag`` where the library spoke of ``param``.

    >>> with_flag("duration = 0 s: must be in (0, 600]", "duration", "--duration")
    '--duration 0 s: must be in (0, 600]'
    >>> with_flag("must be >= 0", "seed", "--seed")
    '--seed: must be >= 0'
    """
    m = re.match(rf"{re.escape(param)}\b( = | )?", message)
    if m:
        return flag + (" " if m.group(1) else "") + message[m.end() :]
    return f"{flag}: {message}"


def with_switches(message: str, switches: dict[str, str], known: set[str]) -> str:
    """``message`` naming each library switch ``name=True`` by its flag in ``switches`` (this
    command's flags by name); ``known`` are the names of every command's flags.

    A switch is named in a clause of its own, after ``"; "``; a clause naming a known switch
    that this command does not have is left out (the command cannot do what it offers).
    Anything else (a value a user typed, say) is left as it is.

    >>> known = {"force", "allow_damaged"}
    >>> with_switches("out p.toml: exists; force=True replaces it", {"force": "--force"}, known)
    'out p.toml: exists; --force replaces it'
    >>> with_switches("cut.ulg: truncated; allow_damaged=True reads what could be read", {}, known)
    'cut.ulg: truncated'
    >>> with_switches("a.ulg: bad; names 'x=True': expected KEY=NAME", {}, known)
    "a.ulg: bad; names 'x=True': expected KEY=NAME"
    """

    def named(clause: str) -> set[str]:
        return {n for n in re.findall(_SWITCH, clause) if n in known}

    clauses = message.split("; ")
    kept = [c for i, c in enumerate(clauses) if i == 0 or named(c) <= set(switches)]
    return re.sub(
        _SWITCH,
        lambda m: switches.get(m.group(1), m.group(0)) if m.group(1) in known else m.group(0),
        "; ".join(kept),
    )


_SWITCH = SWITCH


def _switches(ctx: click.Context | None) -> dict[str, str]:
    """The on/off flags of this command (``--force``, ``--allow-damaged``) by their names."""
    if ctx is None:
        return {}
    return {
        p.name: max(p.opts, key=len)
        for p in ctx.command.params
        if isinstance(p, click.Option) and p.is_flag and p.name and p.opts
    }


@functools.cache
def _all_switches() -> frozenset[str]:
    """The names of every command's on/off flags."""
    names: set[str] = set()

    def walk(cmd: click.Command) -> None:
        if isinstance(cmd, click.Group):
            for sub in cmd.commands.values():
                walk(sub)
        names.update(
            p.name for p in cmd.params if isinstance(p, click.Option) and p.is_flag and p.name
        )

    walk(cli)
    return frozenset(names - {"help", "version"})


def _speak_flags(command: click.Command) -> click.Command:
    """Wrap a command (and a group's subcommands) so library errors name their option."""
    if isinstance(command, click.Group):
        for sub in command.commands.values():
            _speak_flags(sub)
        return command
    callback = command.callback

    @functools.wraps(callback)
    def wrapped(*args, **kwargs):
        try:
            return callback(*args, **kwargs)
        except OSError as exc:  # unhandled (stdout on a full disk): main prints one line
            ctx = click.get_current_context(silent=True)
            if ctx is not None:
                exc.command_path = ctx.command_path
            raise
        except PushsafeError as exc:
            ctx = click.get_current_context(silent=True)
            if exc.param:
                exc.args = (with_flag(str(exc), exc.param, flag_for(ctx, exc.param)),)
                exc.param = None
            exc.args = (with_switches(str(exc), _switches(ctx), _all_switches()),)
            if ctx is not None:  # errors name the command, as click's usage errors do
                exc.command_path = ctx.command_path
            raise

    command.callback = wrapped
    return command


for _module in (assess, design, optimize, sim, logs, sweep, rig, calibrate, learn):
    for _command in _module.COMMANDS:
        cli.add_command(_speak_flags(_command))


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 for any user error).

    Parameters
    ----------
    argv
        Arguments without the program name; ``None`` reads ``sys.argv``.
    """
    try:
        rv = cli.main(args=argv, prog_name="pushsafe", standalone_mode=False)
        sys.stdout.flush()  # `> file` on a full disk fails here for a short output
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
        where = getattr(exc, "command_path", None) or "pushsafe"
        click.echo(f"{where}: error: {exc}", err=True)
        return 2
    except OSError as exc:
        where = getattr(exc, "command_path", None) or "pushsafe"
        _drop_stdout()  # what is still buffered would fail again at exit, with a traceback
        if exc.errno == errno.EPIPE:  # `pushsafe ... | head`: the reader has gone; say nothing
            return 1
        what = f"{exc.filename}: " if exc.filename else "cannot write the output: "
        click.echo(f"{where}: error: {what}{exc.strerror or exc}", err=True)
        return 2
    return rv if isinstance(rv, int) else 0


def _drop_stdout() -> None:
    """Point standard output at the null device, so that the interpreter's last flush passes."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a test's capture has no file descriptor
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, fd)
    finally:
        os.close(null)
