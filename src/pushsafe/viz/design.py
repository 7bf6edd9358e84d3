"""The figure the paper lacks: largest safe and critical contact force against ``beta0``."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..zones import Zone
from ._mpl import pyplot, save
from .model import ZONE_COLORS

if TYPE_CHECKING:  # pragma: no cover
    from ..design import ForceEnvelope

__all__ = ["force_envelope_figure"]

_ORDER = (Zone.SAFE, Zone.CRITICAL, Zone.FAILURE)


def _zone_grid(env: ForceEnvelope, forces: np.ndarray) -> np.ndarray:
    """Zone index (0 safe, 1 critical, 2 failure) of each force at each ``beta0``, by interval."""
    codes = np.full((forces.size, len(env.limits)), 2, dtype=int)
    for j, lim in enumerate(env.limits):
        for k, ivs in enumerate((lim.safe_forces_n, lim.critical_forces_n)):
            for lo, hi in ivs:
                codes[(forces >= lo) & (forces < hi), j] = k
    return codes


def force_envelope_figure(
    env: ForceEnvelope,
    path: str | Path,
    *,
    marks: Sequence[tuple[float, float]] = (),
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Largest safe and critical force (ramp limits) against ``beta0``, over the zones.

    Parameters
    ----------
    env
        The envelope (:func:`pushsafe.design.force_envelope`).
    path
        File name; its suffix is replaced by each of ``formats``.
    marks
        ``(beta_deg, force_n)`` points to mark (the forces asked for).
    """
    from matplotlib.colors import ListedColormap

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    b = np.asarray(env.beta_deg, float)
    fs = np.asarray(env.max_force_safe_n, float)
    fc = np.asarray(env.max_force_critical_n, float)
    top = float(np.nanmax(fc)) * 1.15 if np.isfinite(fc).any() else 1.0
    forces = np.linspace(0.0, top, 300)
    cmap = ListedColormap([ZONE_COLORS[z] for z in _ORDER])
    ax.pcolormesh(
        b, forces, _zone_grid(env, forces), cmap=cmap, vmin=-0.5, vmax=2.5, alpha=0.22,
        shading="nearest", rasterized=True,
    )  # fmt: skip
    ax.plot(b, fs, color=ZONE_COLORS[Zone.SAFE], lw=2.2, label="largest safe force (ramp from 0)")
    ax.plot(b, fc, color=ZONE_COLORS[Zone.CRITICAL], lw=2.2, label="largest critical force")
    for z in _ORDER:
        ax.fill_between([], [], color=ZONE_COLORS[z], alpha=0.3, label=f"{z.value} zone")
    if marks:
        mb, mf = zip(*marks, strict=True)
        ax.plot(mb, mf, "kx", ms=8, mew=2, label="asked for")
    ax.set_xlim(float(b.min()), float(b.max()))
    ax.set_ylim(0, top)
    ax.set_xlabel("surface orientation beta0 (deg)")
    ax.set_ylabel("contact force f_e (N)")
    ax.set_title(
        f"{env.platform}\nmodel = {env.settings.model}, eta = {env.settings.eta:g}, "
        f"rotors = {env.settings.rotors}",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return save(fig, path, formats=formats)
