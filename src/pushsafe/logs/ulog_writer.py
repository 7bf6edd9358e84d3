"""Write PX4 ULog files: a small writer of PX4's published file format, checked by pyulog.

pyulog reads ULog and writes back a log it has loaded, but has no public way to
make a new one; no maintained Python library does. This module writes the
subset a flight needs, from PX4's "ULog File Format" description (docs.px4.io,
``dev_log/ulog_file_format``): the 16-byte header (magic ``ULog`` ``01 12 35``,
version 1, the start time in us), a flag-bits message, then information
(``I``), format (``F``) and parameter (``P``) messages, and the data section:
one subscription (``A``) per topic and its data (``D``) messages in time order.
Every message is framed ``uint16 size, uint8 type, payload``, little endian.
Fields are packed; PX4's alignment padding is not written (the logger drops a
message's trailing padding, and readers skip padding fields), so the formats
carry none.

:func:`write_ulog` writes any topics; :func:`write_px4_flight` writes a flight
in PX4's own message names and fields (``vehicle_attitude``,
``actuator_motors``, ``actuator_outputs``, ``hover_thrust_estimate``) and
parameters (``THR_MDL_FAC``, ``PWM_MAIN_MINn``/``MAXn``, ``PWM_MAIN_FUNCn``,
``CA_ROTOR*``, ``MPC_THR_HOVER``), with the semantics the reader
(:meth:`pushsafe.logs.ulog.FlightLog.motors`) expects: ``actuator_motors`` the
thrust set-points before PX4's thrust model, ``actuator_outputs`` the PWM signal
after it.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import PushsafeError
from ..geometry import quat_multiply

__all__ = ["PWM_RANGE", "ULogTopic", "frd_ned_quaternion", "write_px4_flight", "write_ulog"]

#: ULog's basic types and their little-endian NumPy codes.
_TYPES = {
    "int8_t": "i1",
    "uint8_t": "u1",
    "int16_t": "<i2",
    "uint16_t": "<u2",
    "int32_t": "<i4",
    "uint32_t": "<u4",
    "int64_t": "<i8",
    "uint64_t": "<u8",
    "float": "<f4",
    "double": "<f8",
    "bool": "u1",
    "char": "S1",
}
_MAGIC = b"ULog\x01\x12\x35"
#: The PWM range written to ``actuator_outputs`` (PX4's defaults for ``PWM_MAIN_MINn``/``MAXn``).
PWM_RANGE = (1000, 2000)


@dataclass(frozen=True)
class ULogTopic:
    """One logged topic: its name, fields and samples.

    Attributes
    ----------
    name : str
        The message name (``vehicle_attitude``).
    fields : sequence of (type, name, count)
        After the leading ``uint64_t timestamp`` (written first, always): each field's
        ULog type (``float``, ``uint8_t``, ...), its name and its array length (1: a
        scalar).
    timestamp : ndarray of int
        us, on the log's clock, non-decreasing.
    data : mapping of name to ndarray
        ``(N,)`` for a scalar field, ``(N, count)`` for an array; a field not given is
        written as zeros (padding, reset counters).
    multi_id : int
        The instance (0 for the first).
    """

    name: str
    fields: Sequence[tuple[str, str, int]]
    timestamp: np.ndarray
    data: Mapping[str, np.ndarray] = field(default_factory=dict)
    multi_id: int = 0

    def dtype(self) -> np.dtype:
        parts = [("timestamp", "<u8")]
        for typ, name, count in self.fields:
            if typ not in _TYPES:
                raise PushsafeError(f"ULog topic {self.name}: unknown field type {typ!r}")
            parts.append((name, _TYPES[typ], (count,)) if count > 1 else (name, _TYPES[typ]))
        return np.dtype(parts)  # packed: ULog has no alignment

    def format_text(self) -> str:
        body = "".join(
            f"{typ}[{count}] {name};" if count > 1 else f"{typ} {name};"
            for typ, name, count in self.fields
        )
        return f"{self.name}:uint64_t timestamp;{body}"

    def records(self) -> np.ndarray:
        t = np.asarray(self.timestamp)
        rec = np.zeros(t.size, dtype=self.dtype())
        rec["timestamp"] = t
        for name, values in self.data.items():
            if name not in rec.dtype.names:
                raise PushsafeError(f"ULog topic {self.name}: no field {name!r} in its format")
            rec[name] = values
        return rec


def _message(kind: bytes, payload: bytes) -> bytes:
    if len(payload) > 0xFFFF:
        raise PushsafeError(f"ULog message of {len(payload)} bytes: at most 65535")
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _key_value(typ: str, key: str, value) -> bytes:
    if typ == "char":
        raw = str(value).encode("utf-8")
        k = f"char[{len(raw)}] {key}".encode()
        return struct.pack("<B", len(k)) + k + raw
    k = f"{typ} {key}".encode()
    return struct.pack("<B", len(k)) + k + np.array(value, dtype=_TYPES[typ]).tobytes()


def write_ulog(
    path: str | Path,
    topics: Sequence[ULogTopic],
    *,
    parameters: Mapping[str, int | float] | None = None,
    info: Mapping[str, str] | None = None,
    start_us: int = 0,
) -> Path:
    """Write ``topics`` as one ULog file (module docstring); refuses an existing path.

    A parameter that is a Python ``int`` is written as ``int32_t``, a ``float`` as
    ``float`` (PX4's two parameter types).

    >>> import tempfile, pathlib
    >>> top = ULogTopic("demo", [("float", "x", 1)], np.array([0, 1000]), {"x": [1.0, 2.0]})
    >>> p = write_ulog(pathlib.Path(tempfile.mkdtemp()) / "d.ulg", [top], parameters={"A": 1})
    >>> p.read_bytes()[:7]
    b'ULog\\x01\\x125'
    """
    p = Path(path)
    if p.exists():
        raise PushsafeError(f"{p}: already exists; give a new path")
    out = bytearray(_MAGIC + bytes([1]) + struct.pack("<Q", int(start_us)))
    out += _message(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
    for key, value in (info or {}).items():
        out += _message(b"I", _key_value("char", key, value))
    for top in topics:
        out += _message(b"F", top.format_text().encode())
    for key, value in (parameters or {}).items():
        typ = "int32_t" if isinstance(value, (int, np.integer)) else "float"
        out += _message(b"P", _key_value(typ, key, value))
    stamps, chunks = [], []
    for msg_id, top in enumerate(topics):
        out += _message(b"A", struct.pack("<BH", top.multi_id, msg_id) + top.name.encode())
        rec = top.records()
        if rec.size and np.any(np.diff(rec["timestamp"].astype(np.int64)) < 0):
            raise PushsafeError(f"ULog topic {top.name}: time stamps must not decrease")
        head = struct.pack("<HBH", rec.dtype.itemsize + 2, ord("D"), msg_id)
        raw = rec.tobytes()
        size = rec.dtype.itemsize
        for i in range(rec.size):
            chunks.append(head + raw[i * size : (i + 1) * size])
        stamps.append(rec["timestamp"])
    order = np.argsort(np.concatenate(stamps) if stamps else np.zeros(0), kind="stable")
    out += b"".join(chunks[i] for i in order)
    p.write_bytes(bytes(out))
    return p


# -- a flight in PX4's names and meanings --------------------------------------
def frd_ned_quaternion(quat_flu_zup: np.ndarray) -> np.ndarray:
    """PX4's ``q`` (FRD body to NED) of pushsafe's FLU-body-to-z-up-world quaternions.

    Both frames of each pair differ by 180 deg about ``x``:
    ``q_ned_frd = qx(pi) q qx(pi)^-1``; the roll is the same number
    (:mod:`pushsafe.logs.series`).
    """
    q = np.asarray(quat_flu_zup, dtype=float)
    qx = np.broadcast_to(np.array([0.0, 1.0, 0.0, 0.0]), q.shape)
    return quat_multiply(quat_multiply(qx, q), -qx)  # qx(pi)^-1 = -qx(pi)


def write_px4_flight(
    path: str | Path,
    t: np.ndarray,
    quat: np.ndarray,
    u: np.ndarray,
    *,
    thrust_model_factor: float,
    rotors_px_py: Sequence[tuple[float, float]],
    hover_ratio: float,
    hover: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
    start_us: int = 1_000_000,
    name: str = "pushsafe simulator",
) -> Path:
    """A flight as PX4 logs it (module docstring).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time, s, from 0 (the log's clock starts at ``start_us``).
    quat : ndarray, shape (N, 4)
        FLU body to z-up world, ``w, x, y, z``.
    u : ndarray, shape (N, n)
        Each motor's signal, 0..1 (the command of ``T/T_max = (1 - k) u + k u^2``).
    thrust_model_factor
        ``THR_MDL_FAC``: the curve PX4 was configured with. ``actuator_motors.control``
        holds ``f u^2 + (1 - f) u``, the thrust set-point PX4 inverts to ``u``.
    rotors_px_py
        Each rotor's position, m, FLU body (written as ``CA_ROTORi_PX``/``PY`` in FRD).
    hover_ratio
        ``MPC_THR_HOVER``: the hover thrust PX4 was configured with, 0..1.
    hover : (t, hover_thrust, hover_thrust_var, valid), optional
        ``hover_thrust_estimate`` samples (t in s on the same clock).
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(quat, dtype=float)
    u = np.asarray(u, dtype=float)
    n = u.shape[1] if u.ndim == 2 else 0
    if t.ndim != 1 or q.shape != (t.size, 4) or u.shape != (t.size, n) or not 1 <= n <= 12:
        raise PushsafeError(
            f"a PX4 flight needs t (N,), quat (N, 4) and u (N, 1..12); got {t.shape}, "
            f"{q.shape}, {u.shape}"
        )
    f = float(thrust_model_factor)
    if not 0.0 <= f <= 1.0:
        raise PushsafeError(f"thrust_model_factor = {f:g}: PX4's THR_MDL_FAC is in [0, 1]")
    us = start_us + np.round(t * 1e6).astype(np.int64)
    control = np.full((t.size, 12), np.nan)
    control[:, :n] = f * u**2 + (1.0 - f) * u
    lo, hi = PWM_RANGE
    output = np.zeros((t.size, 16))
    output[:, :n] = lo + (hi - lo) * u
    topics = [
        ULogTopic(
            "vehicle_attitude",
            [
                ("uint64_t", "timestamp_sample", 1),
                ("float", "q", 4),
                ("float", "delta_q_reset", 4),
                ("uint8_t", "quat_reset_counter", 1),
            ],
            us,
            {"timestamp_sample": us, "q": frd_ned_quaternion(q)},
        ),
        ULogTopic(
            "actuator_motors",
            [
                ("uint64_t", "timestamp_sample", 1),
                ("float", "control", 12),
                ("uint16_t", "reversible_flags", 1),
            ],
            us,
            {"timestamp_sample": us, "control": control},
        ),
        ULogTopic(
            "actuator_outputs",
            [("float", "output", 16), ("uint32_t", "noutputs", 1)],
            us,
            {"output": output, "noutputs": np.full(t.size, n)},
        ),
    ]
    if hover is not None:
        th, val, var, valid = (np.asarray(a) for a in hover)
        hus = start_us + np.round(th.astype(float) * 1e6).astype(np.int64)
        topics.append(
            ULogTopic(
                "hover_thrust_estimate",
                [
                    ("uint64_t", "timestamp_sample", 1),
                    ("float", "hover_thrust", 1),
                    ("float", "hover_thrust_var", 1),
                    ("float", "accel_innov", 1),
                    ("float", "accel_innov_var", 1),
                    ("float", "accel_innov_test_ratio", 1),
                    ("float", "accel_noise_var", 1),
                    ("bool", "valid", 1),
                ],
                hus,
                {
                    "timestamp_sample": hus,
                    "hover_thrust": val,
                    "hover_thrust_var": var,
                    "valid": valid.astype(bool),
                },
            )
        )
    params: dict[str, int | float] = {
        "THR_MDL_FAC": f,
        "MPC_THR_HOVER": float(hover_ratio),
        "CA_ROTOR_COUNT": int(n),
    }
    for i, (px, py) in enumerate(rotors_px_py):
        params[f"CA_ROTOR{i}_PX"] = float(px)
        params[f"CA_ROTOR{i}_PY"] = float(-py)  # FLU -> FRD
    for i in range(n):
        params[f"PWM_MAIN_FUNC{i + 1}"] = 101 + i
        params[f"PWM_MAIN_MIN{i + 1}"] = lo
        params[f"PWM_MAIN_MAX{i + 1}"] = hi
    return write_ulog(
        path, topics, parameters=params, info={"sys_name": name, "ver_sw": "pushsafe"},
        start_us=start_us,
    )  # fmt: skip
