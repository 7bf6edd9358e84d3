"""Sweep backend ``static``: the static model under uncertainty (fast).

``static``: each sample perturbs the platform and the operating point, and
the perturbed quasi-static equilibrium decides the outcome. What it models:
vehicle mass, CoM offset (y shifts the rotors, z shortens ``b1``), thrust
limit, roll bias and noise (the vehicle holds ``phi_ref - bias - noise``),
surface angle error. What it cannot see: motor lag, friction, approach speed
and gusts (dynamic effects); the ``sim`` backend flies them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...outcomes import EpisodeOutcome
from ...platform import Platform, Rotor
from ...sampling import Sample, Task, Uncertainty, draw
from ...statics import Allocator, equilibrium
from . import base_row

__all__ = ["StaticBackend", "perturbed_platform"]

# The static backend speaks the simulator's outcome words, so backends compare.
_SUCCESS = EpisodeOutcome.SUCCESS.value
_SATURATION = EpisodeOutcome.ROTOR_SATURATION.value
_CONTACT_LOST = EpisodeOutcome.CONTACT_LOST.value


def perturbed_platform(platform: Platform, values: Sample) -> Platform:
    """The platform as sampled: mass, thrust limit and CoM offset applied.

    Parameters
    ----------
    platform
        The nominal platform.
    values
        The sample: ``mass_scale``, ``thrust_scale``, ``com_offset_y`` and
        ``com_offset_z`` (m; y shifts the rotors, z shortens ``b1``) are used.

    Raises
    ------
    ValueError
        The sampled vehicle is not a valid platform (e.g. it cannot hover).
    """
    dy, dz = values.com_offset_y, values.com_offset_z
    rotors = tuple(Rotor(r.px, r.py - dy, r.km) for r in platform.rotors)
    return replace(
        platform,
        mass=platform.mass * values.mass_scale,
        t_max=platform.t_max * values.thrust_scale,
        rotors=rotors,
        b1=max(platform.b1 - dz, 0.0),
    )


@dataclass(frozen=True)
class StaticBackend:
    """Outcome from the perturbed statics (see the module docstring).

    Attributes
    ----------
    model
        The per-rotor model of the equilibrium (``"consistent"`` or ``"paper"``).
    """

    model: str = "consistent"
    name: str = "static"
    default_chunk: int = 256
    columns: tuple[str, ...] = (
        "outcome",
        "reason",
        "f_e_predicted",
        "f_e_measured",
        "max_thrust_share",
        "roll_true_deg",
    )

    @classmethod
    def from_settings(cls, *, model: str = "consistent", **_ignored) -> StaticBackend:
        """The backend for the per-rotor ``model``; other settings do not apply."""
        return cls(model=model)

    def options(self) -> dict:
        """Settings stored in ``sweep.json`` (none change the rows beyond ``model``)."""
        return {"duration": None}

    def check(self, spec) -> None:
        """Nothing beyond the spec's own checks."""

    def run(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> list[dict[str, Any]]:
        """One row per task: the sampled values, the outcome and the forces.

        Parameters
        ----------
        platform
            The nominal platform.
        uncertainty
            What is sampled per episode.
        tasks
            The chunk's episodes.
        seed
            The sweep's seed (with the task, it seeds each episode's draws).
        """
        rows = []
        nominal_alloc = Allocator(platform)
        for task, rng, v in draw(tasks, seed, uncertainty):
            row = base_row(task, seed, v, self.name)
            beta = math.radians(min(task.beta_deg + v.surface_angle_error_deg, 90.0))
            noise = rng.normal(0.0, v.attitude_noise_deg) if v.attitude_noise_deg else 0.0
            phi = math.radians(task.phi_deg - v.attitude_bias_deg - noise)
            nominal = equilibrium(
                platform,
                math.radians(task.beta_deg),
                math.radians(task.phi_deg),
                self.model,
                nominal_alloc,
            )
            row["f_e_predicted"] = float(nominal.f_e)
            try:
                p = perturbed_platform(platform, v)
            except ValueError:
                p = None  # the sampled vehicle cannot even hover
            if p is None:
                row.update(
                    outcome=_SATURATION,
                    reason="cannot hover",
                    f_e_measured=math.nan,
                    max_thrust_share=math.inf,
                    roll_true_deg=math.degrees(phi),
                )
            elif not (0 < beta and 0 <= phi < beta):
                row.update(
                    outcome=_CONTACT_LOST,
                    reason="no equilibrium: phi outside [0, beta)",
                    f_e_measured=math.nan,
                    max_thrust_share=math.nan,
                    roll_true_deg=math.degrees(phi),
                )
            else:
                eq = equilibrium(p, beta, phi, self.model)
                caps = p.rotor_t_max
                share = float(np.max(eq.thrust / caps))
                bad = [
                    i + 1 for i, (t, c) in enumerate(zip(eq.thrust, caps, strict=True))
                    if t > c or t < p.t_min
                ]  # fmt: skip
                row.update(
                    outcome=_SUCCESS if not bad else _SATURATION,
                    reason="" if not bad else "rotors " + ",".join(map(str, bad)),
                    f_e_measured=float(eq.f_e),
                    max_thrust_share=share,
                    roll_true_deg=math.degrees(phi),
                )
            rows.append(row)
        return rows
