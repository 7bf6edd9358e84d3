"""CLI command ``design``: from the contact force wanted to the roll and lock angle to set."""

from __future__ import annotations

import click

from ._interrupt import interrupted_exits
from ._options import (
    echo_json,
    format_option,
    get_platform,
    model_options,
    parse_float_list,
    platform_option,
)

__all__ = ["COMMANDS", "design"]


@click.command()
@click.option("--beta", "betas", required=True, metavar="B[,B2,...]", help="beta0, deg (signed).")
@click.option(
    "--force", "forces", required=True, metavar="F[,F2,...]", help="Contact force wanted, N (> 0)."
)
@platform_option
@model_options
@click.option(
    "--uncertainty",
    "uncertainty",
    default=None,
    metavar="FILE.toml|default",
    help="Also P(failure) at each point: --samples sampled episodes (static backend), "
    "k/n with its 95 % Jeffreys interval.",
)
@click.option("--samples", type=int, default=40, show_default=True, help="Episodes for P(failure).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed for P(failure).")
@click.option(
    "--figure",
    default=None,
    metavar="FILE.png",
    help="Also draw the largest safe and critical force against beta0 (PNG and SVG).",
)
@format_option(("table", "json"))
def design(betas, forces, platform_spec, zone_settings, uncertainty, samples, seed, figure, fmt):
    """Roll reference and joint lock angle for a contact force; zone, lambda, force limits.

    One --beta and one --force: the set-points of that push. Lists
    (--beta 30,60,90 --force 2,4,6): the lock-angle table for the rig.
    """
    from ..design import design_for, force_envelope
    from ..sweep.estimate import design_failures

    platform = get_platform(platform_spec)
    bs, fs = parse_float_list(betas, "--beta"), parse_float_list(forces, "--force")
    result = design_for(platform, bs, fs, zone_settings)
    if uncertainty is not None:
        with interrupted_exits():
            result = design_failures(result, platform, uncertainty, samples=samples, seed=seed)
    written = []
    if figure:
        env = force_envelope(platform, None, zone_settings)
        written = env.plot(figure, marks=[(abs(b), f) for b in bs for f in fs])
    if fmt == "json":
        echo_json(result.to_dict())
        return
    click.echo(result.to_table())
    if written:
        click.echo(f"Wrote {', '.join(str(p) for p in written)}")


COMMANDS = [design]
