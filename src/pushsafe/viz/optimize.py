"""Figures of :class:`pushsafe.optimize.OptimizeResult`: the objective over the varied keys,
and each surface's largest force before and after."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..zones import Zone
from ._mpl import pyplot, save
from .model import ZONE_COLORS

if TYPE_CHECKING:  # pragma: no cover
    from ..optimize.result import OptimizeResult

__all__ = ["objective_figure", "surfaces_figure"]

_BEST = "#1f5fa8"
_BASE = "#444444"


def _title(r: OptimizeResult) -> str:
    return f"{r.platform}\n{r.objective_text}\n{r.settings.describe()}"


def _label(r: OptimizeResult, key: str) -> str:
    return f"{key} (file: {'default' if r.baseline[key] is None else f'{r.baseline[key]:g}'})"


def objective_figure(
    r: OptimizeResult, path: str | Path, *, formats: Sequence[str] = ("png", "svg")
) -> list[Path]:
    """The objective over one varied key (a line) or two (a map), optimum and baseline marked.

    One key: the objective from the cross-check grid, each surface's force thin beside it,
    skipped candidates shaded, a plateau shaded. Two keys: a map of the objective, skipped
    candidates blank, the equally good points of a ridge or plateau marked.
    """
    plt = pyplot()
    keys = [v.key for v in r.vary]
    g = r.grid
    if len(keys) == 1:
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        x = g.axes[0]
        for j, b in enumerate(r.betas_deg):
            ax.plot(x, g.forces[:, j], lw=1.4, zorder=2, label=f"beta0 = {b:g} deg")
        # a wide band under the surfaces' lines: the worst surface's line stays visible on it
        ax.plot(
            x,
            g.values,
            color="black",
            lw=6,
            alpha=0.25,
            zorder=1,
            label=f"objective ({r.objective})",
        )
        skipped = np.isnan(g.values)
        if skipped.any():
            ax.fill_between(
                x,
                0,
                1,
                where=skipped,
                transform=ax.get_xaxis_transform(),
                color="#bbbbbb",
                alpha=0.5,
                label="skipped (fails a platform check)",
            )
        if r.plateau is not None:
            lo, hi = r.plateau.extent[keys[0]]
            ax.axvspan(lo, hi, color=ZONE_COLORS[Zone.SAFE], alpha=0.15, label="plateau")
        xb = r.best[keys[0]]
        ax.plot(
            [xb],
            [r.value_n],
            "*",
            color=_BEST,
            ms=16,
            mec="white",
            zorder=5,
            label=f"optimum {xb:.4g}: {r.value_n:.3f} N",
        )
        if r.baseline[keys[0]] is not None:
            x0 = r.baseline[keys[0]]
            ax.axvline(x0, color=_BASE, ls="--", lw=1)
            ax.plot(
                [x0],
                [r.baseline_value_n],
                "X",
                color=_BASE,
                ms=10,
                mec="white",
                zorder=5,
                label=f"the file {x0:.4g}: {r.baseline_value_n:.3f} N",
            )
        ax.set_xlabel(_label(r, keys[0]))
        what = "safe" if r.limit == "safe" else "critical"
        ax.set_ylabel(f"largest ramp-{what} force (N)")
        finite = g.forces[np.isfinite(g.forces)]
        ax.set_ylim(0, float(finite.max()) * 1.08 if finite.size else 1.0)
        ax.set_xlim(float(x[0]), float(x[-1]))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    elif len(keys) == 2:
        fig, ax = plt.subplots(figsize=(7.0, 5.2))
        x, y = g.axes
        vals = np.ma.masked_invalid(g.values.T)
        mesh = ax.pcolormesh(x, y, vals, shading="nearest", cmap="viridis", rasterized=True)
        if np.isfinite(g.values).sum() > 4:
            ax.contour(x, y, vals, levels=8, colors="white", linewidths=0.6, alpha=0.7)
        fig.colorbar(mesh, ax=ax, label=f"objective ({r.objective}), N")
        if r.plateau is not None:
            pts = np.array(r.plateau.samples)
            ax.plot(
                pts[:, 0],
                pts[:, 1],
                "o",
                color="white",
                mec="black",
                ms=5,
                label=f"equally good points found ({len(pts)})",
            )
        ax.plot(
            [r.best[keys[0]]],
            [r.best[keys[1]]],
            "*",
            color="white",
            mec=_BEST,
            ms=18,
            label=f"optimum: {r.value_n:.3f} N",
        )
        if all(r.baseline[k] is not None for k in keys):
            ax.plot(
                [r.baseline[keys[0]]],
                [r.baseline[keys[1]]],
                "X",
                color=_BASE,
                mec="white",
                ms=12,
                label=f"the file: {r.baseline_value_n:.3f} N",
            )
        ax.set_xlabel(_label(r, keys[0]))
        ax.set_ylabel(_label(r, keys[1]))
        ax.legend(fontsize=8, loc="lower right", framealpha=0.85)
    else:
        from ..errors import PushsafeError

        raise PushsafeError(f"the objective figure draws one or two keys, not {len(keys)}")
    ax.set_title(_title(r), fontsize=9)
    return save(fig, path, formats=formats)


def surfaces_figure(
    r: OptimizeResult, path: str | Path, *, formats: Sequence[str] = ("png", "svg")
) -> list[Path]:
    """Each surface's largest ramp force with the file's values and with the optimum."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    n = len(r.per_surface)
    pos = np.arange(n)
    base = [s.baseline_n for s in r.per_surface]
    best = [s.best_n for s in r.per_surface]
    w = 0.38
    b0 = ax.bar(pos - w / 2, base, w, color="#9aa4ae", label="the file's platform")
    b1 = ax.bar(pos + w / 2, best, w, color=_BEST, label="optimised")
    for bars in (b0, b1):
        ax.bar_label(bars, fmt="%.2f", fontsize=8, padding=2)
    ax.axhline(
        r.value_n, color=_BEST, ls=":", lw=1, label=f"objective, optimised: {r.value_n:.3f} N"
    )
    ax.axhline(
        r.baseline_value_n,
        color="#6b747d",
        ls=":",
        lw=1,
        label=f"objective, the file: {r.baseline_value_n:.3f} N",
    )
    ax.set_xticks(pos, [f"beta0 = {s.beta_deg:g} deg" for s in r.per_surface])
    what = "safe" if r.limit == "safe" else "critical"
    ax.set_ylabel(f"largest ramp-{what} force (N)")
    top = max([v for v in base + best if np.isfinite(v)] or [1.0])
    ax.set_ylim(0, top * 1.2)
    ax.legend(fontsize=8, loc="upper left")
    changed = ", ".join(f"{k} = {v:.4g}" for k, v in r.best.items())
    ax.set_title(f"{_title(r)}\noptimised: {changed}", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return save(fig, path, formats=formats)
