"""What a person reads of a validation or an identification: the tables the commands
print and the Markdown report (figures are drawn by :mod:`pushsafe.viz.validation`; the
results' ``write`` methods put the files in place)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .sources import describe_health

if TYPE_CHECKING:  # pragma: no cover
    from .geometry import GeometryIdentification
    from .hover import HoverIdentification
    from .validate import Validation

__all__ = [
    "geometry_table",
    "hover_table",
    "validation_markdown",
    "validation_table",
]


def _f(v: float | None, fmt: str = ".3f") -> str:
    return "-" if v is None else format(v, fmt)


def _pct(v: float | None) -> str:
    return _f(None if v is None else 100 * v, ".2f")


def hover_table(r: HoverIdentification) -> str:
    """Human-readable summary of a hover identification."""
    if r.window_s is None:
        window = "-"
    else:
        a, b = (x - r.log_start_s for x in r.window_s)
        window = (
            f"{a:.3f} .. {b:.3f} s from the log start "
            f"(log clock {r.window_s[0]:.3f} .. {r.window_s[1]:.3f} s)"
        )
    rows = [
        ("log", r.log),
        ("source", f"{r.source} ({r.source_detail})"),
        ("samples", str(r.samples)),
        ("hover_ratio C_h", f"{r.hover_ratio:.4f}"),
        (
            "  std / min / max",
            f"{_f(r.hover_ratio_std, '.4f')} / {_f(r.hover_ratio_min, '.4f')} / "
            f"{_f(r.hover_ratio_max, '.4f')}",
        ),
        ("weight m g", f"{r.weight:.3f} N  (mass {r.mass:g} kg, g {r.g:g} m/s^2)"),
        ("T_sum_max = m g / C_h", f"{r.t_sum_max:.3f} N"),
        ("rotors", f"{r.n_rotors} (from {r.rotors_from})"),
        ("max_per_rotor T_max", f"{r.max_per_rotor:.3f} N"),
        ("thrust model", r.thrust_model),
        ("samples from", window),
        (
            "log health",
            describe_health(
                {
                    "file_corruption": r.file_corruption,
                    "truncated": r.truncated,
                    "dropouts": r.dropouts,
                    "dropout_total_s": r.dropout_total_s,
                }
            ),
        ),
    ]
    w = max(len(k) for k, _ in rows)
    lines = [f"{k:<{w}}  {v}" for k, v in rows]
    lines += [f"note: {n}" for n in r.notes]
    return "\n".join(lines)


def geometry_table(g: GeometryIdentification) -> str:
    """Human-readable rotor layout (pushsafe FLU and PX4 FRD side by side)."""
    lines = [
        f"log: {g.log}",
        f"link side: {g.link_side}; px = PX, py = -PY, km = -KM (PX4 FRD -> pushsafe FLU)",
        "rotor i is PX4's CA_ROTOR{i-1}, motor channel i-1",
        f"{'rotor':>5} {'px (m)':>9} {'py (m)':>9} {'km':>8}   "
        f"{'CA_ROTOR':>8} {'PX':>8} {'PY':>8} {'KM':>8}",
    ]
    for i, (r, p) in enumerate(zip(g.rotors, g.rotors_px4, strict=True), start=1):
        lines.append(
            f"{i:>5} {r.px:>9.4f} {r.py:>9.4f} {r.km:>8.4f}   "
            f"{i - 1:>8} {p[0]:>8.4f} {p[1]:>8.4f} {p[2]:>8.4f}"
        )
    return "\n".join(lines)


def validation_table(v: Validation) -> str:
    """Human-readable per-window table and error statistics."""
    s = v.stats()
    lines = [
        f"platform: {v.platform}; beta = {v.beta_deg:g} deg; model: {v.model}",
        f"wrench: {v.sources['wrench']}; attitude: {v.sources['attitude']}",
        f"time offset: {v.offset_s:.3f} s ({v.offset_method})",
        f"{'win':>3} {'t0 (s)':>9} {'t1 (s)':>9} {'roll (deg)':>10} {'f_meas (N)':>10} "
        f"{'f_pred (N)':>10} {'err (N)':>8} {'err (%)':>8}",
    ]
    for w in v.windows:
        rel = None if w.f_rel_error is None else 100 * w.f_rel_error
        lines.append(
            f"{w.index:>3} {w.t_start:>9.3f} {w.t_end:>9.3f} {w.roll_deg:>10.2f} {w.f_meas:>10.3f} "
            f"{_f(w.f_pred):>10} {_f(w.f_error):>8} {_f(rel, '.2f'):>8}"
            + (f"  {w.note}" if w.note else "")
        )
        if w.u_logged is not None and w.u_pred is not None:
            lines.append(
                "    rotor commands logged / predicted: "
                + ", ".join(f"{a:.3f}/{b:.3f}" for a, b in zip(w.u_logged, w.u_pred, strict=True))
            )
    lines.append(
        f"error over {s['n_predicted']} window(s): mean {_f(s['f_error_mean_N'])} N, "
        f"rms {_f(s['f_error_rms_N'])} N, max |rel| "
        f"{_pct(s['f_rel_error_max_abs'])} %"
    )
    if s.get("u_error_rms") is not None:
        lines.append(f"rotor command error rms {s['u_error_rms']:.4f} ({v.thrust_model})")
    if v.health:
        lines.append(f"log health: {v.health_text}")
    return "\n".join(lines)


def validation_markdown(v: Validation, fig_name: str) -> str:
    """The Markdown report of a validation; it shows the figure file ``fig_name`` beside it."""
    s = v.stats()
    out = [
        "# Model validation: measured vs predicted contact force",
        "",
        f"- Platform: {v.platform}",
        f"- Surface orientation: beta0 = {abs(v.beta_deg):g} deg; per-rotor model: {v.model}",
        f"- Wrench: `{v.sources['wrench']}`; attitude: `{v.sources['attitude']}`"
        + (f"; motors: `{v.sources['motors']}`" if "motors" in v.sources else ""),
        f"- Time offset: {v.offset_s:.3f} s ({v.offset_method})",
        f"- Sensor to surface: rotation rpy = {tuple(v.mapping.rpy_deg)} deg, normal axis "
        f"{v.mapping.normal_axis}",
        f"- Windows: normal force > {v.window_options.min_force:g} N, |rate| < "
        f"{v.window_options.max_rate:g} N/s for at least {v.window_options.min_duration_s:g} s",
        f"- Rotor commands: {v.thrust_model}",
    ]
    if v.health:
        out.append(f"- Log health: {v.health_text}")
    out += [
        "",
        f"![measured roll, measured and predicted normal force]({fig_name})",
        "",
        "| window | t0 (s) | t1 (s) | roll (deg) | f_meas (N) | std (N) | f_pred (N) "
        "| error (N) | error (%) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for w in v.windows:
        rel = None if w.f_rel_error is None else 100 * w.f_rel_error
        out.append(
            f"| {w.index} | {w.t_start:.3f} | {w.t_end:.3f} | {w.roll_deg:.2f} | {w.f_meas:.3f} | "
            f"{w.f_meas_std:.3f} | {_f(w.f_pred)} | {_f(w.f_error)} | {_f(rel, '.2f')} |"
        )
    notes = [f"window {w.index}: {w.note}" for w in v.windows if w.note]
    if any(w.u_logged is not None for w in v.windows):
        out += ["", "| window | rotor | logged u | predicted u |", "|---:|---:|---:|---:|"]
        for w in v.windows:
            if w.u_logged is None or w.u_pred is None:
                continue
            for i, (a, b) in enumerate(zip(w.u_logged, w.u_pred, strict=True), start=1):
                out.append(f"| {w.index} | {i} | {a:.3f} | {b:.3f} |")
    out += [
        "",
        "## Error statistics",
        "",
        f"- Windows: {s['n_windows']} ({s['n_predicted']} with a prediction)",
        f"- Force error mean {_f(s['f_error_mean_N'])} N, rms {_f(s['f_error_rms_N'])} N, "
        f"largest |relative| error "
        f"{_pct(s['f_rel_error_max_abs'])} %",
    ]
    if s.get("u_error_rms") is not None:
        out.append(
            f"- Rotor command error rms {s['u_error_rms']:.4f}, max {s['u_error_max_abs']:.4f}"
        )
    out += [f"- {n}" for n in notes]
    out += [
        "",
        "Predicted f_e* = G_t sin(phi0) / sin(beta0 - phi0) with phi0 the magnitude of the mean "
        "measured roll in each window (pushsafe.statics).",
        "",
    ]
    return "\n".join(out)
