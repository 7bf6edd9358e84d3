"""The validation figure: a flight's roll, force and rotor commands against the model."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ._mpl import DPI, pyplot, save

if TYPE_CHECKING:  # pragma: no cover
    from ..logs.validate import Validation

__all__ = ["validation_figure", "validation_png"]


def validation_figure(v: Validation, path: str | Path | None = None):
    """The figure in the style of the paper's Fig. "plots": roll, f_e measured vs f_e*.

    A third panel shows the logged vs predicted normalised rotor commands when
    the motors were logged. Time is relative to the start of the wrench record.

    Parameters
    ----------
    v
        The validation.
    path
        Where to save it (PNG, atomically; see :func:`._mpl.save`); None returns
        the open figure, for the caller to save and close.

    Returns
    -------
    list of Path or matplotlib.figure.Figure
        The files written, or the figure when ``path`` is None.
    """
    plt = pyplot()
    s = v.series
    t0 = float(s.t_wrench[0])
    has_u = s.u_motors is not None
    n = 3 if has_u else 2
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.4 * n + 0.6), sharex=True)
    ax_r, ax_f = axes[0], axes[1]
    sel = (s.t_attitude >= s.t_wrench[0]) & (s.t_attitude <= s.t_wrench[-1])
    ax_r.plot(s.t_attitude[sel] - t0, s.roll_deg[sel], color="C0", lw=1, label=r"$\varphi_{meas}$")
    ax_f.plot(s.t_wrench - t0, s.f_normal, color="C0", lw=0.6, alpha=0.8, label=r"$f_e^{meas}$")
    for k, w in enumerate(v.windows):
        a, b = w.t_start - t0, w.t_end - t0
        for ax in axes:
            ax.axvspan(a, b, color="0.9", zorder=0)
        ax_r.hlines(
            w.roll_deg,
            a,
            b,
            colors="k",
            linestyles=":",
            lw=1.2,
            label="window mean" if k == 0 else None,
        )
        if w.f_pred is not None:
            ax_f.hlines(
                w.f_pred,
                a,
                b,
                colors="C3",
                linestyles="--",
                lw=1.8,
                label=r"$f_e^*$ predicted" if k == 0 else None,
            )
            ax_f.annotate(
                f"{100 * (w.f_rel_error or 0):+.1f} %",
                ((a + b) / 2, w.f_pred),
                textcoords="offset points",
                xytext=(0, 6),
                ha="center",
                fontsize=8,
            )
    ax_r.set_ylabel("roll (deg)")
    ax_f.set_ylabel("normal force (N)")
    ax_r.legend(loc="best", fontsize=8)
    ax_f.legend(loc="best", fontsize=8)
    if has_u:
        ax_u = axes[2]
        for i in range(s.u_motors.shape[1]):
            ax_u.plot(
                s.t_motors - t0, s.u_motors[:, i], lw=0.8, color=f"C{i}", label=f"rotor {i + 1}"
            )
            for w in v.windows:
                if w.u_pred is not None:
                    ax_u.hlines(
                        w.u_pred[i],
                        w.t_start - t0,
                        w.t_end - t0,
                        colors=f"C{i}",
                        linestyles="--",
                        lw=1.5,
                    )
        ax_u.axhline(1.0, color="k", lw=0.8)
        ax_u.set_ylabel("rotor command (0..1)")
        ax_u.set_ylim(0, 1.1)
        ax_u.legend(loc="best", fontsize=7, ncol=4, title="dashed: predicted", title_fontsize=7)
    axes[-1].set_xlabel(f"time (s) from {t0:.3f} s on the wrench clock")
    axes[-1].set_xlim(0, float(s.t_wrench[-1] - t0))
    fig.suptitle(f"beta0 = {abs(v.beta_deg):g} deg, {v.platform}", fontsize=9)
    fig.tight_layout()
    return fig if path is None else save(fig, path)


def validation_png(v: Validation) -> bytes:
    """The validation figure as PNG bytes (for writing it together with other files)."""
    import io

    fig = validation_figure(v)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    finally:
        pyplot().close(fig)
    return buf.getvalue()
