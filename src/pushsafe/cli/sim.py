"""CLI commands for the simulator: ``simulate`` and ``campaign``.

Both need the ``sim`` extra (MuJoCo); it is imported only when a command
runs, so ``pushsafe --help`` works without it. Every input is checked before
the output folder is created: an error leaves nothing half-written.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click

from .._util import replacing_dir
from ..errors import MissingExtraError, PushsafeError, require
from ..guard import LEVEL_CAP
from ..sim.episode import check_duration
from ..sim.render import choose_headless_gl
from ._options import (
    cases_option,
    echo_json,
    format_option,
    get_platform,
    guard_option,
    load_cases,
    model_options,
    platform_option,
    prepare_out_dir,
    zone_source,
    zones_option,
)
from .assess import MAX_RISK
from .sweep import controller_option

__all__ = ["COMMANDS"]


def _need_mujoco() -> None:
    """Import mujoco, choosing a headless GL backend first (see :func:`choose_headless_gl`)."""
    choose_headless_gl()
    try:
        require("mujoco", "sim")
    except MissingExtraError:
        raise
    except Exception as exc:  # noqa: BLE001 - a broken GL backend breaks the import
        gl = os.environ.get("MUJOCO_GL", "")
        raise PushsafeError(
            f"mujoco cannot be imported with MUJOCO_GL={gl!r} ({type(exc).__name__}: {exc}); "
            "unset MUJOCO_GL or install that backend (egl: libegl1, osmesa: libosmesa6)"
        ) from None


def _check_duration(duration: float | None) -> None:
    if duration is not None:
        check_duration(duration)


def _check_seed(seed: int) -> None:
    if seed < 0:
        raise PushsafeError(f"seed = {seed}: must be >= 0", param="seed")


def _fmt(v, nd=3) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x, nd) for x in v) + "]"
    return f"{v:.{nd}f}"


def _episode_table(d: dict) -> str:
    rows = [
        ("outcome", d["outcome"]),
        ("reason", d["reason"]),
        ("f_e measured / predicted (N)", f"{_fmt(d['f_e_measured'])} / {_fmt(d['f_e_predicted'])}"),
        (
            "roll measured / reference (deg)",
            f"{_fmt(d['roll_measured_deg'])} / {_fmt(d['roll_reference_deg'])}",
        ),
        ("rotor thrust measured (N)", _fmt(d["rotor_thrust_measured"])),
        ("rotor thrust predicted, consistent (N)", _fmt(d["rotor_thrust_predicted"])),
        ("rotor thrust predicted, paper (N)", _fmt(d["rotor_thrust_predicted_paper"])),
        ("saturated rotors", ", ".join(d["saturated_rotor_labels"]) or "none"),
        *([("guard", d["guard"])] if d.get("guard") and "guard_level" in d["details"] else []),
        *(
            [
                (
                    "aborted at roll (deg), command",
                    f"{_fmt(d['details']['aborted_at_phi_deg'], 2)}, rotor "
                    f"{d['details']['abort_rotor']} at {_fmt(d['details']['abort_command'])}",
                )
            ]
            if d["details"].get("aborted_at_phi_deg") is not None
            else []
        ),
        ("impact speed (m/s)", _fmt(d["details"].get("impact_speed_m_s"))),
        ("stand-off (m)", _fmt(d["details"].get("standoff_m"))),
        (
            "simulated / wall time (s)",
            f"{d['sim_seconds']:.2f} / {d['wall_seconds']:.3f} "
            f"({d['realtime_factor']:.0f}x real time)",
        ),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(w)}  {v}" for k, v in rows)


@click.command()
@click.option("--beta", type=float, required=True, help="Surface orientation beta, deg (signed).")
@click.option("--phi", type=float, required=True, help="Roll reference phi, deg (same sign).")
@platform_option
@click.option(
    "--duration",
    type=float,
    default=None,
    help="Simulated time, s (default: approach + roll ramp + 6 s to settle and hold).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Initial perturbation seed.")
@click.option(
    "--out",
    "out_dir",
    default=None,
    metavar="DIR",
    help="Folder for the episode files. A folder an earlier run wrote is replaced as a whole "
    "(files pushsafe did not write are left alone).",
)
@click.option("--no-render", is_flag=True, help="Skip the rendered scene image.")
@click.option(
    "--export",
    "exports",
    default="",
    metavar="FORMATS",
    help="Also write the episode for `pushsafe validate`: any of mcap,sqlite3,ros1,csv "
    "(comma-separated; needs --out and the logs extra).",
)
@controller_option
@guard_option(
    "The run-time guard: abort the push when any rotor's filtered command exceeds LEVEL "
    "(a normalised command in (0, 1), e.g. 0.93), back off and leave the surface; auto: "
    f"{LEVEL_CAP:g} here (no predicted distribution); off: the paper's procedure."
)
@format_option(("table", "json"))
def simulate(
    beta, phi, platform_spec, duration, seed, out_dir, no_render, exports, controller, guard, fmt
):
    """Fly one push in the MuJoCo simulator: approach, contact, hold; print the outcome.

    With --out DIR it writes episode.json, timeseries.csv, plots.png (roll and
    force against reference and prediction) and scene.png (where headless
    OpenGL works); --export adds the sensor's WrenchStamped and the attitude as a
    ROS bag (mcap, sqlite3, ros1) and/or CSV files that `pushsafe validate` reads.
    """
    from ..logs.writers import validate_command
    from ..sim.controllers import get_controller
    from ..sim.episode import EpisodeConfig, check_angles, run_episode, write_episode
    from ..sim.guard import Guard, check_guardable

    _check_duration(duration)
    _check_seed(seed)
    platform = get_platform(platform_spec)
    formats = _export_formats(exports, out_dir)
    get_controller(controller)
    check_angles(beta, phi)
    cfg = EpisodeConfig.for_case(phi, duration)
    if out_dir is not None:
        prepare_out_dir(out_dir)  # every input checked; now checked writable (made when written)
    _need_mujoco()
    level = guard.level_for()
    if level is not None:
        check_guardable(controller)
    ep = run_episode(
        platform, beta, phi, cfg, seed, controller, guard=None if level is None else Guard(level)
    )
    d = ep.to_dict()
    d["guard"] = guard.describe()
    if out_dir is not None:
        with replacing_dir(out_dir) as out:  # episode and exports: one run's files, whole
            w = write_episode(ep, out, render=not no_render, logs=formats, vehicle=platform)
        d["files"] = {k: str(out / v) for k, v in (w["files"] | w["logs"]).items()}
        if w["render"] not in (None, "not requested"):
            click.echo(f"pushsafe: no scene image ({w['render']})", err=True)
        if w["logs"]:
            click.echo(validate_command({k: out / v for k, v in w["logs"].items()}, beta), err=True)
    return _emit_episode(d, fmt)


def _emit_episode(d: dict, fmt: str) -> int:
    """``simulate``'s output: the episode (and the files written)."""
    if fmt == "json":
        echo_json(d)
    else:
        click.echo(_episode_table(d))
        for k, v in d.get("files", {}).items():
            click.echo(f"wrote {k}: {v}")
    return 0


@click.command()
@cases_option
@zones_option
@platform_option
@model_options
@click.option("--duration", type=float, default=None, help="Simulated time per case, s.")
@click.option("--seed", type=int, default=0, show_default=True, help="Initial perturbation seed.")
@click.option(
    "--out",
    "out_dir",
    default="pushsafe-campaign",
    show_default=True,
    metavar="DIR",
    help="Folder for campaign.csv, evaluation.png and one folder per case flown. A folder an "
    "earlier run wrote is replaced as a whole (files pushsafe did not write are left alone); "
    "Ctrl-C keeps the cases flown.",
)
@click.option("--no-render", is_flag=True, help="Skip the rendered scene images.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option(
    "--uncertainty",
    "unc_spec",
    default=None,
    metavar="FILE.toml",
    help="Also show each case's simulated P(failure) under this uncertainty (a prior or a "
    "calibrated file), beside lambda: k/n and its 95 % Jeffreys interval.",
)
@click.option(
    "--samples", type=int, default=50, show_default=True, help="Episodes per case for P(failure)."
)
@click.option(
    "--truth",
    "truth_spec",
    default=None,
    metavar="TRUTH.toml",
    help="Fly this platform file (the vehicle as it is) while planning, and telling the "
    "controller, --platform (the belief); each case's folder gets its logs (wrench.csv, "
    "attitude.csv, motors.csv) and each case's predicted command is shown beside the measured.",
)
@click.option(
    "--learn",
    "learn_each",
    is_flag=True,
    help="With --truth: learn the vehicle from the logs after every flown case (as "
    "`pushsafe learn`), and do not run a case whose predicted P(failure) exceeds --max-risk.",
)
@click.option(
    "--max-risk",
    type=float,
    default=MAX_RISK,
    show_default=True,
    help="Largest predicted P(failure) of a case run (with --learn); as `plan --max-risk`.",
)
@click.option(
    "--headroom",
    "headroom_text",
    default="auto",
    show_default=True,
    metavar="auto|H",
    help="With --truth: the belief's control headroom (share of T_max), measured in the "
    "simulator per case and cached, or one number for every case (as `pushsafe learn`).",
)
@click.option(
    "--log-format",
    "log_format",
    type=click.Choice(("csv", "ulog")),
    default="csv",
    show_default=True,
    help="With --truth: each case's logs as wrench/attitude/motors CSV, or as a PX4 ULog "
    "(flight.ulg) with the F/T sensor's wrench.csv beside it.",
)
@click.option(
    "--explore",
    is_flag=True,
    help="With --learn and --guard: once the plan's cases are flown, fly guarded the cases "
    "of the plan's surfaces (every 1 deg of roll) that the belief put in the failure zone or "
    "outside the plan and the learned vehicle holds with P(failure) <= --max-risk, the most "
    "information per risk first (at most 10).",
)
@controller_option
@guard_option(
    "Fly every case under the run-time guard: abort when any rotor's filtered command exceeds "
    "LEVEL (in (0, 1)); auto: each case's level from its prediction (with --learn; else "
    f"{LEVEL_CAP:g}). With --learn a case above --max-risk whose P(saturation before the "
    "guard acts) is within it is flown guarded."
)
@format_option(("table", "json"))
def campaign(
    cases_spec,
    zones_spec,
    platform_spec,
    zone_settings,
    duration,
    seed,
    out_dir,
    no_render,
    no_progress,
    unc_spec,
    samples,
    truth_spec,
    learn_each,
    max_risk,
    headroom_text,
    log_format,
    explore,
    controller,
    guard,
    fmt,
):
    """Plan the cases by risk and fly them in the simulator, stopping at the first failure.

    A failed critical case stops the campaign (the paper's rule); so does a failed
    safe case (the model then disagrees with the vehicle).

    With --truth the simulator flies another vehicle than the one planned with:
    a rehearsal of a campaign whose platform file is wrong. With --learn it
    learns after every flight and holds back what it then predicts will fail.
    """
    from ..planning import guard_levels, make_plan
    from ..sim.executor import CampaignInterrupted, SimulationExecutor, fly_campaign
    from ..sim.guard import check_guardable
    from ..sweep.estimate import plan_failure_probabilities
    from ._interrupt import interrupted_exits

    platform = get_platform(platform_spec)
    truth = _truth(truth_spec, learn_each, max_risk, controller, unc_spec, headroom_text,
                   log_format)  # fmt: skip
    executor = SimulationExecutor(
        platform, duration, seed, Path(out_dir), not no_render, truth, controller, (log_format,)
    )
    if explore and not (learn_each and guard.on):
        raise PushsafeError(
            "explore: flies cases beyond the plan under the guard, as the learned vehicle holds "
            "them; it needs --learn (with --truth) and --guard LEVEL|auto",
            param="explore",
        )
    zones = zone_source(platform, zones_spec, zone_settings)
    plan = make_plan(load_cases(cases_spec), zones)
    if guard.on:
        check_guardable(controller)
        plan = guard_levels(plan, {pc.case: guard.level_for() for pc in plan.to_run()})
    executor.check(plan)  # every case's timing, then the folder, before any work
    prepare_out_dir(out_dir)  # checked writable now; made when the first file is written
    _need_mujoco()
    with interrupted_exits("no case flown yet"):
        probs = plan_failure_probabilities(platform, plan, unc_spec, samples=samples, seed=seed)
        steps = _learning(
            truth, learn_each, headroom_text, platform, plan, max_risk, seed, fmt, guard,
            explore, zones,
        )  # fmt: skip
    bar = _CaseBar(len(plan.to_run()), enabled=not no_progress and sys.stderr.isatty())
    try:
        plan = fly_campaign(plan, executor, steps=steps, on_case=bar.update)
    except CampaignInterrupted as stop:
        bar.close()
        click.echo(f"pushsafe: {stop}", err=True)
        raise click.exceptions.Exit(130) from None
    bar.close()
    for note in sorted(set(executor.render_notes)):
        click.echo(f"pushsafe: no scene image ({note})", err=True)
    if steps:
        return _emit_rehearsal(steps[0].rehearsal(plan), truth_spec, executor.out, probs, fmt)
    return _emit_campaign(plan, executor.out, probs, fmt)


def _truth(truth_spec, learn_each, max_risk, controller, unc_spec, headroom_text, log_format):
    """``--truth``'s platform (``--learn`` and ``--log-format`` need it, and a good
    ``--max-risk``), or None.

    Another ``--controller`` than the default cannot go with what measures the default's
    numbers: ``--uncertainty`` (its P(failure) estimate) and ``--headroom auto``.
    """
    from ..planning import Plan, hold_back
    from ..sim.controllers import DEFAULT_CONTROLLER, get_controller

    get_controller(controller)
    if truth_spec is None and log_format != "csv":
        raise PushsafeError(
            f"log-format = {log_format}: case logs come with --truth only", param="log_format"
        )
    if controller != DEFAULT_CONTROLLER and unc_spec is not None:
        raise PushsafeError(
            f"--controller {controller} with --uncertainty: the P(failure) estimate flies the "
            f"{DEFAULT_CONTROLLER} controller; leave one out"
        )
    if controller != DEFAULT_CONTROLLER and truth_spec is not None:
        if headroom_text.strip().lower() == "auto":
            raise PushsafeError(
                f"--controller {controller} with --truth: --headroom auto measures the "
                f"{DEFAULT_CONTROLLER} controller's headroom; give --headroom H (a share of T_max)"
            )

    if truth_spec is None and learn_each:
        raise PushsafeError(
            "--learn needs --truth TRUTH.toml (the vehicle the simulator flies)", param="learn"
        )
    if learn_each:
        hold_back(Plan(()), {}, max_risk)  # --max-risk checked before any work
    if truth_spec is None:
        return None
    try:
        return get_platform(truth_spec)
    except PushsafeError as exc:
        raise PushsafeError(f"truth: {exc}", param="truth") from None


def _learning(
    truth, learn_each, headroom_text, platform, plan, max_risk, seed, fmt, guard, explore, zones
) -> tuple:
    """``--truth``'s step of the campaign (:class:`~pushsafe.learn.rehearse.Rehearsing`), its
    ``--headroom`` measured for the belief at every case to run (cached) or given; or none.
    """
    if truth is None:
        return ()
    from ..learn.rehearse import Rehearsing
    from .learn import _headroom

    cases = [(pc.case.beta_deg, pc.case.phi_deg) for pc in plan.to_run()]
    headroom = _headroom(headroom_text, platform, cases, fmt == "table")
    step = Rehearsing(platform, learn_each=learn_each, headroom=headroom, max_risk=max_risk,
                      seed=seed, guard=guard, explore=explore, zones=zones)  # fmt: skip
    return (step,)


def _emit_campaign(plan, out: Path, probs, fmt: str) -> int:
    """``campaign``'s output: the plan as flown."""
    from ..sim.executor import case_folder_name
    from ..sweep.estimate import probability_table

    if fmt == "json":
        d = plan.to_dict() | {"files": {"campaign": str(out / "campaign.csv")}}
        d["files"]["evaluation"] = str(out / "evaluation.png")
        d["episodes"] = [
            {"folder": case_folder_name(pc), **pc.result.details} for pc in plan.cases if pc.result
        ]
        if probs is not None:
            d["p_failure"] = probs
        echo_json(d)
        return 0
    click.echo(f"Campaign ({plan.zones_description}), simulated:")
    click.echo(plan.to_table())
    if probs is not None:
        click.echo(probability_table(probs))
    click.echo(f"wrote {out / 'campaign.csv'}, {out / 'evaluation.png'} and a folder per case")
    return 0


def _emit_rehearsal(reh, truth_spec: str, out: Path, probs, fmt: str) -> int:
    """``campaign --truth``'s output: each case predicted (before it flew) against measured."""
    from ..sweep.estimate import probability_table

    files = {"campaign": str(out / "campaign.csv"), "evaluation": str(out / "evaluation.png")}
    if fmt == "json":
        d = reh.to_dict() | {"truth": str(truth_spec), "files": files}
        if probs is not None:
            d["p_failure"] = probs
        echo_json(d)
        return 0
    how = "learning after every flight" if reh.learned_each else "the paper's rule, not learning"
    click.echo(f"Campaign ({reh.plan.zones_description}), simulated against {truth_spec} ({how}):")
    click.echo(reh.plan.to_table())
    click.echo(
        "Largest rotor command, predicted before each flight (95 %) and measured (median over "
        "the quasi-static window); P(sat): predicted P(failure) against the control headroom "
        f"({reh.history[0].headroom.describe() if reh.history else 'none flown'}):"
    )
    click.echo(reh.to_table())
    if probs is not None:
        click.echo(probability_table(probs))
    click.echo(
        f"wrote {files['campaign']}, {files['evaluation']} and a folder per case with its logs"
    )
    return 0


class _CaseBar:
    """A tqdm bar over the cases on stderr, only when asked and stderr is a terminal."""

    def __init__(self, total: int, *, enabled: bool) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc="campaign", unit="case", disable=not enabled or not total)

    def update(self, pc, current) -> None:
        self.bar.set_postfix_str(f"{pc.case.label()} {pc.outcome_token}")
        self.bar.update(1)
        if not current.to_run():
            self.bar.total = self.bar.n
            self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


def _export_formats(text: str, out_dir: str | None) -> list[str]:
    """Parse and check ``--export`` before anything runs."""
    from ..logs.writers import check_log_formats

    formats = check_log_formats(text.split(","), param="exports")
    if formats and out_dir is None:
        raise PushsafeError("--export needs --out DIR (the folder the files go to)")
    return formats


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [simulate, campaign]
