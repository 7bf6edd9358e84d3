"""One simulated push: the nominal run and its files.

:func:`run_episode` is ``pushsafe simulate``: the nominal
:class:`~pushsafe.sim.rollout.EpisodePlan` of a case (every uncertain
quantity at its nominal value, the random stream of sweep sample 0 at the
same seed) flown by :func:`~pushsafe.sim.rollout.run_one`. A sweep with an
empty uncertainty file flies exactly this episode. :func:`write_episode`
writes its files. The timing (:class:`EpisodeConfig`) and the result
(:class:`Episode`) live in :mod:`pushsafe.sim.result`, below the runner, and
are named here too. The outcome rules and their thresholds are the table in
:mod:`pushsafe.sim.judge`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._util import atomic_write, json_ready, prepare_out_dir, staged_dir
from ..errors import DomainError, PushsafeError
from ..logs.writers import write_episode_logs
from ..platform import Platform
from ..sampling import Sample, Task, episode_rng
from ..statics import domain, domain_message
from .control import Controller
from .controllers import ControllerEntry
from .guard import Guard
from .judge import LIMITS, Limits, Series
from .result import (
    CONTROL_DT,
    HOLD_WINDOW,
    MAX_DURATION,
    MIN_RAMP,
    RAMP_RATE,
    SETTLE_TIME,
    Episode,
    EpisodeConfig,
    check_duration,
)
from .rollout import EpisodePlan, plan_episode, run_one
from .scene import build_scene

__all__ = [
    "CONTROL_DT",
    "HOLD_WINDOW",
    "MAX_DURATION",
    "MIN_RAMP",
    "RAMP_RATE",
    "SETTLE_TIME",
    "Episode",
    "EpisodeConfig",
    "Series",
    "check_angles",
    "check_duration",
    "nominal_plan",
    "run_episode",
    "write_episode",
]


def write_episode(
    ep: Episode,
    out: str | Path,
    *,
    render: bool = True,
    logs: Sequence[str] = (),
    vehicle: Platform | None = None,
) -> dict[str, Any]:
    """Write ``episode.json``, ``timeseries.csv``, ``plots.png`` and ``scene.png`` to ``out``.

    ``logs``: also the episode's logs in these formats
    (:data:`pushsafe.logs.writers.LOG_FORMATS`: ``csv``, ``mcap``, ...;
    :func:`pushsafe.logs.writers.write_episode_logs`), the commands as ``vehicle``
    logs them (the platform whose thrust curve turns the simulated thrusts into
    commands; needed with ``logs``).

    All or nothing (:func:`pushsafe._util.staged_dir`): a full disk or a read-only
    folder leaves ``out`` as it was and raises one
    :class:`~pushsafe.errors.OutputError`. The folder is made if needed. Returns
    the names of the files written (``"files"``, as ``episode.json`` lists them;
    ``"logs"``, the logs' keys and names) and, under ``"render"``, why no scene
    image was made (``None`` if it was).
    """
    from .render import render_scene

    if logs and vehicle is None:
        raise PushsafeError("logs need the vehicle whose commands they log", param="vehicle")
    out = prepare_out_dir(out)
    files = {
        "episode": "episode.json",
        "timeseries": "timeseries.csv",
        "plots": "plots.png",
    }
    with staged_dir(out) as tmp:
        ep.series.write_csv(tmp / files["timeseries"])
        ep.plot(tmp / files["plots"])
        why = "not requested"
        if render and ep.final_qpos is not None and ep.scene_xml:
            why = render_scene(ep.scene_xml, ep.final_qpos, tmp / "scene.png")
            if why is None:
                files["scene"] = "scene.png"
        d = ep.to_dict()
        d["files"] = files
        atomic_write(tmp / files["episode"], json.dumps(json_ready(d), indent=2, allow_nan=False))
        written = write_episode_logs(ep, vehicle, tmp, logs) if logs else {}
    names = {k: str(p.relative_to(tmp)) for k, p in written.items()}
    return {"files": files, "logs": names, "render": why}


# -- running ------------------------------------------------------------------
def check_angles(beta_deg: float, phi_deg: float) -> tuple[float, float]:
    """Signed degrees to radian magnitudes, or the statics' :class:`DomainError`.

    A mirrored push (negative angles) is simulated as its mirror image.
    """
    b, f = math.radians(beta_deg), math.radians(phi_deg)
    beta0, phi0, _, valid = domain(b, f)
    if not bool(valid):
        raise DomainError(domain_message(b, f))
    return float(beta0), float(phi0)


def nominal_plan(
    platform: Platform,
    beta_deg: float,
    phi_deg: float,
    config: EpisodeConfig | None = None,
    seed: int = 0,
    *,
    controller: Controller | str | ControllerEntry | None = None,
    standoff: float | None = None,
    limits: Limits = LIMITS,
    guard: Guard | None = None,
) -> tuple[EpisodePlan, Platform]:
    """The :class:`~pushsafe.sim.rollout.EpisodePlan` of ``pushsafe simulate``.

    Every uncertain quantity nominal; the random stream (the initial
    perturbation) is sweep sample 0's at ``seed``, so a sweep with an empty
    uncertainty file flies this very episode. Returns ``(plan, platform)``
    with the platform mirrored for a negative ``beta``.
    """
    cfg = config or EpisodeConfig.for_case(phi_deg)
    beta0, phi0 = check_angles(beta_deg, phi_deg)
    if beta_deg < 0:
        platform = platform.mirrored()
    values = Sample.nominal()
    if standoff is not None:
        values = values.replace(standoff=float(standoff))
    rng = episode_rng(seed, Task(abs(beta_deg), abs(phi_deg), 0))
    scene = build_scene(platform, beta0, phi0)
    factory = controller
    if controller is not None and not isinstance(controller, (str, ControllerEntry)):

        def factory():  # the one instance, reset for this flight
            return controller

    plan = plan_episode(
        platform,
        scene,
        beta_deg=beta_deg,
        phi_deg=phi_deg,
        rng=rng,
        values=values,
        config=cfg,
        controller=factory,
        seed=seed,
        limits=limits,
        guard=guard,
    )
    return plan, platform


def run_episode(
    platform: Platform,
    beta_deg: float,
    phi_deg: float,
    config: EpisodeConfig | None = None,
    seed: int = 0,
    controller: Controller | str | ControllerEntry | None = None,
    *,
    standoff: float | None = None,
    limits: Limits = LIMITS,
    guard: Guard | None = None,
) -> Episode:
    """Fly one nominal push and judge it (:func:`nominal_plan` + :func:`~.rollout.run_one`).

    Parameters
    ----------
    platform
        The vehicle (mirrored pushes are flown as their mirror image).
    beta_deg, phi_deg
        Surface orientation and roll reference, deg (one sign).
    config
        Timing (default :meth:`EpisodeConfig.for_case`).
    seed
        Seed of the initial position perturbation. Same seed, same numbers.
    controller
        A controller, or a name or entry of the registry
        (:mod:`pushsafe.sim.controllers`: ``"hold"``, ``"module:Class"``); default
        ``interaction``, :class:`~pushsafe.sim.control.InteractionController`. Its
        first command (asked once at ``t = 0``) sets the rotors' initial
        thrust, so the run starts in trim. A controller without a
        ``reference_roll(t)`` method is judged against the roll the link is
        locked for.
    standoff
        Gap at the stand-off point, m (default the nominal
        :data:`pushsafe.sim.scene.STANDOFF`).
    limits
        The judge's thresholds (:class:`~pushsafe.sim.judge.Limits`).
    guard
        The run-time guard (:class:`~pushsafe.sim.guard.Guard`: abort when a rotor's
        filtered command exceeds its level; :mod:`pushsafe.guard`); None: the paper's
        procedure.

    Raises
    ------
    DomainError
        If ``(beta, phi)`` lies outside the statics' domain.
    """
    plan, platform = nominal_plan(
        platform,
        beta_deg,
        phi_deg,
        config,
        seed,
        controller=controller,
        standoff=standoff,
        limits=limits,
        guard=guard,
    )
    return run_one(platform, plan)
