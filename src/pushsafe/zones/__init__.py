"""Safe, critical and failure zones over the roll angle, and the risk indicator.

For a surface orientation ``beta0`` a roll ``phi0`` in ``[0, beta0)`` is

* **safe** if every checked rotor's thrust lies in ``[T_min, eta T_max]``,
* **critical** if every checked rotor lies in ``[T_min, T_max]`` and one is
  above ``eta T_max``,
* **failure** otherwise (a rotor would have to exceed ``T_max`` or pull).

The checked rotors are every rotor (``rotors = "all"``, the default) or the
rotors on the far side of the push plane (``"outer"``, the paper's ``T_out``
criterion). The safety factor, the per-rotor model and the checked rotors
travel together as one :class:`ZoneSettings`. A zone is a union of intervals of ``phi0``, not always
``[0, phi_s]``: the boundaries are the roots of ``t_i(phi0) = level`` for the
levels ``T_min``, ``eta T_max`` and ``T_max``.

The roots are found exactly, for any rotor count up to
:data:`~pushsafe.statics.MAX_EXACT_ROTORS` (companion-matrix roots polished by Newton's
method; the method and its one fallback are stated once, in :mod:`.roots`).

Risk in the critical zone (paper Sec. V-B): ``lambda = phi0 / phi_u`` with
``phi_u`` the upper end of the critical interval that holds ``phi0``.

Where each piece lives: :mod:`.pointwise` (:class:`Zone` and its codes,
:class:`ZoneSettings`, :func:`classify`, :func:`zone_at`), :mod:`.roots` (the
exact root solver), :mod:`.intervals` (:class:`ZoneIntervals`,
:func:`zone_intervals`), :mod:`.sources` (:class:`ZoneSource`,
:class:`ModelZones`, :class:`TableZones`, :func:`read_zone_table`) and
:mod:`.formatting` (integer-degree runs like Table 1's). Every name is
imported here: ``from pushsafe.zones import X`` is the way to take them.
"""

from .formatting import format_runs, integer_degree_zones, integer_ranges
from .intervals import Interval, ZoneIntervals, zone_intervals
from .pointwise import (
    CODE_CRITICAL,
    CODE_FAILURE,
    CODE_OUT_OF_DOMAIN,
    CODE_SAFE,
    ROTORS,
    Zone,
    ZoneSettings,
    check_eta,
    check_rotors,
    checked_rotors,
    classify,
    classify_thrust,
    zone_at,
    zone_settings,
)
from .sources import (
    PAPER_TABLE,
    TABLE_COLUMNS,
    ModelZones,
    TableRow,
    TableZones,
    ZoneSource,
    read_zone_table,
)

__all__ = [
    "check_eta",
    "check_rotors",
    "checked_rotors",
    "classify",
    "classify_thrust",
    "CODE_CRITICAL",
    "CODE_FAILURE",
    "CODE_OUT_OF_DOMAIN",
    "CODE_SAFE",
    "format_runs",
    "integer_degree_zones",
    "integer_ranges",
    "Interval",
    "ModelZones",
    "PAPER_TABLE",
    "read_zone_table",
    "ROTORS",
    "TABLE_COLUMNS",
    "TableRow",
    "TableZones",
    "Zone",
    "zone_at",
    "zone_intervals",
    "ZoneIntervals",
    "ZoneSettings",
    "zone_settings",
    "ZoneSource",
]
