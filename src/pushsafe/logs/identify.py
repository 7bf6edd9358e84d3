"""Identify the platform from a PX4 ULog: hover ratio / thrust limit, rotor layout.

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
detected hover windows; the ``MPC_THR_HOVER`` parameter (a warning: it is a
configured value, not a measurement).

Geometry
--------
PX4 stores the layout as ``CA_ROTOR_COUNT`` and ``CA_ROTOR{i}_PX/_PY/_KM`` in
its FRD body frame. pushsafe's body frame is FLU with the surface on the
vehicle's left (``x`` forward, ``y`` towards the surface, ``z`` up): ``z`` and
``y`` flip, so ``px = PX``, ``py = -PY``; a yaw moment about ``z_FRD`` (down)
is minus the same moment about ``z_FLU`` (up), so ``km = -KM`` (PX4: ``KM > 0``
for a counter-clockwise rotor, whose drag turns the frame clockwise seen from
above, i.e. about ``+z_FRD``). A link on another side rotates the layout about
``z`` (``link_side``).
"""

from __future__ import annotations

import json
import math
import re
import tomllib
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready, true_runs
from ..errors import InputFileError, PlatformError, PushsafeError
from ..platform import Rotor, ThrustCurve, platform_from_dict
from .series import LogWarning
from .ulog import FlightLog, ULogNames

__all__ = [
    "HOVER_SOURCES",
    "LINK_SIDES",
    "PLACEHOLDERS",
    "GeometryIdentification",
    "HoverIdentification",
    "fill_placeholders",
    "identify_geometry",
    "identify_hover",
    "parse_values",
    "parse_window",
]

HOVER_SOURCES = ("hover_thrust_estimate", "thrust_setpoint", "MPC_THR_HOVER")
LINK_SIDES = ("left", "right", "front", "back")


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
        from .report import hover_table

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


def _runs(
    mask: np.ndarray, t: np.ndarray, min_duration: float, u: np.ndarray, max_spread: float
) -> np.ndarray:
    """Keep runs of ``mask`` lasting ``min_duration`` s or more whose ``u`` is steady.

    A run is steady when ``std(u) / mean(u) <= max_spread``: a vehicle on the
    ground with a flickering land detector, or one taking off, has a widely
    varying thrust set-point; a hovering one does not.
    """
    out = np.zeros_like(mask)
    for k, stop in zip(*true_runs(mask), strict=True):
        seg = u[k:stop]
        if t[stop - 1] - t[k] >= min_duration and np.std(seg) <= max_spread * np.mean(seg):
            out[k:stop] = True
    return out


def parse_window(value: str | tuple[float, float] | None) -> tuple[float, float] | None:
    """A time window ``"T0:T1"`` (s) or a pair as ``(t0, t1)`` with ``t0 < t1``; None stays None.

    Raises
    ------
    PushsafeError
        Malformed, not finite, or ``t0 >= t1`` (``param="window"``).

    Examples
    --------
    >>> parse_window("10:25.5")
    (10.0, 25.5)
    """
    if value is None:
        return None
    if isinstance(value, str):
        a, sep, b = value.partition(":")
        parts = (a, b) if sep else (a,)
    else:
        parts = tuple(value)
    try:
        t = tuple(float(x) for x in parts)
    except (TypeError, ValueError):
        t = ()
    if len(t) != 2 or not all(math.isfinite(x) for x in t) or not t[0] < t[1]:
        raise PushsafeError(
            f"window {value!r}: expected T0:T1 in seconds with T0 < T1", param="window"
        )
    return t  # type: ignore[return-value]


def parse_values(items: tuple[str, ...] | list[str] | dict[str, float] = ()) -> dict[str, float]:
    """``("vehicle.mass=2.0", ...)`` -> ``{"vehicle.mass": 2.0}``; a dict is checked as is.

    Raises
    ------
    PushsafeError
        Not ``KEY=NUMBER`` or an unknown key (``param="values"``).
    """
    allowed = [k for k, _ in PLACEHOLDERS] + ["thrust.max_per_rotor"]
    if isinstance(items, dict):
        raw = [(f"{k}={v}", str(k), v) for k, v in items.items()]
    else:
        raw = [(i, *i.partition("=")[::2]) for i in items]
    out: dict[str, float] = {}
    for item, key, value in raw:
        key = key.strip()
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise PushsafeError(f"values {item!r}: expected KEY=NUMBER", param="values") from None
        if key not in allowed:
            raise PushsafeError(
                f"values {item!r}: unknown key {key!r}; allowed: {', '.join(allowed)}",
                param="values",
            )
        out[key] = v
    return out


def _open(log: FlightLog | str | Path, names, allow_damaged: bool) -> FlightLog:
    if isinstance(log, FlightLog):
        return log
    return FlightLog(log, ULogNames.with_overrides(names), allow_damaged=allow_damaged)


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
    log = _open(log, names, allow_damaged)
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
            m = _runs(m, t, min_duration, u, max_spread)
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


# -- geometry -------------------------------------------------------------------
#: Keys the log cannot give, written as placeholders: (TOML path, unit and meaning).
PLACEHOLDERS = (
    ("vehicle.mass", "kg, vehicle mass m_b without the link"),
    ("manipulator.mass", "kg, link mass m_e"),
    ("manipulator.b1", "m, vehicle CoM to the joint along z_B"),
    ("manipulator.b2", "m, joint to the link CoM along the link"),
    (
        "thrust.hover_ratio",
        "C_h in (0, 1), e.g. from `pushsafe identify hover`; "
        "or give thrust.max_per_rotor (N) instead",
    ),
)
_FILL = "# FILL IN: "


@dataclass(frozen=True)
class GeometryIdentification:
    """Rotor layout read from ``CA_ROTOR*`` parameters.

    Attributes
    ----------
    rotors : tuple of Rotor
        Layout in pushsafe's body frame (FLU, surface on ``link_side``), m and N*m/N.
    rotors_px4 : tuple of tuple
        ``(PX, PY, KM)`` as logged (FRD).
    ct : tuple of float
        ``CA_ROTOR{i}_CT`` (PX4's thrust coefficient, N at full signal; a
        configured value, reported only).
    link_side : str
        Side of the vehicle the link and the surface are on.
    placeholders : tuple of str
        TOML keys the log cannot give.
    name : str
        Platform name written into the TOML.
    log : str
        The log file.
    notes : tuple of str
        Warnings.
    values : dict
        Values given for placeholders (``{"vehicle.mass": 2.1}``), checked.
    files : tuple of str
        Files written (the TOML), if any.
    """

    rotors: tuple[Rotor, ...]
    rotors_px4: tuple[tuple[float, float, float], ...]
    ct: tuple[float, ...]
    link_side: str
    placeholders: tuple[str, ...]
    name: str
    log: str
    notes: tuple[str, ...] = ()
    values: dict[str, float] = field(default_factory=dict)
    files: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready(
            {
                "log": self.log,
                "name": self.name,
                "link_side": self.link_side,
                "n_rotors": len(self.rotors),
                "rotors": [{"px": r.px, "py": r.py, "km": r.km} for r in self.rotors],
                "rotors_px4_frd": [{"PX": a, "PY": b, "KM": c} for a, b, c in self.rotors_px4],
                "ct": list(self.ct),
                "conversion": "px = PX, py = -PY, km = -KM (FRD -> FLU), then turned for link_side",
                "placeholders": list(self.placeholders),
                "values": dict(self.values),
                "missing": self.missing(),
                "notes": list(self.notes),
                "files": list(self.files),
            }
        )

    def to_table(self) -> str:
        """Human-readable rotor layout (see :func:`.report.geometry_table`)."""
        from .report import geometry_table

        return geometry_table(self)

    def write(self, out: str | Path, *, force: bool = False) -> GeometryIdentification:
        """Write the platform TOML to ``out`` atomically (replace a file only with ``force``).

        Returns
        -------
        GeometryIdentification
            This result with :attr:`files` set.

        Raises
        ------
        OutputError
            One line naming the path and the reason; an existing file is intact.
        """
        from .._util import atomic_write
        from .report import check_out_file

        p = check_out_file(out, force=force)
        atomic_write(p, self.to_toml())
        return replace(self, files=(str(p),))

    def to_toml(self, values: dict[str, float] | None = None) -> str:
        """Platform TOML text; keys not given are ``# FILL IN:`` placeholders.

        ``values`` maps TOML paths (``"vehicle.mass"``) to numbers; None uses
        :attr:`values`.
        """
        vals = parse_values(self.values if values is None else values)
        meaning = dict(PLACEHOLDERS)

        def line(key: str) -> str:
            short = key.split(".")[1]
            if key in vals:
                return f"{short} = {float(vals[key])!r}  # {meaning.get(key, 'N')}"
            return f"{_FILL}{short} = ?  # {meaning[key]}"

        out = [
            f"# Platform identified by `pushsafe identify geometry` from {self.log}.",
            "# Rotor layout: PX4's CA_ROTOR{i}_PX/_PY/_KM are in the FRD body frame; pushsafe's",
            "# body frame is FLU with the surface on the vehicle's left (x forward, y towards the",
            "# surface, z up): px = PX, py = -PY, km = -KM (a yaw moment about z down is minus",
            f"# the same moment about z up). Link side: {self.link_side}"
            + (" (no rotation)." if self.link_side == "left" else " (layout rotated about z)."),
            "# Lines starting with '# FILL IN:' are values the log cannot give: replace each",
            "# with `key = value` before loading this file.",
            f"name = {json.dumps(self.name)}",  # a JSON string is a valid TOML basic string
            "g = 9.81  # m/s^2",
            "",
            "[vehicle]",
            line("vehicle.mass"),
        ]
        for i, r in enumerate(self.rotors):
            px4 = self.rotors_px4[i]
            out += [
                "",
                "[[vehicle.rotors]]",
                f"# rotor {i + 1} = CA_ROTOR{i}: PX = {px4[0]:.6g}, PY = {px4[1]:.6g}, "
                f"KM = {px4[2]:.6g} (FRD)",
                # PX4 stores float32: 7 significant digits carry all of it
                f"px = {r.px:.7g}  # m",
                f"py = {r.py:.7g}  # m",
                f"km = {r.km:.7g}  # N*m/N, yaw moment about z up per newton",
            ]
        out += [
            "",
            "[manipulator]",
            line("manipulator.mass"),
            line("manipulator.b1"),
            line("manipulator.b2"),
            "",
            "[thrust]",
        ]
        if "thrust.max_per_rotor" in vals:
            out.append(line("thrust.max_per_rotor"))
        else:
            out.append(line("thrust.hover_ratio"))
        if any(self.ct):
            out.append(
                f"# (PX4's CA_ROTOR*_CT = {', '.join(f'{c:g}' for c in self.ct)} N: a configured "
                "thrust coefficient, not a measurement)"
            )
        out.append("min_per_rotor = 0.0  # N")
        return "\n".join(out) + "\n"

    def missing(self, values: dict[str, float] | None = None) -> list[str]:
        """TOML keys still to fill in once ``values`` (default :attr:`values`) are given."""
        vals = self.values if values is None else values
        miss = [k for k in self.placeholders if k not in vals]
        if "thrust.max_per_rotor" in vals and "thrust.hover_ratio" in miss:
            miss.remove("thrust.hover_ratio")
        return miss


def fill_placeholders(text: str, values: dict[str, float]) -> str:
    """Replace ``# FILL IN: key = ?`` lines of a TOML from :meth:`GeometryIdentification.to_toml`.

    Parameters
    ----------
    text
        The TOML text.
    values
        TOML paths (``"manipulator.b1"``) to numbers.
    """
    section = ""
    out = []
    for ln in text.splitlines():
        m = re.match(r"^\[+([A-Za-z_.]+)\]+", ln)
        if m:
            section = m.group(1)
        if ln.startswith(_FILL):
            key = ln[len(_FILL) :].split("=")[0].strip()
            path = f"{section}.{key}"
            if path in values:
                ln = f"{key} = {float(values[path])!r}"
        out.append(ln)
    return "\n".join(out) + "\n"


def _rotate(px: float, py: float, side: str) -> tuple[float, float]:
    # Rotation about z taking FLU (surface on the left) to a frame with y towards the surface.
    if side == "left":
        return px, py
    if side == "right":
        return -px, -py
    if side == "front":  # new y = old x, new x = -old y
        return -py, px
    return py, -px  # back: new y = -old x, new x = old y


#: Stand-in values used only to check a partly filled platform with the platform loader.
_STAND_INS = {
    "vehicle.mass": 1e-3,
    "manipulator.mass": 0.0,
    "manipulator.b1": 0.0,
    "manipulator.b2": 0.0,
    "thrust.hover_ratio": 0.5,
}


def _check_values(g: GeometryIdentification) -> None:
    """Load the TOML with the platform loader's checks, gaps filled with harmless stand-ins.

    With every value given, any failure is reported; with gaps, only failures
    that name a given key (a stand-in must not be blamed on the user).
    """
    if not g.values:
        return
    missing = g.missing()
    filled = {**{k: v for k, v in _STAND_INS.items() if k in missing}, **g.values}
    text = fill_placeholders(g.to_toml(), filled)
    try:
        platform_from_dict(tomllib.loads(text), source=g.log)
    except PlatformError as exc:
        given = [k for k in g.values if k in str(exc)]
        if missing and not given:
            return
        raise PushsafeError(
            f"values {', '.join(given) or 'given'}: the platform does not pass its checks: {exc}",
            param="values",
        ) from None


def identify_geometry(
    log: FlightLog | str | Path,
    *,
    link_side: str = "left",
    values: tuple[str, ...] | list[str] | dict[str, float] = (),
    allow_damaged: bool = False,
    out: str | Path | None = None,
    force: bool = False,
) -> GeometryIdentification:
    """Rotor layout from ``CA_ROTOR_COUNT`` and ``CA_ROTOR{i}_PX/_PY/_KM``.

    Parameters
    ----------
    log
        The flight log, or the path of a ``.ulg`` file.
    link_side
        Side of the vehicle the link (and the surface) is on: ``left``
        (pushsafe's FLU frame as is), ``right``, ``front`` or ``back``.
    values
        Values the log cannot give (``"vehicle.mass=2.1"`` strings or a dict),
        checked by the platform loader (:func:`pushsafe.platform.platform_from_dict`).
    allow_damaged
        Use a truncated or corrupt-flagged log (when ``log`` is a path).
    out
        Write the platform TOML here (checked before the log is read; atomic).
    force
        Replace an existing ``out``.

    Raises
    ------
    InputFileError
        If the parameters are missing (logs before PX4's control allocation).
    PushsafeError
        A bad ``link_side`` or ``values``; :class:`~pushsafe.errors.OutputError`
        when ``out`` cannot be written.
    """
    from .report import check_out_file

    if link_side not in LINK_SIDES:
        raise PushsafeError(
            f"link_side {link_side!r}: allowed {', '.join(LINK_SIDES)}", param="link_side"
        )
    vals = parse_values(values)
    if out is not None:
        check_out_file(out, force=force)
    log = _open(log, (), allow_damaged)
    p = log.parameters
    if "CA_ROTOR_COUNT" not in p:
        ca = sorted(k for k in p if k.startswith("CA_"))
        raise log._fail(
            "no CA_ROTOR_COUNT parameter: the log predates PX4's control allocation "
            f"(v1.13) or is not a multirotor; CA_ parameters present: {', '.join(ca) or 'none'}"
        )
    n = int(p["CA_ROTOR_COUNT"])
    if n < 4:
        raise log._fail(f"CA_ROTOR_COUNT = {n}: pushsafe needs at least 4 rotors")
    notes = []
    frd, flu, ct = [], [], []
    for i in range(n):
        keys = [f"CA_ROTOR{i}_{s}" for s in ("PX", "PY", "KM")]
        missing = [k for k in keys if k not in p]
        if missing:
            raise log._fail(f"CA_ROTOR_COUNT = {n} but parameter {missing[0]} is missing")
        px4 = tuple(float(p[k]) for k in keys)
        frd.append(px4)
        ax, ay = float(p.get(f"CA_ROTOR{i}_AX", 0.0)), float(p.get(f"CA_ROTOR{i}_AY", 0.0))
        if abs(ax) > 1e-3 or abs(ay) > 1e-3:
            msg = f"CA_ROTOR{i} axis is tilted (AX = {ax:g}, AY = {ay:g}); taken as vertical"
            warnings.warn(f"{log.path}: {msg}", LogWarning, stacklevel=2)
            notes.append(msg)
        x, y = _rotate(px4[0], -px4[1], link_side)
        flu.append(Rotor(x, y, -px4[2]))
        ct.append(float(p.get(f"CA_ROTOR{i}_CT", 0.0)))
    info = log.ulog.msg_info_dict
    hw = str(info.get("ver_hw", "")).strip()
    name = f"{hw or 'vehicle'} ({log.path.stem})"
    g = GeometryIdentification(
        rotors=tuple(flu),
        rotors_px4=tuple(frd),
        ct=tuple(ct),
        link_side=link_side,
        placeholders=tuple(k for k, _ in PLACEHOLDERS),
        name=name,
        log=str(log.path),
        notes=tuple(notes),
        values=vals,
    )
    _check_values(g)
    return g if out is None else g.write(out, force=force)
