"""The vehicle's value types: :class:`Platform`, its :class:`Rotor` layout, :class:`ThrustCurve`
and :class:`SimulationParams`; the allocation rows and the checks a layout must pass.

Body frame (see ``docs/model.md``): right-handed, ``x`` along the contact line,
``y`` towards the surface, ``z`` up (FLU with the link on the vehicle's left
side). Rotor ``i`` sits at ``(px_i, py_i)`` in that frame, thrusts along
``z_B`` and makes a yaw moment ``km_i * t_i`` (sign = spin direction).

Positions (rotor hubs, and the joint at ``b1`` above the origin) are measured
from the frame's centre. The vehicle's CoM sits ``com_offset`` (m) from that
centre along body ``+y``, towards the surface (default 0: the CoM is the
centre); every torque balances about the CoM, so :attr:`Platform.px` and
:attr:`Platform.py` are the hubs relative to the CoM (``py - com_offset``).
The thrust curve (:class:`ThrustCurve`, PX4's ``THR_MDL_FAC``) maps a rotor's
thrust to the normalised command a flight log records; ``t_max`` is the
thrust at full command whatever the curve.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import PlatformError, PushsafeError

__all__ = [
    "DEFAULT_KM",
    "Platform",
    "Rotor",
    "SimulationParams",
    "ThrustCurve",
    "allocation_rows",
    "symmetric_quad",
]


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

        :func:`~pushsafe.platform.platform_from_dict` reads it back to an equal platform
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
