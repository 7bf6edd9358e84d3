"""The calibration figure: prior and posterior of each quantity, per-case P(failure)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._mpl import pyplot, save

__all__ = ["calibration_figure"]


def calibration_figure(cal, path: str | Path) -> list[Path]:
    """Left: each calibrated quantity's prior and posterior density on the grid.

    Right: per flown case, P(failure) under the prior (95 % Jeffreys) and the
    posterior (95 %, with the Monte-Carlo uncertainty of the case's episodes),
    the real outcome marked (red: failed; a case flown more than once is
    labelled with its failed/flown count). The model behind the numbers is in
    the title.
    """
    plt = pyplot()
    names = list(cal.grid)
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(5.0 * (len(names) + 1), 4.2))
    for ax, name in zip(axes[:-1], names, strict=True):
        g = cal.grid[name]
        x = np.asarray(g["x"])
        dx = float(x[1] - x[0]) if len(x) > 1 else 1.0
        ax.plot(x, np.asarray(g["prior"]) / dx, color="0.5", label="prior")
        ax.plot(x, np.asarray(g["posterior"]) / dx, color="C0", label="posterior")
        p = cal.params[name]
        ax.axvspan(p["low"], p["high"], color="C0", alpha=0.15, label="95 % credible")
        ax.set_xlabel(name)
        ax.set_ylabel("density")
        ax.legend(fontsize=8)
    ax = axes[-1]
    cs = cal.cases
    idx = np.arange(len(cs))
    for off, key, lo, hi, col, lab in (
        (-0.15, "p_failure_prior", "prior_low", "prior_high", "0.5", "prior (Jeffreys)"),
        (
            0.15,
            "p_failure_posterior",
            "posterior_low",
            "posterior_high",
            "C0",
            "posterior (with Monte-Carlo uncertainty)",
        ),
    ):
        v = np.array([c[key] for c in cs])
        err = np.array([[c[key] - c[lo] for c in cs], [c[hi] - c[key] for c in cs]])
        ax.errorbar(idx + off, v, yerr=np.maximum(err, 0), fmt="o", color=col, label=lab, ms=4)
    for i, c in enumerate(cs):
        if c.get("flights_failed", c["outcome"] == "failed"):
            ax.axvspan(i - 0.45, i + 0.45, color="C3", alpha=0.15)

    def label(c) -> str:
        flown = c.get("flights", 1)
        extra = f"\n{c['flights_failed']}/{flown} failed" if flown > 1 else ""
        return f"({c['beta_deg']:g},{c['phi_deg']:g}){extra}"

    ax.set_xticks(idx, [label(c) for c in cs], rotation=45)
    ax.set_ylabel("P(failure)")
    ax.set_ylim(0, 1)
    ax.set_title("flown cases (red band: real failure)", fontsize=9)
    ax.legend(fontsize=8)
    fig.suptitle(f"Calibration: {cal.model}", fontsize=9)
    fig.tight_layout()
    return save(fig, path)
