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
    "LOG_NOISE_KEYS",
    "Platform",
    "Rotor",
    "SimulationParams",
    "ThrustCurve",
    "ThrustTable",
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


#: The keys of ``simulation.log_noise`` (normalised command, deg of roll, N of force).
LOG_NOISE_KEYS = ("command", "attitude_deg", "force_n")


@dataclass(frozen=True)
class ThrustTable:
    """A measured thrust-stand curve: relative thrust against normalised command, tabulated.

    ``points`` are ``(u, T / T_max)`` pairs, both strictly increasing from ``(0, 0)`` to
    ``(1, 1)``, joined by straight lines (``thrust.curve_table`` of a platform file).
    A thrust stand's table of the vehicle's own motor and propeller is the source
    (relative thrust against throttle is convex for such propulsion); one quadratic
    ``k`` (PX4's ``THR_MDL_FAC``) does not follow every such curve.

    Examples
    --------
    >>> c = ThrustTable(((0.0, 0.0), (0.5, 0.3), (1.0, 1.0)))
    >>> float(c.ratio(0.25)), float(c.command(0.65))
    (0.15, 0.75)
    """

    points: tuple[tuple[float, float], ...]
    param: str = field(default="thrust.curve_table", compare=False, repr=False)

    def __post_init__(self) -> None:
        pts = self.points
        ok = isinstance(pts, (tuple, list)) and len(pts) >= 2
        try:
            arr = np.array(pts, dtype=float) if ok else np.zeros((0, 2))
        except (TypeError, ValueError):
            ok, arr = False, np.zeros((0, 2))
        ok = ok and arr.ndim == 2 and arr.shape[1] == 2 and bool(np.all(np.isfinite(arr)))
        ok = ok and bool(np.all(np.diff(arr[:, 0]) > 0) and np.all(np.diff(arr[:, 1]) > 0))
        ok = ok and tuple(arr[0]) == (0.0, 0.0) and tuple(arr[-1]) == (1.0, 1.0)
        if not ok:
            raise PlatformError(
                f"{self.param} = {pts!r}: a list of [u, T/T_max] pairs, both strictly "
                "increasing, from [0, 0] to [1, 1] (at least two points)"
            )
        object.__setattr__(self, "points", tuple((float(a), float(b)) for a, b in arr))

    @property
    def _uv(self) -> tuple[np.ndarray, np.ndarray]:
        a = np.array(self.points)
        return a[:, 0], a[:, 1]

    @property
    def k(self) -> float:
        """The quadratic curve nearest the table (least squares over its points, in
        ``[0, 1]``): the ``THR_MDL_FAC`` PX4 would be given for it."""
        u, r = self._uv
        d = u * u - u
        denom = float(d @ d)
        k = float(d @ (r - u)) / denom if denom > 0 else 0.0
        return min(max(k, 0.0), 1.0)

    @property
    def proportional(self) -> bool:
        """Whether the table is the straight line (thrust proportional to the command)."""
        return len(self.points) == 2

    def ratio(self, u: np.ndarray | float) -> np.ndarray:
        """Relative thrust of the command ``u`` (linear between the table's points)."""
        x, y = self._uv
        return np.interp(np.asarray(u, dtype=float), x, y)

    def command(self, ratio: np.ndarray | float) -> np.ndarray:
        """The command giving the relative thrust ``ratio`` (the table read backwards)."""
        x, y = self._uv
        return np.interp(np.asarray(ratio, dtype=float), y, x)

    def describe(self, what: str = "thrust / T_max") -> str:
        """One line naming the model."""
        return (
            f"{what} from a thrust-stand table of {len(self.points)} points (the nearest "
            f"quadratic has k = {self.k:.3g})"
        )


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
    log_noise : tuple of float
        White noise the simulator adds to every logged sample (``simulation.log_noise``,
        a table ``command`` (normalised, 0..1), ``attitude_deg`` (deg of roll) and
        ``force_n`` (N of the F/T sensor's every axis)): an ESC's command quantisation
        and a flight controller's jitter, an attitude estimate's noise (a few tenths of a
        degree), an F/T sensor's noise (about 0.05-0.5 N for a 6-axis sensor of this
        range). Default none.
    """

    inertia: tuple[float, float, float] = (0.0217, 0.0217, 0.040)
    tip_distance: float | None = None
    motor_time_constant: float = 0.03
    log_noise: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        ln = self.log_noise
        if not (
            isinstance(ln, (tuple, list)) and len(ln) == 3
            and all(isinstance(x, (int, float)) and 0 <= x for x in ln)
            and ln[0] <= 0.1 and ln[1] <= 5.0 and ln[2] <= 5.0
        ):  # fmt: skip
            raise PlatformError(
                f"simulation.log_noise = {ln!r}: command in [0, 0.1], attitude_deg in [0, 5] "
                "deg, force_n in [0, 5] N"
            )
        object.__setattr__(self, "log_noise", tuple(float(x) for x in ln))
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
    thrust_curve : ThrustCurve or ThrustTable
        Relative thrust against normalised command (``thrust.curve``, PX4's
        ``THR_MDL_FAC``, or a measured ``thrust.curve_table``; default
        proportional). ``t_max`` is the thrust at command 1 whatever the curve,
        so thrusts and zones in N do not depend on it; it maps them to the
        commands a log records (:meth:`command`).
    com_offset : float
        Offset of the vehicle CoM from the frame's centre along body ``+y``
        (towards the surface), m (``vehicle.com_offset``; default 0). The
        rotors and the joint are where the file puts them relative to the
        centre; torques balance about the CoM. The quantity the uncertainty
        file calls ``com_offset_y``, with the same sign.
    rotor_scale : tuple of float or None
        Each rotor's ceiling as a factor of ``t_max`` (``thrust.rotor_scale``, in
        the order of :attr:`rotors`, which ``pushsafe point --format json`` lists;
        None: all 1). A team that measured one weaker rotor says so here; zones,
        design and the simulator then judge each rotor by its own ceiling
        (:attr:`rotor_t_max`).
    sag : float
        Share of the ceiling lost from a full to an empty battery (``thrust.sag``,
        0 by default): a LiPo's voltage falls from about 4.2 to 3.5 V per cell over
        a flight, and a propeller's static thrust falls roughly with the voltage
        squared, so 0.1-0.3 is typical.
    battery_s : float or None
        Flight seconds per battery (``thrust.battery_s``); with ``sag``, a campaign
        swaps the battery when the next flight would not fit.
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
    thrust_curve: ThrustCurve | ThrustTable = field(default_factory=ThrustCurve)
    com_offset: float = 0.0
    rotor_scale: tuple[float, ...] | None = None
    sag: float = 0.0
    battery_s: float | None = None

    def __post_init__(self) -> None:
        _check_layout(self.rotors, "vehicle.rotors")
        self._check_rotor_scale()
        if not (isinstance(self.sag, (int, float)) and 0.0 <= self.sag <= 0.5):
            raise PlatformError(f"thrust.sag = {self.sag!r} is out of range; allowed [0, 0.5]")
        if self.battery_s is not None and not (
            isinstance(self.battery_s, (int, float)) and math.isfinite(self.battery_s)
            and self.battery_s >= 10.0
        ):  # fmt: skip
            raise PlatformError(
                f"thrust.battery_s = {self.battery_s!r} s is out of range; allowed >= 10 s"
            )
        curve = self.thrust_curve
        if not isinstance(curve, (ThrustCurve, ThrustTable)):
            if isinstance(curve, bool) or not isinstance(curve, (int, float)):
                raise PlatformError(f"thrust.curve = {curve!r} must be a number in [0, 1]")
            object.__setattr__(self, "thrust_curve", ThrustCurve(float(curve), "thrust.curve"))
        c = self.com_offset
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
            raise PlatformError(f"vehicle.com_offset = {c!r} must be a finite number (m)")
        object.__setattr__(self, "com_offset", float(c))
        if float(np.sum(self.rotor_t_max)) <= self.total_weight:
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

    def _check_rotor_scale(self) -> None:
        rs = self.rotor_scale
        if rs is None:
            return
        n = len(self.rotors)
        good = (
            isinstance(rs, (tuple, list))
            and len(rs) == n
            and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and 0.5 <= x <= 1.5
                for x in rs
            )
        )
        if not good:
            raise PlatformError(
                f"thrust.rotor_scale = {rs!r}: one factor per rotor ({n}), each in [0.5, 1.5] "
                "(the rotor's ceiling over max_per_rotor)"
            )
        scale = tuple(float(x) for x in rs)
        if n > 4 and len(set(scale)) > 1:
            raise PlatformError(
                f"thrust.rotor_scale = {list(scale)}: rotors of their own ceiling are judged "
                "for four-rotor layouts (the allocation is exact); with more rotors the "
                "allocation that spares the weakest is not implemented"
            )
        object.__setattr__(self, "rotor_scale", None if set(scale) == {1.0} else scale)

    # -- derived quantities -------------------------------------------------
    @property
    def rotor_t_max(self) -> np.ndarray:
        """Each rotor's ceiling, N, shape ``(n,)``: ``t_max`` times :attr:`rotor_scale`."""
        if self.rotor_scale is None:
            return np.full(self.n_rotors, self.t_max)
        return self.t_max * np.asarray(self.rotor_scale)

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

    def _ceilings(self, thrust: np.ndarray) -> np.ndarray | float:
        """Each rotor's ceiling for thrusts whose last axis is the rotors (else ``t_max``)."""
        if self.rotor_scale is not None and thrust.ndim and thrust.shape[-1] == self.n_rotors:
            return self.rotor_t_max
        return self.t_max

    def command(self, thrust: np.ndarray | float) -> np.ndarray:
        """The normalised command ``u`` (0..1) that gives rotor ``thrust`` (N): what a log records.

        ``thrust / T_max,i = (1 - k) u + k u^2`` inverted (:class:`ThrustCurve`, or a
        :class:`ThrustTable` read backwards), ``T_max,i`` each rotor's ceiling when the
        last axis of ``thrust`` is the rotors; with ``k = 0`` this is
        ``thrust / t_max`` exactly.
        """
        t = np.asarray(thrust, dtype=float)
        return self.thrust_curve.command(t / self._ceilings(t))

    def thrust_at(self, command: np.ndarray | float) -> np.ndarray:
        """Rotor thrust (N) at the normalised ``command`` (the thrust curve)."""
        u = np.asarray(command, dtype=float)
        return self._ceilings(u) * self.thrust_curve.ratio(u)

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
                "curve": None
                if isinstance(self.thrust_curve, ThrustTable)
                else self.thrust_curve.k,
                **self._extra_thrust(),
            },
            "simulation": {
                "inertia": list(sim.inertia),
                "tip_distance": sim.tip_distance,
                "motor_time_constant": sim.motor_time_constant,
                **(
                    {"log_noise": dict(zip(LOG_NOISE_KEYS, sim.log_noise, strict=True))}
                    if any(sim.log_noise)
                    else {}
                ),
            },
        }

    def _extra_thrust(self) -> dict[str, Any]:
        """The ``[thrust]`` keys a vehicle as it can be has, given only where set."""
        out: dict[str, Any] = {}
        if isinstance(self.thrust_curve, ThrustTable):
            out["curve_table"] = [list(p) for p in self.thrust_curve.points]
        if self.rotor_scale is not None:
            out["rotor_scale"] = list(self.rotor_scale)
        if self.sag:
            out["sag"] = self.sag
        if self.battery_s is not None:
            out["battery_s"] = self.battery_s
        return out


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
