"""CLI command ``sweep``: P(failure) over (beta0, phi0) under uncertainty."""

from __future__ import annotations

import shlex
import sys

import click

from ..platform import load_platform
from ..sweep.backends import BACKENDS, make_backend
from ..sweep.schedulers import WORKERS_PER_CORE
from ._options import model_options, platform_option

__all__ = ["COMMANDS", "controller_option", "sweep", "workers_option"]


def workers_option(f):
    """``--workers``, as every command that flies episodes takes it (the bound in its help)."""
    return click.option(
        "--workers",
        type=int,
        default=None,
        help=f"Worker processes (default: all cores; at most {WORKERS_PER_CORE} per core, and "
        "never more than there are chunks of episodes to run).",
    )(f)


def controller_option(f):
    """``--controller``, as every command that flies episodes takes it (the registry's names)."""
    from ..sim.controllers import CONTROLLERS, DEFAULT_CONTROLLER

    return click.option(
        "--controller",
        default=DEFAULT_CONTROLLER,
        show_default=True,
        metavar="NAME",
        help="The controller that flies each push: "
        + "; ".join(f"'{e.name}' {e.summary}" for e in CONTROLLERS.values())
        + "; or MODULE:NAME, a Controller class to import (see docs/simulation.md).",
    )(f)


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
@click.option(
    "--seed", type=int, default=0, show_default=True, help="Seed of every episode's draws, >= 0."
)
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
    help="Sim backend: step many episodes together (same results, faster; a controller "
    "without a batched form flies one by one).",
)
@controller_option
@click.option(
    "--scheduler",
    default="local",
    show_default=True,
    metavar="local|dask-local|tcp://HOST:PORT",
    help="Where chunks run: this machine's cores, a local Dask cluster, or a Dask scheduler.",
)
@workers_option
@click.option(
    "--chunk",
    "chunk_size",
    type=int,
    default=None,
    help="Episodes per chunk, >= 1, written as one Parquet file (default: the backend's).",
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
@click.option(
    "--out",
    "out_dir",
    default="pushsafe-sweep",
    show_default=True,
    metavar="DIR",
    help="The sweep's folder (episodes, sweep.json, report.md, figures).",
)
@click.option(
    "--progress/--no-progress",
    default=None,
    help="Show a progress bar on stderr (default: when stderr is a terminal).",
)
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
    controller,
    scheduler,
    workers,
    chunk_size,
    target,
    resume,
    out_dir,
    progress,
    platform_spec,
    zone_settings,
):
    """Fly many simulated pushes per grid point and map P(failure) beside the zones.

    Episodes are stored as each chunk finishes (16 sim episodes, a few seconds of a
    core; 256 static ones). Ctrl-C stops the sweep at once and keeps every finished
    chunk; the line it prints gives the command that resumes it. A sweep that fails
    or is stopped before any episode is stored leaves no new folder.
    """
    from ..sampling import load_uncertainty
    from ..sweep.analysis import run_and_report
    from ..sweep.runner import SweepInterrupted
    from ..sweep.spec import SweepSpec

    platform, unc = load_platform(platform_spec), load_uncertainty(unc_spec)
    model = zone_settings.model
    be = _backend(backend, controller, model=model, duration=duration, batched=batched)
    spec = SweepSpec.build(
        betas=beta_spec, phis=phi_spec, samples=samples, seed=seed, platform=platform,
        uncertainty=unc, backend=be, model=model,
    )  # fmt: skip
    bar = _Bar(sys.stderr.isatty() if progress is None else progress)
    try:
        report = run_and_report(
            spec, platform, unc, be, out_dir, settings=zone_settings, target=target,
            scheduler=scheduler, workers=workers, resume=resume, chunk_size=chunk_size,
            progress=bar,
        )  # fmt: skip
    except SweepInterrupted as stop:
        bar.close()
        again = _resume_command(click.get_current_context())
        if stop.stored:
            text = f"{stop.stored} of {stop.total} episodes stored in {stop.out}; resume with"
        else:  # nothing finished: a folder the sweep made is gone again
            text = f"0 of {stop.total} episodes finished, nothing kept; run again with"
            again = again.removesuffix(" --resume")
        click.echo(f"pushsafe: interrupted: {text}: {again}", err=True)
        raise click.exceptions.Exit(130) from None
    finally:
        bar.close()
    for line in report.summary_lines():
        click.echo(line)


def _backend(name: str, controller: str, **settings):
    """``--backend`` built with ``--controller`` (which only the sim backend flies)."""
    from ..errors import PushsafeError
    from ..sim.controllers import DEFAULT_CONTROLLER

    if name != "sim" and controller != DEFAULT_CONTROLLER:
        raise PushsafeError(
            f"--controller {controller}: only the sim backend flies a controller "
            f"(--backend {name} has none); leave --controller out or use --backend sim"
        )
    be = make_backend(name, controller=controller, **settings)
    if name == "sim" and settings.get("batched") and not be.flies_batched:
        click.echo(
            f"pushsafe sweep: controller {controller!r} has no batched form; its episodes "
            "are flown one by one (the same rows, slower)",
            err=True,
        )
    return be


class _Bar:
    """The progress callback: a tqdm bar on stderr, opened at the first report (after
    every check passed), or nothing when ``enabled`` is false."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.bar = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.bar is None:  # episodes already there (resume) do not count towards the rate
            from tqdm import tqdm

            self.bar = tqdm(
                total=total, initial=done, unit="episode", file=sys.stderr, desc="sweep",
                dynamic_ncols=True,
            )  # fmt: skip
            return
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _resume_command(ctx: click.Context) -> str:
    """The command line that resumes this sweep: every option given, ``--out`` and ``--resume``."""
    words = [ctx.command_path]
    for p in ctx.command.params:
        if not isinstance(p, click.Option) or p.name in ("resume", "progress"):
            continue
        value = ctx.params.get(p.name)
        given = ctx.get_parameter_source(p.name) is not click.core.ParameterSource.DEFAULT
        if not (given or p.name == "out_dir") or value is None:
            continue
        if p.is_flag and p.secondary_opts:
            words.append(p.opts[0] if value else p.secondary_opts[0])
        else:
            words += [max(p.opts, key=len), str(value)]
    return shlex.join([*words[0].split(), *words[1:], "--resume"])


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [sweep]
