"""The platform file: TOML (or its parsed ``dict``) to a checked :class:`~.vehicle.Platform`.

A platform is loaded from a small TOML file (SI units) or from a shipped
preset (``x500-paper``, the paper's platform). Every value is checked at the
boundary; a bad file is refused with one line naming the key, the value, the
unit and the allowed range.

Reading goes section by section, one small function each (``_read_vehicle``,
``_read_manipulator``, ``_read_thrust``, ``_read_simulation``), each returning
the :class:`~.vehicle.Platform` fields it gives. The keys a section allows are
listed once, in ``_SECTION_KEYS``: a new key goes there and into its section's
function.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from .._util import read_toml
from ..errors import PlatformError
from .checks import can_hover, check_plausible
from .vehicle import (
    LOG_NOISE_KEYS,
    Platform,
    Rotor,
    SimulationParams,
    ThrustCurve,
    ThrustTable,
    symmetric_quad,
)

__all__ = ["PRESETS", "load_platform", "paper_platform", "platform_from_dict"]

#: Names of the presets shipped with the package.
PRESETS = ("x500-paper",)

# -- the keys of a platform file ----------------------------------------------
_TOP_KEYS = {"name", "g", "vehicle", "manipulator", "thrust", "simulation", "source"}
_SECTION_KEYS = {
    "vehicle": {"mass", "lever_arm", "rotors", "com_offset"},
    "manipulator": {"mass", "b1", "b2"},
    "thrust": {
        "max_per_rotor",
        "hover_ratio",
        "min_per_rotor",
        "curve",
        "curve_table",
        "rotor_scale",
        "sag",
        "battery_s",
    },
    "simulation": {"inertia", "tip_distance", "motor_time_constant", "log_noise"},
}
_ROTOR_KEYS = {"px", "py", "km"}


def _num(
    table: dict,
    key: str,
    path: str,
    unit: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    required: bool = True,
    default: float | None = None,
) -> float | None:
    if key not in table:
        if required:
            raise PlatformError(f"missing key {path}{key} ({unit})")
        return default
    v = table[key]
    rng = _range_text(unit, lo, hi, lo_open, hi_open)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PlatformError(f"{path}{key} = {v!r} is not a number; expected {unit}, {rng}")
    v = float(v)
    bad = not math.isfinite(v)
    if lo is not None:
        bad |= v <= lo if lo_open else v < lo
    if hi is not None:
        bad |= v >= hi if hi_open else v > hi
    if bad:
        raise PlatformError(f"{path}{key} = {v:g} {unit} is out of range; allowed {rng}")
    return v


def _range_text(unit, lo, hi, lo_open, hi_open) -> str:
    if lo is not None and hi is not None:
        return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'} {unit}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g} {unit}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g} {unit}"
    return f"any finite value in {unit}"


def _unknown(table: dict, allowed: set[str], path: str) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise PlatformError(
            f"unknown key {path}{extra[0]}; allowed keys here: {', '.join(sorted(allowed))}"
        )


def _table(data: dict, key: str, required: bool = True) -> dict:
    if key not in data:
        if required:
            raise PlatformError(f"missing table [{key}]")
        return {}
    t = data[key]
    if not isinstance(t, dict):
        raise PlatformError(f"{key} = {t!r} must be a table [{key}]")
    return t


def _given(table: dict) -> dict:
    """The table without ``None`` values (JSON's ``null``: the key was not given)."""
    return {k: v for k, v in table.items() if v is not None}


def _section(data: dict, key: str, required: bool = True) -> dict:
    """The section ``[key]`` with its given keys, every one of them in ``_SECTION_KEYS``."""
    table = _given(_table(data, key, required))
    _unknown(table, _SECTION_KEYS[key], f"{key}.")
    return table


# -- one function per section -------------------------------------------------
def _read_top(data: dict, source: str) -> dict[str, Any]:
    """``name``, ``g`` and ``source`` (a ``to_dict`` names its own where the caller gives none)."""
    if source == "<dict>" and isinstance(data.get("source"), str):
        source = data["source"]
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise PlatformError(f"name = {name!r} must be a string")
    g = _num(data, "g", "", "m/s^2", 0, 100, lo_open=True, required=False, default=9.81)
    return {"name": name, "g": g, "source": source}


def _read_rotors(raw: Any) -> tuple[Rotor, ...]:
    """``[[vehicle.rotors]]``: one table of ``px``, ``py``, ``km`` per rotor."""
    if not isinstance(raw, list) or not all(isinstance(r, dict) for r in raw):
        raise PlatformError("vehicle.rotors must be an array of tables [[vehicle.rotors]]")
    rotors = []
    for i, r in enumerate(raw):
        p = f"vehicle.rotors[{i}]."
        _unknown(r, _ROTOR_KEYS, p)
        rotors.append(
            Rotor(
                _num(r, "px", p, "m", -10, 10),
                _num(r, "py", p, "m", -10, 10),
                _num(r, "km", p, "N*m/N", -1, 1),
            )
        )
    return tuple(rotors)


def _read_vehicle(veh: dict) -> dict[str, Any]:
    """``[vehicle]``: the mass, the CoM offset and the rotors (a list, or a ``lever_arm``)."""
    mass = _num(veh, "mass", "vehicle.", "kg", 0, None, lo_open=True)
    com_offset = _num(veh, "com_offset", "vehicle.", "m", -10, 10, required=False, default=0.0)
    both = "lever_arm" in veh and "rotors" in veh
    if both:
        arm = _num(veh, "lever_arm", "vehicle.", "m", 0, 10, lo_open=True)
    if "rotors" in veh:
        rotors = _read_rotors(veh["rotors"])
        lever_arm = None
        if both:
            if rotors != symmetric_quad(arm):
                raise PlatformError(
                    "vehicle.lever_arm and vehicle.rotors are both given and the rotors are not "
                    "the lever arm's layout; give one of them"
                )
            lever_arm = arm
    else:
        lever_arm = _num(veh, "lever_arm", "vehicle.", "m", 0, 10, lo_open=True)
        rotors = symmetric_quad(lever_arm)
    return {"mass": mass, "com_offset": com_offset, "rotors": rotors, "lever_arm": lever_arm}


def _read_manipulator(man: dict) -> dict[str, Any]:
    """``[manipulator]``: the link's mass ``m_e`` and its lengths ``b1``, ``b2``."""
    m_e = _num(man, "mass", "manipulator.", "kg", 0, None)
    b1 = _num(man, "b1", "manipulator.", "m", 0, 10)
    b2 = _num(man, "b2", "manipulator.", "m", 0, 10)
    if b2 == 0:
        raise PlatformError(
            "manipulator.b2 = 0 m: the link's CoM lies along the link, beyond the joint, and "
            "a link of no length reaches no surface; allowed (0, 10] m"
        )
    return {"m_e": m_e, "b1": b1, "b2": b2}


def _read_thrust(thr: dict, weight: float, n: int) -> dict[str, Any]:
    """``[thrust]``: ``t_max`` (or the ``hover_ratio`` of the ``weight`` on ``n`` rotors,
    N), ``t_min`` and the curve."""
    t_max = _num(thr, "max_per_rotor", "thrust.", "N", 0, None, lo_open=True, required=False)
    c_h = _num(thr, "hover_ratio", "thrust.", "(ratio)", 0, 1, True, True, required=False)
    if t_max is None and c_h is None:
        raise PlatformError("missing key thrust.max_per_rotor (N) or thrust.hover_ratio")
    if c_h is not None:
        derived = weight / c_h / n
        if t_max is None:
            t_max = derived
        elif abs(derived - t_max) > 0.01 * t_max:
            raise PlatformError(
                f"thrust.hover_ratio = {c_h:g} gives max_per_rotor = {derived:.4g} N, "
                f"but thrust.max_per_rotor = {t_max:g} N; they must agree within 1 %"
            )
    t_min = _num(thr, "min_per_rotor", "thrust.", "N", 0, None, required=False, default=0.0)
    curve = _num(thr, "curve", "thrust.", "(THR_MDL_FAC)", 0, 1, required=False, default=0.0)
    shape: ThrustCurve | ThrustTable = ThrustCurve(curve, "thrust.curve")
    if "curve_table" in thr:
        if "curve" in thr:
            raise PlatformError(
                "thrust.curve and thrust.curve_table both given: a table replaces the "
                "quadratic; give one"
            )
        shape = ThrustTable(thr["curve_table"])
    out: dict[str, Any] = {"t_max": t_max, "t_min": t_min, "thrust_curve": shape}
    if "rotor_scale" in thr:
        out["rotor_scale"] = thr["rotor_scale"]
    out["sag"] = _num(thr, "sag", "thrust.", "(share)", 0, 0.5, required=False, default=0.0)
    out["battery_s"] = _num(thr, "battery_s", "thrust.", "s", 10, None, required=False)
    return out


def _read_simulation(sim_t: dict, b2: float) -> SimulationParams:
    """``[simulation]`` (optional): what only a simulation needs; the tip lies beyond ``b2``."""
    kw: dict[str, Any] = {}
    if "inertia" in sim_t:
        iv = sim_t["inertia"]
        if (
            not isinstance(iv, list)
            or len(iv) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in iv)
            or not all(x > 0 for x in iv)
        ):
            raise PlatformError(
                f"simulation.inertia = {iv!r} must be three positive numbers "
                "[Ixx, Iyy, Izz] in kg*m^2"
            )
        kw["inertia"] = tuple(float(x) for x in iv)
    if "tip_distance" in sim_t:
        kw["tip_distance"] = _num(sim_t, "tip_distance", "simulation.", "m", b2, 10)
    if "motor_time_constant" in sim_t:
        kw["motor_time_constant"] = _num(
            sim_t, "motor_time_constant", "simulation.", "s", 0, 1, lo_open=True
        )
    if "log_noise" in sim_t:
        ln = sim_t["log_noise"]
        if not isinstance(ln, dict):
            raise PlatformError(
                f"simulation.log_noise = {ln!r}: a table of {', '.join(LOG_NOISE_KEYS)}"
            )
        _unknown(_given(ln), set(LOG_NOISE_KEYS), "simulation.log_noise.")
        limits = {"command": ("(normalised)", 0.1), "attitude_deg": ("deg", 5), "force_n": ("N", 5)}
        kw["log_noise"] = tuple(
            _num(ln, k, "simulation.log_noise.", limits[k][0], 0, limits[k][1], required=False,
                 default=0.0)
            for k in LOG_NOISE_KEYS
        )  # fmt: skip
    return replace(SimulationParams(), **kw)


# -- the platform ---------------------------------------------------------------
def platform_from_dict(data: dict[str, Any], source: str = "<dict>") -> Platform:
    """Build and check a :class:`~pushsafe.platform.Platform` from the parsed TOML structure.

    Also reads :meth:`~pushsafe.platform.Platform.to_dict` back (a ``None``
    value is a key not given; ``source`` names the origin where the caller
    gives none; a ``lever_arm`` beside the ``rotors`` it makes is accepted).

    Raises
    ------
    PlatformError
        For an unknown or missing key, a non-numeric or out-of-range value,
        both ``lever_arm`` and other ``rotors``, a layout without roll
        authority or that cannot hover, or a vehicle no multirotor of this
        kind is (:func:`~pushsafe.platform.check_plausible`).
    """
    data = _given(data)
    _unknown(data, _TOP_KEYS, "")
    top = _read_top(data, source)
    vehicle = _read_vehicle(_section(data, "vehicle"))
    link = _read_manipulator(_section(data, "manipulator"))
    weight = (vehicle["mass"] + link["m_e"]) * top["g"]
    thrust = _read_thrust(_section(data, "thrust"), weight, len(vehicle["rotors"]))
    sim_t = _section(data, "simulation", required=False)
    sim = _read_simulation(sim_t, link["b2"])

    platform = Platform(**top, **vehicle, **link, **thrust, simulation=sim)
    check_plausible(
        platform,
        inertia_given="inertia" in sim_t,
        tip_given="tip_distance" in sim_t,
    )
    if not can_hover(platform):
        raise PlatformError(
            "vehicle.rotors: the layout cannot hover with every rotor within "
            f"[min_per_rotor, max_per_rotor] = [{platform.t_min:g}, {platform.t_max:g}] N: no "
            "thrusts in that range give the weight with zero roll, pitch and yaw torque"
        )
    return platform


def load_platform(spec: str | Path = "x500-paper") -> Platform:
    """Load a platform from a preset name or a TOML file path.

    Parameters
    ----------
    spec
        A preset name from :data:`PRESETS` or the path of a TOML file.

    Raises
    ------
    PlatformError
        If the file is missing, not TOML, or fails a check.
    """
    data, source = read_toml(spec, {p: f"{p}.toml" for p in PRESETS}, "platform", PlatformError)
    try:
        return platform_from_dict(data, source=source)
    except PlatformError as exc:
        raise PlatformError(f"platform file {source}: {exc}") from None


def paper_platform() -> Platform:
    """The paper's platform (preset ``x500-paper``)."""
    return load_platform("x500-paper")
