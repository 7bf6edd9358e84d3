"""CLI command ``optimize``: which platform values give the largest safe push."""

from __future__ import annotations

import click

from .._util import replacing_dir
from ._options import (
    echo_json,
    format_option,
    model_options,
    parse_float_list,
    platform_option,
    prepare_out_dir,
)

__all__ = ["COMMANDS", "optimize"]


@click.command()
@click.option(
    "--beta", "betas", required=True, metavar="B1,B2,...", help="The surfaces to serve, beta0 deg."
)
@click.option(
    "--vary",
    "vary",
    multiple=True,
    required=True,
    metavar="SECTION.KEY=LOW:HIGH",
    help="A numeric key of the platform file and its bounds (repeat for more keys), e.g. "
    "manipulator.b1=0.02:0.4.",
)
@click.option(
    "--objective",
    type=click.Choice(("worst", "mean")),
    default="worst",
    show_default=True,
    help="Over the surfaces: the smallest largest force, or their mean.",
)
@click.option(
    "--limit",
    type=click.Choice(("safe", "critical")),
    default="safe",
    show_default=True,
    help="The ramp limit: largest safe force (design's max_force_safe_n) or largest critical.",
)
@platform_option
@model_options
@click.option(
    "--grid",
    "grid_points",
    type=int,
    default=None,
    metavar="N",
    help="Points per key of the cross-check grid [default: 401 for one key, 41 for two].",
)
@format_option(("table", "json"))
@click.option(
    "--out",
    "out_dir",
    default=None,
    metavar="DIR",
    help="Also write optimized.toml, optimize.json, the figures and report.html there "
    "(a used DIR: what an earlier run wrote there is replaced as a whole).",
)
def optimize(
    betas, vary, objective, limit, platform_spec, zone_settings, grid_points, fmt, out_dir
):
    """Which values of platform keys give the largest safe push on these surfaces (statics).

    The objective is exact (the zone intervals); a global SciPy method, polished locally,
    with a dense-grid cross-check beside it. Rehearse the result with `pushsafe campaign`.
    """
    from ..optimize import optimize as run_optimize

    bs = parse_float_list(betas, "--beta")
    if out_dir:
        prepare_out_dir(out_dir)  # refuse an unwritable --out before the work
    result = run_optimize(
        platform_spec, bs, list(vary), objective=objective, limit=limit, settings=zone_settings,
        grid_points=grid_points,
    )  # fmt: skip
    written = []
    if out_dir:  # a used --out is replaced as a whole (what an earlier run wrote there)
        with replacing_dir(out_dir) as out:
            written = result.write(out)
    if fmt == "json":
        echo_json(result.to_dict())
        return
    click.echo(result.to_table())
    if written:
        click.echo(f"Wrote to {out_dir}/: {', '.join(p.name for p in written)}")


COMMANDS = [optimize]
