"""CLI commands for flight logs: ``identify hover``, ``identify geometry``, ``validate``.

The library lives in :mod:`pushsafe.logs`; these are thin wrappers. Warnings
from the readers (a corrupt-flagged ULog, dropouts, a fallback source) are
printed as ``pushsafe: warning: ...`` lines on stderr after a successful run;
an error is one line and exit code 2.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator

import click

from ..errors import PushsafeError
from ..statics import MODELS
from ._options import echo_json, format_option, get_platform, platform_option, prepare_out_dir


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


def _window(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    a, sep, b = text.partition(":")
    try:
        t0, t1 = float(a), float(b)
    except ValueError:
        raise PushsafeError(f"--window {text!r}: expected T0:T1 in seconds") from None
    if not sep or not t0 < t1:
        raise PushsafeError(f"--window {text!r}: expected T0:T1 with T0 < T1 (s)")
    return t0, t1


def _key_values(items: tuple[str, ...], option: str) -> dict[str, float]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise PushsafeError(f"{option} {item!r}: expected KEY=NUMBER") from None
        if not sep:
            raise PushsafeError(f"{option} {item!r}: expected KEY=NUMBER")
    return out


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
@click.option(
    "--max-vz",
    type=float,
    default=1.0,
    show_default=True,
    help="Steady hover: |vz| limit, m/s.",
)
@click.option(
    "--max-vxy",
    type=float,
    default=1.0,
    show_default=True,
    help="Steady hover: horizontal speed limit, m/s.",
)
@click.option(
    "--max-az",
    type=float,
    default=0.5,
    show_default=True,
    help="Steady hover: |az| limit, m/s^2.",
)
@click.option(
    "--window",
    "window",
    default=None,
    metavar="T0:T1",
    help="Only samples in this time window, s (log clock).",
)
@_names_option
@_damaged_option
@format_option(("table", "json"))
def hover(
    log,
    mass,
    g,
    rotors,
    thrust_curve,
    max_vz,
    max_vxy,
    max_az,
    window,
    names,
    allow_damaged,
    fmt,
):
    """C_h = T_hover / T_sum_max and T_max from the hover in LOG (paper Sec. V-A).

    Uses the valid hover_thrust_estimate samples in steady hover, else the
    thrust set-point in detected hover windows, else MPC_THR_HOVER (with a
    warning). Normalised thrust is taken as proportional to thrust.
    """
    from ..logs.identify import identify_hover
    from ..logs.report import hover_table
    from ..logs.ulog import FlightLog, ULogNames

    with _warnings_to_stderr():
        flog = FlightLog(log, ULogNames.with_overrides(names), allow_damaged=allow_damaged)
        r = identify_hover(
            flog,
            mass,
            g=g,
            rotors=rotors,
            thrust_curve=thrust_curve,
            max_vz=max_vz,
            max_vxy=max_vxy,
            max_az=max_az,
            window=_window(window),
        )
        if fmt == "json":
            echo_json(r.to_dict())
        else:
            click.echo(hover_table(r))


@identify.command("geometry")
@click.argument("log", type=click.Path(dir_okay=False))
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the platform TOML here.",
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
    "sets",
    multiple=True,
    metavar="KEY=VALUE",
    help="Fill a value the log cannot give (vehicle.mass=2.0, manipulator.b1=0.11, ...).",
)
@_damaged_option
@format_option(("toml", "table", "json"), default="toml")
def geometry(log, out, force, link_side, sets, allow_damaged, fmt):
    """Rotor layout from CA_ROTOR_COUNT and CA_ROTOR{i}_PX/_PY/_KM as a platform TOML.

    PX4's FRD body frame becomes pushsafe's FLU frame: px = PX, py = -PY,
    km = -KM. Values the log cannot give are '# FILL IN:' lines; the
    command lists them on stderr.
    """
    from ..logs.identify import identify_geometry, write_text
    from ..logs.report import geometry_table
    from ..logs.ulog import FlightLog

    values = _key_values(sets, "--set")
    with _warnings_to_stderr():
        g = identify_geometry(FlightLog(log, allow_damaged=allow_damaged), link_side=link_side)
        text = g.to_toml(values)
        missing = g.missing(values)
        if out is not None:
            write_text(out, text, force=force)
        if fmt == "json":
            d = g.to_dict()
            d["placeholders"] = missing
            d["toml"] = text
            echo_json(d)
        elif fmt == "table" or out is not None:
            click.echo(geometry_table(g))
            if out is not None:
                click.echo(f"wrote {out}")
        else:
            click.echo(text, nl=False)
        if missing:
            warnings.warn(
                "fill in before loading the platform: "
                + ", ".join(missing)
                + " (the '# FILL IN:' lines)",
                UserWarning,
                stacklevel=1,
            )


@click.command("validate")
@click.option(
    "--wrench",
    "wrench_path",
    required=True,
    type=click.Path(),
    help="Force/torque record: ROS 1 .bag, ROS 2 bag folder, .mcap or .csv.",
)
@click.option(
    "--ulog",
    "ulog_path",
    default=None,
    type=click.Path(dir_okay=False),
    help="PX4 ULog with the attitude (and motor commands).",
)
@click.option(
    "--attitude",
    "attitude_path",
    default=None,
    type=click.Path(),
    help="Attitude from a bag or CSV instead of --ulog (may be the --wrench bag).",
)
@click.option(
    "--motors",
    "motors_path",
    default=None,
    type=click.Path(dir_okay=False),
    help="Rotor commands CSV (time_s,u1,...,un; 0..1) for an --attitude run.",
)
@click.option(
    "--beta",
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
@click.option(
    "--min-force",
    type=float,
    default=0.5,
    show_default=True,
    help="Contact: normal force above this, N.",
)
@click.option(
    "--max-rate",
    type=float,
    default=0.25,
    show_default=True,
    help="Quasi-static: |df/dt| below this, N/s.",
)
@click.option(
    "--min-duration",
    type=float,
    default=1.0,
    show_default=True,
    help="Shortest contact window, s.",
)
@click.option(
    "--smooth", type=float, default=0.2, show_default=True, help="Moving-average span, s."
)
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
    help="Log motor channel of each platform rotor (default 0,1,2,...).",
)
@_damaged_option
@format_option(("table", "json"))
@click.option(
    "--out",
    "out_dir",
    default=None,
    type=click.Path(file_okay=False),
    help="Write validation.png, validation.json and report.md here.",
)
def validate_cmd(
    wrench_path,
    ulog_path,
    attitude_path,
    motors_path,
    beta,
    platform_spec,
    model,
    offset,
    wrench_topic,
    attitude_topic,
    columns,
    names,
    normal_axis,
    sensor_rpy,
    min_force,
    max_rate,
    min_duration,
    smooth,
    thrust_curve,
    motor_order,
    allow_damaged,
    fmt,
    out_dir,
):
    """Compare the measured contact force (and rotor commands) with the model.

    Finds the quasi-static contact windows in the wrench record; for each,
    the measured roll, the measured normal force, the predicted f_e for
    that roll, and the predicted vs logged rotor commands (with --ulog).
    """
    from ..logs.report import validation_table, write_validation_report
    from ..logs.ulog import FlightLog, ULogNames
    from ..logs.validate import SensorMapping, WindowOptions, validate
    from ..logs.wrench import parse_columns, read_attitude, read_motors_csv, read_wrench
    from ._options import parse_float_list

    if (ulog_path is None) == (attitude_path is None):
        raise PushsafeError("give exactly one of --ulog LOG.ulg and --attitude FILE")
    if motors_path is not None and ulog_path is not None:
        raise PushsafeError("--motors goes with --attitude; with --ulog the log's motors are used")
    rpy = parse_float_list(sensor_rpy, "--sensor-rpy")
    if len(rpy) != 3:
        raise PushsafeError(f"--sensor-rpy {sensor_rpy!r}: expected three angles R,P,Y in deg")
    order = None
    if motor_order is not None:
        try:
            order = tuple(int(x) for x in motor_order.split(","))
        except ValueError:
            raise PushsafeError(
                f"--motor-order {motor_order!r}: expected I,J,... integers"
            ) from None
    with _warnings_to_stderr():
        platform = get_platform(platform_spec)
        mapping = SensorMapping(tuple(rpy), normal_axis)
        opts = WindowOptions(min_force, max_rate, min_duration, smooth)
        cols = parse_columns(columns)
        wrench = read_wrench(wrench_path, wrench_topic, cols)
        motors = None
        utc = None
        check = None
        health = {}
        if ulog_path is not None:
            flog = FlightLog(
                ulog_path, ULogNames.with_overrides(names), allow_damaged=allow_damaged
            )
            attitude = flog.attitude()
            motors = (
                flog.motors(platform.n_rotors)
                if (flog.has(flog.names.motors) or flog.has(flog.names.outputs))
                else None
            )
            utc = flog.utc_offset()
            health = flog.health()

            def check(_src, t, t0, t1):
                flog.check_coverage(flog.names.attitude, t, t0, t1)
        else:
            attitude = read_attitude(attitude_path, attitude_topic, cols)
            if motors_path is not None:
                motors = read_motors_csv(motors_path)
        off: float | str = offset
        result = validate(
            wrench,
            attitude,
            platform,
            beta,
            motors=motors,
            model=model,
            mapping=mapping,
            window_options=opts,
            offset=off,
            utc_offset=utc,
            thrust_curve=thrust_curve,
            motor_order=order,
            coverage_check=check,
            health=health,
        )
        if out_dir is not None:
            paths = write_validation_report(result, prepare_out_dir(out_dir))
        if fmt == "json":
            d = result.to_dict()
            if out_dir is not None:
                d["files"] = {k: str(v) for k, v in paths.items()}
            echo_json(d)
        else:
            click.echo(validation_table(result))
            if out_dir is not None:
                click.echo(f"wrote {', '.join(str(p) for p in paths.values())}")


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [identify, validate_cmd]
