"""CLI command ``sweep``: P(failure) over (beta0, phi0) under uncertainty."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..errors import PushsafeError
from ..sim.episode import check_duration
from ..sweep.backends import BACKENDS, make_backend
from ..zones import check_criterion, check_eta
from ._options import get_platform, model_options, platform_option


@click.command()
@click.option(
    "--beta",
    "beta_spec",
    default="10:90:5",
    show_default=True,
    metavar="START:STOP:STEP",
    help="beta0 grid, deg (or a list 10,30,60).",
)
@click.option(
    "--phi",
    "phi_spec",
    default="0:45:1",
    show_default=True,
    metavar="START:STOP:STEP",
    help="phi0 grid, deg; points with phi0 >= beta0 are skipped.",
)
@click.option("--samples", type=int, default=20, show_default=True, help="Episodes per grid point.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--uncertainty",
    "unc_spec",
    default=None,
    metavar="FILE.toml",
    help="Uncertainty description (default: the shipped 'default').",
)
@click.option(
    "--backend",
    type=click.Choice(list(BACKENDS)),
    default="sim",
    show_default=True,
    help="; ".join(f"'{e.name}' {e.summary}" for e in BACKENDS.values()) + ".",
)
@click.option(
    "--duration",
    type=float,
    default=None,
    help="Simulated seconds per episode (sim backend; default: 2 s approach + roll ramp "
    "at 6 deg/s + 6 s to settle and hold, as 'pushsafe simulate').",
)
@click.option(
    "--batch/--no-batch",
    "batched",
    default=True,
    show_default=True,
    help="Sim backend: step many episodes together (same results, faster).",
)
@click.option(
    "--scheduler", default="local", show_default=True, metavar="local|dask-local|tcp://HOST:PORT"
)
@click.option("--workers", type=int, default=None, help="Worker processes (default: all cores).")
@click.option(
    "--chunk",
    "chunk_size",
    type=int,
    default=None,
    help="Episodes per chunk (written as one Parquet file).",
)
@click.option(
    "--target",
    type=float,
    default=0.01,
    show_default=True,
    help="P(failure) target for the largest safe eta.",
)
@click.option(
    "--resume", is_flag=True, help="Continue the sweep in --out; run only what is missing."
)
@click.option("--out", "out_dir", default="pushsafe-sweep", show_default=True, metavar="DIR")
@platform_option
@model_options
def sweep(
    beta_spec,
    phi_spec,
    samples,
    seed,
    unc_spec,
    backend,
    duration,
    batched,
    scheduler,
    workers,
    chunk_size,
    target,
    resume,
    out_dir,
    platform_spec,
    eta,
    model,
    criterion,
):
    """Fly many simulated pushes per grid point and map P(failure) beside the zones."""
    from tqdm import tqdm

    from ..sweep.analysis import analyse, write_report
    from ..sweep.core import SweepSpec, check_scheduler, parse_range, read_episodes, run_sweep
    from ..sweep.uncertainty import load_uncertainty

    platform = get_platform(platform_spec)
    check_eta(eta)
    check_criterion(criterion)
    betas = parse_range(beta_spec, "--beta")
    phis = parse_range(phi_spec, "--phi")
    if any(not 0 < b <= 90 for b in betas):
        raise PushsafeError(f"--beta {beta_spec}: every beta0 must be in (0, 90] deg")
    if any(not 0 <= f < 90 for f in phis):
        raise PushsafeError(f"--phi {phi_spec}: every phi0 must be in [0, 90) deg")
    if seed < 0:
        raise PushsafeError(f"--seed {seed}: must be >= 0")
    if Path(out_dir).exists() and not Path(out_dir).is_dir():
        raise PushsafeError(f"--out {out_dir}: exists and is not a folder")
    if samples < 1:
        raise PushsafeError(f"--samples {samples}: must be >= 1")
    if duration is not None:
        check_duration(duration)
    if workers is not None and workers < 1:
        raise PushsafeError(f"--workers {workers}: must be >= 1")
    if not 0 < target < 1:
        raise PushsafeError(f"--target {target:g}: must be in (0, 1)")
    check_scheduler(scheduler)
    unc = load_uncertainty(unc_spec)
    be = make_backend(backend, model=model, duration=duration, batched=batched)
    spec = SweepSpec(
        betas_deg=tuple(betas),
        phis_deg=tuple(phis),
        samples=samples,
        seed=seed,
        backend=backend,
        platform=platform.to_dict(),
        uncertainty=unc.to_dict(),
        options={"model": model} | be.options(),
    )
    be.check(spec)  # e.g. a too short --duration fails here, before any work
    total = len(spec.tasks())
    if total == 0:
        raise PushsafeError("the grid has no point with phi0 < beta0")
    chunk = chunk_size or be.default_chunk
    bar = tqdm(total=total, unit="episode", file=sys.stderr, desc="sweep", dynamic_ncols=True)

    first = [True]

    def progress(done, _total):
        if first[0]:  # episodes already there (--resume) do not count towards the rate
            first[0] = False
            bar.initial = bar.n = done
            bar.refresh()
            return
        bar.update(done - bar.n)

    try:
        run = run_sweep(
            spec, platform, unc, be, out_dir, scheduler, workers, resume, chunk, progress
        )
    finally:
        bar.close()
    table = read_episodes(run.out)
    an = analyse(table, platform, eta, target, model, criterion)
    report = write_report(
        an,
        platform,
        run.out,
        {
            "backend": backend,
            "episodes": table.num_rows,
            "samples": samples,
            "seed": seed,
            "uncertainty": unc.source,
            "model": model,
            "rotors": criterion,
        },
    )
    click.echo(
        f"sweep: {run.ran} episodes run, {run.skipped} already done, "
        f"{run.episodes_per_second:.1f} episodes/s ({scheduler})"
    )
    measured = report.read_text().split("## What the sweep measured", 1)[1]
    for line in measured.split("\n\n|", 1)[0].splitlines():
        if line.startswith("- "):
            click.echo(line)
    click.echo(f"Wrote {run.out}/episodes/*.parquet, analysis.json, report.md and figures")


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [sweep]
