"""Figures of an uncertainty sweep: the P(failure) map and P(failure) against lambda."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..zones import Zone, zone_intervals
from ._mpl import pyplot, save

if TYPE_CHECKING:  # pragma: no cover
    from ..platform import Platform
    from ..sweep.analysis import SweepAnalysis

__all__ = ["lambda_figure", "pfail_map_figure"]


def pfail_map_figure(an: SweepAnalysis, platform: Platform, path: str | Path) -> list[Path]:
    """P(failure) over (beta0, phi0) with the zone boundaries of ``an.settings`` over it.

    White cells were not flown (``phi0 >= beta0``, outside the model's domain);
    the legend says so and sits below the axes, off the data.

    Parameters
    ----------
    an
        The analysis (its ``settings`` give the boundaries).
    platform
        The nominal platform.
    path
        The PNG to write.

    Returns
    -------
    list of Path
        The file written.
    """
    from matplotlib.patches import Patch

    plt = pyplot()
    betas = sorted({p.beta_deg for p in an.points})
    phis = sorted({p.phi_deg for p in an.points})
    grid = np.full((len(phis), len(betas)), np.nan)
    for p in an.points:
        grid[phis.index(p.phi_deg), betas.index(p.beta_deg)] = p.p_failure
    fig, ax = plt.subplots(figsize=(7, 5.5))

    def edges(v):
        v = np.asarray(v, float)
        if v.size == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.r_[v[0] - (mid[0] - v[0]), mid, v[-1] + (v[-1] - mid[-1])]

    mesh = ax.pcolormesh(edges(betas), edges(phis), grid, cmap="magma_r", vmin=0, vmax=1)
    fig.colorbar(mesh, ax=ax, label="P(failure)")
    bf = np.linspace(max(min(betas), 0.5), max(betas), 200)
    zis = zone_intervals(platform, np.radians(bf), an.settings)
    for zone, c, lab in (
        (Zone.SAFE, "#1b5e20", "end of safe zone"),
        (Zone.CRITICAL, "#0d47a1", "end of critical zone"),
    ):
        pts = [
            (b, math.degrees(hi))
            for b, zi in zip(bf, zis, strict=True)
            for lo, hi, z in zi.pieces()[:-1]
            if z is zone
        ]
        if pts:
            arr = np.array(pts)
            ax.plot(arr[:, 0], arr[:, 1], ".", ms=2, c=c)
            ax.plot([], [], "o", c=c, label=f"{lab} (eta = {an.settings.eta:g})")
    ax.plot([0, 90], [0, 90], "k-", lw=1, label="phi0 = beta0")
    ax.set(
        xlim=(edges(betas)[0], edges(betas)[-1]),
        ylim=(edges(phis)[0], edges(phis)[-1]),
        xlabel="beta0 (deg)",
        ylabel="phi0 (deg)",
        title=f"Measured P(failure), {platform.name}",
    )
    handles, labels = ax.get_legend_handles_labels()
    if np.isnan(grid).any():
        handles.append(Patch(facecolor="white", edgecolor="0.4"))
        labels.append("white: not flown (phi0 >= beta0)")
    ax.legend(
        handles,
        labels,
        fontsize=7,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.12),
        ncol=2,
        frameon=False,
    )
    return save(fig, path)


def lambda_figure(an: SweepAnalysis, path: str | Path) -> list[Path]:
    """P(failure) against lambda in the critical zone, with the logistic fit.

    Returns
    -------
    list of Path
        The file written, or none when no grid point lies in the critical zone.
    """
    from ..estimates import INTERVAL, interval95

    crit = [p for p in an.points if p.zone is Zone.CRITICAL and p.risk is not None]
    if not crit:
        return []
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    lam = np.array([p.risk for p in crit])
    pf = np.array([p.p_failure for p in crit])
    ci = np.array([interval95(p.failures, p.n) for p in crit])
    ax.errorbar(
        lam,
        pf,
        yerr=[pf - ci[:, 0], ci[:, 1] - pf],
        fmt="o",
        ms=3,
        alpha=0.6,
        label=f"grid points (95 % {INTERVAL})",
    )
    if an.logistic is not None:
        a, b = an.logistic
        x = np.linspace(0, 1, 200)
        ax.plot(x, 1 / (1 + np.exp(-(a + b * x))), "r-", label="logistic fit")
    for v, lab in ((an.lambda_5, "5 %"), (an.lambda_50, "50 %")):
        if v is not None and 0 <= v <= 1.2:
            ax.axvline(v, ls="--", c="grey", lw=1)
            ax.text(v, 0.95, f" {lab}: {v:.2f}", fontsize=8)
    ax.axvline(0.5, ls=":", c="k", lw=1)
    ax.set(
        xlim=(0, 1.05),
        ylim=(-0.02, 1.02),
        xlabel="risk lambda",
        ylabel="P(failure)",
        title=f"Critical zone (eta = {an.settings.eta:g})",
    )
    ax.legend(fontsize=8, loc="center left")
    return save(fig, path)
