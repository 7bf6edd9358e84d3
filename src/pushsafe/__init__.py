"""pushsafe: will every rotor stay within its limit when an underactuated
multirotor with a rigid link pushes on a tilted surface, and how close to the
edge is it?

The pure model lives in :mod:`pushsafe.statics` (equilibrium, allocation),
:mod:`pushsafe.zones` (safe / critical / failure zones, risk) and
:mod:`pushsafe.planning` (risk-ordered campaigns); :mod:`pushsafe.assessment`
turns them into result objects. The simulator (:mod:`pushsafe.sim`), flight
logs (:mod:`pushsafe.logs`), sweeps (:mod:`pushsafe.sweep`), figures
(:mod:`pushsafe.viz`) and the CLI (:mod:`pushsafe.cli`) are built on them;
``docs/architecture.md`` says where each piece goes.
"""

from ._version import __version__
from .assessment import assess, assess_point, zones_for
from .errors import DomainError, OutputError, PlatformError, PushsafeError
from .outcomes import EpisodeOutcome, Outcome
from .planning import make_plan, paper_cases
from .platform import Platform, Rotor, load_platform, paper_platform
from .statics import Allocator, Equilibrium, equilibrium
from .zones import Zone, ZoneIntervals, ZoneSettings, zone_intervals

__all__ = [
    "Allocator",
    "DomainError",
    "EpisodeOutcome",
    "Equilibrium",
    "Outcome",
    "OutputError",
    "Platform",
    "PlatformError",
    "PushsafeError",
    "Rotor",
    "Zone",
    "ZoneIntervals",
    "ZoneSettings",
    "__version__",
    "assess",
    "assess_point",
    "equilibrium",
    "load_platform",
    "make_plan",
    "paper_cases",
    "paper_platform",
    "zone_intervals",
    "zones_for",
]
