"""pushsafe: will every rotor stay within its limit when an underactuated
multirotor with a rigid link pushes on a tilted surface, and how close to the
edge is it?

The pure model lives in :mod:`pushsafe.statics` (equilibrium, allocation),
:mod:`pushsafe.zones` (safe / critical / failure zones, risk) and
:mod:`pushsafe.planning` (risk-ordered campaigns); the CLI, figures and the
simulator are built on them.
"""

from .errors import DomainError, PlatformError, PushsafeError
from .platform import Platform, Rotor, load_platform, paper_platform
from .statics import Allocator, Equilibrium, equilibrium

__version__ = "0.1.0"

__all__ = [
    "Allocator",
    "DomainError",
    "Equilibrium",
    "Platform",
    "PlatformError",
    "PushsafeError",
    "Rotor",
    "equilibrium",
    "load_platform",
    "paper_platform",
    "__version__",
]
