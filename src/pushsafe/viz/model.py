"""Figures of the static model: Fig. "fe", Fig. "zones", Fig. "evaluation", the envelope map.

Every function takes the model's objects, computes nothing new beyond
calling the pure model, and writes PNG (and SVG when the path list asks for
it). matplotlib runs with the non-interactive Agg backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..outcomes import Outcome
from ..planning import Plan, Status
from ..platform import Platform
from ..statics import equilibrium
from ..zones import (
    CODE_CRITICAL,
    CODE_FAILURE,
    CODE_SAFE,
    TableZones,
    Zone,
    ZoneSettings,
    checked_rotors,
    classify,
    zone_intervals,
    zone_settings,
)
from ._mpl import PRINT_WIDTH_IN, pyplot, save

__all__ = [
    "case_state",
    "DEFAULT_BETAS_DEG",
    "envelope_figure",
    "evaluation_figure",
    "fe_figure",
    "STATE_STYLES",
    "ZONE_COLORS",
    "zones_figure",
]


ZONE_COLORS = {
    Zone.SAFE: "#4caf50",
    Zone.CRITICAL: "#ff9800",
    Zone.FAILURE: "#e53935",
    Zone.OUT_OF_DOMAIN: "#9e9e9e",
}
DEFAULT_BETAS_DEG = (10, 30, 60, 80, 90)
#: Panel (b) of Fig. "evaluation": a critical case's state, in colours unlike the zones'.
STATE_STYLES = {
    "flown: success": {"color": "#1e88e5"},
    "aborted (guard)": {"color": "#8e24aa"},
    "failed": {"color": "#212121"},
    "to run": {"color": "#ffffff"},
    "not run (stopped)": {"color": "#d9d9d9", "hatch": "//"},
    "held back (predicted P(failure))": {"color": "#ffe0b2", "hatch": ".."},
}


def _title(platform: Platform, s: ZoneSettings) -> str:
    return f"{platform.name}, model = {s.model}, eta = {s.eta:g}, rotors = {s.rotors}"


def case_state(pc) -> str:
    """Where a planned case stands, as panel (b) of Fig. "evaluation" says it (a
    :data:`STATE_STYLES` key)."""
    if pc.status is Status.DONE:
        if pc.outcome is Outcome.ABORTED:
            return "aborted (guard)"
        return "failed" if pc.outcome is Outcome.FAILED else "flown: success"
    if pc.status is Status.NOT_RUN_PREDICTED:
        return "held back (predicted P(failure))"
    return "to run" if pc.status is Status.TO_RUN else "not run (stopped)"


def fe_figure(
    platform: Platform,
    path: str | Path,
    *,
    betas_deg: Sequence[float] = DEFAULT_BETAS_DEG,
    svg: bool = True,
) -> list[Path]:
    """Fig. "fe": ``f_e`` and ``T_sum`` against ``phi0`` for several ``beta0``."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(PRINT_WIDTH_IN, 3.3), layout="constrained")
    for b in betas_deg:
        phi = np.linspace(0, math.radians(b), 400, endpoint=False)
        eq = equilibrium(platform, np.full_like(phi, math.radians(b)), phi)
        keep = eq.t_sum < 4 * platform.n_rotors * platform.t_max
        ax1.plot(np.degrees(phi[keep]), eq.f_e[keep], label=f"beta0 = {b:g} deg")
        ax2.plot(np.degrees(phi[keep]), eq.t_sum[keep], label=f"beta0 = {b:g} deg")
    ax2.axhline(platform.n_rotors * platform.t_max, ls="--", c="k", lw=1, label="n * T_max")
    ax1.set(xlabel="phi0 (deg)", ylabel="f_e (N)", title="Contact force f_e")
    ax2.set(xlabel="phi0 (deg)", ylabel="T_sum (N)", title="Total thrust T_sum")
    ax1.set_ylim(top=4 * platform.total_weight)
    ax2.set_ylim(top=2.5 * platform.n_rotors * platform.t_max)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
        ax.tick_params(labelsize=8)
        ax.title.set_fontsize(9)
        ax.xaxis.label.set_fontsize(8.5)
        ax.yaxis.label.set_fontsize(8.5)
    ax2.legend(fontsize=7.5)
    fig.suptitle(platform.name, fontsize=9)
    return save(fig, path, formats=("png", "svg") if svg else ("png",))


def zones_figure(
    platform: Platform,
    path: str | Path,
    *,
    settings: ZoneSettings | None = None,
    betas_deg: Sequence[float] = DEFAULT_BETAS_DEG,
    svg: bool = True,
) -> list[Path]:
    """Fig. "zones": every rotor's thrust against ``phi0`` with the zones of ``settings``
    (default :class:`~pushsafe.zones.ZoneSettings`) shaded; rotors not checked dotted."""
    settings = zone_settings(settings)
    eta = settings.eta
    plt = pyplot()
    n = len(betas_deg)
    # at most three panels a row, so that the figure prints readably on one page's width
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(PRINT_WIDTH_IN, 2.3 * rows + 0.7), sharey=True, squeeze=False
    )
    flat = [ax for row in axes for ax in row]
    idx = set(checked_rotors(platform, settings.rotors).tolist())
    labels = platform.rotor_labels()
    for ax, b in zip(flat, betas_deg, strict=False):
        zi = zone_intervals(platform, math.radians(b), settings)
        for lo, hi, z in zi.pieces():
            ax.axvspan(math.degrees(lo), math.degrees(hi), color=ZONE_COLORS[z], alpha=0.18, lw=0)
        phi = np.linspace(0, math.radians(b), 500, endpoint=False)
        eq = equilibrium(platform, np.full_like(phi, math.radians(b)), phi, settings.model)
        curves: list[tuple[np.ndarray, list[int]]] = []  # coincident rotors share one curve
        for i in range(platform.n_rotors):
            t = eq.thrust[:, i]
            same = [c for c in curves if np.allclose(t, c[0], equal_nan=True)]
            if same:
                same[0][1].append(i)
            else:
                curves.append((t, [i]))
        for t, members in curves:
            style = "-" if any(i in idx for i in members) else ":"
            name = "rotor " if len(members) == 1 else "rotors "
            name += ", ".join(labels[i] for i in members)
            ax.plot(np.degrees(phi), t, style, lw=1.6, label=name)
        ax.axhline(eta * platform.t_max, ls="--", c="k", lw=1)
        ax.axhline(platform.t_max, ls="--", c="r", lw=1)
        ax.set(title=f"beta0 = {b:g} deg", xlabel="phi0 (deg)", xlim=(0, b))
        ax.set_ylim(0, 1.35 * platform.t_max)
        ax.grid(alpha=0.3)
    for row in axes:
        row[0].set_ylabel("rotor thrust (N)")
    for ax in flat:
        ax.tick_params(labelsize=8, labelleft=True)
        ax.title.set_fontsize(9)
        ax.xaxis.label.set_fontsize(8)
        ax.yaxis.label.set_fontsize(8)
    flat[0].text(0.02, eta * platform.t_max, " eta T_max", va="bottom", fontsize=8)
    flat[0].text(0.02, platform.t_max, " T_max", va="bottom", fontsize=8, color="r")
    handles, lbls = flat[n - 1].get_legend_handles_labels()
    from matplotlib.patches import Patch

    handles += [
        Patch(color=ZONE_COLORS[z], alpha=0.4) for z in (Zone.SAFE, Zone.CRITICAL, Zone.FAILURE)
    ]
    lbls += ["safe", "critical", "failure"]
    spare = flat[n:]
    for ax in spare:
        ax.set_axis_off()
    if spare:  # the legend in the first empty panel
        spare[0].legend(handles, lbls, loc="center", fontsize=8, frameon=False)
    else:
        fig.legend(handles, lbls, loc="lower center", ncol=3, fontsize=8, frameon=False)
    dotted = len(idx) < platform.n_rotors
    fig.suptitle(
        _title(platform, settings) + ("\n(dotted: rotors not checked)" if dotted else ""),
        fontsize=8,
    )
    fig.tight_layout(rect=(0, 0 if spare else 0.1, 1, 0.97 if not dotted else 0.94))
    return save(fig, path, formats=("png", "svg") if svg else ("png",))


def evaluation_figure(plan: Plan, path: str | Path, *, svg: bool = True) -> list[Path]:
    """Fig. "evaluation": (a) planned cases coloured by zone, (b) risk of the critical cases.

    Done cases are marked by outcome (circle success, cross failed), cases not
    run are hollow.
    """
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(
        1,
        2,
        figsize=(PRINT_WIDTH_IN, 4.4),
        gridspec_kw={"width_ratios": [1, 1]},
        layout="constrained",
    )
    for pc in plan.cases:
        color = ZONE_COLORS[pc.zone]
        b, f = pc.case.beta_deg, pc.case.phi_deg
        if pc.status is Status.DONE:
            marker = {Outcome.SUCCESS: "o", Outcome.ABORTED: "v"}.get(pc.outcome, "X")
            ax1.scatter(b, f, s=110, c=color, marker=marker, edgecolors="k", zorder=3)
        elif pc.status is Status.TO_RUN:
            ax1.scatter(b, f, s=90, c=color, marker="s", edgecolors="k", zorder=3)
        else:
            ax1.scatter(b, f, s=90, facecolors="none", edgecolors=color, lw=2, zorder=3)
        if pc.order is not None:
            ax1.annotate(
                str(pc.order), (b, f), xytext=(6, 6), textcoords="offset points", fontsize=8
            )
    from matplotlib.lines import Line2D

    legend = [
        Line2D([], [], ls="", marker="s", color=ZONE_COLORS[z], markeredgecolor="k", label=z.value)
        for z in (Zone.SAFE, Zone.CRITICAL, Zone.FAILURE, Zone.OUT_OF_DOMAIN)
    ] + [
        Line2D([], [], ls="", marker="o", color="w", markeredgecolor="k", label="done: success"),
        Line2D([], [], ls="", marker="X", color="w", markeredgecolor="k", label="done: failed"),
        *(
            [Line2D([], [], ls="", marker="v", color="w", markeredgecolor="k", label="aborted")]
            if any(pc.outcome is Outcome.ABORTED for pc in plan.cases)
            else []
        ),
        Line2D([], [], ls="", marker="o", color="w", markeredgecolor="grey", label="not run"),
    ]
    ax1.legend(
        handles=legend,
        fontsize=7.5,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.16),
        ncol=3,
        frameon=False,
        handletextpad=0.2,
        columnspacing=0.8,
    )
    top = max([pc.case.phi_deg for pc in plan.cases] + [5.0])
    ax1.set(
        xlabel="beta0 (deg)",
        ylabel="phi0 (deg)",
        title="(a) planned cases (number: order)",
        xlim=(0, 95),
        ylim=(0, 1.15 * top + 1),
    )
    ax1.grid(alpha=0.3)
    crit = sorted((pc for pc in plan.cases if pc.risk is not None), key=lambda c: c.risk)
    ys = np.arange(len(crit))
    from matplotlib.patches import Patch

    # panel (b) shows where each critical case stands, in colours of its own (not the zones')
    state = case_state
    if crit:
        for y, pc in zip(ys, crit, strict=True):
            st = STATE_STYLES[state(pc)]
            ax2.barh(y, pc.risk, color=st["color"], hatch=st.get("hatch"), edgecolor="k")
            ax2.text(
                pc.risk + 0.015,
                y,
                f"{pc.risk:.2f}",
                va="center",
                fontsize=8,
                bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.5},
                zorder=4,
            )
        ax2.set_yticks(ys, [pc.case.label() for pc in crit], fontsize=8)
    else:
        ax2.set_yticks([])
        ax2.text(0.55, 0.5, "no critical cases", ha="center", va="center", fontsize=9)
    line = ax2.axvline(0.5, ls="--", c="k", lw=1, zorder=1)
    shown = [k for k in STATE_STYLES if any(state(pc) == k for pc in crit)]
    handles = [
        Patch(facecolor=STATE_STYLES[k]["color"], hatch=STATE_STYLES[k].get("hatch"), edgecolor="k")
        for k in shown
    ] + [line]
    ax2.legend(
        handles,
        shown + ["lambda = 0.5 (paper's advice)"],
        fontsize=7.5,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.16),
        ncol=2,
        frameon=False,
        handletextpad=0.4,
        columnspacing=0.8,
    )
    ax2.set(xlim=(0, 1.15), xlabel="risk lambda", title="(b) critical cases, bottom to top")
    for ax in (ax1, ax2):
        ax.tick_params(labelsize=8)
        ax.title.set_fontsize(9)
        ax.xaxis.label.set_fontsize(8.5)
        ax.yaxis.label.set_fontsize(8.5)
    fig.suptitle(plan.zones_description, fontsize=8)
    return save(fig, path, formats=("png", "svg") if svg else ("png",))


def envelope_figure(
    platform: Platform,
    path: str | Path,
    *,
    settings: ZoneSettings | None = None,
    table: TableZones | None = None,
    n: int = 400,
    svg: bool = True,
) -> list[Path]:
    """The whole ``(beta0, phi0)`` envelope: zone map and exact boundary curves.

    The zones are those of ``settings`` (default :class:`~pushsafe.zones.ZoneSettings`);
    Table 1's points are overlaid when ``table`` is given.
    """
    settings = zone_settings(settings)
    plt = pyplot()
    from matplotlib.colors import ListedColormap

    betas = np.linspace(0.5, 90, n)
    phis = np.linspace(0, 90, n)
    bb, ff = np.meshgrid(np.radians(betas), np.radians(phis))
    codes = classify(platform, bb, ff, settings).astype(float)
    codes[codes < 0] = np.nan
    cmap = ListedColormap(
        [ZONE_COLORS[Zone.SAFE], ZONE_COLORS[Zone.CRITICAL], ZONE_COLORS[Zone.FAILURE]]
    )
    fig, ax = plt.subplots(figsize=(7, 5.5))
    ax.imshow(
        codes,
        origin="lower",
        extent=(betas[0], betas[-1], phis[0], phis[-1]),
        aspect="auto",
        cmap=cmap,
        vmin=-0.5,
        vmax=2.5,
        alpha=0.35,
        interpolation="nearest",
    )
    zis = zone_intervals(platform, np.radians(betas), settings)
    pts = {CODE_SAFE: [], CODE_CRITICAL: [], CODE_FAILURE: []}
    for b, zi in zip(betas, zis, strict=True):
        for _lo, hi, z in zi.pieces()[:-1]:
            code = {Zone.SAFE: CODE_SAFE, Zone.CRITICAL: CODE_CRITICAL, Zone.FAILURE: CODE_FAILURE}[
                z
            ]
            pts[code].append((b, math.degrees(hi)))
    for code, c, lab in (
        (CODE_SAFE, "#1b5e20", "end of a safe interval"),
        (CODE_CRITICAL, "#b71c1c", "end of a critical interval"),
        (CODE_FAILURE, "#4a148c", "end of a failure interval"),
    ):
        if pts[code]:
            arr = np.array(pts[code])
            ax.scatter(arr[:, 0], arr[:, 1], s=2, c=c)
            ax.plot([], [], "o", ms=5, c=c, label=lab)  # legend proxy: the real dots are tiny
    ax.plot([0, 90], [0, 90], "k-", lw=1, label="phi0 = beta0 (domain edge)")
    if table is not None:
        tb = np.array([r.beta_deg for r in table.rows])
        ax.scatter(
            tb,
            [r.safe_to_deg for r in table.rows],
            marker="^",
            s=60,
            c="#1b5e20",
            edgecolors="k",
            zorder=4,
            label="Table 1: last safe degree",
        )
        ax.scatter(
            tb,
            [r.critical_to_deg for r in table.rows],
            marker="v",
            s=60,
            c="#b71c1c",
            edgecolors="k",
            zorder=4,
            label="Table 1: last critical degree",
        )
    ax.set(xlim=(0, 90), ylim=(0, 90), xlabel="beta0 (deg)", ylabel="phi0 (deg)")
    ax.set_title(
        "Envelope (green safe, orange critical, red failure)\n" + _title(platform, settings),
        fontsize=9,
    )
    ax.legend(fontsize=7.5, loc="upper left")
    ax.grid(alpha=0.3)
    return save(fig, path, formats=("png", "svg") if svg else ("png",))
