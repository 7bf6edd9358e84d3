"""The ``sim`` sweep backend: each sampled episode flown in MuJoCo (an adapter).

A task ``(beta0, phi0, sample)`` and its sampled values become one
:class:`~pushsafe.sim.rollout.EpisodePlan` (what each quantity does to the
physics is documented there), flown by the simulator's one runner
(:func:`~pushsafe.sim.rollout.run_one`, or
:func:`~pushsafe.sim.rollout.run_batch` for ``batch_size`` episodes at a
time), judged by :mod:`pushsafe.sim.judge`, and written as one row. This
module has no loop and no control law of its own: the controller is a name of the
registry (:mod:`pushsafe.sim.controllers`, ``--controller``); one without a batched
form flies one by one even when ``batched`` is asked (same rows). With an empty
uncertainty file, sample 0 at seed ``S`` is exactly ``pushsafe simulate --seed S``
(with the same ``--controller``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ...platform import Platform
from ...sampling import Task, Uncertainty, draw
from ...sim.controllers import DEFAULT_CONTROLLER, get_controller
from ...sim.episode import SETTLE_TIME, EpisodeConfig, check_angles
from ...sim.guard import Guard
from ...sim.rollout import EpisodePlan, plan_episode, run_batch, run_one
from ...sim.scene import build_scene
from . import base_row

__all__ = ["SimBackend", "episode_duration", "episode_row"]

#: Seconds each push gets after its roll ramp, to settle and hold, by default.
SETTLE = SETTLE_TIME
#: Episodes stepped together by default in the batched path.
BATCH_SIZE = 64


def episode_duration(phi_deg: float, duration: float | None, settle: float) -> EpisodeConfig:
    """The :class:`EpisodeConfig` of a push at ``phi_deg``: approach, ramp, then ``settle`` s.

    ``duration`` (s), when given, is the total instead; it must leave the
    approach, the ramp and the hold window (``EpisodeConfig`` says so).
    """
    base = EpisodeConfig.for_case(phi_deg, None)
    total = duration if duration is not None else base.t_switch + base.t_ramp + settle
    return EpisodeConfig.for_case(phi_deg, total)


def _num(x) -> float:
    return math.nan if x is None else float(x)


def episode_row(ep) -> dict[str, Any]:
    """The backend's columns of one judged episode."""
    dt = ep.details
    return {
        "outcome": ep.outcome.value,
        "reason": ep.reason,
        "f_e_measured": _num(ep.f_e_measured),
        "f_e_predicted": float(ep.f_e_predicted),
        "max_thrust_share": float(dt["max_thrust_share"]),
        "roll_measured_deg": _num(ep.roll_measured_deg),
        "saturated_rotors": ",".join(str(i) for i in ep.saturated_rotors),
        "tip_slip_m": _num(dt.get("tip_slip_m")),
        "contact_gap_share": _num(dt.get("contact_gap_share")),
        "impact_speed_m_s": _num(dt.get("impact_speed_m_s")),
        "sim_seconds": float(ep.sim_seconds),
    }


@dataclass(frozen=True)
class SimBackend:
    """Each episode flown in MuJoCo with the sampled perturbations (module docstring).

    Attributes
    ----------
    duration : float or None
        Total simulated seconds per episode; None (default): the approach
        (2 s), the roll ramp (6 deg/s, at least 1 s) and :attr:`settle`.
    settle : float
        Seconds after the ramp to settle and hold (the hold window is the
        last 1.5 s), when ``duration`` is None.
    batched : bool
        Step ``batch_size`` episodes together (rollout + vectorised
        controller); False: one Python loop per episode. A controller without
        a batched form flies one by one either way (:attr:`flies_batched`).
    batch_size : int
        Episodes per rollout batch.
    threads : int
        Rollout threads of the batched path (1: the calling thread). With a
        process per core (the ``local`` scheduler) keep 1.
    gust_axes : str
        World axes the gust acts along: ``"y"`` (default: horizontal in the
        push plane, towards or away from the surface), ``"x"`` (along the
        contact line) or ``"xy"``. Both components are always drawn, so the
        random stream does not depend on this.
    controller : str
        The controller every episode is flown with: a name of
        :mod:`pushsafe.sim.controllers` (``interaction``, ``hold``, ``module:Class``;
        a plain string, so the backend pickles to the workers).
    guard_level : float or None
        Fly every episode under the run-time guard at this abort level
        (:mod:`pushsafe.guard`; one by one, the guard has no batched form); None: the
        paper's procedure. An aborted episode is no failure in the estimate.
    """

    duration: float | None = None
    settle: float = SETTLE
    batched: bool = True
    batch_size: int = BATCH_SIZE
    threads: int = 1
    gust_axes: str = "y"
    controller: str = DEFAULT_CONTROLLER
    guard_level: float | None = None
    name: str = "sim"
    #: A chunk (one Parquet file, the most an interrupt loses per worker) takes a few
    #: seconds of one core: about 0.1-0.3 s per 9.5 s episode.
    default_chunk: int = 16
    columns: tuple[str, ...] = (
        "outcome",
        "reason",
        "f_e_measured",
        "f_e_predicted",
        "max_thrust_share",
        "roll_measured_deg",
        "saturated_rotors",
        "tip_slip_m",
        "contact_gap_share",
        "impact_speed_m_s",
        "sim_seconds",
    )

    @classmethod
    def from_settings(
        cls,
        *,
        model: str = "consistent",
        duration: float | None = None,
        batched: bool = True,
        controller: str | None = None,
        guard_level: float | None = None,
        **_ignored,
    ) -> SimBackend:
        """The backend with the CLI's settings (``model`` is the statics' and not used here)."""
        name = DEFAULT_CONTROLLER if controller is None else str(controller)
        get_controller(name)  # an unknown name: one line, before any work
        if guard_level is not None:
            guard_level = Guard(float(guard_level)).level  # a bad level: one line
        return cls(duration=duration, batched=batched, controller=name, guard_level=guard_level)

    @property
    def flies_batched(self) -> bool:
        """Whether the batched path runs: asked for, and the controller has a batched form."""
        return self.batched and self.guard_level is None and get_controller(self.controller).batched

    def options(self) -> dict:
        """Settings stored in ``sweep.json`` (``--resume`` refuses a change).

        The controller is stored when it is not the default (so a sweep made before
        controllers were a choice resumes as it was).
        """
        opts = {
            "duration": self.duration,
            "settle": self.settle,
            "gust_axes": self.gust_axes,
            "physics": "v2: stiff wood contact, damped tip spring, drag, stand-off from rest",
        }
        if self.controller != DEFAULT_CONTROLLER:
            opts["controller"] = self.controller
        if self.guard_level is not None:
            opts["guard_level"] = self.guard_level
        return opts

    def check(self, spec) -> None:
        """The controller must be known; every point's episode must fit in ``duration``."""
        get_controller(self.controller)
        for f in sorted({f for _, f in spec.points()}):
            episode_duration(f, self.duration, self.settle)

    def plans(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> tuple[list[EpisodePlan], list[dict[str, Any]], dict]:
        """Draw every task's episode; the base rows; the nominal scene per grid point."""
        scenes: dict = {}
        plans, rows = [], []
        for task, rng, v in draw(tasks, seed, uncertainty):
            key = (round(task.beta_deg, 9), round(task.phi_deg, 9))
            if key not in scenes:
                b0, f0 = check_angles(task.beta_deg, task.phi_deg)
                scenes[key] = build_scene(platform, b0, f0)
            cfg = episode_duration(task.phi_deg, self.duration, self.settle)
            plan = plan_episode(
                platform,
                scenes[key],
                beta_deg=task.beta_deg,
                phi_deg=task.phi_deg,
                rng=rng,
                values=v,
                config=cfg,
                gust_axes=self.gust_axes,
                controller=self.controller,
                seed=seed,
                guard=None if self.guard_level is None else Guard(self.guard_level),
            )
            plans.append(plan)
            rows.append(base_row(task, seed, v, self.name))
        return plans, rows, scenes

    def run(
        self, platform: Platform, uncertainty: Uncertainty, tasks: Sequence[Task], seed: int
    ) -> list[dict[str, Any]]:
        plans, rows, scenes = self.plans(platform, uncertainty, tasks, seed)
        models = {k: s.compile() for k, s in scenes.items()}
        if self.flies_batched:
            eps = []
            size = max(1, int(self.batch_size))
            for i in range(0, len(plans), size):
                eps += run_batch(platform, plans[i : i + size], models, threads=self.threads)
        else:
            eps = [run_one(platform, p, models[p.key]) for p in plans]
        for r, ep in zip(rows, eps, strict=True):
            r.update(episode_row(ep))
        return rows
