"""The figure of ``pushsafe learn``: what was learned, how well it fits, what it predicts."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._mpl import pyplot, save

__all__ = ["learn_figure"]

_LABELS = {
    "max_per_rotor": "common thrust ceiling T_max (N)",
    "thrust_curve": "thrust curve k (1)",
    "com_offset_y": "CoM offset towards the surface (mm)",
}
_UNITS = {"max_per_rotor": "N", "thrust_curve": "", "com_offset_y": "mm"}


def learn_figure(lv, path: str | Path, predictions: Sequence = ()) -> list[Path]:
    """Six panels.

    Top: the posterior (histogram of the draws, density on the left axis) against the
    prior (line, its density on the right axis) of the common ceiling, the curve and
    the CoM offset, each with its 95 % interval and the belief's value; one legend
    above them. Bottom left: each rotor's own ceiling, mean and 95 % interval, against
    the platform file's. Bottom middle: measured minus predicted command of every flown
    window and rotor, with the posterior's 95 % band (hollow: not used, a failed
    flight's contact), titled with the fit check. Bottom right: each remaining case's
    critical rotor's command, 95 % predictive interval, against its saturation limit,
    coloured by P(failure).
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15.0, 8.4))
    q = lv.quantities()
    scale = {"com_offset_y": 1000.0}
    handles = {}
    for ax, name in zip(axes[0], ("max_per_rotor", "thrust_curve", "com_offset_y"), strict=True):
        k = scale.get(name, 1.0)
        x = lv._column(name) * k
        qq = q[name]
        h = ax.hist(x, bins=50, density=True, color="C0", alpha=0.55)[2][0]
        handles["posterior"] = h
        term = lv.prior.term("thrust_scale" if name == "max_per_rotor" else name)
        unit = _UNITS[name]
        if not term.fixed:
            p_scale = lv.platform.t_max if name == "max_per_rotor" else 1.0
            lo, hi = term.support
            grid = np.linspace(lo, hi, 400)
            dens = np.exp(term.logpdf(grid)) / (p_scale * k)
            ax2 = ax.twinx()
            (line,) = ax2.plot(grid * p_scale * k, dens, color="0.4", lw=1.2)
            handles["prior (right axis)"] = line
            ax2.set_ylim(0, max(float(np.max(dens)) * 1.1, 1e-12))
            ax2.set_ylabel(f"prior density (1/{unit or '1'})", fontsize=8, color="0.4")
            ax2.tick_params(labelsize=7, colors="0.4")
        handles["95 % interval"] = ax.axvspan(qq.low * k, qq.high * k, color="C0", alpha=0.12)
        belief = {
            "max_per_rotor": lv.platform.t_max,
            "thrust_curve": lv.platform.thrust_curve.k,
            "com_offset_y": lv.platform.com_offset,
        }[name]
        handles["platform file"] = ax.axvline(belief * k, color="C3", ls="--", lw=1)
        ax.set_xlabel(_LABELS[name])
        ax.set_ylabel(f"posterior density (1/{unit or '1'})", fontsize=8)
        ax.tick_params(labelsize=7)
        nd = 2 if name == "com_offset_y" else 3
        ax.set_title(
            f"{qq.mean * k:.{nd}f} [{qq.low * k:.{nd}f}, {qq.high * k:.{nd}f}] {unit}: "
            f"{qq.told}".replace(" :", ":"),
            fontsize=9,
        )

    ax = axes[1, 0]
    n = lv.platform.n_rotors
    labels = lv.platform.rotor_labels()
    rows = [q[f"max_rotor_{i}"] for i in range(1, n + 1)]
    ax.errorbar(
        range(n),
        [r.mean for r in rows],
        yerr=[[r.mean - r.low for r in rows], [r.high - r.mean for r in rows]],
        fmt="o",
        color="C0",
        capsize=3,
    )
    ax.axhline(lv.platform.t_max, color="C3", ls="--", lw=1)
    ax.set_xticks(range(n), labels, fontsize=7)
    ax.set_ylabel("rotor's thrust ceiling (N)")
    spread = q["rotor_spread"]
    rho = lv.correlation("max_per_rotor", "thrust_curve")
    ax.set_title(
        f"each rotor's ceiling [95 %] (N); rotor spread {spread.mean:.3f} "
        f"[{spread.low:.3f}, {spread.high:.3f}]\nceiling-curve correlation {rho:+.2f}",
        fontsize=8,
    )

    ax = axes[1, 1]
    fits = lv.window_fits()
    if fits:
        keys = []
        for w in fits:
            key = (w.flight, w.kind, w.t_start)
            if key not in keys:
                keys.append(key)
        n = max(w.rotor for w in fits)
        for w in fits:
            j = keys.index((w.flight, w.kind, w.t_start))
            xpos = j + (w.rotor - (n + 1) / 2) * 0.12
            col = f"C{(w.rotor - 1) % 10}"
            ax.errorbar(
                xpos,
                w.measured - w.predicted,
                yerr=[[w.high - w.predicted], [w.predicted - w.low]],
                fmt="o" if w.kind == "contact" else "^",
                ms=4,
                color=col,
                mfc=col if w.used else "none",
                lw=0.8,
                label=f"rotor {w.rotor}" if j == 0 else None,
            )
        labels = []
        for fi, kind, _t in keys:
            fl = lv.flights[fi]
            labels.append(f"({fl.beta_deg:g},{fl.phi_deg:g}) {kind}")
        ax.set_xticks(range(len(keys)), labels, rotation=60, fontsize=7, ha="right")
        ax.axhline(0, color="0.3", lw=0.8)
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "no window with rotor commands", ha="center", transform=ax.transAxes)
    ax.set_ylabel("measured - predicted command (1)")
    fit = lv.fit()
    verdict = (
        "no window to check"
        if not fit.windows
        else (f"fit {'holds' if fit.ok else 'DOES NOT HOLD'} ({fit.kind})")
    )
    ax.set_title(
        f"flown windows (o contact, ^ hover; hollow: not used); {verdict}",
        fontsize=9,
        color="k" if fit.ok else "C3",
    )

    ax = axes[1, 2]
    ps = [p for p in predictions if p.p_failure is not None]
    if ps:
        cmap = plt.get_cmap("RdYlGn_r")
        for i, p in enumerate(ps):
            col = cmap(p.p_failure)
            ax.errorbar(
                i,
                p.command,
                yerr=[[p.command - p.command_low], [p.command_high - p.command]],
                fmt="o",
                color=col,
                ms=5,
            )
            ax.plot([i - 0.35, i + 0.35], [p.command_limit] * 2, color="k", lw=1)
            ax.annotate(
                f"{p.p_failure:.2f}", (i, p.command_high), fontsize=7, ha="center", va="bottom"
            )
        ax.set_xticks(
            range(len(ps)), [f"({p.beta_deg:g},{p.phi_deg:g})" for p in ps], rotation=60, fontsize=7
        )
        ax.set_ylabel("critical rotor's command (1)")
        ax.set_title(
            "remaining cases: critical rotor's command [95 %], limit (bar), P(failure)",
            fontsize=9,
        )
    else:
        ax.text(0.5, 0.5, "no remaining case", ha="center", transform=ax.transAxes)
        ax.set_axis_off()
    fig.suptitle(
        f"pushsafe learn: {lv.platform.name}, {len(lv.flights)} flown case(s); statics model "
        f"({lv.model}) + learned posterior + simulated headroom; update {lv.seconds:.2f} s",
        fontsize=10,
    )
    fig.legend(
        list(handles.values()), list(handles), loc="upper center", ncol=len(handles),
        fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.965),
    )  # fmt: skip
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return save(fig, path)
