"""What no multirotor of this kind is: the plausibility checks of a platform, and hover.

:func:`check_plausible` holds a vehicle against :data:`PLAUSIBLE`: the frame's
size against its mass, the link's lengths against the frame, the inertia
against the frame and the CoM offset against the frame, each with its reason
(``docs/model.md``). :func:`can_hover` asks whether the rotors, within their
limits, hold the vehicle level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PlatformError
from .vehicle import Platform, allocation_rows

__all__ = ["PLAUSIBLE", "PlausibleRanges", "can_hover", "check_plausible"]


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
