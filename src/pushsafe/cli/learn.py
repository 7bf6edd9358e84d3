"""CLI command ``learn``: the vehicle from its own flights, and what it says of the cases left.

A thin command: read the flights, measure (or read back) the control
headroom, one call to :func:`pushsafe.learn.learn`, predict, print, write.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click

from .._util import replacing_dir
from ..errors import PushsafeError, require
from ..logs.align import parse_offset
from ._options import (
    cases_option,
    echo_json,
    format_option,
    get_platform,
    load_cases,
    platform_option,
    prepare_out_dir,
)

__all__ = ["COMMANDS", "learn"]


def _headroom(text: str, platform, cases, show: bool):
    """``--headroom auto`` (measured in the simulator, cached) or a number."""
    from ..learn import Headroom, measure_headroom

    if text.strip().lower() != "auto":
        try:
            h = float(text)
        except ValueError:
            raise PushsafeError(
                f"headroom = {text!r}: 'auto' or a share of T_max in [0, 0.5)", param="headroom"
            ) from None
        return Headroom.given(h)
    try:
        require("mujoco", "sim")
    except PushsafeError:
        raise PushsafeError(
            "headroom = auto measures it in the simulator, which needs the sim extra "
            "(pip install 'pushsafe[sim]'); or give it as a number, e.g. --headroom 0.06",
            param="headroom",
        ) from None

    def progress(b, f, hit):
        if show and not hit:
            click.echo(f"  measuring the control headroom at ({b:g}, {f:g}) ...", err=True)

    return measure_headroom(platform, cases, on_case=progress)


def _cases(flights: str, cases_spec: str):
    """The cases of ``--cases``; unless it was given, a campaign folder's own (its
    ``campaign.csv``: every case it planned)."""
    from ..planning import read_cases

    given = click.get_current_context().get_parameter_source("cases_spec")
    folder = Path(flights)
    if given is click.core.ParameterSource.DEFAULT and (folder / "campaign.csv").is_file():
        return read_cases(folder / "campaign.csv")
    return load_cases(cases_spec)


@click.command()
@click.argument("flights", metavar="FLIGHTS")
@platform_option
@cases_option
@click.option(
    "--prior",
    "prior_spec",
    default=None,
    metavar="FILE.toml",
    help="Replace quantities of the stated default prior (see docs/learning.md).",
)
@click.option(
    "--headroom",
    "headroom_text",
    default="auto",
    show_default=True,
    metavar="auto|H",
    help="Control headroom (share of T_max): measured in the simulator per case and cached, "
    "or one number for every case.",
)
@click.option(
    "--model",
    type=click.Choice(("consistent", "paper")),
    default="consistent",
    show_default=True,
    help="Per-rotor model of the statics.",
)
@click.option(
    "--uncertainty",
    "unc_spec",
    default=None,
    metavar="FILE.toml",
    help="Base of learned-uncertainty.toml: every quantity not learned is taken from it "
    "(default: the shipped default).",
)
@click.option(
    "--offset",
    "offset_text",
    default="auto",
    show_default=True,
    metavar="S|auto|onset",
    help="Seconds added to the attitude/ULog times to reach the wrench clock (as validate); a "
    "manifest's offset column overrides it per flight.",
)
@click.option(
    "--normal-axis",
    type=click.Choice(("x", "y", "z", "-x", "-y", "-z")),
    default="z",
    show_default=True,
    help="Axis of the F/T sensor along the surface normal, into the surface.",
)
@click.option(
    "--simulate",
    is_flag=True,
    help="Also each remaining case's simulated P(failure) under the learned uncertainty "
    "(needs the sim extra; slow).",
)
@click.option("--samples", type=int, default=50, show_default=True, help="Episodes per case.")
@click.option(
    "--charge",
    type=float,
    default=None,
    metavar="C",
    help="Battery charge (1 full, 0 empty) the predictions are for, where the flights carry "
    "their charges (default: the lowest flown).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the sampler.")
@click.option(
    "--out",
    "out_dir",
    default=None,
    metavar="DIR",
    help="Folder for the files (a used DIR: what an earlier run wrote there is replaced as a "
    "whole).",
)
@click.option("--no-figure", is_flag=True, help="Skip learn.png.")
@format_option(("table", "json"))
def learn(
    flights,
    platform_spec,
    cases_spec,
    prior_spec,
    headroom_text,
    model,
    unc_spec,
    offset_text,
    normal_axis,
    simulate,
    samples,
    charge,
    seed,
    out_dir,
    no_figure,
    fmt,
):
    """Learn the vehicle's thrust ceiling, curve and CoM offset from its flights; predict the rest.

    FLIGHTS is a campaign folder (pushsafe campaign --out), the rig's
    outcomes.csv, or a CSV manifest beta_deg,phi_deg,outcome with optional
    reason, wrench, attitude, motors and logs columns. The rotor commands of
    the quasi-static and hover windows and the outcomes give a posterior over
    the ceiling, the curve, the CoM offset and the noise; every remaining case
    of --cases (default: a campaign folder's own cases, else the paper's) gets its
    largest rotor command [95 %] and P(failure).
    """
    from ..learn import LearnedVehicle, WindowSettings, load_prior, read_flights
    from ..learn import learn as run_learn
    from ..logs.options import SensorMapping
    from ..sampling import load_uncertainty

    offset = parse_offset(offset_text)  # checked before any file is read
    platform = get_platform(platform_spec)
    prior = load_prior(prior_spec, platform)
    base = None if unc_spec is None else load_uncertainty(unc_spec)
    flown = read_flights(flights)
    flown_cases = {(f.case.beta_deg, f.case.phi_deg) for f in flown}
    remaining = [
        c for c in _cases(flights, cases_spec) if (c.beta_deg, c.phi_deg) not in flown_cases
    ]
    if samples < 1:
        raise PushsafeError(f"samples = {samples}: must be >= 1", param="samples")
    if charge is not None and not 0.0 <= charge <= 1.0:
        raise PushsafeError(f"charge = {charge:g}: must be in [0, 1] (1 full)", param="charge")
    if out_dir is not None:
        prepare_out_dir(out_dir)  # checked before any work
    show = sys.stderr.isatty()
    every = sorted(flown_cases | {(c.beta_deg, c.phi_deg) for c in remaining})
    headroom = _headroom(headroom_text, platform, every, show)
    settings = WindowSettings(mapping=SensorMapping(normal_axis=normal_axis), offset=offset)
    lv: LearnedVehicle = run_learn(
        flown, platform, prior, headroom=headroom, model=model, settings=settings, seed=seed
    )
    if charge is not None and lv.charge is None:
        raise PushsafeError(
            f"charge = {charge:g}: no flight carries its battery's charge (a campaign.csv or "
            "manifest charge column), so the ceiling is the flights' own and --charge has "
            "nothing to act on",
            param="charge",
        )
    preds = lv.predict(remaining, charge=charge)
    simulated = None
    if simulate:
        from ._interrupt import interrupted_exits

        with interrupted_exits():
            simulated = _simulated(lv, remaining, base, samples, seed)
    files = {}
    if out_dir is not None:
        with replacing_dir(out_dir) as out:  # a used --out is replaced as a whole
            files = lv.write(out, preds, base=base, figure=not no_figure)
    if fmt == "json":
        d = lv.to_dict(preds)
        if simulated is not None:
            d["p_failure_simulated"] = [e.to_dict() for e in simulated]
        d["files"] = {k: str(v) for k, v in files.items()}
        echo_json(d)
        return
    click.echo(lv.to_table(preds))
    if simulated is not None:
        click.echo("")
        click.echo("Simulated with learned.toml and the learned uncertainty (sim backend):")
        for e in simulated:
            click.echo(f"  ({e.beta_deg:g}, {e.phi_deg:g})  P(failure) {e.interval_text(3)}")
        if simulated:
            click.echo(f"  {simulated[0].model_text()}; 95 % Jeffreys intervals")
    if files:
        click.echo(f"wrote {', '.join(str(p) for p in files.values())}")


def _simulated(lv, cases, base, samples: int, seed: int):
    """The one estimator's P(failure) at each case in the domain (learned platform, uncertainty)."""
    from ..statics import domain
    from ..sweep.estimate import estimate_failures

    require("mujoco", "sim")
    pts = [
        (c.beta_deg, c.phi_deg)
        for c in cases
        if bool(domain(math.radians(c.beta_deg), math.radians(c.phi_deg))[3])
    ]
    if not pts:
        return []
    return estimate_failures(
        lv.to_platform(), pts, lv.to_uncertainty(base), backend="sim", samples=samples, seed=seed
    )


#: The commands this module adds to the ``pushsafe`` group.
COMMANDS = [learn]
