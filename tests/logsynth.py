"""Synthetic pushes, the sample ULogs and small helpers shared by the log tests
(tests/logs/ for the library, tests/cli/test_logs.py for the command line)."""

from __future__ import annotations

import json
import math
import os
import warnings
from pathlib import Path

import numpy as np

from pushsafe.geometry import roll_to_quat
from pushsafe.platform import load_platform
from pushsafe.statics import contact_force

PLATFORM = load_platform("x500-paper")
#: ``../shared`` beside the repository; ``PUSHSAFE_SHARED`` names it where the checkout sits elsewhere
#: (a git worktree, say).
SHARED = Path(
    os.environ.get("PUSHSAFE_SHARED") or Path(__file__).resolve().parents[1].parent / "shared"
)
ULOG_DIR = SHARED / "data" / "ulog"
EVENTS = ULOG_DIR / "sample_px4_events.ulg"  # SITL, hover_thrust_estimate, CA_ROTOR*
OLD = ULOG_DIR / "sample.ulg"  # old firmware: actuator_outputs, no CA_ROTOR*
ALL_LOGS = sorted(ULOG_DIR.glob("*.ulg")) if ULOG_DIR.is_dir() else []
NO_LOGS = f"sample logs not found in {ULOG_DIR} (../shared is absent)"
FILL = {
    "vehicle.mass": 2.0,
    "manipulator.mass": 0.1,
    "manipulator.b1": 0.1,
    "manipulator.b2": 0.5,
    "thrust.hover_ratio": 0.5,
}


def ramp(t, t0, t1, tau=0.3):
    """0 before t0, 1 between t0 + tau and t1, smooth ramps in between."""
    up = np.clip((t - t0) / tau, 0, 1)
    down = np.clip((t1 - t) / tau, 0, 1)
    s = np.minimum(up, down)
    return 0.5 - 0.5 * np.cos(np.pi * s)


def push(
    beta_deg=60.0,
    pushes=((10.0, 6.0, 16.0),),
    t_end=22.0,
    dt=0.002,
    noise=0.05,
    roll_noise_deg=0.1,
    t0=0.0,
    seed=0,
):
    """Time, sensor wrench (N, 6) with the normal force on +z, body quaternion.

    ``pushes``: (phi0 deg, contact start, contact end); the roll steps to -phi0
    one second before each contact and back one second after it.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, dt)
    f = np.zeros_like(t)
    roll = np.zeros_like(t)
    for phi, a, b in pushes:
        fe = float(contact_force(PLATFORM, math.radians(beta_deg), math.radians(phi))[0])
        f += fe * ramp(t, a, b)
        roll += -math.radians(phi) * ramp(t, a - 1.0, b + 1.0, tau=0.5)
    f += rng.normal(0, noise, t.size)
    roll += rng.normal(0, math.radians(roll_noise_deg), t.size)
    w = np.zeros((t.size, 6))
    w[:, 2] = f
    return t + t0, w, roll_to_quat(roll)


def series(t, w, q, src="synthetic"):
    """The wrench and attitude containers of a synthetic push (both on one clock)."""
    from pushsafe.logs.series import Attitude, WrenchSeries

    return WrenchSeries(t, w[:, :3], w[:, 3:], src), Attitude(t, q, src)


def strict_json(text):
    """Parse JSON refusing NaN/Infinity."""

    def bad(c):
        raise ValueError(f"non-standard JSON constant {c}")

    return json.loads(text, parse_constant=bad)


def quiet_log(path, **kw):
    """A FlightLog, without the dropout warnings some sample logs raise."""
    from pushsafe.logs.ulog import FlightLog

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return FlightLog(path, **kw)


def damaged(tmp_path: Path, src: Path, kind: str) -> Path:
    """A damaged copy of ``src``: empty, random, truncated, half random, header only."""
    data = src.read_bytes()
    rng = np.random.default_rng(11)
    new = {
        "empty": b"",
        "random": rng.bytes(50_000),
        "truncated": data[: int(0.6 * len(data))],
        "half": data[: len(data) // 2] + rng.bytes(len(data) - len(data) // 2),
        "header": data[:200],
    }[kind]
    p = tmp_path / f"{kind}_{src.name}"
    p.write_bytes(new)
    return p


def ulog_with_push(tmp_path: Path) -> tuple[Path, Path]:
    """The events sample log with a 10 deg roll from 8 to 24 s, and a matching wrench CSV."""
    from pyulog import ULog

    u = ULog(str(EVENTS))
    att = u.get_dataset("vehicle_attitude").data
    t = att["timestamp"].astype(float) * 1e-6
    t0 = t[0]
    on = (t > t0 + 8) & (t < t0 + 24)
    r = -math.radians(10)
    att["q[0]"][on], att["q[1]"][on] = math.cos(r / 2), math.sin(r / 2)
    att["q[2]"][on] = att["q[3]"][on] = 0.0
    log_path = tmp_path / "push.ulg"
    u.write_ulog(str(log_path))
    fe = float(contact_force(PLATFORM, math.radians(60), math.radians(10))[0])
    tw = np.arange(t0, t[-1], 0.01)
    f = np.where((tw > t0 + 10) & (tw < t0 + 20), fe, 0.0)
    w = tmp_path / "w.csv"
    w.write_text(
        "time_s,fx,fy,fz\n"
        + "".join(f"{float(a)!r},0,0,{float(b)!r}\n" for a, b in zip(tw, f, strict=True))
    )
    return log_path, w
