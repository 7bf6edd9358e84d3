"""The hover ratio ``C_h`` and the thrust limit ``T_max`` from a hover in a PX4 ULog.

Hover (paper Sec. V-A)
----------------------
``C_h = T_hover / T_sum_max``. PX4's normalised collective thrust (the
thrust set-point and ``hover_thrust_estimate.hover_thrust``, 0..1) is taken
to be **proportional to thrust**, so ``C_h`` is the hover thrust itself,
``T_sum_max = m g / C_h`` and ``T_max = T_sum_max / n``. PX4 makes that
set-point linear in thrust by inverting its thrust-curve parameter
``THR_MDL_FAC`` on the way to the motors, so where the log has
``THR_MDL_FAC = k > 0`` the proportional reading is what PX4 itself assumes
(``k`` is reported, not applied a second time). Where the normalised values
are raw motor signals with a known curve ``thrust / thrust_max = (1-k) u + k u^2``
(``THR_MDL_FAC`` left at 0 but a thrust-stand curve known), pass
``thrust_curve=k`` to apply it.

Sources, in order: valid ``hover_thrust_estimate`` samples in steady hover
(airborne, ``|vz|`` and horizontal speed small); the thrust set-point in
detected hover windows (:func:`.windows.steady_runs`); the ``MPC_THR_HOVER``
parameter (a warning: it is a configured value, not a measurement).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready
from ..errors import InputFileError, PushsafeError
from ..platform import ThrustCurve
from .options import parse_window
from .report import hover_table
from .series import LogWarning
from .ulog import FlightLog, open_log
from .windows import steady_runs

__all__ = ["HOVER_SOURCES", "HoverIdentification", "identify_hover"]

HOVER_SOURCES = ("hover_thrust_estimate", "thrust_setpoint", "MPC_THR_HOVER")


@dataclass(frozen=True)
class HoverIdentification:
    """``C_h`` and ``T_max`` identified from a hover flight.

    Attributes
    ----------
    hover_ratio : float
        ``C_h = T_hover / T_sum_max`` (after the thrust curve, if one was given).
    hover_ratio_std : float or None
        Spread (standard deviation) of the samples used; None for ``MPC_THR_HOVER``.
    hover_ratio_min, hover_ratio_max : float or None
        Range of the samples used.
    hover_throttle : float
        Mean normalised hover thrust as logged (before any thrust curve), 0..1.
    samples : int
        Number of samples used (0 for ``MPC_THR_HOVER``).
    source : str
        One of :data:`HOVER_SOURCES`.
    source_detail : str
        Topic/field or parameter.
    mass : float
        Flying mass given, kg. g : float, m/s^2.
    weight : float
        ``m g``, N.
    t_sum_max : float
        ``m g / C_h``, N.
    max_per_rotor : float
        ``T_sum_max / n_rotors``, N.
    n_rotors : int
        Rotor count. rotors_from : str -- ``"CA_ROTOR_COUNT"`` or ``"rotors"``.
    thrust_model : str
        How normalised thrust was turned into thrust.
    thr_mdl_fac : float or None
        ``THR_MDL_FAC`` in the log (reported; see the module docstring).
    window_s : tuple of float or None
        First and last time of the samples used, s (log clock).
    file_corruption, truncated, dropouts : bool, bool, int
        Health of the log.
    log : str
        The log file.
    notes : tuple of str
        What was tried and not used (warnings go to ``warnings``, not here).
    log_start_s : float
        First time stamp of the log, s (log clock): ``window_s`` minus this is
        seconds from the log start.
    dropout_total_s : float
        Total duration of the logging dropouts, s.
    """

    hover_ratio: float
    hover_ratio_std: float | None
    hover_ratio_min: float | None
    hover_ratio_max: float | None
    hover_throttle: float
    samples: int
    source: str
    source_detail: str
    mass: float
    g: float
    weight: float
    t_sum_max: float
    max_per_rotor: float
    n_rotors: int
    rotors_from: str
    thrust_model: str
    thr_mdl_fac: float | None
    window_s: tuple[float, float] | None
    file_corruption: bool
    truncated: bool
    dropouts: int
    log: str
    notes: tuple[str, ...] = field(default_factory=tuple)
    log_start_s: float = 0.0
    dropout_total_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (SI units, no NaN)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["window_s"] = list(self.window_s) if self.window_s else None
        d["notes"] = list(self.notes)
        return json_ready(d)

    def to_table(self) -> str:
        """Human-readable summary (see :func:`.report.hover_table`)."""
        return hover_table(self)


def _hold(t_src: np.ndarray, v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Zero-order hold of samples ``v(t_src)`` at times ``t`` (first sample before the start)."""
    k = np.searchsorted(t_src, t, side="right") - 1
    return v[np.clip(k, 0, len(t_src) - 1)]


def _steady(
    log: FlightLog, t: np.ndarray, max_vz: float, max_vxy: float, max_az: float
) -> tuple[np.ndarray, list[str]]:
    """Mask of times that are airborne, slow and not accelerating; and notes."""
    notes = []
    mask = np.ones(t.shape, bool)
    vel = log.velocity()
    if vel is None:
        notes.append(f"no {log.names.local_position}: hover not checked by speed")
    else:
        tv, v = vel
        vh = _hold(tv, v, t)
        mask &= np.abs(vh[:, 2]) <= max_vz
        mask &= np.hypot(vh[:, 0], vh[:, 1]) <= max_vxy
        mask &= np.all(np.isfinite(vh), axis=1)
        acc = log.vertical_acceleration()
        if acc is not None:
            ah = _hold(acc[0], acc[1], t)
            mask &= np.isfinite(ah) & (np.abs(ah) <= max_az)
    land = log.landed()
    if land is None:
        notes.append(f"no {log.names.land_detected}: airborne not checked")
    else:
        tl, landed = land
        mask &= ~_hold(tl, landed, t)
    return mask, notes


def identify_hover(
    log: FlightLog | str | Path,
    mass: float,
    *,
    names: tuple[str, ...] = (),
    allow_damaged: bool = False,
    g: float = 9.81,
    rotors: int | None = None,
    thrust_curve: float | None = None,
    max_vz: float = 1.0,
    max_vxy: float = 1.0,
    max_az: float = 0.5,
    min_duration: float = 1.0,
    max_spread: float = 0.1,
    window: str | tuple[float, float] | None = None,
) -> HoverIdentification:
    """``C_h`` and ``T_max`` from a hover flight.

    Parameters
    ----------
    log
        The flight log, or the path of a ``.ulg`` file.
    mass
        Mass that flew, kg (with the link if it was mounted: the weight the
        hover thrust carried).
    names
        ``KEY=NAME`` topic/field overrides when ``log`` is a path.
    allow_damaged
        Use a truncated or corrupt-flagged log (when ``log`` is a path).
    g
        Gravity, m/s^2.
    rotors
        Rotor count when the log has no ``CA_ROTOR_COUNT`` (default 4).
    thrust_curve
        ``k`` of ``thrust/thrust_max = (1-k) u + k u^2`` when the normalised
        values are raw signals; None: proportional (see the module docstring).
    max_vz, max_vxy, max_az
        Steady hover: vertical / horizontal speed limits, m/s, and vertical
        acceleration limit, m/s^2 (``vehicle_local_position``; the
        acceleration check is skipped where the log has no ``az``).
    min_duration, max_spread
        Thrust set-point fallback: shortest hover window, s, and largest
        relative spread ``std/mean`` of the set-point within it.
    window
        Only samples within ``(t0, t1)`` or ``"T0:T1"``, s on the log clock; the
        attitude topic (logged throughout a flight) must cover it.

    Raises
    ------
    PushsafeError
        For a bad argument (``param`` names it); :class:`InputFileError` for an
        unusable log.
    """
    if not (math.isfinite(mass) and mass > 0):
        raise PushsafeError(f"mass = {mass:g} kg: must be > 0 kg", param="mass")
    if not (math.isfinite(g) and 0 < g < 100):
        raise PushsafeError(f"g = {g:g} m/s^2 is out of range; allowed (0, 100) m/s^2", param="g")
    curve = ThrustCurve(0.0 if thrust_curve is None else thrust_curve)
    window = parse_window(window)
    if rotors is not None and rotors < 1:
        raise PushsafeError(f"rotors = {rotors}: must be at least 1", param="rotors")
    log = open_log(log, names, allow_damaged=allow_damaged)
    params = log.parameters
    if "CA_ROTOR_COUNT" in params and int(params["CA_ROTOR_COUNT"]) > 0:
        n = int(params["CA_ROTOR_COUNT"])
        n_from = "CA_ROTOR_COUNT"
        if rotors is not None and rotors != n:
            raise PushsafeError(
                f"rotors = {rotors} disagrees with CA_ROTOR_COUNT = {n} in the log", param="rotors"
            )
    else:
        n = 4 if rotors is None else rotors
        n_from = "rotors" if rotors is not None else "rotors (default 4)"
    fac = params.get("THR_MDL_FAC")
    fac = None if fac is None else float(fac)
    notes: list[str] = []

    if window is not None:
        # hover estimates are event-driven; the attitude is logged throughout
        t_att, _ = log.dataset(log.names.attitude, ["timestamp"])
        log.check_coverage(log.names.attitude, t_att, *window)

    def in_window(t: np.ndarray, topic: str) -> np.ndarray:
        if window is None:
            return np.ones(t.shape, bool)
        return (t >= window[0]) & (t <= window[1])

    values = None
    source = detail = ""
    t_used = None
    if log.has(log.names.hover):
        t, ht, _var, valid = log.hover_estimate()
        steady, n1 = _steady(log, t, max_vz, max_vxy, max_az)
        m = valid & steady & np.isfinite(ht) & (ht > 0) & (ht < 1) & in_window(t, log.names.hover)
        if np.any(m):
            values, t_used = ht[m], t[m]
            source, detail = HOVER_SOURCES[0], f"{log.names.hover}.{log.names.hover_field}"
            notes += n1
        else:
            notes.append(
                f"{log.names.hover}: {int(valid.sum())} valid of {t.size} samples, "
                "none in steady hover; trying the thrust set-point"
            )
    else:
        notes.append(f"no {log.names.hover} in the log; trying the thrust set-point")
    if values is None:
        try:
            t, u, where = log.thrust_setpoint()
        except InputFileError:
            t = None
        if t is not None and log.velocity() is not None:
            steady, n1 = _steady(log, t, max_vz, max_vxy, max_az)
            m = steady & np.isfinite(u) & (u > 0.05) & (u < 1) & in_window(t, where.split(".")[0])
            m = steady_runs(m, t, min_duration, u, max_spread)
            if np.any(m):
                values, t_used = u[m], t[m]
                source, detail = HOVER_SOURCES[1], where
                notes += n1
            else:
                notes.append(
                    f"{where}: no steady hover window of {min_duration:g} s or more "
                    f"(thrust spread <= {max_spread:g})"
                )
        elif t is not None:
            notes.append("no velocity in the log, so no hover window can be detected")
    if values is None:
        if "MPC_THR_HOVER" not in params:
            raise log._fail(
                "no hover information: no steady-hover hover_thrust_estimate or thrust "
                "set-point, and no MPC_THR_HOVER parameter"
            )
        values = np.array([float(params["MPC_THR_HOVER"])])
        source, detail = HOVER_SOURCES[2], "parameter MPC_THR_HOVER"
        msg = (
            f"{log.path}: using the MPC_THR_HOVER parameter ({values[0]:g}): a configured "
            "value, not a measurement"
        )
        warnings.warn(msg, LogWarning, stacklevel=2)
    ratios = curve.ratio(values)
    c_h = float(np.mean(ratios))
    if not 0 < c_h < 1:
        raise log._fail(f"the hover thrust {c_h:g} is outside (0, 1)")
    if thrust_curve is None:
        model = "proportional: thrust / T_sum_max = normalised thrust"
        if fac:
            model += f" (PX4 linearises with THR_MDL_FAC = {fac:g}; not applied again)"
    else:
        model = curve.describe("thrust / thrust_max") + " (thrust_curve)"
    weight = mass * g
    t_sum_max = weight / c_h
    sampled = source != HOVER_SOURCES[2]
    health = log.health()
    return HoverIdentification(
        hover_ratio=c_h,
        hover_ratio_std=float(np.std(ratios)) if sampled else None,
        hover_ratio_min=float(np.min(ratios)) if sampled else None,
        hover_ratio_max=float(np.max(ratios)) if sampled else None,
        hover_throttle=float(np.mean(values)),
        samples=int(values.size) if sampled else 0,
        source=source,
        source_detail=detail,
        mass=float(mass),
        g=float(g),
        weight=weight,
        t_sum_max=t_sum_max,
        max_per_rotor=t_sum_max / n,
        n_rotors=n,
        rotors_from=n_from,
        thrust_model=model,
        thr_mdl_fac=fac,
        window_s=(float(t_used[0]), float(t_used[-1])) if t_used is not None else None,
        file_corruption=health["file_corruption"],
        truncated=health["truncated"],
        dropouts=health["dropouts"],
        log=str(log.path),
        notes=tuple(notes),
        log_start_s=float(log.t_start),
        dropout_total_s=float(health["dropout_total_s"]),
    )
