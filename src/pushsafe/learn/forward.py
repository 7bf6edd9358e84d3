"""The forward model of :mod:`.model`: the command each rotor logs in a window of a flight.

For a ceiling ``T_max = s T_max0`` (``T_max0`` the platform file's), a thrust
curve ``k`` and a CoM offset ``c`` along body ``y`` towards the surface, a
window of a flight at surface angle ``beta`` predicts rotor ``i``'s command

    u_i = g_k^-1(t_i(beta, phi; c) / T_max),   g_k(u) = (1 - k) u + k u^2,

with ``t_i`` the statics' rotor thrusts (:func:`pushsafe.statics.equilibrium`
of the platform with ``com_offset = c``). A contact window is taken at the
planned roll, the controller's reference whose feed-forward sets the total
thrust, when its measured roll is within :data:`ROLL_TOLERANCE_DEG` of it
(else at its measured roll); a hover window is the statics with no contact
force: roll 0 with the link locked at ``alpha0 = beta0 - phi0``, i.e. the
point ``(alpha0, 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache

import numpy as np

from ..outcomes import Outcome
from ..platform import Platform
from ..statics import domain, equilibrium
from .flights import Flight, Window

__all__ = [
    "CHUNK_VALUES",
    "COM_GRID",
    "ROLL_TOLERANCE_DEG",
    "ROLL_TOLERANCE_DEG_CASE",
    "ROLL_TOLERANCE_SHARE",
    "chunks",
    "contact_roll",
    "curve_command",
    "flight_unused",
    "roll_direction",
    "roll_tolerance",
]

#: A contact window whose measured roll is this close to the planned one (deg) is the planned
#: push held: the statics are taken at the planned roll, the controller's reference, whose
#: feed-forward sets the total thrust (the tip's friction carries what a small roll error
#: leaves); a window farther from it is taken at its measured roll.
ROLL_TOLERANCE_DEG = 1.0
#: Logs whose roll in contact lies further than ``max(ROLL_TOLERANCE_DEG_CASE,
#: ROLL_TOLERANCE_SHARE * phi0)`` from the case's ``phi0`` are another case's (a flight that
#: held its case is within a few tenths of a degree; the paper's cases are 5 deg apart): the
#: rule of the rig's uploads (:mod:`pushsafe.rig.learning`).
ROLL_TOLERANCE_DEG_CASE = 3.0
ROLL_TOLERANCE_SHARE = 0.2
#: Points of the CoM-offset grid on which the statics are tabulated (linear in between).
COM_GRID = 81


def curve_command(ratio: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Command ``u`` with ``(1 - k) u + k u^2 = ratio`` (the root ``u >= 0``), broadcast.

    Written as ``2 r / ((1 - k) + sqrt((1 - k)^2 + 4 k r))``, which is exact at ``k = 0``.

    >>> float(curve_command(0.375, 0.5))
    0.5
    """
    r = np.asarray(ratio, float)
    k = np.asarray(k, float)
    a = 1.0 - k
    return 2.0 * r / (a + np.sqrt(a * a + 4.0 * k * r))


def _curve_slope(u: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``d ratio / d u = (1 - k) + 2 k u``."""
    return (1.0 - k) + 2.0 * k * u


def _with_offset(platform: Platform, c: float) -> Platform:
    if hasattr(platform, "com_offset"):
        return replace(platform, com_offset=float(c))
    return platform


@lru_cache(maxsize=16)
def _offset_platforms(platform: Platform, c_grid: tuple[float, ...]) -> tuple[Platform, ...]:
    """The platform at each offset of ``c_grid`` (built once: every learning update tabulates
    its designs on the same grid, and building a checked platform is most of a design's time)."""
    return tuple(_with_offset(platform, c) for c in c_grid)


# -- the design: every prediction the likelihood needs, tabulated over c ------------
@dataclass(frozen=True, eq=False)
class _Design:
    """Thrusts of the statics at every point the model predicts, on a grid of CoM offsets."""

    c_grid: np.ndarray  # (G,)
    thrust: np.ndarray  # (P, G, n)

    @cached_property
    def _by_offset(self) -> tuple[np.ndarray, np.ndarray]:
        """The table as ``(G, P, n)`` and its steps between grid points ``(G - 1, P, n)``."""
        t = np.ascontiguousarray(np.moveaxis(self.thrust, 1, 0))
        return t, np.diff(t, axis=0)

    @property
    def size(self) -> int:
        """The points ``P``."""
        return self.thrust.shape[0]

    def at(self, c: np.ndarray, rows: slice = slice(None)) -> np.ndarray:
        """Thrusts at offsets ``c`` (N,) of the points ``rows``, shape ``(N, P, n)`` (linear
        between grid points)."""
        g = self.c_grid
        if g.size == 1:
            t = self.thrust[rows, 0, :]
            return np.broadcast_to(t[None], (c.size,) + t.shape)
        t, step = self._by_offset
        x = np.clip((c - g[0]) / (g[-1] - g[0]) * (g.size - 1), 0.0, g.size - 1 - 1e-12)
        j = np.floor(x).astype(int)
        return t[j, rows] + (x - j)[:, None, None] * step[j, rows]


#: The most values (particles x points x rotors) one array of a likelihood or prediction
#: holds at a time: points are taken in chunks of this many values (8 MB of float64), so
#: that memory stays flat however many windows or outcomes there are.
CHUNK_VALUES = 1 << 20


def chunks(points: int, particles: int, rotors: int):
    """Slices of ``points`` rows, each with at most :data:`CHUNK_VALUES` values per array."""
    step = max(1, CHUNK_VALUES // max(1, particles * rotors))
    return [slice(i, min(i + step, points)) for i in range(0, points, step)]


def _design(platform: Platform, points: list[tuple[float, float]], c_grid, model) -> _Design:
    """``points`` are signed ``(beta, phi)`` in rad."""
    n = platform.n_rotors
    out = np.full((len(points), c_grid.size, n), np.nan)
    if points:
        b = np.array([p[0] for p in points])
        f = np.array([p[1] for p in points])
        for j, p in enumerate(_offset_platforms(platform, tuple(map(float, c_grid)))):
            out[:, j, :] = equilibrium(p, b, f, model).thrust
    return _Design(np.asarray(c_grid, float), out)


def roll_direction(platform: Platform) -> np.ndarray:
    """``delta``: each rotor's share of a window's roll-torque offset, ``(py - mean) / max|.|``."""
    d = platform.py - platform.py.mean()
    return d / np.max(np.abs(d))


def _window_point(fl: Flight, w: Window) -> tuple[float, float]:
    """Signed ``(beta, phi)`` rad of the statics a window is compared with."""
    side = fl.side
    if w.kind == "hover":
        alpha0 = math.radians(abs(fl.beta_deg) - abs(fl.phi_deg))
        return side * alpha0, 0.0
    phi = abs(fl.phi_deg) if abs(w.phi0_deg - abs(fl.phi_deg)) <= ROLL_TOLERANCE_DEG else w.phi0_deg
    return side * math.radians(abs(fl.beta_deg)), side * math.radians(phi)


def _window_used(fl: Flight, w: Window) -> bool:
    return not _window_unused(fl, w)


def _window_unused(fl: Flight, w: Window) -> str:
    """Why a window does not enter the likelihood, in a few words ('' when it does)."""
    if flight_unused(fl):
        return "its flight, see the notes"
    if w.kind == "contact" and fl.outcome is Outcome.FAILED:
        return "a failed flight's contact"
    b, f = _window_point(fl, w)
    if not bool(domain(b, f)[3]):
        return "its roll lies outside the model's domain"
    if max(w.u) >= 0.999:
        return "a rotor at full command"
    return ""


def contact_roll(flight: Flight) -> tuple[float, int] | None:
    """The median ``|roll|`` of the flight's quasi-static contact windows, deg, and their
    number; None without such a window."""
    rolls = [w.phi0_deg for w in flight.windows or () if w.kind == "contact"]
    return (float(np.median(rolls)), len(rolls)) if rolls else None


def roll_tolerance(phi0_deg: float) -> float:
    """How far, deg, the logs' roll in contact may lie from a case's ``phi0``:
    ``max(ROLL_TOLERANCE_DEG_CASE, ROLL_TOLERANCE_SHARE * phi0)`` (the rig's rule for uploads)."""
    return max(ROLL_TOLERANCE_DEG_CASE, ROLL_TOLERANCE_SHARE * abs(phi0_deg))


def _off_domain(beta0: float, phi0: float) -> str:
    """Why a case (magnitudes, rad) lies outside the domain, in a few words."""
    b, f = math.degrees(beta0), math.degrees(phi0)
    if not b > 0:
        return "beta0 = 0 is singular"
    if b > 90:
        return f"beta0 {b:g} deg is above 90 deg"
    return f"phi0 {f:g} deg is not below beta0 {b:g} deg"


def flight_unused(fl: Flight) -> str:
    """Why no part of a flight (windows or outcome) is used, as the one note it gets ('' when
    it is used).

    * Its case lies outside the model's domain (the statics do not hold there).
    * It is mis-filed: its logs' roll in contact (the median over its quasi-static contact
      windows, :func:`contact_roll`) lies further than :func:`roll_tolerance` from the
      case's ``phi0``. A push that stopped on the way (failed or aborted) may hold a
      contact window below its ``phi0``: for those only a roll above it counts.
    """
    b, f = math.radians(fl.case.beta_deg), math.radians(fl.case.phi_deg)
    case = f"case ({fl.case.beta_deg:g}, {fl.case.phi_deg:g})"
    got = contact_roll(fl)
    if not bool(domain(b, f)[3]):
        roll = "" if got is None else f" (its logs' roll in contact {got[0]:.1f} deg)"
        return (
            f"{case}: outside the model's domain ({_off_domain(b, f)}){roll}: its windows "
            "and outcome are not used"
        )
    if got is None:
        return ""
    roll, n = got
    phi0 = fl.case.phi_deg
    off = roll - phi0
    stopped = fl.outcome is not Outcome.SUCCESS
    if abs(off) <= roll_tolerance(phi0) or (stopped and off < 0):
        return ""
    return (
        f"{case}: the logs' roll {roll:.1f} deg (median of {n} contact window"
        f"{'s' if n != 1 else ''}) is not the case's {phi0:g} deg: filed under the wrong "
        "case? its windows and outcome are not used"
    )
