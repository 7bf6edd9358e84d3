"""Synthetic flights of a known vehicle for the learning tests (no simulator).

A *truth* is the platform as it is (its ceiling, curve and CoM offset); its
commands are what the statics ask of it, through its thrust curve, plus noise.
:func:`windows` makes the windows directly (fast, for the library tests);
:func:`write_flight` writes the logs the readers accept (wrench, attitude and
motors CSV) of a hover followed by a push, for the reading and CLI tests.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from pushsafe.geometry import roll_to_quat
from pushsafe.learn import Flight, FlightLogs, Window
from pushsafe.logs import writers
from pushsafe.outcomes import Outcome
from pushsafe.platform import ThrustCurve, load_platform
from pushsafe.statics import contact_force, equilibrium

BELIEF = load_platform("x500-paper")


def truth(scale: float = 0.85, k: float = 0.3, c: float = 0.008):
    """The belief with another ceiling, curve and CoM offset: the vehicle as it is."""
    return replace(BELIEF, t_max=scale * BELIEF.t_max, thrust_curve=ThrustCurve(k), com_offset=c)


def commands(vehicle, beta_deg: float, phi_deg: float) -> np.ndarray:
    """The commands the vehicle logs in the statics at ``(beta, phi)`` (deg)."""
    t = equilibrium(vehicle, math.radians(beta_deg), math.radians(phi_deg)).thrust
    return np.asarray(vehicle.command(t), float)


def windows(vehicle, beta: float, phi: float, rng, noise=0.002, offset=0.002, hover=True):
    """A contact window at the case (and a hover window before it), commands with noise.

    Each window gets its own common offset (``offset`` std) on top of each rotor's noise.
    """
    out = []
    pts = [("contact", beta, phi)]
    if hover:
        pts.insert(0, ("hover", beta - phi, 0.0))
    for kind, b, f in pts:
        u = commands(vehicle, b, f) + rng.normal(0, offset) + rng.normal(0, noise, 4)
        force = (
            None
            if kind == "hover"
            else float(contact_force(vehicle, math.radians(b), math.radians(f))[0])
        )
        out.append(Window(kind, 0.0, 1.0, f, force, tuple(float(x) for x in u), 100))
    return tuple(out)


def flights(vehicle, cases, seed=0, **kw) -> list[Flight]:
    """Successful flights at ``cases`` with windows made by :func:`windows`."""
    rng = np.random.default_rng(seed)
    return [
        Flight(
            b,
            f,
            Outcome.SUCCESS,
            "",
            None,
            f"synthetic ({b:g}, {f:g})",
            windows(vehicle, b, f, rng, **kw),
        )
        for b, f in cases
    ]


def write_flight(folder: Path, vehicle, beta: float, phi: float, seed=0, noise=0.002) -> FlightLogs:
    """Write wrench.csv, attitude.csv and motors.csv of a hover then a push at ``(beta, phi)``.

    0-3 s hover (roll 0, no contact), 3-4 s the roll ramps to ``phi`` (no
    contact yet), 4-10 s the push (force ramps to ``f_e`` and holds), 10-11 s back.
    """
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, 11.0, 0.01)
    u_h = commands(vehicle, beta - phi, 0.0)
    u_c = commands(vehicle, beta, phi)
    fe = float(contact_force(vehicle, math.radians(beta), math.radians(phi))[0])
    ramp = np.clip(t - 3.0, 0, 1)
    contact = np.clip((t - 4.0) / 0.5, 0, 1) * np.clip((10.0 - t) / 0.5, 0, 1)
    roll = -math.radians(phi) * np.minimum(ramp, np.clip(11.0 - t, 0, 1))
    u = u_h[None] + (u_c - u_h)[None] * np.where(t >= 4.0, contact, 0.0)[:, None]
    u = np.clip(u + rng.normal(0, noise, u.shape), 0, 1)
    w = np.zeros((t.size, 6))
    w[:, 2] = fe * contact + rng.normal(0, 0.02, t.size)
    writers.write_wrench_csv(folder / "wrench.csv", t, w)
    writers.write_attitude_csv(folder / "attitude.csv", t, roll_to_quat(roll))
    writers.write_motors_csv(folder / "motors.csv", t, u)
    return FlightLogs(folder / "wrench.csv", folder / "attitude.csv", folder / "motors.csv")


def write_manifest(root: Path, vehicle, rows) -> Path:
    """A manifest ``beta_deg,phi_deg,outcome,reason,wrench,attitude,motors`` of flights.

    ``rows``: ``(beta, phi, outcome, reason, with_logs)``; logs go to ``root/bB_fF/``.
    """
    root.mkdir(parents=True, exist_ok=True)
    path = root / "flights.csv"
    with path.open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["beta_deg", "phi_deg", "outcome", "reason", "wrench", "attitude", "motors"])
        for i, (b, f, outcome, reason, with_logs) in enumerate(rows):
            files = ["", "", ""]
            if with_logs:
                name = f"b{b:g}_f{f:g}"
                write_flight(root / name, vehicle, b, f, seed=i)
                files = [f"{name}/wrench.csv", f"{name}/attitude.csv", f"{name}/motors.csv"]
            wr.writerow([b, f, outcome, reason, *files])
    return path
