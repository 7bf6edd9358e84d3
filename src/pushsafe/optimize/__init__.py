"""What should we build? The platform values that give the largest safe push.

:mod:`pushsafe.design` answers "what roll and lock angle give this force on this
surface" for a vehicle that exists. :func:`optimize` answers the question before
it: which values of one or more numeric keys of the platform file (the link's
``manipulator.b1`` and ``manipulator.b2``, its mass, the arm length, ...) give the
largest safe contact force on the surfaces a team must serve.

Objective
---------
For one candidate platform and one surface ``beta0`` the force is the ramp limit
of :func:`pushsafe.design.force_limits`: ``max_force_safe_n`` (``limit="safe"``,
every force from 0 up to it safe) or ``max_force_critical_n`` (``"critical"``,
every force up to it within the rotor limits); 0 N where the ramp does not start
in that zone. Over the surfaces, ``objective="worst"`` takes the smallest (a
max-min: the platform must serve every surface) and ``"mean"`` the mean.

It is exact: the force comes from the exact zone intervals of
:mod:`pushsafe.zones`, never from a sampling of ``phi0``. For a linear allocation
(every quadrotor) the zone ends of all candidates and surfaces are found in one
vectorised pass: the companion-matrix roots of :mod:`pushsafe.zones` with each
candidate's numbers, the pieces between them classified at their midpoints, as
:func:`~pushsafe.zones.zone_intervals` does; the first use in a run is checked
against :func:`~pushsafe.design.force_limits` (the loop below takes over if they
ever differ). The min-max allocation of more rotors is evaluated with one exact
:func:`~pushsafe.design.force_limits` per candidate. The numbers reported for the
optimum and the baseline always come from :func:`~pushsafe.design.force_limits`.

Candidates
----------
A candidate is the platform file's parsed TOML with the varied keys set, checked
by :func:`pushsafe.platform.platform_from_dict`, so every platform check applies.
One that fails a check (cannot hover, a layout without roll authority, ...) is
skipped, and its reason counted. Where the file gives both
``thrust.max_per_rotor`` and ``thrust.hover_ratio`` (the paper's preset does), the
derived one is left out of the candidates: a heavier vehicle has another hover
ratio, and the two must agree within 1 %.

Method
------
The objective has kinks (the worst surface changes) and can jump (a zone
interval appears), so a global method runs first:
:func:`scipy.optimize.differential_evolution` (vectorised over its population,
seeded, the baseline in the first population), then a local polish from its best
point (:func:`scipy.optimize.minimize_scalar`, bounded, for one key; Nelder-Mead
within the bounds for more). A dense grid of the same objective is evaluated
beside it as a cross-check (its points, best value and the gap).

Where the optimum is not one point the result says so and gives the extent of the
equally good points (within 1e-6 relative): a plateau (flat grid points around
the optimum; for one key its ends are bisected) or, for two or more keys, a ridge
(local searches from the grid's best points, spread apart, that reach the same
value elsewhere: with ``b1`` and ``b2`` free, every link with zero roll torque at
the worst surface's limit gives the same force). The point reported is then the
one nearest the middle of that extent.

Statics only: a longer or heavier link also changes the inertia and the dynamics
of the push, which this objective does not see; rehearse the optimised platform
with ``pushsafe campaign`` before building it.
"""

from .keys import MAX_KEYS, Vary, parse_vary
from .objective import ramp_force
from .result import GridCheck, OptimizeResult, Plateau, SurfaceForce
from .search import LIMITS, OBJECTIVES, optimize

__all__ = [
    "GridCheck",
    "LIMITS",
    "MAX_KEYS",
    "OBJECTIVES",
    "OptimizeResult",
    "Plateau",
    "SurfaceForce",
    "Vary",
    "optimize",
    "parse_vary",
    "ramp_force",
]
