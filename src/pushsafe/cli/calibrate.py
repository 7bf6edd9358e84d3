"""CLI command ``calibrate``: update uncertain quantities from recorded outcomes."""

from __future__ import annotations

import click

from .._util import replacing_dir
from ._interrupt import interrupted_exits
from ._options import echo_json, format_option, get_platform, platform_option
from .sweep import workers_option

__all__ = ["COMMANDS"]


@click.command()
@click.option(
    "--outcomes",
    "outcomes_file",
    required=True,
    metavar="FILE.csv",
    help="Recorded flights: beta_deg,phi_deg,outcome (success | failed), as plan --outcomes; "
    "each row is one flight (repeat flights of a case count as trials and must differ in some "
    "column, e.g. recorded_at; an exact duplicate row is refused).",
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
    help="The quantities to calibrate (one or two, each once), e.g. thrust_scale.",
)
@click.option("--samples", type=int, default=100, show_default=True, help="Episodes per case.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the episodes, >= 0.")
@click.option(
    "--backend",
    default="sim",
    show_default=True,
    type=click.Choice(["sim", "static"]),
    help="What flies each episode.",
)
@workers_option
@click.option(
    "--out",
    "out_dir",
    required=True,
    metavar="DIR",
    help="Folder for the results (written all at once; a failed or interrupted run leaves it "
    "as it was; what an earlier run wrote there is replaced as a whole).",
)
@platform_option
@format_option(("table", "json"))
def calibrate(
    outcomes_file, unc_spec, params, samples, seed, backend, workers, out_dir, platform_spec, fmt
):
    """Calibrate uncertain quantities from recorded outcomes, by simulation.

    Writes DIR/calibrated.toml (usable as --uncertainty everywhere), calibration.json,
    report.md and calibration.png. The method (a grid likelihood from one run of
    episodes under the prior) is in `pushsafe.calibrate`. Ctrl-C stops at once and
    writes nothing.
    """
    from ..calibrate import calibrate as run
    from ..calibrate import read_trials
    from ..sampling import load_uncertainty

    platform = get_platform(platform_spec)
    trials = read_trials(outcomes_file)
    prior = load_uncertainty(unc_spec)
    names = [p.strip() for p in params.split(",") if p.strip()]
    with replacing_dir(out_dir) as out, interrupted_exits():  # checked before any episode
        cal = run(
            platform, trials, prior, names, samples=samples, seed=seed, backend=backend,
            workers=workers,
        )  # fmt: skip
        files = cal.write(out)
    if fmt == "json":
        echo_json(cal.to_dict() | {"files": {k: str(v) for k, v in files.items()}})
    else:
        click.echo(cal.to_table())
        click.echo(f"wrote {', '.join(str(v) for v in files.values())}")
    return 0


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [calibrate]
