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
from functools import cached_property

import numpy as np

from ..outcomes import Outcome
from ..platform import Platform
from ..statics import domain, equilibrium
from .flights import Flight, Window

__all__ = ["COM_GRID", "ROLL_TOLERANCE_DEG", "curve_command", "roll_direction"]

#: A contact window whose measured roll is this close to the planned one (deg) is the planned
#: push held: the statics are taken at the planned roll, the controller's reference, whose
#: feed-forward sets the total thrust (the tip's friction carries what a small roll error
#: leaves); a window farther from it is taken at its measured roll.
ROLL_TOLERANCE_DEG = 1.0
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

    def at(self, c: np.ndarray) -> np.ndarray:
        """Thrusts at offsets ``c`` (N,), shape ``(N, P, n)`` (linear between grid points)."""
        g = self.c_grid
        if g.size == 1:
            return np.broadcast_to(self.thrust[None, :, 0, :], (c.size,) + self.thrust[:, 0].shape)
        t, step = self._by_offset
        x = np.clip((c - g[0]) / (g[-1] - g[0]) * (g.size - 1), 0.0, g.size - 1 - 1e-12)
        j = np.floor(x).astype(int)
        return t[j] + (x - j)[:, None, None] * step[j]


def _design(platform: Platform, points: list[tuple[float, float]], c_grid, model) -> _Design:
    """``points`` are signed ``(beta, phi)`` in rad."""
    n = platform.n_rotors
    out = np.full((len(points), c_grid.size, n), np.nan)
    if points:
        b = np.array([p[0] for p in points])
        f = np.array([p[1] for p in points])
        for j, c in enumerate(c_grid):
            out[:, j, :] = equilibrium(_with_offset(platform, c), b, f, model).thrust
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
    if w.kind == "contact" and fl.outcome is Outcome.FAILED:
        return False
    b, f = _window_point(fl, w)
    return bool(domain(b, f)[3]) and max(w.u) < 0.999
