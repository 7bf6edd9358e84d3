"""The paper's Fig. "plots" for one simulated episode."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ._mpl import pyplot, save

if TYPE_CHECKING:  # pragma: no cover
    from ..sim.result import Episode

__all__ = ["episode_figure"]


def episode_figure(ep: Episode, path: str | Path) -> list[Path]:
    """The paper's Fig. "plots" for one episode: roll and force over time, and rotor thrusts.

    Top: measured roll against its reference. Middle: the force the board's
    F/T sensor measures along the normal against the statics' ``f_e``.
    Bottom: every rotor's thrust against the ``consistent`` prediction and
    the limits. The hold window over which the steady state is judged is shaded.
    """
    from ..sim.result import HOLD_WINDOW

    plt = pyplot()
    s = ep.series
    t = s.time
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.5), sharex=True)
    hold0 = t[-1] - HOLD_WINDOW if ep.f_e_measured is not None else None
    for k, ax in enumerate(axes):
        if hold0 is not None:
            lab = "hold window" if k == 0 else None
            ax.axvspan(hold0, t[-1], color="0.9", zorder=0, label=lab)
        ax.grid(True, alpha=0.3)
    sign = -1.0 if ep.beta_deg < 0 else 1.0
    ax = axes[0]
    ax.plot(t, sign * s.roll_deg, color="C0", lw=1.5, label="roll, measured")
    ax.plot(t, sign * s.roll_reference_deg, "--", color="k", lw=1.0, label="roll reference")
    ax.set_ylabel("roll (deg)")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(
        f"beta0 = {ep.beta_deg:g} deg, phi0 = {ep.phi_deg:g} deg: {ep.outcome.value}", fontsize=11
    )
    ax = axes[1]
    ax.plot(t, s.f_e, color="C3", lw=1.5, label="f_e, F/T sensor")
    ax.axhline(ep.f_e_predicted, ls="--", color="k", lw=1.0, label="f_e, statics")
    ax.set_ylabel("normal force (N)")
    ax.legend(loc="lower right", fontsize=8)
    ax = axes[2]
    for i in range(s.thrust.shape[1]):
        c = f"C{i % 10}"
        # rotors with equal thrust overlap: the later ones are drawn thinner
        lw = max(2.6 - 0.5 * i, 0.8)
        ax.plot(t, s.thrust[:, i], color=c, lw=lw, label=f"rotor {i + 1}")
        ax.axhline(ep.rotor_thrust_predicted[i], color=c, ls=":", lw=1.0)
    limits = ""
    if ep.saturated_rotors:  # otherwise the limits would squash the steady state
        limits = "; solid black: T_min, T_max"
        for key in ("t_max_N", "t_min_N"):
            v = ep.details[key]  # one limit, or each rotor's own ceiling
            for y in sorted(set(v)) if isinstance(v, (list, tuple)) else (v,):
                ax.axhline(y, color="k", lw=1.2, alpha=0.6)
    ax.set_ylabel("rotor thrust (N)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="lower right", fontsize=8, ncol=min(4, s.thrust.shape[1]))
    ax.text(
        0.01,
        0.95,
        "dotted: consistent allocation" + limits,
        transform=ax.transAxes,
        fontsize=8,
        va="top",
    )
    fig.tight_layout()
    return save(fig, path)
