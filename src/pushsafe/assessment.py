"""The safety assessment as result objects: zones of several surfaces, one operating point,
and the main job (``pushsafe assess``) with the paper's Table 1 beside the model.

Everything here calls the pure model (:mod:`pushsafe.statics`, :mod:`pushsafe.zones`,
:mod:`pushsafe.planning`) and never re-derives a formula; the CLI only prints what
these objects say. Angles are degrees in the public signatures (what a user types),
radians inside the model.

Examples
--------
>>> from pushsafe import load_platform
>>> pt = assess_point(load_platform("x500-paper"), 60, 10)
>>> pt.zone.value, round(pt.f_e_n, 3)
('critical', 4.887)
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._util import json_ready, prepare_out_dir, staged_dir
from .errors import PushsafeError
from .planning import Plan, make_plan, paper_cases
from .platform import Platform
from .statics import equilibrium
from .zones import (
    PAPER_TABLE,
    TableZones,
    Zone,
    ZoneIntervals,
    ZoneSettings,
    format_runs,
    integer_degree_zones,
    read_zone_table,
    zone_at,
    zone_intervals,
    zone_settings,
)

__all__ = [
    "ASSESS_BETAS",
    "Assessment",
    "PointAssessment",
    "ZonesResult",
    "assess",
    "assess_point",
    "zones_for",
]

#: The surfaces of the paper's Table 1, deg.
ASSESS_BETAS = (10.0, 30.0, 60.0, 80.0, 90.0)


def _text_table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


@dataclass(frozen=True)
class ZonesResult:
    """Exact zones of ``phi0`` for several surfaces, optionally beside a zone table."""

    platform: Platform
    settings: ZoneSettings
    zones: tuple[ZoneIntervals, ...]
    table: TableZones | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``zones --format json`` document (intervals in degrees, tiling ``[0, beta0)``)."""
        return json_ready(
            {
                "platform": self.platform.to_dict(),
                **self.settings.to_dict(),
                "zones": [zi.to_dict() for zi in self.zones],
            }
        )

    def to_csv(self) -> str:
        """One row per interval: ``beta_deg, zone, phi_from_deg, phi_to_deg`` (degrees)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["beta_deg", "zone", "phi_from_deg", "phi_to_deg"])
        for zi in self.zones:
            for lo, hi, z in zi.pieces():
                b = math.degrees(zi.beta0)
                w.writerow(
                    [f"{b:.10g}", z.value, f"{math.degrees(lo):.10f}", f"{math.degrees(hi):.10f}"]
                )
        return buf.getvalue()

    def to_table(self) -> str:
        """Integer-degree zones like Table 1, the exact boundaries, and the table beside."""
        head = ["beta0", "safe", "critical", "failure", "boundaries (deg, exact)"]
        if self.table is not None:
            head += ["| Table 1 safe", "Table 1 critical"]
        rows = [head]
        for zi in self.zones:
            runs = integer_degree_zones(zi)
            bounds = ", ".join(f"{math.degrees(hi):.3f}" for _, hi, _ in zi.pieces()[:-1]) or "-"
            row = [
                f"{math.degrees(zi.beta0):g}",
                format_runs(runs[Zone.SAFE]),
                format_runs(runs[Zone.CRITICAL]),
                format_runs(runs[Zone.FAILURE]),
                bounds,
            ]
            if self.table is not None:
                try:
                    r = self.table.row(math.degrees(zi.beta0))
                    row += [
                        f"| {r.safe_from_deg:g} -> {r.safe_to_deg:g}",
                        f"{r.critical_from_deg:g} -> {r.critical_to_deg:g}",
                    ]
                except PushsafeError:
                    row += ["| -", "-"]
            rows.append(row)
        return _text_table(rows)

    def differences(self) -> list[str]:
        """The differences between the model's zones and :attr:`table`, in words."""
        if self.table is None:
            return []
        lines = []
        for zi in self.zones:
            b = math.degrees(zi.beta0)
            try:
                r = self.table.row(b)
            except PushsafeError:
                continue
            lines.append(f"beta0 = {b:g}: " + _difference(integer_degree_zones(zi), r))
        return lines


def _difference(runs: dict, r) -> str:
    safe, crit = runs[Zone.SAFE], runs[Zone.CRITICAL]
    parts = []
    if not safe:
        parts.append(f"the model has no safe integer degree (Table 1: 0 -> {r.safe_to_deg:g})")
    elif len(safe) > 1 or safe[0][0] != 0:
        parts.append(f"safe zone {format_runs(safe)} vs Table 1 0 -> {r.safe_to_deg:g}")
    elif safe[-1][1] != r.safe_to_deg:
        d = safe[-1][1] - r.safe_to_deg
        parts.append(
            f"safe zone {format_runs(safe)} vs Table 1 0 -> {r.safe_to_deg:g} "
            f"({abs(d):g} deg {'wider' if d > 0 else 'narrower'})"
        )
    if crit and crit[-1][1] != r.critical_to_deg:
        d = crit[-1][1] - r.critical_to_deg
        parts.append(
            f"critical zone ends at {crit[-1][1]} vs {r.critical_to_deg:g} "
            f"({abs(d):g} deg {'higher' if d > 0 else 'lower'})"
        )
    return "; ".join(parts) if parts else "agrees with Table 1"


def zones_for(
    platform: Platform,
    betas_deg: Sequence[float],
    settings: ZoneSettings | None = None,
    *,
    table: TableZones | None = None,
) -> ZonesResult:
    """Exact zone intervals at each ``beta0`` (deg, in ``(0, 90]``)."""
    settings = zone_settings(settings)
    for b in betas_deg:
        if not (math.isfinite(b) and 0 < b <= 90):
            raise PushsafeError(f"beta = {b:g}: beta0 must be in (0, 90] deg", param="beta")
    zis = zone_intervals(platform, [math.radians(b) for b in betas_deg], settings)
    return ZonesResult(platform, settings, tuple(zis), table)


@dataclass(frozen=True)
class PointAssessment:
    """One operating point: forces, every rotor's thrust and share of ``T_max``, zone, risk."""

    platform: Platform
    settings: ZoneSettings
    beta_deg: float
    phi_deg: float
    f_e_n: float
    t_sum_n: float
    tau_x_nm: float
    rotor_thrust_n: tuple[float, ...]
    zone: Zone
    risk: float | None
    phi_u_deg: float | None

    @property
    def alpha_deg(self) -> float:
        """The joint lock angle ``beta - phi``, deg."""
        return self.beta_deg - self.phi_deg

    @property
    def rotor_share(self) -> tuple[float, ...]:
        """Each rotor's thrust over its ceiling (``T_max``, or its own: ``thrust.rotor_scale``)."""
        caps = self.platform.rotor_t_max
        return tuple(t / c for t, c in zip(self.rotor_thrust_n, caps, strict=True))

    def to_dict(self) -> dict[str, Any]:
        """The ``point --format json`` document (N, N*m, deg)."""
        s = self.settings
        return json_ready(
            {
                "platform": self.platform.name,
                "model": s.model,
                "rotors": s.rotors,
                "eta": s.eta,
                "beta_deg": self.beta_deg,
                "phi_deg": self.phi_deg,
                "alpha_deg": self.alpha_deg,
                "f_e": self.f_e_n,
                "t_sum": self.t_sum_n,
                "tau_x": self.tau_x_nm,
                "rotor_thrust": list(self.rotor_thrust_n),
                "rotor_share_of_t_max": list(self.rotor_share),
                "t_max": self.platform.t_max,
                "zone": self.zone.value,
                "risk": self.risk,
                "phi_u_deg": self.phi_u_deg,
            }
        )

    def to_table(self) -> str:
        """The text ``pushsafe point`` prints."""
        p, b, f = self.platform, self.beta_deg, self.phi_deg
        lines = [
            f"{p.name}: beta = {b:g} deg, phi = {f:g} deg (alpha = {self.alpha_deg:g} deg)",
            f"  {self.settings.describe()}",
            f"  f_e   = {self.f_e_n:.4f} N   (contact force along the surface normal)",
            f"  T_sum = {self.t_sum_n:.4f} N",
            f"  tau_x = {self.tau_x_nm:.4f} N*m (roll torque about the vehicle CoM)",
        ]
        labels = p.rotor_labels(math.copysign(1.0, b))
        own = p.rotor_scale is not None
        for lab, t, c in zip(labels, self.rotor_thrust_n, p.rotor_t_max, strict=True):
            of = f"of its {c:.3g} N" if own else "of T_max"
            lines.append(f"  rotor {lab:8s} {t:8.4f} N  {100 * t / c:6.1f} % {of}")
        lines.append(f"  zone: {self.zone.value} ({self.zone.message})")
        if self.risk is not None:
            lines.append(f"  risk lambda = {self.risk:.3f} (phi_u = {self.phi_u_deg:.3f} deg)")
        return "\n".join(lines)


def assess_point(
    platform: Platform, beta_deg: float, phi_deg: float, settings: ZoneSettings | None = None
) -> PointAssessment:
    """Assess one operating point (signed angles in deg; mirrored inputs mirror the rotors)."""
    s = zone_settings(settings)
    b, f = math.radians(beta_deg), math.radians(phi_deg)
    eq = equilibrium(platform, b, f, s.model)
    zone = zone_at(platform, b, f, s)
    zi = zone_intervals(platform, b, s)
    risk = zi.risk(abs(f))
    return PointAssessment(
        platform=platform,
        settings=s,
        beta_deg=beta_deg,
        phi_deg=phi_deg,
        f_e_n=float(eq.f_e),
        t_sum_n=float(eq.t_sum),
        tau_x_nm=float(eq.tau_x),
        rotor_thrust_n=tuple(float(t) for t in eq.thrust),
        zone=zone,
        risk=risk,
        phi_u_deg=None if risk is None else math.degrees(zi.phi_upper(abs(f))),
    )


@dataclass(frozen=True)
class Assessment:
    """The main job: zones at Table 1's surfaces, the comparison with Table 1, the paper's plan."""

    zones: ZonesResult
    plan: Plan

    @property
    def platform(self) -> Platform:
        """The platform assessed."""
        return self.zones.platform

    @property
    def settings(self) -> ZoneSettings:
        """How the zones were judged."""
        return self.zones.settings

    def header_lines(self) -> list[str]:
        """The platform and settings, as the report starts."""
        p = self.platform
        return [
            f"pushsafe assess: {p.name} ({p.source})",
            f"  G_t = {p.total_weight:.3f} N, T_max = {p.t_max:.3f} N per rotor "
            f"({p.n_rotors} rotors, C_h = {p.hover_ratio:.3f}), T_min = {p.t_min:g} N",
            f"  {self.settings.describe()}",
        ]

    def to_table(self) -> str:
        """Everything ``pushsafe assess`` prints."""
        lines = self.header_lines() + [
            "",
            "Zones of phi0 in integer degrees (like the paper's Table 1):",
        ]
        lines.append(self.zones.to_table())
        if self.zones.table is not None:
            lines += [
                "",
                "Table 1 of the paper does not follow from its printed parameters (see "
                "docs/model.md); pushsafe computes the zones from the model and never fits them:",
            ]
            lines += [f"  {d}" for d in self.zones.differences()]
            lines.append("  To plan with Table 1 instead: pushsafe plan --zones paper")
        lines += ["", "Plan of the paper's cases (model zones):", self.plan.to_table()]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Zones (as ``zones --format json``), differences from Table 1, and the plan."""
        return json_ready(
            self.zones.to_dict()
            | {"table1_differences": self.zones.differences(), "plan": self.plan.to_dict()}
        )

    def write(
        self,
        out: str | Path,
        *,
        figures: bool = True,
        progress: Callable[[str], None] | None = None,
    ) -> list[Path]:
        """Write ``zones.json``, ``zones.csv``, ``plan.csv``, the figures and ``report.html``.

        All or nothing: the files are made in a staging folder inside ``out`` and
        moved into place only when every one was written, so a full disk or a
        read-only folder leaves ``out`` as it was and raises one
        :class:`~pushsafe.errors.OutputError` naming the path.

        Parameters
        ----------
        progress
            Called with each file's name before it is made (figures can take seconds).
        """
        from .design import force_envelope
        from .report_html import write_report
        from .viz import model as viz

        out = prepare_out_dir(out)
        say = progress or (lambda _name: None)
        with staged_dir(out) as tmp:
            say("zones.json")
            (tmp / "zones.json").write_text(json.dumps(self.zones.to_dict(), indent=2) + "\n")
            say("zones.csv")
            (tmp / "zones.csv").write_text(self.zones.to_csv())
            say("plan.csv")
            (tmp / "plan.csv").write_text(self.plan.to_csv())
            if figures:
                p, s = self.platform, self.settings
                say("fig_fe.png")
                viz.fe_figure(p, tmp / "fig_fe.png")
                say("fig_zones.png")
                viz.zones_figure(p, tmp / "fig_zones.png", settings=s)
                say("fig_evaluation.png")
                self.plan.plot(tmp / "fig_evaluation.png")
                say("fig_envelope.png")
                viz.envelope_figure(p, tmp / "fig_envelope.png", settings=s, table=self.zones.table)
                say("fig_force.png")
                force_envelope(p, None, s).plot(tmp / "fig_force.png")
            say("report.html")
            write_report(self, tmp / "report.html", sorted(tmp.glob("fig_*.png")))
            names = sorted(f.name for f in tmp.iterdir())
        return [out / n for n in names]


def assess(
    platform: Platform,
    settings: ZoneSettings | None = None,
    *,
    betas_deg: Sequence[float] = ASSESS_BETAS,
) -> Assessment:
    """The main job on ``platform``: zones, Table 1 beside them (the paper's platform), the plan."""
    settings = zone_settings(settings)
    table = read_zone_table(PAPER_TABLE) if platform.source == "x500-paper" else None
    zones = zones_for(platform, betas_deg, settings, table=table)
    return Assessment(zones, make_plan(paper_cases(), settings.zone_source(platform)))
