"""Pieces shared by every CLI command: options, output, one-line errors."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any

import click

from .._util import prepare_out_dir as _prepare_out_dir
from ..errors import PushsafeError
from ..platform import PRESETS, Platform, load_platform
from ..statics import MODELS
from ..zones import ROTORS, ZoneSettings

__all__ = [
    "cases_option",
    "echo_json",
    "format_option",
    "get_platform",
    "guard_option",
    "load_cases",
    "model_options",
    "parse_float_list",
    "platform_option",
    "prepare_out_dir",
    "zone_source",
    "zones_option",
]


def platform_option(f):
    """``--platform P``: a preset name or a TOML path (default ``x500-paper``)."""
    return click.option(
        "--platform",
        "platform_spec",
        default="x500-paper",
        show_default=True,
        metavar="P",
        help=f"Preset ({', '.join(PRESETS)}) or path of a platform TOML file.",
    )(f)


def model_options(f):
    """``--eta``, ``--model`` and ``--rotors``, given to the command as one ``zone_settings``.

    The command receives a :class:`~pushsafe.zones.ZoneSettings` (checked when it
    runs, so a bad ``--eta`` is one line naming the flag), the value in which the
    three travel through the library.
    """

    body = f

    @functools.wraps(body)
    def command(*args, eta, model, rotors, **kwargs):
        return body(*args, zone_settings=ZoneSettings(eta, model, rotors), **kwargs)

    f = click.option(
        "--rotors",
        type=click.Choice(ROTORS),
        default="all",
        show_default=True,
        help="Rotors checked against the limits: every rotor, or the paper's T_out only.",
    )(command)
    f = click.option(
        "--model",
        type=click.Choice(MODELS),
        default="consistent",
        show_default=True,
        help="Per-rotor model: 'consistent' (rigid-body allocation) or the printed 'paper' one.",
    )(f)
    f = click.option(
        "--eta",
        type=float,
        default=0.7,
        show_default=True,
        help="Safety factor, in (0, 0.9].",
    )(f)
    return f


def format_option(choices=("table", "json", "csv"), default="table"):
    """``--format``."""
    return click.option(
        "--format", "fmt", type=click.Choice(choices), default=default, show_default=True
    )


def guard_option(help_text: str):
    """``--guard LEVEL|auto|off`` (:func:`pushsafe.guard.parse_guard`), as ``guard``."""

    def convert(ctx, param, value):
        from ..guard import parse_guard

        try:
            return parse_guard(value)
        except PushsafeError as exc:
            raise click.BadParameter(str(exc).removeprefix("guard = "), param=param) from None

    return click.option(
        "--guard",
        "guard",
        default="off",
        show_default=True,
        metavar="LEVEL|auto|off",
        callback=convert,
        help=help_text,
    )


def cases_option(f):
    """``--cases paper|FILE.csv``."""
    return click.option(
        "--cases",
        "cases_spec",
        default="paper",
        show_default=True,
        metavar="paper|FILE.csv",
        help="The paper's 15 cases, or a CSV with columns beta_deg,phi_deg.",
    )(f)


def zones_option(f):
    """``--zones paper|TABLE.csv`` (default: zones from the model)."""
    return click.option(
        "--zones",
        "zones_spec",
        default=None,
        metavar="paper|TABLE.csv",
        help="Use a zone table (the paper's Table 1, or a CSV like it) instead of the model.",
    )(f)


def load_cases(spec: str):
    """The cases named by ``--cases``."""
    from ..planning import paper_cases, read_cases

    return paper_cases() if spec == "paper" else read_cases(spec)


def zone_source(platform: Platform, zones_spec: str | None, settings: ZoneSettings):
    """A zone table (``--zones``), or the model's zones of ``settings``."""
    from ..zones import read_zone_table

    return read_zone_table(zones_spec) if zones_spec else settings.zone_source(platform)


def get_platform(spec: str) -> Platform:
    """Load the platform named on the command line."""
    return load_platform(spec)


def parse_float_list(text: str, name: str) -> list[float]:
    """``"10,30,60"`` -> ``[10.0, 30.0, 60.0]``; raise a one-line error naming ``name``."""
    out = []
    for part in text.split(","):
        part = part.strip()
        try:
            v = float(part)
        except ValueError:
            raise PushsafeError(f"{name} = {text!r}: {part!r} is not a number") from None
        if not math.isfinite(v):
            raise PushsafeError(f"{name} = {text!r}: {part!r} is not a finite number")
        out.append(v)
    if not out:
        raise PushsafeError(f"{name} is empty")
    return out


def echo_json(obj: Any) -> None:
    """Print ``obj`` as indented JSON."""
    click.echo(json.dumps(obj, indent=2, allow_nan=False))


def prepare_out_dir(path: str | Path) -> Path:
    """Check the output folder can be made and written (made when written); one line if not."""
    return _prepare_out_dir(path)
