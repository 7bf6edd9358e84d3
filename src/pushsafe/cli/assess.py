"""CLI commands of the safety assessment: ``assess``, ``point``, ``zones``, ``plan``."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import click

from ..errors import PushsafeError
from ..planning import Plan, make_plan, paper_cases, read_outcomes, write_plan
from ..platform import Platform
from ..statics import equilibrium
from ..zones import (
    PAPER_TABLE,
    ModelZones,
    TableZones,
    Zone,
    ZoneIntervals,
    check_criterion,
    check_eta,
    format_runs,
    integer_degree_zones,
    read_zone_table,
    write_zone_table_csv,
    zone_at,
    zone_intervals,
)
from ._options import (
    cases_option,
    echo_json,
    format_option,
    get_platform,
    load_cases,
    model_options,
    parse_float_list,
    platform_option,
    prepare_out_dir,
    zone_source,
    zones_option,
)

ASSESS_BETAS = (10.0, 30.0, 60.0, 80.0, 90.0)


# -- shared helpers -------------------------------------------------------------
def _zones_list(platform, betas_deg, eta, model, criterion) -> list[ZoneIntervals]:
    check_eta(eta)
    check_criterion(criterion)
    for b in betas_deg:
        if not 0 < b <= 90:
            raise PushsafeError(f"--beta {b:g}: beta0 must be in (0, 90] deg")
    return zone_intervals(platform, [math.radians(b) for b in betas_deg], eta, model, criterion)


def zones_json(platform: Platform, zis: list[ZoneIntervals], eta, model, criterion) -> dict:
    """The ``zones --format json`` document."""
    return {
        "platform": platform.to_dict(),
        "eta": eta,
        "model": model,
        "rotors": criterion,
        "zones": [zi.to_dict() for zi in zis],
    }


def zones_table(zis: list[ZoneIntervals], table: TableZones | None = None) -> str:
    """Integer-degree zones like Table 1, with the exact boundaries and Table 1 beside."""
    head = ["beta0", "safe", "critical", "failure", "boundaries (deg, exact)"]
    if table is not None:
        head += ["| Table 1 safe", "Table 1 critical"]
    rows = [head]
    for zi in zis:
        runs = integer_degree_zones(zi)
        bounds = ", ".join(f"{math.degrees(hi):.3f}" for _, hi, _ in zi.pieces()[:-1]) or "-"
        row = [
            f"{math.degrees(zi.beta0):g}",
            format_runs(runs[Zone.SAFE]),
            format_runs(runs[Zone.CRITICAL]),
            format_runs(runs[Zone.FAILURE]),
            bounds,
        ]
        if table is not None:
            try:
                r = table.row(math.degrees(zi.beta0))
                row += [
                    f"| {r.safe_from_deg:g} -> {r.safe_to_deg:g}",
                    f"{r.critical_from_deg:g} -> {r.critical_to_deg:g}",
                ]
            except PushsafeError:
                row += ["| -", "-"]
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def compare_with_table(zis: list[ZoneIntervals], table: TableZones) -> list[str]:
    """The differences between the model's zones and a zone table, in words."""
    lines = []
    for zi in zis:
        b = math.degrees(zi.beta0)
        try:
            r = table.row(b)
        except PushsafeError:
            continue
        runs = integer_degree_zones(zi)
        safe_last = runs[Zone.SAFE][-1][1] if runs[Zone.SAFE] else None
        crit_last = runs[Zone.CRITICAL][-1][1] if runs[Zone.CRITICAL] else None
        parts = []
        if safe_last is None:
            parts.append(f"the model has no safe integer degree (Table 1: 0 -> {r.safe_to_deg:g})")
        elif safe_last != r.safe_to_deg or len(runs[Zone.SAFE]) > 1 or runs[Zone.SAFE][0][0] != 0:
            d = safe_last - r.safe_to_deg
            parts.append(
                f"safe zone {format_runs(runs[Zone.SAFE])} vs Table 1 0 -> {r.safe_to_deg:g} "
                f"({abs(d):g} deg {'wider' if d > 0 else 'narrower'})"
                if len(runs[Zone.SAFE]) == 1 and runs[Zone.SAFE][0][0] == 0
                else f"safe zone {format_runs(runs[Zone.SAFE])} vs Table 1 0 -> {r.safe_to_deg:g}"
            )
        if crit_last is not None and crit_last != r.critical_to_deg:
            d = crit_last - r.critical_to_deg
            parts.append(
                f"critical zone ends at {crit_last} vs {r.critical_to_deg:g} "
                f"({abs(d):g} deg {'higher' if d > 0 else 'lower'})"
            )
        lines.append(f"  beta0 = {b:g}: " + ("; ".join(parts) if parts else "agrees with Table 1"))
    return lines


def _is_paper_platform(platform: Platform) -> bool:
    return platform.source == "x500-paper"


def _emit_plan(plan: Plan, fmt: str) -> None:
    if fmt == "json":
        click.echo(plan.to_json())
    elif fmt == "csv":
        click.echo(plan.to_csv(), nl=False)
    else:
        click.echo(f"Plan ({plan.zones_description}):")
        click.echo(plan.to_table())


# -- commands ---------------------------------------------------------------------
@click.command()
@platform_option
@model_options
@click.option(
    "--out",
    "out_dir",
    default="pushsafe-out",
    show_default=True,
    metavar="DIR",
    help="Folder for zones.json, zones.csv, plan.csv and the figures.",
)
@click.option("--no-figures", is_flag=True, help="Skip the figures (faster).")
def assess(platform_spec, eta, model, criterion, out_dir, no_figures):
    """The main job: zones, Table 1 comparison, the paper's plan, files and figures."""
    from ..viz import model as plots

    platform = get_platform(platform_spec)
    zis = _zones_list(platform, ASSESS_BETAS, eta, model, criterion)
    paper = _is_paper_platform(platform)
    table = read_zone_table(PAPER_TABLE) if paper else None
    plan = make_plan(paper_cases(), ModelZones(platform, eta, model, criterion))

    out = prepare_out_dir(out_dir)
    click.echo(f"pushsafe assess: {platform.name} ({platform.source})")
    click.echo(
        f"  G_t = {platform.total_weight:.3f} N, T_max = {platform.t_max:.3f} N per rotor "
        f"({platform.n_rotors} rotors, C_h = {platform.hover_ratio:.3f}), "
        f"T_min = {platform.t_min:g} N"
    )
    click.echo(f"  model = {model}, rotors checked = {criterion}, eta = {eta:g}")
    click.echo("")
    click.echo("Zones of phi0 in integer degrees (like the paper's Table 1):")
    click.echo(zones_table(zis, table))
    if table is not None:
        click.echo("")
        click.echo(
            "Table 1 of the paper does not follow from its printed parameters "
            "(see MODEL.md); pushsafe computes the zones from the model and never fits them:"
        )
        for line in compare_with_table(zis, table):
            click.echo(line)
        click.echo("  To plan with Table 1 instead: pushsafe plan --zones paper")
    click.echo("")
    click.echo("Plan of the paper's cases (model zones):")
    click.echo(plan.to_table())

    (out / "zones.json").write_text(
        json.dumps(zones_json(platform, zis, eta, model, criterion), indent=2)
    )
    write_zone_table_csv(zis, out / "zones.csv")
    write_plan(plan, out / "plan.csv")
    written = ["zones.json", "zones.csv", "plan.csv"]
    if not no_figures:
        figs = []
        figs += plots.fe_figure(platform, out / "fig_fe.png")
        figs += plots.zones_figure(platform, out / "fig_zones.png", eta, model, criterion)
        figs += plots.evaluation_figure(plan, out / "fig_evaluation.png")
        figs += plots.envelope_figure(
            platform, out / "fig_envelope.png", eta, model, criterion, table
        )
        written += [f.name for f in figs]
    click.echo("")
    click.echo(f"Wrote to {out}/: {', '.join(written)}")


@click.command()
@click.option("--beta", type=float, required=True, help="Surface orientation beta, deg (signed).")
@click.option("--phi", type=float, required=True, help="Vehicle roll phi, deg (same sign as beta).")
@platform_option
@model_options
@format_option(("table", "json"))
def point(beta, phi, platform_spec, eta, model, criterion, fmt):
    """f_e, T_sum, each rotor's thrust and share of T_max, the zone and lambda."""
    platform = get_platform(platform_spec)
    check_eta(eta)
    b, f = math.radians(beta), math.radians(phi)
    eq = equilibrium(platform, b, f, model)
    zone = zone_at(platform, b, f, eta, model, criterion)
    zi = zone_intervals(platform, abs(b), eta, model, criterion)
    risk = zi.risk(abs(f))
    thrust = [float(t) for t in eq.thrust]
    doc = {
        "platform": platform.name,
        "model": model,
        "rotors": criterion,
        "eta": eta,
        "beta_deg": beta,
        "phi_deg": phi,
        "alpha_deg": beta - phi,
        "f_e": float(eq.f_e),
        "t_sum": float(eq.t_sum),
        "tau_x": float(eq.tau_x),
        "rotor_thrust": thrust,
        "rotor_share_of_t_max": [t / platform.t_max for t in thrust],
        "t_max": platform.t_max,
        "zone": zone.value,
        "risk": risk,
        "phi_u_deg": None if risk is None else math.degrees(zi.phi_upper(abs(f))),
    }
    if fmt == "json":
        echo_json(doc)
        return
    click.echo(
        f"{platform.name}: beta = {beta:g} deg, phi = {phi:g} deg (alpha = {beta - phi:g} deg)"
    )
    click.echo(f"  model = {model}, rotors checked = {criterion}, eta = {eta:g}")
    click.echo(f"  f_e   = {doc['f_e']:.4f} N   (contact force along the surface normal)")
    click.echo(f"  T_sum = {doc['t_sum']:.4f} N")
    click.echo(f"  tau_x = {doc['tau_x']:.4f} N*m (roll torque about the vehicle CoM)")
    for lab, t in zip(platform.rotor_labels(math.copysign(1.0, beta)), thrust, strict=True):
        click.echo(f"  rotor {lab:8s} {t:8.4f} N  {100 * t / platform.t_max:6.1f} % of T_max")
    click.echo(f"  zone: {zone.value} ({zone.message})")
    if risk is not None:
        click.echo(f"  risk lambda = {risk:.3f} (phi_u = {doc['phi_u_deg']:.3f} deg)")


@click.command()
@click.option("--beta", "betas", required=True, metavar="B1,B2,...", help="beta0 values, deg.")
@platform_option
@model_options
@format_option()
def zones(betas, platform_spec, eta, model, criterion, fmt):
    """Exact safe / critical / failure intervals of phi0 for each beta0."""
    platform = get_platform(platform_spec)
    bs = parse_float_list(betas, "--beta")
    zis = _zones_list(platform, bs, eta, model, criterion)
    if fmt == "json":
        echo_json(zones_json(platform, zis, eta, model, criterion))
    elif fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["beta_deg", "zone", "phi_from_deg", "phi_to_deg"])
        for zi in zis:
            for lo, hi, z in zi.pieces():
                w.writerow(
                    [
                        f"{math.degrees(zi.beta0):g}",
                        z.value,
                        f"{math.degrees(lo):.10f}",
                        f"{math.degrees(hi):.10f}",
                    ]
                )
        click.echo(buf.getvalue(), nl=False)
    else:
        click.echo(f"{platform.name}; model = {model}, rotors = {criterion}, eta = {eta:g}")
        click.echo(zones_table(zis))


@click.command()
@cases_option
@zones_option
@click.option(
    "--outcomes",
    "outcomes_file",
    default=None,
    metavar="FILE.csv",
    help="Outcomes so far: CSV beta_deg,phi_deg,outcome (success|failed).",
)
@platform_option
@model_options
@format_option()
@click.option(
    "--out", "out_file", default=None, metavar="FILE", help="Also write the plan (.csv or .json)."
)
def plan(
    cases_spec, zones_spec, outcomes_file, platform_spec, eta, model, criterion, fmt, out_file
):
    """Classify cases, order them by risk, apply the stop rule to recorded outcomes."""
    platform = get_platform(platform_spec)
    source = zone_source(platform, zones_spec, eta, model, criterion)
    cases = load_cases(cases_spec)
    outcomes = read_outcomes(outcomes_file) if outcomes_file else None
    p = make_plan(cases, source, outcomes)
    if out_file:
        path = Path(out_file)
        if not path.parent.is_dir():
            raise PushsafeError(f"--out {out_file}: folder {path.parent} does not exist")
        write_plan(p, path)
    _emit_plan(p, fmt)


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [assess, point, zones, plan]
