"""A sweep backend to copy: the :class:`~pushsafe.sweep.backends.Backend` protocol, filled in.

:class:`ThrustMarginBackend` decides each episode by one question: does the nominal
equilibrium's busiest rotor need more than the sampled thrust ceiling
(``thrust_scale * T_max``)? It ignores every other sampled quantity, so it is a toy next to
``static`` (:mod:`.static`), but it shows all a backend must do, in a few lines:

* ``name``, ``default_chunk`` and ``columns``: its registry name (written into every row), the
  episodes per chunk when the user gives none, and the row columns it adds;
* ``options()``: the settings that change its rows (stored in ``sweep.json``; a resume with
  other settings is refused);
* ``check(spec)``: refuse a sweep it cannot run, before any work (one
  :class:`~pushsafe.errors.PushsafeError`);
* ``run(platform, uncertainty, tasks, seed)``: one row per task, in order, each starting with
  :func:`~pushsafe.sweep.backends.base_row`. Draw each episode's values and random stream with
  :func:`pushsafe.sampling.draw`, so the same seed gives the same rows on any scheduler and
  any chunking. It runs in worker processes: the backend object must pickle.

An object like this runs as it is through :func:`pushsafe.sweep.runner.run_episodes` and
:func:`~pushsafe.sweep.runner.run_sweep`. To reach it by name (``pushsafe sweep --backend``,
:func:`pushsafe.sweep.estimate.estimate_failures`), add a
:class:`~pushsafe.sweep.backends.BackendEntry` to
:data:`~pushsafe.sweep.backends.BACKENDS`; :func:`~pushsafe.sweep.backends.make_backend` then
builds it with the class method ``from_settings(**settings)``, which takes the settings it
knows and ignores the rest. This one is not registered: ``tests/sweep/test_backend_template.py``
registers it for its own run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ...outcomes import EpisodeOutcome
from ...platform import Platform
from ...sampling import Task, Uncertainty, draw
from ...statics import Allocator, equilibrium
from . import base_row

__all__ = ["ThrustMarginBackend"]


@dataclass(frozen=True)
class ThrustMarginBackend:
    """Success while the nominal equilibrium fits the sampled thrust ceiling (module docstring).

    Attributes
    ----------
    model
        The statics' per-rotor model (``"consistent"`` or ``"paper"``).
    """

    model: str = "consistent"
    name: str = "template"
    default_chunk: int = 256
    columns: tuple[str, ...] = ("outcome", "reason", "max_thrust_share")

    @classmethod
    def from_settings(cls, *, model: str = "consistent", **_ignored: Any) -> ThrustMarginBackend:
        """What :func:`~pushsafe.sweep.backends.make_backend` calls: the settings it knows."""
        return cls(model=model)

    def options(self) -> dict[str, Any]:
        """Settings that change the rows, stored in ``sweep.json``."""
        return {"model": self.model}

    def check(self, spec) -> None:
        """Nothing to refuse beyond the spec's own checks."""

    def run(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> list[dict[str, Any]]:
        """One row per task: the sampled values, the outcome and the busiest rotor's share."""
        alloc = Allocator(platform)
        rows = []
        for task, _rng, values in draw(tasks, seed, uncertainty):
            eq = equilibrium(
                platform,
                math.radians(task.beta_deg),
                math.radians(task.phi_deg),
                self.model,
                alloc,
            )
            share = float(eq.thrust.max()) / (platform.t_max * values.thrust_scale)
            ok = share <= 1.0
            row = base_row(task, seed, values, self.name)
            row.update(
                outcome=(EpisodeOutcome.SUCCESS if ok else EpisodeOutcome.ROTOR_SATURATION).value,
                reason="" if ok else "the busiest rotor needs more than the thrust ceiling",
                max_thrust_share=share,
            )
            rows.append(row)
        return rows
