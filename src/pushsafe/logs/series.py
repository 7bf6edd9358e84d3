"""Time series read from logs, and the roll-angle convention.

Roll convention
---------------
A quaternion ``q = (w, x, y, z)`` (Hamilton) rotates the vehicle body frame
into the world frame. The roll is the first angle of the z-y-x (yaw, pitch,
roll) Euler sequence::

    phi = atan2(2 (w x + y z), 1 - 2 (x^2 + y^2))

It is a rotation about the body ``x`` axis and does not depend on the
heading. PX4 logs ``vehicle_attitude.q`` from the FRD body to NED; the FLU
body frame of pushsafe and a z-up world (``x`` forward, ``y`` left) are both
obtained by turning FRD and NED by 180 deg about ``x``, and
``Rx(pi) Rx(phi) Rx(pi) = Rx(phi)``: **the roll angle is the same number in
both conventions** (positive = right side down), so the formula above is used
for PX4 and for FLU/z-up quaternions alike. The statics model works with the
magnitude ``phi0 = |phi|``; the validator reports the sign it saw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import quat_to_roll

__all__ = ["Attitude", "LogWarning", "Motors", "WrenchSeries"]


class LogWarning(UserWarning):
    """Something in a log is suspicious but usable (corruption flag, dropouts, fallbacks)."""


@dataclass(frozen=True, eq=False)
class Attitude:
    """Vehicle attitude over time.

    Attributes
    ----------
    t : ndarray, shape ``(N,)``
        Time, s, increasing, on the file's own clock.
    quat : ndarray, shape ``(N, 4)``
        Body-to-world quaternion ``w, x, y, z``.
    source : str
        File and topic it came from.
    """

    t: np.ndarray
    quat: np.ndarray
    source: str

    @property
    def roll(self) -> np.ndarray:
        """Roll angle, rad, shape ``(N,)`` (see the module docstring for the sign)."""
        return quat_to_roll(self.quat)

    def shifted(self, offset: float) -> Attitude:
        """The same series with ``offset`` seconds added to every time stamp."""
        return Attitude(self.t + offset, self.quat, self.source)


@dataclass(frozen=True, eq=False)
class WrenchSeries:
    """Force/torque sensor record.

    Attributes
    ----------
    t : ndarray, shape ``(N,)``
        Time, s, increasing.
    force : ndarray, shape ``(N, 3)``
        Force in the sensor frame, N.
    torque : ndarray, shape ``(N, 3)``
        Torque in the sensor frame, N*m (NaN where the file has none).
    source : str
        File and topic.
    frame_id : str
        The message's ``header.frame_id`` (empty for CSV).
    """

    t: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    source: str
    frame_id: str = ""


@dataclass(frozen=True, eq=False)
class Motors:
    """Logged rotor commands.

    Attributes
    ----------
    t : ndarray, shape ``(N,)``
        Time, s.
    u : ndarray, shape ``(N, n)``
        Normalised command of each motor, 0 (idle) to 1 (full), in the
        flight controller's motor order (PX4: ``CA_ROTOR{i}`` is channel i).
    source : str
        File, topic and how the command was normalised.
    """

    t: np.ndarray
    u: np.ndarray
    source: str

    def shifted(self, offset: float) -> Motors:
        """The same series with ``offset`` seconds added to every time stamp."""
        return Motors(self.t + offset, self.u, self.source)
