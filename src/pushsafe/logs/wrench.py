"""Force/torque records and attitude from ROS bags and CSV files.

Bags
----
ROS 1 (``.bag``), ROS 2 folders (``metadata.yaml`` + sqlite3 ``.db3`` or
``.mcap``) and bare ``.mcap`` files are read with ``rosbags.highlevel.AnyReader``.
The wrench topic must carry ``geometry_msgs/msg/WrenchStamped``; without
``--wrench-topic`` the only topic of that type is used. The attitude topic
may carry ``geometry_msgs/msg/QuaternionStamped``, ``geometry_msgs/msg/PoseStamped``
or ``sensor_msgs/msg/Imu`` (its ``orientation``); the quaternion is body to
world (see :mod:`.series`). Time is ``header.stamp`` in seconds; where every
header stamp is zero, the bag's record time is used (with a warning).

CSV
---
Comma separated, one header row, ``#`` comment lines allowed. Wrench:
``time_s,fx,fy,fz[,tx,ty,tz]`` (s, N, N*m, sensor frame). Attitude:
``time_s,qw,qx,qy,qz`` (body to world) or ``time_s,roll_deg``. Motor commands:
``time_s,u1,...,un`` (normalised 0..1, platform rotor order). Other column
names are mapped with ``columns={"fx": "Fx [N]", ...}``. A UTF-8 byte-order mark
at the start of a CSV file is accepted.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._util import csv_row
from ..errors import InputFileError, PushsafeError, require
from ..geometry import roll_to_quat
from .series import Attitude, LogWarning, Motors, WrenchSeries

__all__ = [
    "ATTITUDE_TYPES",
    "WRENCH_TYPE",
    "file_kind",
    "parse_columns",
    "read_attitude",
    "read_motors_csv",
    "read_wrench",
]

WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
ATTITUDE_TYPES = (
    "geometry_msgs/msg/QuaternionStamped",
    "geometry_msgs/msg/PoseStamped",
    "sensor_msgs/msg/Imu",
)
WRENCH_COLUMNS = ("time_s", "fx", "fy", "fz", "tx", "ty", "tz")
QUAT_COLUMNS = ("time_s", "qw", "qx", "qy", "qz")
ROLL_COLUMNS = ("time_s", "roll_deg")


def file_kind(path: str | Path) -> str:
    """``"ros2"`` (folder), ``"ros1"`` (.bag), ``"mcap"``, ``"db3"`` or ``"csv"``.

    Raises
    ------
    InputFileError
        Missing path, ROS 2 folder without ``metadata.yaml``, or unknown suffix.
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such file or folder")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            found = ", ".join(sorted(x.name for x in p.iterdir())[:8]) or "nothing"
            raise InputFileError(
                f"{p}: a ROS 2 bag folder needs metadata.yaml, which is missing (found: {found})"
            )
        return "ros2"
    suffix = p.suffix.lower()
    kinds = {".bag": "ros1", ".mcap": "mcap", ".db3": "db3", ".csv": "csv", ".txt": "csv"}
    if suffix not in kinds:
        raise InputFileError(
            f"{p}: unknown kind of file {suffix or '(no suffix)'}; expected a ROS 1 .bag, "
            "a ROS 2 bag folder, an .mcap file or a .csv file"
        )
    if p.stat().st_size == 0:
        raise InputFileError(f"{p}: the file is empty")
    magic = {"ros1": b"#ROSBAG V2.0", "mcap": b"\x89MCAP"}.get(kinds[suffix])
    if magic is not None:
        with p.open("rb") as fh:
            head = fh.read(len(magic))
        if head != magic:
            raise InputFileError(
                f"{p}: not a {'ROS 1 bag' if kinds[suffix] == 'ros1' else 'MCAP file'} "
                f"(it does not start with {magic!r}: damaged or another format)"
            )
    if kinds[suffix] == "db3":
        raise InputFileError(
            f"{p}: give the ROS 2 bag folder (with metadata.yaml), not the .db3 file inside it"
        )
    return kinds[suffix]


# -- bags ---------------------------------------------------------------------
def _stamp(header: Any) -> float:
    s = header.stamp
    return float(s.sec) + 1e-9 * float(s.nanosec)


def _read_bag(
    path: Path,
    topic: str | None,
    types: tuple[str, ...],
    what: str,
    extract: Callable[[Any], list[float]],
) -> tuple[np.ndarray, np.ndarray, str, str]:
    """Time stamps (s), extracted rows, frame_id and topic of one bag topic."""
    highlevel = require("rosbags.highlevel", "logs")
    typesys = require("rosbags.typesys", "logs")
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    rows: list[list[float]] = []
    stamps: list[float] = []
    rec: list[float] = []
    frame = ""
    try:
        with highlevel.AnyReader([Path(path)], default_typestore=store) as reader:
            conns = list(reader.connections)
            present = sorted({f"{c.topic} ({c.msgtype})" for c in conns})
            if topic is None:
                cands = sorted({c.topic for c in conns if c.msgtype in types})
                if len(cands) != 1:
                    how = "none" if not cands else f"several: {', '.join(cands)}"
                    raise InputFileError(
                        f"{path}: cannot choose the {what} topic ({how} of type "
                        f"{' or '.join(types)}); give it; topics present: "
                        f"{', '.join(present) or 'none'}"
                    )
                topic = cands[0]
            sel = [c for c in conns if c.topic == topic]
            if not sel:
                raise InputFileError(
                    f"{path}: topic {topic!r} is not in the bag; topics present: "
                    f"{', '.join(present) or 'none'}"
                )
            bad = [c.msgtype for c in sel if c.msgtype not in types]
            if bad:
                raise InputFileError(
                    f"{path}: topic {topic!r} has type {bad[0]}, expected {' or '.join(types)}"
                )
            expected = sum(int(c.msgcount or 0) for c in sel)
            for conn, t_ns, raw in reader.messages(connections=sel):
                msg = reader.deserialize(raw, conn.msgtype)
                stamps.append(_stamp(msg.header))
                rec.append(t_ns * 1e-9)
                frame = msg.header.frame_id
                rows.append(extract(msg))
    except (InputFileError, PushsafeError):
        raise
    except Exception as exc:  # rosbags raises many kinds on damaged input
        raise InputFileError(
            f"{path}: not a readable bag ({type(exc).__name__}: {str(exc)[:200]})"
        ) from None
    if not rows:
        raise InputFileError(f"{path}: topic {topic!r} has no messages")
    if expected and len(rows) < expected:
        raise InputFileError(
            f"{path}: topic {topic!r}: the bag's index lists {expected} messages but only "
            f"{len(rows)} could be read (truncated or damaged file?)"
        )
    t = np.asarray(stamps)
    if np.all(t == 0):
        warnings.warn(
            f"{path}: every header.stamp on {topic} is zero; using the bag's record time",
            LogWarning,
            stacklevel=3,
        )
        t = np.asarray(rec)
    data = np.asarray(rows, dtype=float)
    order = np.argsort(t, kind="stable")
    return t[order], data[order], frame, topic


def _wrench_row(msg: Any) -> list[float]:
    f, m = msg.wrench.force, msg.wrench.torque
    return [f.x, f.y, f.z, m.x, m.y, m.z]


def _quat_row(msg: Any) -> list[float]:
    if hasattr(msg, "quaternion"):
        q = msg.quaternion
    elif hasattr(msg, "pose"):
        q = msg.pose.orientation
    else:
        q = msg.orientation
    return [q.w, q.x, q.y, q.z]


# -- CSV ------------------------------------------------------------------------
def _read_csv(
    path: Path, needed: tuple[str, ...], optional: tuple[str, ...], columns: dict[str, str]
) -> dict[str, np.ndarray]:
    """Named float columns of a CSV file; checks header, field counts and values."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise InputFileError(f"{path}: not a text CSV file (binary or damaged content)") from None
    except OSError as exc:
        raise InputFileError(f"{path}: cannot be read ({exc.strerror})") from None
    if "\x00" in text:
        raise InputFileError(f"{path}: not a text CSV file (contains NUL bytes: damaged?)")
    lines = [
        (i, ln)
        for i, ln in enumerate(text.splitlines(), 1)
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not lines:
        raise InputFileError(f"{path}: the file has no header row and no data")
    header_line, header = lines[0][0], csv_row(lines[0][1], path, lines[0][0])
    header = [h.strip() for h in header]
    want = {k: columns.get(k, k) for k in needed + optional}
    missing = [want[k] for k in needed if want[k] not in header]
    if missing:
        raise InputFileError(
            f"{path}: missing column(s) {', '.join(missing)} in the header on line "
            f"{header_line}; columns present: {', '.join(header) or 'none'}"
        )
    idx = {k: header.index(v) for k, v in want.items() if v in header}
    rows = []
    for lineno, ln in lines[1:]:
        rec = csv_row(ln, path, lineno)
        if len(rec) != len(header):
            raise InputFileError(
                f"{path}: line {lineno} has {len(rec)} fields, the header has {len(header)} "
                "(truncated or damaged file?)"
            )
        try:
            vals = [float(rec[j]) for j in idx.values()]
        except ValueError:
            raise InputFileError(f"{path}: line {lineno}: a value is not a number") from None
        if not all(np.isfinite(vals)):
            raise InputFileError(f"{path}: line {lineno}: a value is not finite")
        rows.append(vals)
    if not rows:
        raise InputFileError(f"{path}: the file has a header but no data rows")
    arr = np.asarray(rows)
    out = {k: arr[:, j] for j, k in enumerate(idx)}
    t = out[needed[0]]
    if np.any(np.diff(t) < 0):
        k = int(np.argmax(np.diff(t) < 0))
        raise InputFileError(f"{path}: column {want[needed[0]]} decreases after data row {k + 1}")
    return out


def parse_columns(items: list[str] | tuple[str, ...] | dict[str, str] = ()) -> dict[str, str]:
    """``("fx=Fx [N]", ...)`` -> ``{"fx": "Fx [N]"}``, checking the keys.

    Parameters
    ----------
    items
        ``KEY=NAME`` strings, or a dict ``{KEY: NAME}`` (checked the same way).

    Raises
    ------
    PushsafeError
        A malformed item or an unknown key (``param="columns"``).
    """
    allowed = set(WRENCH_COLUMNS) | set(QUAT_COLUMNS) | set(ROLL_COLUMNS)
    if isinstance(items, dict):
        items = [f"{k}={v}" for k, v in items.items()]
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not value or key not in allowed:
            raise PushsafeError(
                f"columns {item!r}: expected KEY=NAME with KEY one of {', '.join(sorted(allowed))}",
                param="columns",
            )
        out[key] = value
    return out


# -- public readers ---------------------------------------------------------------
def read_wrench(
    path: str | Path, topic: str | None = None, columns: dict[str, str] | None = None
) -> WrenchSeries:
    """Read a force/torque record from a bag or a CSV file.

    Parameters
    ----------
    path
        ROS 1 ``.bag``, ROS 2 bag folder, ``.mcap`` file or ``.csv`` file.
    topic
        Wrench topic in a bag; ``None`` picks the only ``WrenchStamped`` topic.
    columns
        CSV column names that differ from the defaults (``{"fx": "Fx"}``).

    Raises
    ------
    InputFileError
        One line naming the file and the problem.
    """
    p = Path(path)
    kind = file_kind(p)
    if kind == "csv":
        d = _read_csv(p, WRENCH_COLUMNS[:4], WRENCH_COLUMNS[4:], columns or {})
        n = d["time_s"].size
        force = np.column_stack([d["fx"], d["fy"], d["fz"]])
        if all(k in d for k in ("tx", "ty", "tz")):
            torque = np.column_stack([d["tx"], d["ty"], d["tz"]])
        else:
            torque = np.full((n, 3), np.nan)
        return WrenchSeries(d["time_s"], force, torque, str(p), "")
    t, data, frame, top = _read_bag(p, topic, (WRENCH_TYPE,), "wrench", _wrench_row)
    return WrenchSeries(t, data[:, :3], data[:, 3:], f"{p}:{top}", frame)


def read_attitude(
    path: str | Path, topic: str | None = None, columns: dict[str, str] | None = None
) -> Attitude:
    """Read the vehicle attitude from a bag or a CSV file (not a ULog: see :mod:`.ulog`).

    Parameters
    ----------
    path
        ROS 1 ``.bag``, ROS 2 bag folder, ``.mcap`` or ``.csv``.
    topic
        Attitude topic in a bag; ``None`` picks the only topic of an accepted type.
    columns
        CSV column names that differ from the defaults.
    """
    p = Path(path)
    kind = file_kind(p)
    cols = columns or {}
    if kind == "csv":
        header_names = _peek_header(p)
        if (
            cols.get("roll_deg", "roll_deg") in header_names
            and cols.get("qw", "qw") not in header_names
        ):
            d = _read_csv(p, ROLL_COLUMNS, (), cols)
            return Attitude(d["time_s"], roll_to_quat(np.radians(d["roll_deg"])), str(p))
        d = _read_csv(p, QUAT_COLUMNS, (), cols)
        q = np.column_stack([d["qw"], d["qx"], d["qy"], d["qz"]])
        _check_quat(q, p)
        return Attitude(d["time_s"], q, str(p))
    t, q, _, top = _read_bag(p, topic, ATTITUDE_TYPES, "attitude", _quat_row)
    _check_quat(q, p)
    return Attitude(t, q, f"{p}:{top}")


def _check_quat(q: np.ndarray, path: Path) -> None:
    n = np.linalg.norm(q, axis=1)
    if np.any(np.abs(n - 1.0) > 0.05):
        k = int(np.argmax(np.abs(n - 1.0) > 0.05))
        raise InputFileError(f"{path}: quaternion {k + 1} has norm {n[k]:.3g}, expected 1")


def _peek_header(path: Path) -> list[str]:
    try:
        with path.open(encoding="utf-8-sig") as fh:
            for ln in fh:
                if ln.strip() and not ln.lstrip().startswith("#"):
                    return [h.strip() for h in csv_row(ln, path)]
    except (UnicodeDecodeError, OSError, InputFileError):
        return []
    return []


def read_motors_csv(path: str | Path) -> Motors:
    """Normalised rotor commands from ``time_s,u1,...,un`` (0..1, platform rotor order).

    Raises
    ------
    InputFileError
        Not a CSV, no ``u1`` column, or a value outside ``[0, 1]`` (naming the
        column, the data row and the value).
    """
    p = Path(path)
    if file_kind(p) != "csv":
        raise InputFileError(f"{p}: motor commands are read from a CSV file (time_s,u1,...,un)")
    names = _peek_header(p)
    us = []
    while f"u{len(us) + 1}" in names:
        us.append(f"u{len(us) + 1}")
    if not us:
        raise InputFileError(
            f"{p}: no motor columns u1, u2, ...; columns present: {', '.join(names) or 'none'}"
        )
    d = _read_csv(p, ("time_s", *us), (), {})
    u = np.column_stack([d[k] for k in us])
    bad = (u < 0) | (u > 1)
    if np.any(bad):
        row, col = (int(x[0]) for x in np.nonzero(bad))
        raise InputFileError(
            f"{p}: column {us[col]}, data row {row + 1}: value {u[row, col]:g} is outside "
            "[0, 1] (a normalised rotor command: 0 idle, 1 full)"
        )
    return Motors(d["time_s"], u, f"{p} (u = thrust / T_max)")
