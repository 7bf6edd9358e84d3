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

Where each piece lives: :mod:`.vehicle` (the value types :class:`Platform`,
:class:`Rotor`, :class:`ThrustCurve`, :class:`SimulationParams`, and the
layout: :func:`allocation_rows`, :func:`symmetric_quad`), :mod:`.reading` (the
file: :func:`load_platform`, :func:`platform_from_dict`, :data:`PRESETS`) and
:mod:`.checks` (:func:`check_plausible` against :data:`PLAUSIBLE`, and
:func:`can_hover`). Every name is imported here: ``from pushsafe.platform
import X`` is the way to take them.
"""

from .checks import PLAUSIBLE, PlausibleRanges, can_hover, check_plausible
from .reading import PRESETS, load_platform, paper_platform, platform_from_dict
from .vehicle import (
    DEFAULT_KM,
    Platform,
    Rotor,
    SimulationParams,
    ThrustCurve,
    ThrustTable,
    allocation_rows,
    symmetric_quad,
)

__all__ = [
    "ThrustCurve",
    "ThrustTable",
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
