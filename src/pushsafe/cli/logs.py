"""CLI commands for flight logs: ``identify hover``, ``identify geometry``, ``validate``.

Thin wrappers: each parses its options, makes one call into :mod:`pushsafe.logs`
and prints the result. Option destinations are the library's parameter names,
so a library error naming ``motor_order`` is printed as ``--motor-order``.
Warnings from the readers (a corrupt-flagged ULog, dropouts, a fallback
source) are printed as ``pushsafe: warning: ...`` lines on stderr after a
successful run; an error is one line and exit code 2.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator

import click

from ..statics import MODELS
from ._options import echo_json, format_option, platform_option

__all__ = ["COMMANDS", "geometry", "hover", "identify", "validate_cmd"]


@contextlib.contextmanager
def _warnings_to_stderr() -> Iterator[None]:
    """Collect warnings; print each as one line on stderr if the command succeeds."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    seen = set()
    for w in caught:
        msg = str(w.message)
        if msg not in seen:
            seen.add(msg)
            click.echo(f"pushsafe: warning: {msg}", err=True)


def _names_option(f):
    return click.option(
        "--name",
        "names",
        multiple=True,
        metavar="KEY=NAME",
        help="Override a ULog topic or field name (e.g. hover=hover_thrust_estimate); repeatable.",
    )(f)


def _damaged_option(f):
    return click.option(
        "--allow-damaged",
        is_flag=True,
        help="Use a truncated or corrupt-flagged ULog (what could be read), with a warning.",
    )(f)


def _float_option(name: str, dest: str, default: float, text: str):
    return click.option(name, dest, type=float, default=default, show_default=True, help=text)


@click.group()
def identify() -> None:
    """Identify the platform from a PX4 flight log (ULog)."""


@identify.command("hover")
@click.argument("log", type=click.Path(dir_okay=False))
@click.option(
    "--mass", type=float, required=True, help="Mass that flew, kg (with the link if mounted)."
)
@click.option("--g", "g", type=float, default=9.81, show_default=True, help="Gravity, m/s^2.")
@click.option(
    "--rotors", type=int, default=None, help="Rotor count if the log has no CA_ROTOR_COUNT [4]."
)
@click.option(
    "--thrust-curve",
    type=float,
    default=None,
    metavar="K",
    help="Normalised values are raw signals with thrust/thrust_max = (1-K) u + K u^2.",
)
@_float_option("--max-vz", "max_vz", 1.0, "Steady hover: |vz| limit, m/s.")
@_float_option("--max-vxy", "max_vxy", 1.0, "Steady hover: horizontal speed limit, m/s.")
@_float_option("--max-az", "max_az", 0.5, "Steady hover: |az| limit, m/s^2.")
@click.option(
    "--window",
    default=None,
    metavar="T0:T1",
    help="Only samples in this time window, s on the log clock.",
)
@_names_option
@_damaged_option
@format_option(("table", "json"))
def hover(log, mass, fmt, **opts):
    """C_h = T_hover / T_sum_max and T_max from the hover in LOG (paper Sec. V-A).

    Uses the valid hover_thrust_estimate samples in steady hover, else the
    thrust set-point in detected hover windows, else MPC_THR_HOVER (with a
    warning). Normalised thrust is taken as proportional to thrust.
    """
    from ..logs.hover import identify_hover

    with _warnings_to_stderr():
        r = identify_hover(log, mass, **opts)
        echo_json(r.to_dict()) if fmt == "json" else click.echo(r.to_table())


@identify.command("geometry")
@click.argument("log", type=click.Path(dir_okay=False))
@click.option(
    "--out", type=click.Path(dir_okay=False), default=None, help="Write the platform TOML here."
)
@click.option("--force", is_flag=True, help="Replace an existing --out file.")
@click.option(
    "--link-side",
    type=click.Choice(["left", "right", "front", "back"]),
    default="left",
    show_default=True,
    help="Side of the vehicle the link (and the surface) is on.",
)
@click.option(
    "--set",
    "values",
    multiple=True,
    metavar="KEY=VALUE",
    help="Fill a value the log cannot give (vehicle.mass=2.0, manipulator.b1=0.11, ...).",
)
@_damaged_option
@format_option(("toml", "table", "json"), default="toml")
def geometry(log, out, fmt, **opts):
    """Rotor layout from CA_ROTOR_COUNT and CA_ROTOR{i}_PX/_PY/_KM as a platform TOML.

    PX4's FRD body frame becomes pushsafe's FLU frame: px = PX, py = -PY,
    km = -KM. Rotor i (1..N) is PX4's CA_ROTOR{i-1}. Values the log cannot
    give are '# FILL IN:' lines; the command lists them on stderr.
    """
    from ..logs.geometry import identify_geometry

    with _warnings_to_stderr():
        g = identify_geometry(log, out=out, **opts)
        if fmt == "json":
            echo_json({**g.to_dict(), "toml": g.to_toml()})
        elif fmt == "table" or out is not None:
            click.echo(g.to_table() + "".join(f"\nwrote {f}" for f in g.files))
        else:
            click.echo(g.to_toml(), nl=False)
        if g.missing():
            missing = ", ".join(g.missing())
            warnings.warn(
                f"fill in before loading the platform: {missing} (the '# FILL IN:' lines)",
                UserWarning,
                stacklevel=1,
            )


@click.command("validate")
@click.option(
    "--wrench",
    required=True,
    type=click.Path(),
    help="Force/torque record: ROS 1 .bag, ROS 2 bag folder, .mcap or .csv.",
)
@click.option(
    "--ulog",
    default=None,
    type=click.Path(dir_okay=False),
    help="PX4 ULog with the attitude (and motor commands).",
)
@click.option(
    "--attitude",
    default=None,
    type=click.Path(),
    help="Attitude from a bag or CSV instead of --ulog (may be the --wrench bag).",
)
@click.option(
    "--motors",
    default=None,
    type=click.Path(dir_okay=False),
    help="Rotor commands CSV (time_s,u1,...,un; 0..1) for an --attitude run.",
)
@click.option(
    "--beta",
    "beta_deg",
    type=float,
    required=True,
    help="Surface orientation beta, deg (0 < |beta| <= 90).",
)
@platform_option
@click.option(
    "--model",
    type=click.Choice(MODELS),
    default="consistent",
    show_default=True,
    help="Per-rotor model.",
)
@click.option(
    "--offset",
    default="auto",
    show_default=True,
    metavar="S|auto|onset",
    help="Seconds added to the attitude/ULog times to reach the wrench clock.",
)
@click.option(
    "--wrench-topic",
    default=None,
    help="Wrench topic in the bag (default: the only WrenchStamped topic).",
)
@click.option(
    "--attitude-topic",
    default=None,
    help="Attitude topic in the bag (QuaternionStamped, PoseStamped or Imu).",
)
@click.option(
    "--column",
    "columns",
    multiple=True,
    metavar="KEY=NAME",
    help="CSV column name override (fx=Fx, time_s=t, ...); repeatable.",
)
@_names_option
@click.option(
    "--normal-axis",
    type=click.Choice(["x", "y", "z", "-x", "-y", "-z"]),
    default="z",
    show_default=True,
    help="Surface-frame axis along the normal, into the surface.",
)
@click.option(
    "--sensor-rpy",
    default="0,0,0",
    show_default=True,
    metavar="R,P,Y",
    help="Rotation sensor -> surface frame, deg (R = Rz(Y) Ry(P) Rx(R)).",
)
@_float_option("--min-force", "min_force", 0.5, "Contact: normal force above this, N.")
@_float_option("--max-rate", "max_rate", 0.25, "Quasi-static: |df/dt| below this, N/s.")
@_float_option("--min-duration", "min_duration_s", 1.0, "Shortest contact window, s.")
@_float_option("--smooth", "smooth_s", 0.2, "Moving-average span, s.")
@click.option(
    "--thrust-curve",
    type=float,
    default=None,
    metavar="K",
    help="Motor commands: thrust/T_max = (1-K) u + K u^2 (default proportional).",
)
@click.option(
    "--motor-order",
    default=None,
    metavar="I,J,...",
    help="Log motor channel (from 0) of each platform rotor, each once (default 0,1,2,...).",
)
@_damaged_option
@format_option(("table", "json"))
@click.option(
    "--out",
    default=None,
    type=click.Path(file_okay=False),
    help="Write validation.png, validation.json and report.md here.",
)
def validate_cmd(wrench, ulog, attitude, platform_spec, beta_deg, fmt, **opts):
    """Compare the measured contact force (and rotor commands) with the model.

    Finds the quasi-static contact windows in the wrench record; for each,
    the measured roll, the measured normal force, the predicted f_e for
    that roll, and the predicted vs logged rotor commands (with --ulog).
    """
    from ..logs.validate import validate_logs

    if (ulog is None) == (attitude is None):
        raise click.UsageError("give exactly one of --ulog LOG.ulg and --attitude FILE")
    kind = "ulog" if ulog is not None else None
    with _warnings_to_stderr():
        v = validate_logs(
            wrench, ulog or attitude, platform_spec, beta_deg, source_kind=kind, **opts
        )
        if fmt == "json":
            echo_json(v.to_dict())
        else:
            click.echo(v.to_table() + (f"\nwrote {', '.join(v.files.values())}" if v.files else ""))


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [identify, validate_cmd]
