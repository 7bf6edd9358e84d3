"""CLI commands of the safety assessment: ``assess``, ``point``, ``zones``, ``plan``.

Thin commands: parse, one call into :mod:`pushsafe.assessment` or
:mod:`pushsafe.planning`, print.
"""

from __future__ import annotations

import math
import sys

import click
import numpy as np

from ..assessment import assess as run_assessment
from ..assessment import assess_point, zones_for
from ..errors import PushsafeError
from ..planning import (
    Case,
    Plan,
    check_plan_path,
    guard_levels,
    make_plan,
    read_outcomes,
    write_plan,
)
from ._options import (
    cases_option,
    echo_json,
    format_option,
    get_platform,
    guard_option,
    load_cases,
    model_options,
    parse_float_list,
    platform_option,
    zone_source,
    zones_option,
)

__all__ = [
    "assess",
    "COMMANDS",
    "plan",
    "point",
    "zones",
]


def _emit_plan(plan: Plan, fmt: str) -> None:
    if fmt == "json":
        click.echo(plan.to_json())
    elif fmt == "csv":
        click.echo(plan.to_csv(), nl=False)
    else:
        click.echo(f"Plan ({plan.zones_description}):")
        click.echo(plan.to_table())


@click.command()
@platform_option
@model_options
@click.option(
    "--out",
    "out_dir",
    default="pushsafe-out",
    show_default=True,
    metavar="DIR",
    help="Folder for zones.json, zones.csv, plan.csv, report.html and the figures. A folder an "
    "earlier run wrote is replaced as a whole (files pushsafe did not write are left alone).",
)
@click.option("--no-figures", is_flag=True, help="Skip the figures (faster).")
def assess(platform_spec, zone_settings, out_dir, no_figures):
    """The main job: zones, Table 1 comparison, the paper's plan, files and figures."""
    from .._util import replacing_dir

    platform = get_platform(platform_spec)
    result = run_assessment(platform, zone_settings)
    show = sys.stderr.isatty()
    # refuses an unwritable --out before printing anything; never a mix of two runs' files
    with replacing_dir(out_dir) as out:
        written = result.write(
            out,
            figures=not no_figures,
            progress=(lambda name: click.echo(f"  writing {name} ...", err=True)) if show else None,
        )
    click.echo(result.to_table())
    click.echo("")
    click.echo(f"Wrote to {out_dir}/: {', '.join(p.name for p in written)}")


@click.command()
@click.option("--beta", type=float, required=True, help="Surface orientation beta, deg (signed).")
@click.option("--phi", type=float, required=True, help="Vehicle roll phi, deg (same sign as beta).")
@platform_option
@model_options
@format_option(("table", "json"))
def point(beta, phi, platform_spec, zone_settings, fmt):
    """f_e, T_sum, each rotor's thrust and share of T_max, the zone and lambda."""
    result = assess_point(get_platform(platform_spec), beta, phi, zone_settings)
    if fmt == "json":
        echo_json(result.to_dict())
    else:
        click.echo(result.to_table())


@click.command()
@click.option("--beta", "betas", required=True, metavar="B1,B2,...", help="beta0 values, deg.")
@platform_option
@model_options
@format_option()
def zones(betas, platform_spec, zone_settings, fmt):
    """Exact safe / critical / failure intervals of phi0 for each beta0."""
    platform = get_platform(platform_spec)
    result = zones_for(platform, parse_float_list(betas, "--beta"), zone_settings)
    if fmt == "json":
        echo_json(result.to_dict())
    elif fmt == "csv":
        click.echo(result.to_csv(), nl=False)
    else:
        click.echo(f"{platform.name}; {zone_settings.describe()}")
        click.echo(result.to_table())


#: Default of ``plan --max-risk``: a paper-sized campaign (15 cases) run at this risk per case
#: expects under one failure (15 x 0.05 = 0.75).
MAX_RISK = 0.05


@click.command()
@cases_option
@zones_option
@click.option(
    "--outcomes",
    "outcomes_file",
    default=None,
    metavar="FILE.csv",
    help="Outcomes so far: CSV beta_deg,phi_deg,outcome (success|failed), rows in any order "
    "(applied in plan order; one after a recorded failure is refused). The rig console takes "
    "only the next case.",
)
@platform_option
@model_options
@format_option()
@click.option(
    "--out", "out_file", default=None, metavar="FILE", help="Also write the plan (.csv or .json)."
)
@click.option(
    "--uncertainty",
    "unc_spec",
    default=None,
    metavar="FILE.toml",
    help="Also show each case's simulated P(failure) under this uncertainty (a prior or a "
    "calibrated file; needs the sim extra), beside lambda: k/n and its 95 % Jeffreys interval.",
)
@click.option("--samples", type=int, default=50, show_default=True, help="Episodes per case.")
@click.option(
    "--seed", type=int, default=0, show_default=True, help="Seed of those episodes, >= 0."
)
@click.option(
    "--learned",
    "learned_dir",
    default=None,
    metavar="DIR",
    help="A `pushsafe learn --out` folder: predict each case to run, and do not run one whose "
    "P(failure) exceeds --max-risk.",
)
@click.option(
    "--max-risk",
    type=float,
    default=MAX_RISK,
    show_default=True,
    help="Largest predicted P(failure) of a case run (with --learned): at 0.05 a campaign of the "
    "paper's 15 cases, each at the limit, expects under one failure (0.75).",
)
@guard_option(
    "Plan every case to run under the run-time guard: its abort level in the plan (LEVEL in "
    "(0, 1); auto: from its prediction with --learned, else the cap). With --learned a case "
    "above --max-risk whose P(saturation before the guard acts), measured by guarded sim "
    "episodes of the learned vehicle, is within it stays in the plan, guarded."
)
def plan(
    cases_spec,
    zones_spec,
    outcomes_file,
    platform_spec,
    zone_settings,
    fmt,
    out_file,
    unc_spec,
    samples,
    seed,
    learned_dir,
    max_risk,
    guard,
):
    """Classify cases, order them by risk, apply the stop rule to recorded outcomes."""
    from ..sweep.estimate import plan_failure_probabilities, probability_table
    from ._interrupt import interrupted_exits

    if out_file:
        check_plan_path(out_file)  # before any work
    platform = get_platform(platform_spec)
    source = zone_source(platform, zones_spec, zone_settings)
    outcomes = read_outcomes(outcomes_file) if outcomes_file else None
    given = click.get_current_context().get_parameter_source("max_risk")
    if learned_dir is None and given is not click.core.ParameterSource.DEFAULT:
        raise PushsafeError(
            f"max-risk = {max_risk:g} acts only with --learned (the predicted P(failure) it "
            "limits comes from a learned folder); give --learned DIR or leave it out",
            param="max_risk",
        )
    p = make_plan(load_cases(cases_spec), source, outcomes)
    if guard.on and learned_dir is None:
        p = guard_levels(p, {pc.case: guard.level_for() for pc in p.to_run()})
    with interrupted_exits():
        p, learned = _hold_back(p, learned_dir, max_risk, platform, guard, seed)
    with interrupted_exits():
        probs = plan_failure_probabilities(platform, p, unc_spec, samples=samples, seed=seed)
    if out_file:
        write_plan(p, out_file)
    if fmt == "json" and learned is not None:
        echo_json(p.to_dict() | ({} if probs is None else {"p_failure": probs}) | learned[0])
        return
    if fmt == "json" and probs is not None:
        echo_json(p.to_dict() | {"p_failure": probs})
        return
    _emit_plan(p, fmt)
    if probs is not None and fmt == "table":
        click.echo(probability_table(probs))
    if learned is not None and fmt == "table":
        click.echo(learned[1])


def _hold_back(p: Plan, learned_dir: str | None, max_risk: float, platform, guard, seed=0):
    """``--learned``: the plan without the cases predicted above ``--max-risk``; the predictions
    as JSON and as text (None without ``--learned``). A folder learned for another vehicle
    than ``--platform`` is refused."""
    if learned_dir is None:
        return p, None
    from ..learn import LearnedVehicle, beyond_measured
    from ..learn.report import predictions_table
    from ..planning import hold_back

    lv = LearnedVehicle.load(learned_dir)
    b = lv.platform
    same = (
        b.n_rotors == platform.n_rotors
        and all(
            math.isclose(getattr(b, k), getattr(platform, k), rel_tol=1e-9, abs_tol=1e-12)
            for k in ("mass", "m_e", "b1", "b2", "t_max", "g")  # the CoM offset is learned
        )
        and np.allclose([(r.px, r.py) for r in b.rotors], [(r.px, r.py) for r in platform.rotors])
    )
    if not same:
        raise PushsafeError(
            f"learned = {learned_dir}: learned for {b.name!r} ({b.n_rotors} rotors, T_max "
            f"{b.t_max:g} N), but the plan is for {platform.name!r} ({platform.n_rotors} rotors, "
            f"T_max {platform.t_max:g} N): learn again with this --platform, or plan with the "
            "one it was learned for",
            param="learned",
        )
    todo = p.to_run()
    preds = lv.predict([pc.case for pc in todo])
    risks = {Case(x.beta_deg, x.phi_deg): x.p_failure for x in preds if x.p_failure is not None}
    guarded = None
    if guard.on:
        from ..learn.rehearse import GUARD_TRIES, guarded_risk

        levels = {pc.case: guard.level_for(x.command_high, x.command_limit)
                  for pc, x in zip(todo, preds, strict=True)}  # fmt: skip
        p = guard_levels(p, levels)
        over = [pc.case for pc in todo if (risks.get(pc.case) or 0.0) > max_risk]
        guarded = {}
        for c in over[:GUARD_TRIES]:  # in the plan's order
            guarded[c] = guarded_risk(lv, c, levels[c], seed=seed).mean
    p = hold_back(p, risks, max_risk, f"learned: {learned_dir}", held=beyond_measured(lv, preds),
                  guarded=guarded)  # fmt: skip
    doc = {
        "predicted": [x.to_dict() for x in preds],
        "max_risk": max_risk,
        "learned": str(learned_dir),
    }
    text = f"Learned ({learned_dir}), max risk {max_risk:g}:\n" + predictions_table(lv, preds)
    return p, (doc, text)


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [assess, point, zones, plan]
