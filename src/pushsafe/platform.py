"""Platform description: the vehicle, its rigid link and its thrust limits.

A platform is loaded from a small TOML file (SI units) or from a shipped
preset (``x500-paper``, the paper's platform). Every value is checked at the
boundary; a bad file is refused with one line naming the key, the value, the
unit and the allowed range.

Body frame (see ``docs/model.md``): right-handed, ``x`` along the contact line,
``y`` towards the surface, ``z`` up (FLU with the link on the vehicle's left
side). Rotor ``i`` sits at ``(px_i, py_i)`` in that frame, thrusts along
``z_B`` and makes a yaw moment ``km_i * t_i`` (sign = spin direction).

Positions in the file (rotor hubs, and the joint at ``b1`` above the origin)
are measured from the frame's centre. The vehicle's CoM sits
``vehicle.com_offset`` (m) from that centre along body ``+y``, towards the
surface (default 0: the CoM is the centre); every torque balances about the
CoM, so :attr:`Platform.px` and :attr:`Platform.py` are the hubs relative to
the CoM (``py - com_offset``). The thrust curve (``thrust.curve``, PX4's
``THR_MDL_FAC``) maps a rotor's thrust to the normalised command a flight log
records; ``thrust.max_per_rotor`` is the thrust at full command whatever the
curve.

A platform file is also checked against what no multirotor of this kind has
(:data:`PLAUSIBLE`): the frame's size against its mass, the link's lengths
against the frame, the inertia against the frame and the CoM offset against
the frame, each with its reason (``docs/model.md``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ._util import read_toml
from .errors import PlatformError

__all__ = [
    "ThrustCurve",
    "can_hover",
    "check_plausible",
    "allocation_rows",
    "DEFAULT_KM",
    "load_platform",
    "paper_platform",
    "Platform",
    "platform_from_dict",
    "PLAUSIBLE",
    "PlausibleRanges",
    "PRESETS",
    "Rotor",
    "SimulationParams",
    "symmetric_quad",
]


#: Names of the presets shipped with the package.
PRESETS = ("x500-paper",)

#: Default yaw-moment coefficient for layouts derived from ``lever_arm`` (N*m/N).
DEFAULT_KM = 0.016


@dataclass(frozen=True)
class Rotor:
    """One rotor: position in the body frame and yaw-moment coefficient.

    Attributes
    ----------
    px, py : float
        Position of the rotor hub relative to the frame's centre, m (body x,
        y); the vehicle CoM when ``Platform.com_offset`` is 0.
    km : float
        Yaw moment per newton of thrust, N*m/N; its sign is the spin direction.
    """

    px: float
    py: float
    km: float


@dataclass(frozen=True)
class ThrustCurve:
    """A rotor's thrust against its normalised command: ``r = (1 - k) u + k u^2``.

    ``u`` is the normalised command (0 idle, 1 full) and ``r = thrust / thrust_max``;
    ``k = 0`` is the proportional reading. This is PX4's ``THR_MDL_FAC`` model.

    Parameters
    ----------
    k
        Curve factor, in ``[0, 1]`` (dimensionless).
    param
        Name of the parameter ``k`` came from, used in the error message.

    Raises
    ------
    PushsafeError
        If ``k`` is not a number in ``[0, 1]``.

    Examples
    --------
    >>> c = ThrustCurve(0.5)
    >>> float(c.ratio(0.5)), float(c.command(c.ratio(0.5)))
    (0.375, 0.5)
    """

    k: float = 0.0
    param: str = field(default="thrust_curve", compare=False, repr=False)

    def __post_init__(self) -> None:
        from .errors import PushsafeError

        if not (isinstance(self.k, (int, float)) and math.isfinite(self.k) and 0 <= self.k <= 1):
            raise PushsafeError(
                f"{self.param} = {self.k!r} is out of range; allowed [0, 1]", param=self.param
            )

    @property
    def proportional(self) -> bool:
        """Whether ``k == 0`` (thrust proportional to the command)."""
        return self.k == 0

    def ratio(self, u: np.ndarray | float) -> np.ndarray:
        """Relative thrust ``thrust / thrust_max`` of the normalised command ``u``."""
        u = np.asarray(u, dtype=float)
        return (1.0 - self.k) * u + self.k * u * u

    def command(self, ratio: np.ndarray | float) -> np.ndarray:
        """Normalised command ``u >= 0`` giving the relative thrust ``ratio`` (the inverse)."""
        r = np.asarray(ratio, dtype=float)
        k = self.k
        if k == 0:
            return r
        return (-(1.0 - k) + np.sqrt((1.0 - k) ** 2 + 4.0 * k * r)) / (2.0 * k)

    def describe(self, what: str = "thrust / T_max") -> str:
        """One line naming the model, e.g. ``thrust / T_max = (1 - 0.3) u + 0.3 u^2``."""
        if self.proportional:
            return f"proportional: {what} = normalised command u"
        return f"{what} = (1 - {self.k:g}) u + {self.k:g} u^2"


@dataclass(frozen=True)
class SimulationParams:
    """Values a physics simulation needs that the paper does not give.

    The defaults are documented choices, not measurements: the inertia is the
    one of PX4's own SITL model of the x500 (``model.sdf`` of the ``x500``
    Gazebo model: 0.0217, 0.0217, 0.040 kg*m^2 at 2.0 kg), the link is taken
    as a uniform rod so its tip is at twice ``b2`` from the joint, and the
    motor time constant is a typical value for 2212-class motors with 10"
    propellers (about 30 ms).

    Attributes
    ----------
    inertia : tuple of float
        Principal moments of inertia of the vehicle body about its CoM,
        ``(Ixx, Iyy, Izz)``, kg*m^2.
    tip_distance : float or None
        Distance from the joint to the end-effector tip along the link, m.
        ``None`` means ``2 * b2`` (uniform rod).
    motor_time_constant : float
        First-order lag of each rotor's thrust, s.
    """

    inertia: tuple[float, float, float] = (0.0217, 0.0217, 0.040)
    tip_distance: float | None = None
    motor_time_constant: float = 0.03

    def __post_init__(self) -> None:
        iv = tuple(float(x) for x in self.inertia)
        if len(iv) != 3 or not all(math.isfinite(x) and x > 0 for x in iv):
            raise PlatformError(
                f"simulation.inertia = {list(self.inertia)!r} must be three positive numbers "
                "[Ixx, Iyy, Izz] in kg*m^2"
            )
        names = ("Ixx", "Iyy", "Izz")
        for k in range(3):
            i, j = (k + 1) % 3, (k + 2) % 3
            if iv[i] + iv[j] < iv[k] * (1 - 1e-9):
                raise PlatformError(
                    f"simulation.inertia = {list(iv)!r} kg*m^2 is not a rigid body's: "
                    f"{names[i]} + {names[j]} = {iv[i] + iv[j]:g} < {names[k]} = {iv[k]:g}; "
                    "each principal moment must be at most the sum of the other two"
                )


@dataclass(frozen=True)
class Platform:
    """An underactuated multirotor with a rigid (locked) link.

    Attributes
    ----------
    name : str
        Human-readable name.
    g : float
        Gravity, m/s^2.
    mass : float
        Vehicle mass ``m_b``, kg.
    rotors : tuple of Rotor
        Rotor layout in the body frame (at least four).
    m_e : float
        Link (manipulator) mass, kg.
    b1 : float
        Height of the joint above the vehicle CoM along ``z_B``, m (the joint
        sits above the frame's centre; ``com_offset`` moves the CoM along
        ``y`` only).
    b2 : float
        Distance from the joint to the link CoM along the link, m.
    t_max : float
        Largest thrust of one rotor, N.
    t_min : float
        Smallest thrust of one rotor, N (a rotor cannot pull: usually 0).
    lever_arm : float or None
        ``|r^B|`` if the layout was derived from it (symmetric quadrotor).
    source : str
        Where the platform came from (preset name or file path).
    simulation : SimulationParams
        Values only a simulation needs.
    thrust_curve : ThrustCurve
        Relative thrust against normalised command (``thrust.curve``, PX4's
        ``THR_MDL_FAC``; default proportional). ``t_max`` is the thrust at
        command 1 whatever the curve, so thrusts and zones in N do not depend
        on it; it maps them to the commands a log records (:meth:`command`).
    com_offset : float
        Offset of the vehicle CoM from the frame's centre along body ``+y``
        (towards the surface), m (``vehicle.com_offset``; default 0). The
        rotors and the joint are where the file puts them relative to the
        centre; torques balance about the CoM. The quantity the uncertainty
        file calls ``com_offset_y``, with the same sign.
    """

    name: str
    g: float
    mass: float
    rotors: tuple[Rotor, ...]
    m_e: float
    b1: float
    b2: float
    t_max: float
    t_min: float = 0.0
    lever_arm: float | None = None
    source: str = "<memory>"
    simulation: SimulationParams = field(default_factory=SimulationParams)
    thrust_curve: ThrustCurve = field(default_factory=ThrustCurve)
    com_offset: float = 0.0

    def __post_init__(self) -> None:
        _check_layout(self.rotors, "vehicle.rotors")
        curve = self.thrust_curve
        if not isinstance(curve, ThrustCurve):
            if isinstance(curve, bool) or not isinstance(curve, (int, float)):
                raise PlatformError(f"thrust.curve = {curve!r} must be a number in [0, 1]")
            object.__setattr__(self, "thrust_curve", ThrustCurve(float(curve), "thrust.curve"))
        c = self.com_offset
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
            raise PlatformError(f"vehicle.com_offset = {c!r} must be a finite number (m)")
        object.__setattr__(self, "com_offset", float(c))
        if self.t_max * self.n_rotors <= self.total_weight:
            raise PlatformError(
                f"thrust.max_per_rotor = {self.t_max:g} N is too small to hover: "
                f"{self.n_rotors} rotors give {self.t_max * self.n_rotors:.3g} N, the weight is "
                f"{self.total_weight:.3g} N; allowed range > "
                f"{self.total_weight / self.n_rotors:.4g} N"
            )
        if not self.t_min < self.t_max:
            raise PlatformError(
                f"thrust.min_per_rotor = {self.t_min:g} N must be below "
                f"thrust.max_per_rotor = {self.t_max:g} N"
            )
        if self.t_min * self.n_rotors >= self.total_weight:
            raise PlatformError(
                f"thrust.min_per_rotor = {self.t_min:g} N is too large to hover: "
                f"{self.n_rotors} rotors at their minimum give {self.t_min * self.n_rotors:.3g} N, "
                f"the weight is {self.total_weight:.3g} N; allowed range < "
                f"{self.total_weight / self.n_rotors:.4g} N"
            )

    # -- derived quantities -------------------------------------------------
    @property
    def n_rotors(self) -> int:
        """Number of rotors."""
        return len(self.rotors)

    @property
    def total_weight(self) -> float:
        """``G_t = (m_b + m_e) g``, N."""
        return (self.mass + self.m_e) * self.g

    @property
    def hover_ratio(self) -> float:
        """``C_h = G_t / (n T_max)``: the share of full thrust needed to hover."""
        return self.total_weight / (self.n_rotors * self.t_max)

    @property
    def px(self) -> np.ndarray:
        """Rotor x positions relative to the vehicle CoM, m, shape ``(n,)``."""
        return np.array([r.px for r in self.rotors])

    @property
    def py(self) -> np.ndarray:
        """Rotor y positions relative to the vehicle CoM (``Rotor.py - com_offset``), m."""
        y = self.frame_py
        return y - self.com_offset if self.com_offset else y

    @property
    def frame_py(self) -> np.ndarray:
        """Rotor y positions relative to the frame's centre (as in the file), m."""
        return np.array([r.py for r in self.rotors])

    @property
    def frame_radius(self) -> float:
        """Largest distance of a rotor hub from the frame's centre, m (the frame's size)."""
        return float(max(math.hypot(r.px, r.py) for r in self.rotors))

    @property
    def km(self) -> np.ndarray:
        """Rotor yaw-moment coefficients, N*m/N, shape ``(n,)``."""
        return np.array([r.km for r in self.rotors])

    @property
    def outer_rotors(self) -> np.ndarray:
        """Indices of the rotors on the far side from the surface (``Rotor.py < 0``)."""
        return np.flatnonzero(self.frame_py < 0)

    @property
    def tip_distance(self) -> float:
        """Joint-to-tip distance along the link, m."""
        td = self.simulation.tip_distance
        return 2.0 * self.b2 if td is None else td

    def rotor_labels(self, side: float = 1.0) -> list[str]:
        """Short labels, ``"1 (in)"`` / ``"2 (out)"``: near or far from the surface.

        ``side`` is the sign of the push: for mirrored angles (``side < 0``) the
        surface is on the ``-y`` side and the rotors with ``py < 0`` are "in".
        """
        out = []
        for i, r in enumerate(self.rotors, start=1):
            y = r.py * (1.0 if side >= 0 else -1.0)
            side_name = "in" if y > 0 else ("out" if y < 0 else "mid")
            out.append(f"{i} ({side_name})")
        return out

    def mirrored(self) -> Platform:
        """The platform mirrored in the body ``x-z`` plane (``py -> -py``).

        A mirror image spins the other way, so ``km`` changes sign too, and
        the CoM offset changes side. Used for negative (mirrored) surface and
        roll angles.
        """
        rotors = tuple(Rotor(r.px, -r.py, -r.km) for r in self.rotors)
        c = -self.com_offset if self.com_offset else 0.0
        return replace(self, rotors=rotors, com_offset=c)

    def command(self, thrust: np.ndarray | float) -> np.ndarray:
        """The normalised command ``u`` (0..1) that gives rotor ``thrust`` (N): what a log records.

        ``thrust / t_max = (1 - k) u + k u^2`` inverted (:class:`ThrustCurve`);
        with ``k = 0`` this is ``thrust / t_max`` exactly.
        """
        return self.thrust_curve.command(np.asarray(thrust, dtype=float) / self.t_max)

    def thrust_at(self, command: np.ndarray | float) -> np.ndarray:
        """Rotor thrust (N) at the normalised ``command`` (the thrust curve)."""
        return self.t_max * self.thrust_curve.ratio(command)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (SI units, keys as in the TOML file).

        :func:`platform_from_dict` reads it back to an equal platform
        (``None`` stands for a key not given).
        """
        sim = self.simulation
        return {
            "name": self.name,
            "source": self.source,
            "g": self.g,
            "vehicle": {
                "mass": self.mass,
                "lever_arm": self.lever_arm,
                "rotors": [asdict(r) for r in self.rotors],
                "com_offset": self.com_offset,
            },
            "manipulator": {"mass": self.m_e, "b1": self.b1, "b2": self.b2},
            "thrust": {
                "max_per_rotor": self.t_max,
                "min_per_rotor": self.t_min,
                "hover_ratio": self.hover_ratio,
                "curve": self.thrust_curve.k,
            },
            "simulation": {
                "inertia": list(sim.inertia),
                "tip_distance": sim.tip_distance,
                "motor_time_constant": sim.motor_time_constant,
            },
        }


# -- layout checks ----------------------------------------------------------
def allocation_rows(px: np.ndarray, py: np.ndarray, km: np.ndarray) -> np.ndarray:
    """The allocation matrix ``A`` with ``[T, tau_x, tau_y, tau_z] = A t``.

    The yaw row is left out when every ``km`` is zero (it carries no
    information). A rotor at ``(px, py)`` thrusting ``t`` along ``z_B`` makes
    the moment ``(py t, -px t, km t)`` about the CoM.
    """
    rows = [np.ones_like(px), py, -px]
    if np.any(km != 0):
        rows.append(km)
    return np.vstack(rows)


def _check_layout(rotors: tuple[Rotor, ...], key: str) -> None:
    if len(rotors) < 4:
        raise PlatformError(f"{key}: {len(rotors)} rotors given; allowed range >= 4 rotors")
    px = np.array([r.px for r in rotors])
    py = np.array([r.py for r in rotors])
    km = np.array([r.km for r in rotors])
    scale = max(float(np.max(np.abs(np.concatenate([px, py])))), 1e-12)
    roll = np.vstack([np.ones_like(py), py / scale])
    if np.linalg.matrix_rank(roll, tol=1e-9) < 2:
        raise PlatformError(
            f"{key}: every rotor has py = {py[0]:g} m, so the layout cannot produce roll "
            "torque; allowed: rotors on both sides of the push plane (py of both signs)"
        )
    a = allocation_rows(px / scale, py / scale, km / scale)
    if np.linalg.matrix_rank(a, tol=1e-9) < a.shape[0]:
        names = ["thrust", "roll", "pitch", "yaw"][: a.shape[0]]
        raise PlatformError(
            f"{key}: the layout cannot produce {', '.join(names)} independently "
            "(allocation matrix is rank deficient); check px, py and km"
        )


def symmetric_quad(lever_arm: float, km: float = DEFAULT_KM) -> tuple[Rotor, ...]:
    """The paper's layout: rotor pairs at ``py = +-lever_arm`` (and ``px = +-lever_arm``).

    Order: 1 front-in, 2 back-out, 3 front-out, 4 back-in; diagonal rotors spin
    the same way, as on a quad-X.
    """
    a = lever_arm
    return (
        Rotor(a, a, km),
        Rotor(-a, -a, km),
        Rotor(a, -a, -km),
        Rotor(-a, a, -km),
    )


# -- TOML loading -----------------------------------------------------------
_TOP_KEYS = {"name", "g", "vehicle", "manipulator", "thrust", "simulation", "source"}
_SECTION_KEYS = {
    "vehicle": {"mass", "lever_arm", "rotors", "com_offset"},
    "manipulator": {"mass", "b1", "b2"},
    "thrust": {"max_per_rotor", "hover_ratio", "min_per_rotor", "curve"},
    "simulation": {"inertia", "tip_distance", "motor_time_constant"},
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


def platform_from_dict(data: dict[str, Any], source: str = "<dict>") -> Platform:
    """Build and check a :class:`Platform` from the parsed TOML structure.

    Also reads :meth:`Platform.to_dict` back (a ``None`` value is a key not
    given; ``source`` names the origin where the caller gives none; a
    ``lever_arm`` beside the ``rotors`` it makes is accepted).

    Raises
    ------
    PlatformError
        For an unknown or missing key, a non-numeric or out-of-range value,
        both ``lever_arm`` and other ``rotors``, a layout without roll
        authority or that cannot hover, or a vehicle no multirotor of this
        kind is (:func:`check_plausible`).
    """
    data = _given(data)
    _unknown(data, _TOP_KEYS, "")
    if source == "<dict>" and isinstance(data.get("source"), str):
        source = data["source"]
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise PlatformError(f"name = {name!r} must be a string")
    g = _num(data, "g", "", "m/s^2", 0, 100, lo_open=True, required=False, default=9.81)

    veh = _given(_table(data, "vehicle"))
    _unknown(veh, _SECTION_KEYS["vehicle"], "vehicle.")
    mass = _num(veh, "mass", "vehicle.", "kg", 0, None, lo_open=True)
    com_offset = _num(veh, "com_offset", "vehicle.", "m", -10, 10, required=False, default=0.0)
    both = "lever_arm" in veh and "rotors" in veh
    if both:
        arm = _num(veh, "lever_arm", "vehicle.", "m", 0, 10, lo_open=True)
    if "rotors" in veh:
        raw = veh["rotors"]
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
        rotors_t = tuple(rotors)
        lever_arm = None
        if both:
            if rotors_t != symmetric_quad(arm):
                raise PlatformError(
                    "vehicle.lever_arm and vehicle.rotors are both given and the rotors are not "
                    "the lever arm's layout; give one of them"
                )
            lever_arm = arm
    else:
        lever_arm = _num(veh, "lever_arm", "vehicle.", "m", 0, 10, lo_open=True)
        rotors_t = symmetric_quad(lever_arm)

    man = _given(_table(data, "manipulator"))
    _unknown(man, _SECTION_KEYS["manipulator"], "manipulator.")
    m_e = _num(man, "mass", "manipulator.", "kg", 0, None)
    b1 = _num(man, "b1", "manipulator.", "m", 0, 10)
    b2 = _num(man, "b2", "manipulator.", "m", 0, 10)
    if b2 == 0:
        raise PlatformError(
            "manipulator.b2 = 0 m: the link's CoM lies along the link, beyond the joint, and "
            "a link of no length reaches no surface; allowed (0, 10] m"
        )

    thr = _given(_table(data, "thrust"))
    _unknown(thr, _SECTION_KEYS["thrust"], "thrust.")
    n = len(rotors_t)
    weight = (mass + m_e) * g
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

    sim_t = _given(_table(data, "simulation", required=False))
    _unknown(sim_t, _SECTION_KEYS["simulation"], "simulation.")
    sim = SimulationParams()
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
    sim = replace(sim, **kw)

    platform = Platform(
        name=name,
        g=g,
        mass=mass,
        rotors=rotors_t,
        m_e=m_e,
        b1=b1,
        b2=b2,
        t_max=t_max,
        t_min=t_min,
        lever_arm=lever_arm,
        source=source,
        simulation=sim,
        thrust_curve=ThrustCurve(curve, "thrust.curve"),
        com_offset=com_offset,
    )
    check_plausible(
        platform,
        inertia_given="inertia" in sim_t,
        tip_given="tip_distance" in sim_t,
    )
    if not can_hover(platform):
        raise PlatformError(
            "vehicle.rotors: the layout cannot hover with every rotor within "
            f"[min_per_rotor, max_per_rotor] = [{t_min:g}, {t_max:g}] N: no thrusts in that "
            "range give the weight with zero roll, pitch and yaw torque"
        )
    return platform


@dataclass(frozen=True)
class PlausibleRanges:
    """What no multirotor pushing with a rigid link has: the ranges :func:`check_plausible` allows.

    Lengths are in units of the frame radius ``R`` (the largest distance of a
    rotor hub from the frame's centre, :attr:`Platform.frame_radius`). Each
    range is far wider than real vehicles span; it exists to refuse numbers
    that are typing errors or unit errors, not to judge a design.

    Attributes
    ----------
    size_per_mass : tuple of float
        ``R / m_b^(1/3)``, m/kg^(1/3). A vehicle's size grows with the cube
        root of its mass (geometric similarity): a Crazyflie (27 g, hubs 46 mm
        from the centre) has 0.15, the paper's X500 (2.1 kg, 0.376 m) 0.29.
        ``[0.03, 3]`` is five times beyond either: smaller hubs leave no room
        for propellers that lift the mass; larger ones are a frame no motor
        of that vehicle carries.
    joint_height : float
        Largest ``b1 / R``. The joint is mounted on the frame (the paper's sits
        0.3 R above the CoM); 3 R is a mast ten times that, not a mount.
    tip_reach : tuple of float
        The link's tip distance from the joint (``simulation.tip_distance``,
        default ``2 b2``) in ``R``. Below 0.25 R the tip ends inside the frame's
        hub and can touch nothing; above 10 R (three times the paper's 3.2 R)
        the link is neither the rigid body the model takes it for nor one
        the frame carries.
    gyration : tuple of float
        Radius of gyration ``sqrt(I / m_b)`` about each principal axis, in
        ``R``. A multirotor's mass lies within its frame: every kilogram at the
        hubs gives at most ``R`` (propellers reach beyond the hubs but weigh
        little), so 1.5 R cannot be reached; the motors alone (a tenth to a
        half of the mass, at the hubs) give at least about 0.2 R in roll, so
        below 0.1 R is a point mass, not a multirotor. The paper's preset
        (PX4's x500 model) has 0.27 (roll) and 0.37 (yaw).
    com_offset : float
        Largest ``|com_offset| / R``. Even the battery (about a quarter of the
        mass) strapped to the end of an arm moves the CoM by a quarter of the
        frame radius.
    """

    size_per_mass: tuple[float, float] = (0.03, 3.0)
    joint_height: float = 3.0
    tip_reach: tuple[float, float] = (0.25, 10.0)
    gyration: tuple[float, float] = (0.1, 1.5)
    com_offset: float = 0.25


#: The ranges platform files are checked against (see :class:`PlausibleRanges`).
PLAUSIBLE = PlausibleRanges()


def check_plausible(
    platform: Platform,
    *,
    inertia_given: bool = True,
    tip_given: bool | None = None,
    ranges: PlausibleRanges = PLAUSIBLE,
) -> None:
    """Refuse a vehicle no multirotor of this kind is, naming the key (:class:`PlausibleRanges`).

    Parameters
    ----------
    platform
        The vehicle.
    inertia_given
        Whether ``simulation.inertia`` was stated (the default inertia, PX4's
        x500, is not checked: a file that never flies the simulator need not
        give one).
    tip_given
        Whether ``simulation.tip_distance`` was stated (names the key in the
        message); ``None``: stated if it is set.

    Raises
    ------
    PlatformError
        One line naming the key, the value, the allowed range and why.
    """
    p, r = platform, ranges
    big_r = p.frame_radius
    if tip_given is None:
        tip_given = p.simulation.tip_distance is not None
    lo, hi = (x * p.mass ** (1 / 3) for x in r.size_per_mass)
    if not lo <= big_r <= hi:
        why = (
            f"a {p.mass:g} kg multirotor has its hubs {lo:.3g} to {hi:.3g} m from the centre "
            f"(frame radius / mass^(1/3) in [{r.size_per_mass[0]:g}, {r.size_per_mass[1]:g}] "
            "m/kg^(1/3); a Crazyflie has 0.15, the paper's X500 0.29)"
        )
        if p.lever_arm is not None:
            raise PlatformError(
                f"vehicle.lever_arm = {p.lever_arm:g} m puts the rotor hubs {big_r:.3g} m from "
                f"the centre: {why}; allowed [{lo / math.sqrt(2):.3g}, {hi / math.sqrt(2):.3g}] m"
            )
        raise PlatformError(
            f"vehicle.rotors: the farthest hub is {big_r:.3g} m from the centre: {why}"
        )
    if p.b1 > r.joint_height * big_r:
        raise PlatformError(
            f"manipulator.b1 = {p.b1:g} m puts the joint more than {r.joint_height:g} frame "
            f"radii ({big_r:.3g} m) above the CoM: the joint is mounted on the frame (the "
            f"paper's at 0.3 radii); allowed [0, {r.joint_height * big_r:.4g}] m"
        )
    tip = p.tip_distance
    t_lo, t_hi = (x * big_r for x in r.tip_reach)
    if not t_lo <= tip <= t_hi:
        key = (
            f"simulation.tip_distance = {tip:g} m"
            if tip_given
            else f"manipulator.b2 = {p.b2:g} m puts the tip (at 2 b2, a uniform rod) {tip:g} m "
            "from the joint"
        )
        why = (
            "ends inside the frame's hub and can touch nothing"
            if tip < t_lo
            else "is neither the rigid link the model takes nor one this frame carries"
        )
        raise PlatformError(
            f"{key}: a link reaching {tip / big_r:.3g} frame radii (R = {big_r:.3g} m) {why}; "
            f"allowed tip distance [{t_lo:.3g}, {t_hi:.4g}] m "
            f"({r.tip_reach[0]:g} to {r.tip_reach[1]:g} frame radii)"
        )
    if inertia_given:
        g_lo, g_hi = r.gyration
        for name, inertia in zip(("Ixx", "Iyy", "Izz"), p.simulation.inertia, strict=True):
            k = math.sqrt(inertia / p.mass)
            if not g_lo * big_r <= k <= g_hi * big_r:
                raise PlatformError(
                    f"simulation.inertia = [{', '.join(f'{x:g}' for x in p.simulation.inertia)}] "
                    f"kg*m^2: {name} gives "
                    f"a radius of gyration sqrt({name} / m_b) = {k:.3g} m on a frame of radius "
                    f"{big_r:.3g} m; a multirotor's mass lies within its frame "
                    f"({g_lo:g} to {g_hi:g} frame radii): allowed {name} in "
                    f"[{p.mass * (g_lo * big_r) ** 2:.3g}, {p.mass * (g_hi * big_r) ** 2:.3g}] "
                    "kg*m^2"
                )
    c_hi = r.com_offset * big_r
    if abs(p.com_offset) > c_hi:
        raise PlatformError(
            f"vehicle.com_offset = {p.com_offset:g} m is more than {r.com_offset:g} of the frame "
            f"radius ({big_r:.3g} m) from the centre: even the battery strapped to an arm's end "
            f"moves the CoM less; allowed [{-c_hi:.3g}, {c_hi:.3g}] m"
        )


def can_hover(platform: Platform) -> bool:
    """Whether rotor thrusts within ``[T_min, T_max]`` give ``[G_t, 0, 0, 0]`` (a hover).

    The exact solve for a square allocation, a small linear programme otherwise.
    """
    p = platform
    a = allocation_rows(p.px, p.py, p.km)
    w = np.zeros(a.shape[0])
    w[0] = p.total_weight
    tol = 1e-9 * p.t_max
    if a.shape[0] == a.shape[1]:
        t = np.linalg.solve(a, w)
        return bool(np.all(t >= p.t_min - tol) and np.all(t <= p.t_max + tol))
    from scipy.optimize import linprog

    res = linprog(np.zeros(p.n_rotors), A_eq=a, b_eq=w, bounds=[(p.t_min, p.t_max)] * p.n_rotors)
    return bool(res.status == 0)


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
