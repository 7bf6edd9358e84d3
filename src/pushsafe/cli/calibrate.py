"""CLI command ``calibrate``: update uncertain quantities from recorded outcomes."""

from __future__ import annotations

import click

from ._options import echo_json, format_option, get_platform, platform_option, prepare_out_dir

__all__ = ["COMMANDS"]


@click.command()
@click.option(
    "--outcomes",
    "outcomes_file",
    required=True,
    metavar="FILE.csv",
    help="Recorded outcomes: beta_deg,phi_deg,outcome (success | failed), as plan --outcomes.",
)
@click.option(
    "--uncertainty",
    "unc_spec",
    default=None,
    metavar="PRIOR.toml",
    help="The prior (default: the shipped default uncertainty).",
)
@click.option(
    "--params",
    required=True,
    metavar="NAME[,NAME]",
    help="The quantities to calibrate (one or two), e.g. thrust_scale.",
)
@click.option("--samples", type=int, default=100, show_default=True, help="Episodes per case.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--backend",
    default="sim",
    show_default=True,
    type=click.Choice(["sim", "static"]),
    help="What flies each episode.",
)
@click.option("--workers", type=int, default=None, help="Worker processes (default: all cores).")
@click.option("--out", "out_dir", required=True, metavar="DIR", help="Folder for the results.")
@platform_option
@format_option(("table", "json"))
def calibrate(
    outcomes_file, unc_spec, params, samples, seed, backend, workers, out_dir, platform_spec, fmt
):
    """Calibrate uncertain quantities from recorded outcomes, by simulation.

    Writes DIR/calibrated.toml (usable as --uncertainty everywhere), calibration.json,
    report.md and calibration.png. The method (a grid likelihood from one sweep under
    the prior) is in `pushsafe.calibrate`.
    """
    from ..calibrate import calibrate as run
    from ..planning import read_outcomes
    from ..sweep.uncertainty import load_uncertainty

    platform = get_platform(platform_spec)
    outcomes = read_outcomes(outcomes_file)
    prior = load_uncertainty(unc_spec)
    names = [p.strip() for p in params.split(",") if p.strip()]
    cal = run(
        platform,
        outcomes,
        prior,
        names,
        samples=samples,
        seed=seed,
        backend=backend,
        workers=workers,
    )
    out = prepare_out_dir(out_dir)
    files = cal.write(out)
    if fmt == "json":
        echo_json(cal.to_dict() | {"files": {k: str(v) for k, v in files.items()}})
    else:
        click.echo(cal.to_table())
        click.echo(f"wrote {', '.join(str(v) for v in files.values())}")
    return 0


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [calibrate]
