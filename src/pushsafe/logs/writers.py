"""Write episodes in the formats the readers accept (for the simulator and tests).

Every writer refuses to overwrite an existing path and checks the shapes of
its arrays. Times are seconds on one clock (a simulator's episode time is
fine: it is written to ``header.stamp`` and to the bag's record time).

:func:`write_episode_logs` is the one way from a simulated episode to its logs
(``simulate --export`` and every case folder of ``campaign --truth``): it turns
the episode into :class:`EpisodeLogs` once (the wrench on the board, the
vehicle's commands) and writes each format named, by the registry
:data:`LOG_FORMATS`. To add a format: a function ``write(logs, out) -> {key:
path}`` and one :class:`LogFormat` in :data:`LOG_FORMATS`.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from ..errors import PushsafeError, require
from ..geometry import quat_multiply
from .ulog_writer import write_px4_flight

__all__ = [
    "DEFAULT_ATTITUDE_TOPIC",
    "DEFAULT_WRENCH_TOPIC",
    "LOG_FORMATS",
    "STORAGES",
    "EpisodeLogs",
    "LogFormat",
    "check_log_formats",
    "validate_command",
    "write_attitude_csv",
    "write_episode_bag",
    "write_episode_logs",
    "write_episode_mcap",
    "write_motors_csv",
    "write_wrench_csv",
]

DEFAULT_WRENCH_TOPIC = "/ft_sensor/wrench"
DEFAULT_ATTITUDE_TOPIC = "/vehicle/attitude"
STORAGES = ("mcap", "sqlite3", "ros1")


def _arrays(t, wrench=None, quat=None) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise PushsafeError(f"t must be a non-empty 1-D array, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0) or t[0] < 0:
        raise PushsafeError("t must be finite, non-negative and non-decreasing (s)")
    w = q = None
    if wrench is not None:
        w = np.asarray(wrench, dtype=float)
        if w.ndim != 2 or w.shape[0] != t.size or w.shape[1] not in (3, 6):
            raise PushsafeError(
                f"wrench must have shape ({t.size}, 6) or ({t.size}, 3), got {w.shape}"
            )
        if w.shape[1] == 3:
            w = np.hstack([w, np.zeros_like(w)])
    if quat is not None:
        q = np.asarray(quat, dtype=float)
        if q.shape != (t.size, 4):
            raise PushsafeError(f"quat must have shape ({t.size}, 4) (w, x, y, z), got {q.shape}")
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return t, w, q


def _fresh(path: str | Path) -> Path:
    p = Path(path)
    if p.exists():
        raise PushsafeError(f"{p}: already exists; give a new path")
    return p


def write_episode_bag(
    path: str | Path,
    t,
    wrench,
    quat=None,
    *,
    storage: str = "mcap",
    wrench_topic: str = DEFAULT_WRENCH_TOPIC,
    attitude_topic: str = DEFAULT_ATTITUDE_TOPIC,
    frame_id: str = "ft_sensor",
    world_frame_id: str = "world",
) -> Path:
    """Write the sensor's wrench (and the attitude) as a ROS bag.

    Parameters
    ----------
    path
        New ROS 2 bag folder (``storage`` ``"mcap"`` or ``"sqlite3"``) or new
        ROS 1 ``.bag`` file (``"ros1"``).
    t : array_like, shape ``(N,)``
        Time, s (>= 0, non-decreasing).
    wrench : array_like, shape ``(N, 6)`` or ``(N, 3)``
        ``fx, fy, fz`` (N) and ``tx, ty, tz`` (N*m) in the sensor frame, as
        ``geometry_msgs/msg/WrenchStamped`` on ``wrench_topic``.
    quat : array_like, shape ``(N, 4)``, optional
        Vehicle body-to-world quaternion ``w, x, y, z``, as
        ``geometry_msgs/msg/QuaternionStamped`` on ``attitude_topic``.

    Returns
    -------
    Path
        ``path``.
    """
    t, w, q = _arrays(t, wrench, quat)
    if storage not in STORAGES:
        raise PushsafeError(f"storage = {storage!r}; allowed: {', '.join(STORAGES)}")
    p = _fresh(path)
    typesys = require("rosbags.typesys", "logs")
    ros1 = storage == "ros1"
    store = typesys.get_typestore(
        typesys.Stores.ROS1_NOETIC if ros1 else typesys.Stores.ROS2_HUMBLE
    )
    T = store.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Vec, Wr = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Wrench"]
    WS, Q, QS = (
        T["geometry_msgs/msg/WrenchStamped"],
        T["geometry_msgs/msg/Quaternion"],
        T["geometry_msgs/msg/QuaternionStamped"],
    )
    ns = np.round(t * 1e9).astype(np.int64)

    def header(k: int, frame: str):
        stamp = Time(sec=int(ns[k] // 1_000_000_000), nanosec=int(ns[k] % 1_000_000_000))
        if ros1:
            return Header(seq=k, stamp=stamp, frame_id=frame)
        return Header(stamp=stamp, frame_id=frame)

    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    if ros1:
        writer = require("rosbags.rosbag1", "logs").Writer(p)
    else:
        rb2 = require("rosbags.rosbag2", "logs")
        plugin = rb2.StoragePlugin.MCAP if storage == "mcap" else rb2.StoragePlugin.SQLITE3
        writer = rb2.Writer(p, version=9, storage_plugin=plugin)
    with writer as bag:
        cw = bag.add_connection(wrench_topic, WS.__msgtype__, typestore=store)
        cq = None
        if q is not None:
            cq = bag.add_connection(attitude_topic, QS.__msgtype__, typestore=store)
        for k in range(t.size):
            msg = WS(
                header=header(k, frame_id),
                wrench=Wr(
                    force=Vec(x=w[k, 0], y=w[k, 1], z=w[k, 2]),
                    torque=Vec(x=w[k, 3], y=w[k, 4], z=w[k, 5]),
                ),
            )
            bag.write(cw, int(ns[k]), serialize(msg, WS.__msgtype__))
            if cq is not None:
                qm = QS(
                    header=header(k, world_frame_id),
                    quaternion=Q(x=q[k, 1], y=q[k, 2], z=q[k, 3], w=q[k, 0]),
                )
                bag.write(cq, int(ns[k]), serialize(qm, QS.__msgtype__))
    return p


def write_episode_mcap(path: str | Path, t, wrench, quat, **kw) -> Path:
    """:func:`write_episode_bag` with ``storage="mcap"`` (a ROS 2 bag folder)."""
    return write_episode_bag(path, t, wrench, quat, storage="mcap", **kw)


def write_wrench_csv(path: str | Path, t, wrench) -> Path:
    """Write ``time_s,fx,fy,fz,tx,ty,tz`` (s, N, N*m; sensor frame).

    ``wrench`` has shape ``(N, 6)`` or ``(N, 3)`` (torques written as 0).
    """
    t, w, _ = _arrays(t, wrench=wrench)
    p = _fresh(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow(["time_s", "fx", "fy", "fz", "tx", "ty", "tz"])
        for k in range(t.size):
            out.writerow([repr(float(t[k]))] + [repr(float(x)) for x in w[k]])
    return p


def write_attitude_csv(path: str | Path, t, quat) -> Path:
    """Write ``time_s,qw,qx,qy,qz`` (s; body-to-world quaternion)."""
    t, _, q = _arrays(t, quat=quat)
    p = _fresh(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow(["time_s", "qw", "qx", "qy", "qz"])
        for k in range(t.size):
            out.writerow([repr(float(t[k]))] + [repr(float(x)) for x in q[k]])
    return p


def write_motors_csv(path: str | Path, t, u) -> Path:
    """Write ``time_s,u1,...,un``: normalised rotor commands (0..1, e.g. ``thrust / T_max``)."""
    t, _, _ = _arrays(t)
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[0] != t.size or u.shape[1] < 1:
        raise PushsafeError(f"u must have shape ({t.size}, n_rotors), got {u.shape}")
    p = _fresh(path)
    with p.open("w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow(["time_s"] + [f"u{i + 1}" for i in range(u.shape[1])])
        for k in range(t.size):
            out.writerow([repr(float(t[k]))] + [repr(float(x)) for x in u[k]])
    return p


# -- an episode's logs: one record, one registry of formats -----------------------------
@dataclass(frozen=True)
class EpisodeLogs:
    """What a flight controller and the F/T sensor would have logged of an episode.

    Attributes
    ----------
    t : ndarray, shape ``(N,)``
        Time, s.
    wrench : ndarray, shape ``(N, 6)``
        The wrench the tip applies to the board, in the sensor (board) frame:
        its ``+z`` is the surface normal into the board, so a push reads
        positive and ``pushsafe validate`` needs no axis option. (The
        simulator's own sensor, in ``timeseries.csv``, reports the reaction:
        the push on ``-z``.)
    quat : ndarray, shape ``(N, 4)``
        Body-to-world quaternion ``w, x, y, z``.
    commands : ndarray, shape ``(N, n_rotors)``
        The vehicle's normalised rotor commands of the simulated thrusts
        (:meth:`~pushsafe.platform.Platform.command`: through its thrust
        curve and each rotor's own ceiling, as a flight controller logs them).
    vehicle : Platform or None
        The vehicle flown (what a PX4 log's parameters describe).

    The vehicle's ``simulation.log_noise`` is added to every sample, white and
    seeded by ``seed``: ``command`` (normalised) to each command (kept in
    ``[0, 1]``), ``attitude_deg`` as a roll about body ``x``, ``force_n`` to each
    force axis of the wrench.
    """

    t: np.ndarray
    wrench: np.ndarray
    quat: np.ndarray
    commands: np.ndarray
    vehicle: Any = None

    @classmethod
    def of(cls, series: Any, vehicle: Any, seed: int = 0) -> EpisodeLogs:
        """The logs of an episode's series (``time``, ``wrench``, ``quaternion``, ``thrust``)
        flown by ``vehicle`` (a :class:`~pushsafe.platform.Platform`: the one whose thrust
        curve turns thrust into command), with its log noise."""
        t = np.asarray(series.time)
        wrench = -np.asarray(series.wrench, dtype=float)
        quat = np.asarray(series.quaternion, dtype=float)
        u = np.asarray(vehicle.command(series.thrust), dtype=float)
        sim = getattr(vehicle, "simulation", None)
        du, droll, df = getattr(sim, "log_noise", (0.0, 0.0, 0.0))
        if du or droll or df:
            rng = np.random.default_rng([int(seed), 0x106])
            if du:
                u = np.clip(u + du * rng.standard_normal(u.shape), 0.0, 1.0)
            if droll:
                half = 0.5 * np.radians(droll) * rng.standard_normal(t.size)
                qx = np.column_stack([np.cos(half), np.sin(half), 0 * half, 0 * half])
                quat = quat_multiply(quat, qx)
            if df:
                wrench = wrench.copy()
                wrench[:, :3] += df * rng.standard_normal((t.size, 3))
        return cls(t, wrench, quat, u, vehicle)


#: Samples free of contact (normal force under this, N) and at least this long in flight (s)
#: make the hover estimate a PX4 log carries; its filter's time constant, s.
HOVER_FREE_N, HOVER_AFTER_S, HOVER_TAU_S = 0.2, 1.0, 1.0


def _write_ulog_logs(logs: EpisodeLogs, out: Path) -> dict[str, Path]:
    """``flight.ulg`` (PX4's names and meanings, :mod:`.ulog_writer`) and the F/T sensor's
    ``wrench.csv`` beside it (unless the CSV format wrote it)."""
    v = logs.vehicle
    if v is None:
        raise PushsafeError("the ULog format needs the vehicle flown (its rotors and curve)")
    # PX4's hover thrust estimate: the collective thrust set-point in steady free flight,
    # filtered (hover_thrust_estimate is in thrust units, before the thrust model)
    f = v.thrust_curve.k
    share = f * logs.commands**2 + (1.0 - f) * logs.commands
    free = (np.abs(logs.wrench[:, 2]) < HOVER_FREE_N) & (logs.t >= HOVER_AFTER_S)
    dt = max(float(np.median(np.diff(logs.t))) if logs.t.size > 1 else 0.01, 1e-6)
    a = min(1.0, dt / HOVER_TAU_S)  # first-order filter: est += a (mean share - est)
    mean = share.mean(axis=1)
    est, _ = signal.lfilter([a], [1.0, a - 1.0], mean, zi=[(1.0 - a) * mean[0]])
    step = max(1, int(round(0.1 / dt)))
    keep = slice(None, None, step)  # PX4 publishes it at about 10 Hz
    hover = (logs.t[keep], est[keep], np.full(est[keep].size, 1e-4), free[keep])
    ulg = write_px4_flight(
        out / "flight.ulg",
        logs.t,
        logs.quat,
        logs.commands,
        thrust_model_factor=f,
        rotors_px_py=[(r.px, r.py) for r in v.rotors],
        hover_ratio=min(max(v.hover_ratio, 0.0), 1.0),
        hover=hover,
        start_us=0,  # the simulator's clock, as the CSVs and the wrench have it
    )
    files = {"ulog": ulg}
    if not (out / "wrench.csv").exists():
        files["wrench_csv"] = write_wrench_csv(out / "wrench.csv", logs.t, logs.wrench)
    return files


def _write_csv_logs(logs: EpisodeLogs, out: Path) -> dict[str, Path]:
    return {
        "wrench_csv": write_wrench_csv(out / "wrench.csv", logs.t, logs.wrench),
        "attitude_csv": write_attitude_csv(out / "attitude.csv", logs.t, logs.quat),
        "motors_csv": write_motors_csv(out / "motors.csv", logs.t, logs.commands),
    }


def _bag_writer(storage: str, name: str) -> Callable[[EpisodeLogs, Path], dict[str, Path]]:
    def write(logs: EpisodeLogs, out: Path) -> dict[str, Path]:
        bag = write_episode_bag(out / name, logs.t, logs.wrench, logs.quat, storage=storage)
        return {f"bag_{storage}": bag}

    return write


@dataclass(frozen=True)
class LogFormat:
    """One format an episode's logs can be written in.

    Attributes
    ----------
    name : str
        The word of ``simulate --export``.
    write : callable
        ``write(logs, out) -> {key: path}``: writes :class:`EpisodeLogs` into the folder
        ``out`` (each path new) and returns what it wrote.
    summary : str
        What it writes, in words.
    extra : str or None
        The optional dependency group it needs (``"logs"``: rosbags), or None.
    bag : bool
        Whether it writes one file holding the wrench and the attitude (a bag), which
        ``pushsafe validate`` reads for both.
    """

    name: str
    write: Callable[[EpisodeLogs, Path], dict[str, Path]]
    summary: str
    extra: str | None = None
    bag: bool = False


#: Every format an episode's logs can be written in, by name (``simulate --export``).
LOG_FORMATS: dict[str, LogFormat] = {
    f.name: f
    for f in (
        LogFormat(
            "mcap",
            _bag_writer("mcap", "episode_mcap"),
            "ROS 2 bag folder, MCAP storage",
            "logs",
            True,
        ),
        LogFormat(
            "sqlite3",
            _bag_writer("sqlite3", "episode_sqlite3"),
            "ROS 2 bag folder, SQLite storage",
            "logs",
            True,
        ),
        LogFormat("ros1", _bag_writer("ros1", "episode.bag"), "ROS 1 bag", "logs", True),
        LogFormat(
            "csv", _write_csv_logs, "wrench.csv, attitude.csv and motors.csv (no dependency)"
        ),
        LogFormat(
            "ulog",
            _write_ulog_logs,
            "flight.ulg in PX4's names (vehicle_attitude, actuator_motors, actuator_outputs, "
            "hover_thrust_estimate, THR_MDL_FAC and the PWM limits) and the F/T sensor's "
            "wrench.csv beside it (no dependency)",
        ),
    )
}


def check_log_formats(formats: Sequence[str], *, param: str = "formats") -> list[str]:
    """``formats`` lower-cased and checked against :data:`LOG_FORMATS` (and their extras).

    Raises
    ------
    PushsafeError
        An unknown name (naming ``param``), or a format whose extra is not installed.
    """
    names = [str(f).strip().lower() for f in formats if str(f).strip()]
    bad = [f for f in names if f not in LOG_FORMATS]
    if bad:
        raise PushsafeError(f"{param} {bad[0]!r}: allowed: {', '.join(LOG_FORMATS)}", param=param)
    for extra in sorted({LOG_FORMATS[f].extra for f in names} - {None}):
        require("rosbags", extra)
    return names


def write_episode_logs(
    episode: Any, vehicle: Any, out: str | Path, formats: Sequence[str] = ("csv",)
) -> dict[str, Path]:
    """Write a simulated episode's logs into the folder ``out`` in each of ``formats``.

    Parameters
    ----------
    episode
        A :class:`~pushsafe.sim.result.Episode` (its ``series``), or its series itself.
    vehicle
        The vehicle flown (:class:`~pushsafe.platform.Platform`): its thrust curve
        turns the simulated thrusts into the logged commands.
    out
        An existing folder; every file written is new (:class:`EpisodeLogs` says
        what they hold).
    formats
        Names of :data:`LOG_FORMATS`, written in this order.

    Returns
    -------
    dict
        ``{key: path}`` of what was written (``wrench_csv``, ``attitude_csv``,
        ``motors_csv``, ``bag_mcap``, ...).
    """
    names = check_log_formats(formats)
    seed = int(getattr(episode, "seed", 0) or 0)  # the episode's: its log noise is its own
    logs = EpisodeLogs.of(getattr(episode, "series", episode), vehicle, seed)
    files: dict[str, Path] = {}
    for f in names:
        files.update(LOG_FORMATS[f].write(logs, Path(out)))
    return files


def validate_command(files: dict[str, Path], beta_deg: float) -> str:
    """The ``pushsafe validate`` command line that reads what :func:`write_episode_logs` wrote
    (a bag when one was written, else the CSV files); ``""`` for no files."""
    bags = [f"bag_{n}" for n, f in LOG_FORMATS.items() if f.bag]
    bag = next((files[k] for k in files if k in bags), None)
    if bag is not None:
        src = f"--wrench {bag} --attitude {bag}"
    elif "wrench_csv" in files:
        src = f"--wrench {files['wrench_csv']} --attitude {files['attitude_csv']}"
    else:
        return ""
    return f"validate with: pushsafe validate {src} --beta {abs(beta_deg):g}"
