"""The one-file report of ``pushsafe assess``: ``report.html``, readable mailed or printed.

Built from the result objects (:class:`~pushsafe.assessment.Assessment`) and
the SVG figures ``assess`` wrote beside it: the zone table with the paper's
Table 1 beside it and the differences in words, the plan, and every figure
inline. Nothing is loaded from outside: the style is in the file, each SVG is
written into the page (its ids prefixed, so figures cannot clash), a figure
that has only a PNG becomes a ``data:`` URI, and a Content-Security-Policy
forbids any other source.
"""

from __future__ import annotations

import base64
import html
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ._version import __version__
from .errors import PushsafeError
from .zones import Zone, format_runs, integer_degree_zones

if TYPE_CHECKING:  # pragma: no cover
    from .assessment import Assessment

__all__ = ["CAPTIONS", "build_report", "write_report"]

#: What each figure shows, by file stem (others get their stem as caption).
CAPTIONS = {
    "fig_fe": "Contact force f_e and total thrust T_sum against the roll phi0 (paper Fig. fe).",
    "fig_zones": "Each rotor's thrust against phi0, with eta*T_max and T_max (paper Fig. zones).",
    "fig_evaluation": "The plan of the paper's cases: zones, order, risk (paper Fig. evaluation).",
    "fig_envelope": "Zones over (beta0, phi0), with Table 1 beside where it applies.",
    "fig_force": "Largest safe and critical contact force against beta0 (ramp from zero).",
}

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: #1c232b;
  max-width: 60rem; margin: 1.5rem auto; padding: 0 1rem; line-height: 1.45;
  overflow-wrap: anywhere; }
h1 { font-size: 1.4rem; margin-bottom: .2rem; } h2 { font-size: 1.15rem; margin-top: 1.8rem; }
table { border-collapse: collapse; margin: .6rem 0; font-size: .9rem; }
th, td { border: 1px solid #c9d1d9; padding: .25rem .55rem; text-align: left; vertical-align: top; }
th { background: #f0f3f6; } td.num { font-variant-numeric: tabular-nums; }
.side { border-left: 3px solid #1c232b; }
.safe { color: #1f7a3a; } .critical { color: #a86200; } .failure, .out_of_domain { color: #b3261e; }
.muted { color: #5b6673; } figure { margin: 1.2rem 0; page-break-inside: avoid; }
figure svg, figure img { max-width: 100%; height: auto; } figcaption { font-size: .9rem; }
ul.diff li { margin: .15rem 0; }
@media screen and (max-width: 40rem) {
  /* a phone: each table row becomes a card of "column: value" lines, no sideways scrolling */
  body { margin: 1rem auto; padding: 0 .75rem; }
  table.cards, table.cards tbody, table.cards tr, table.cards td { display: block; }
  table.cards tr.head { display: none; }
  table.cards tr { border: 1px solid #c9d1d9; border-radius: 4px; margin: .5rem 0;
    padding: .3rem .5rem; }
  table.cards td { border: none; padding: .05rem 0; }
  table.cards td:empty { display: none; }
  table.cards td::before { content: attr(data-label) ": "; color: #5b6673; }
  table.cards td.side { border-left: none; }
}
@page { margin: 12mm; }  /* the print width the figures are drawn for (viz._mpl.PRINT_WIDTH_IN) */
@media print { body { margin: 0; max-width: none; } h2 { page-break-after: avoid; } }
"""

_CSP = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"


def _e(v: object) -> str:
    return html.escape(str(v), quote=True)


def _svg_inline(text: str, prefix: str) -> str:
    """An SVG file as an inline element: no XML prolog, every id prefixed."""
    start = text.find("<svg")
    if start < 0:
        raise PushsafeError("not an SVG file (no <svg> element)")
    body = text[start:]
    body = re.sub(r'\bid="([^"]+)"', lambda m: f'id="{prefix}{m.group(1)}"', body)
    body = re.sub(r'href="#([^"]+)"', lambda m: f'href="#{prefix}{m.group(1)}"', body)
    body = re.sub(r"url\(#([^)]+)\)", lambda m: f"url(#{prefix}{m.group(1)})", body)
    body = re.sub(r"<script\b.*?</script>", "", body, flags=re.S)  # matplotlib writes none
    return body


def _figure(path: Path, n: int) -> str:
    caption = CAPTIONS.get(path.stem, path.stem)
    svg = path.with_suffix(".svg")
    if svg.exists():
        inner = _svg_inline(svg.read_text(encoding="utf-8"), f"f{n}-")
    else:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        inner = f'<img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
    return f"<figure>{inner}<figcaption>{_e(caption)}</figcaption></figure>"


def _zones_table(a: Assessment) -> str:
    zr = a.zones
    head = ["beta0 (deg)", "safe", "critical", "failure", "boundaries (deg, exact)"]
    if zr.table is not None:
        head += ["Table 1 safe", "Table 1 critical"]
    rows = [_head_row(head)]
    for zi in zr.zones:
        runs = integer_degree_zones(zi)
        b = math.degrees(zi.beta0)
        bounds = ", ".join(f"{math.degrees(hi):.3f}" for _, hi, _ in zi.pieces()[:-1]) or "-"
        cells = [
            ("num", f"{b:g}"),
            ("safe", format_runs(runs[Zone.SAFE])),
            ("critical", format_runs(runs[Zone.CRITICAL])),
            ("failure", format_runs(runs[Zone.FAILURE])),
            ("num", bounds),
        ]
        if zr.table is not None:
            try:
                r = zr.table.row(b)
                cells += [
                    ("side", f"{r.safe_from_deg:g} -> {r.safe_to_deg:g}"),
                    ("", f"{r.critical_from_deg:g} -> {r.critical_to_deg:g}"),
                ]
            except PushsafeError:
                cells += [("side", "-"), ("", "-")]
        rows.append(_row(head, cells))
    return '<table class="cards">' + "".join(rows) + "</table>"


def _head_row(head: Sequence[str]) -> str:
    return '<tr class="head">' + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>"


def _row(head: Sequence[str], cells: Sequence[tuple[str, object]]) -> str:
    """A table row; each cell carries its column's name, shown beside it on a phone."""
    tds = []
    for h, (cls, v) in zip(head, cells, strict=True):
        c = f' class="{cls}"' if cls else ""
        tds.append(f'<td{c} data-label="{_e(h)}">{_e(v)}</td>')
    return "<tr>" + "".join(tds) + "</tr>"


def _plan_table(a: Assessment) -> str:
    head = ["order", "beta0", "phi0", "zone", "lambda", "status", "note"]
    rows = [_head_row(head)]
    for pc in a.plan.cases:
        d = pc.to_dict()
        cells = [
            "" if d["order"] is None else d["order"],
            f"{pc.case.beta_deg:g}",
            f"{pc.case.phi_deg:g}",
            pc.zone.value.replace("_", " "),
            "" if pc.risk is None else f"{pc.risk:.3f}",
            d["status"],
            d["note"],
        ]
        classes = ["", "", "", pc.zone.value, "", "", ""]
        rows.append(_row(head, list(zip(classes, cells, strict=True))))
    return '<table class="cards">' + "".join(rows) + "</table>"


def build_report(a: Assessment, figures: Sequence[Path] = ()) -> str:
    """The whole report as one HTML string.

    Parameters
    ----------
    a
        The assessment.
    figures
        The figure files (PNG paths; the SVG beside each is inlined when present).
    """
    head = a.header_lines()
    title = f"pushsafe assessment: {a.platform.name}"
    parts = [
        "<!doctype html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{_CSP}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        f'<p class="muted">{_e(a.platform.source)}; '
        + "<br>".join(_e(x.strip()) for x in head[1:])
        + "</p>",
        "<h2>Zones of phi0 in integer degrees</h2>",
    ]
    if a.zones.table is not None:
        parts.append(
            "<p>The model's zones (left) and the paper's Table 1 (right). Table 1 does not "
            "follow from the paper's printed parameters; pushsafe computes the zones from the "
            "model and never fits them. The differences:</p>"
        )
    else:
        parts.append("<p>The paper's Table 1 is for its own platform and is not shown here.</p>")
    parts.append(_zones_table(a))
    diffs = a.zones.differences()
    if diffs:
        parts.append('<ul class="diff">' + "".join(f"<li>{_e(d)}</li>" for d in diffs) + "</ul>")
        parts.append(
            "<p>To plan with Table 1 instead: <code>pushsafe plan --zones paper</code></p>"
        )
    parts += [
        "<h2>Plan of the paper's cases (model zones)</h2>",
        f'<p class="muted">{_e(a.plan.zones_description)}. Safe cases first, then critical ones '
        "by increasing risk lambda; the campaign stops at the first failed case.</p>",
        _plan_table(a),
        "<h2>Figures</h2>",
    ]
    order = list(CAPTIONS)
    figs = sorted(
        (Path(f) for f in figures if Path(f).suffix == ".png"),
        key=lambda f: (order.index(f.stem) if f.stem in order else len(order), f.stem),
    )
    if figs:
        parts += [_figure(f, n) for n, f in enumerate(figs, start=1)]
    else:
        parts.append('<p class="muted">No figures (assess ran with --no-figures).</p>')
    parts.append(
        f'<p class="muted">Written by pushsafe {_e(__version__)}; the numbers come from the '
        "quasi-static model (docs/model.md), not from flights.</p></body></html>"
    )
    return "\n".join(parts) + "\n"


def write_report(a: Assessment, path: str | Path, figures: Sequence[Path] = ()) -> Path:
    """Write :func:`build_report` to ``path``; returns it."""
    path = Path(path)
    path.write_text(build_report(a, figures), encoding="utf-8")
    return path


# -- the report of `pushsafe optimize` --------------------------------------------------
if TYPE_CHECKING:  # pragma: no cover
    from .optimize.result import OptimizeResult

#: What each figure of ``optimize --out`` shows, by file stem.
OPTIMIZE_CAPTIONS = {
    "fig_objective": "The objective over the varied keys: the optimum (star), the file's "
    "platform (cross).",
    "fig_surfaces": "Each surface's largest ramp force: the file's platform and the optimum.",
}

# long words (paths, keys) wrap rather than push a phone's page sideways
_OPTIMIZE_STYLE = "td, th, p, li, code { overflow-wrap: anywhere; } table { max-width: 100%; }"


def build_optimize_report(r: OptimizeResult, figures: Sequence[Path] = ()) -> str:
    """The page of ``pushsafe optimize --out DIR``: the optimum beside the file's values,
    each surface before and after, the cross-check, the method, the limits, the figures.

    Parameters
    ----------
    r
        The result.
    figures
        The figure files (PNG paths; the SVG beside each is inlined when present).
    """
    title = f"pushsafe optimize: {r.platform}"
    keys = [v.key for v in r.vary]

    def num(v, unit=""):
        return "default" if v is None else f"{v:.6g}{unit}"

    def row(cells, head=False):
        tag = "th" if head else "td"
        return "<tr>" + "".join(f"<{tag}>{_e(c)}</{tag}>" for c in cells) + "</tr>"

    best_rows = [row(["", "the file", "optimum"], head=True)]
    best_rows += [row([k, num(r.baseline[k]), num(r.best[k])]) for k in keys]
    best_rows.append(row(["objective", f"{r.baseline_value_n:.3f} N", f"{r.value_n:.3f} N"]))
    surf_rows = [row(["beta0 (deg)", "the file (N)", "optimum (N)"], head=True)]
    surf_rows += [
        row([f"{s.beta_deg:g}", f"{s.baseline_n:.3f}", f"{s.best_n:.3f}"]) for s in r.per_surface
    ]
    g = r.grid
    skipped = sum(n for _, n in r.skipped)
    parts = [
        "<!doctype html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{_CSP}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{_STYLE}{_OPTIMIZE_STYLE}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        f'<p class="muted">{_e(r.source)}; {_e(r.settings.describe())}</p>',
        f"<p>Objective: {_e(r.objective_text)}. Varied: "
        + _e(", ".join(f"{v.key} in [{v.low:g}, {v.high:g}]" for v in r.vary))
        + ".</p>",
        "<h2>The optimum</h2>",
        "<table>" + "".join(best_rows) + "</table>",
    ]
    if r.plateau is not None:
        parts.append(f"<p><strong>Not one point:</strong> {_e(r.plateau.describe())}.</p>")
    parts += [
        "<h2>Each surface</h2>",
        "<table>" + "".join(surf_rows) + "</table>",
        "<h2>How it was found</h2>",
        f"<p>{_e(r.method)}.</p>",
        f"<p>Cross-check: a grid of {g.points} points of the same objective; its best is "
        f"{g.best_value_n:.4f} N, the optimum is {g.gap:+.2g} N from it.</p>",
        f"<p>Skipped candidates (a platform check fails): {skipped} of {r.evaluated}.</p>",
    ]
    if r.skipped:
        parts.append("<ul>" + "".join(f"<li>{n} x {_e(t)}</li>" for t, n in r.skipped) + "</ul>")
    if r.notes:
        parts.append("<ul>" + "".join(f"<li>{_e(n)}</li>" for n in r.notes) + "</ul>")
    parts.append("<h2>Figures</h2>")
    pngs = [Path(f) for f in figures if Path(f).suffix == ".png"]
    for n, f in enumerate(pngs, start=1):
        caption = OPTIMIZE_CAPTIONS.get(f.stem, f.stem)
        svg = f.with_suffix(".svg")
        if svg.exists():
            inner = _svg_inline(svg.read_text(encoding="utf-8"), f"f{n}-")
        else:
            data = base64.b64encode(f.read_bytes()).decode("ascii")
            inner = f'<img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
        parts.append(f"<figure>{inner}<figcaption>{_e(caption)}</figcaption></figure>")
    if not pngs:
        parts.append('<p class="muted">No figures.</p>')
    parts.append(
        f'<p class="muted">Written by pushsafe {_e(__version__)}. Statics only (docs/model.md): '
        "a longer or heavier link also changes the inertia and the dynamics of the push; "
        "rehearse the optimised platform (optimized.toml) with <code>pushsafe campaign</code> "
        "before building it.</p></body></html>"
    )
    return "\n".join(parts) + "\n"


def write_optimize_report(
    r: OptimizeResult, path: str | Path, figures: Sequence[Path] = ()
) -> Path:
    """Write :func:`build_optimize_report` to ``path``; returns it."""
    path = Path(path)
    path.write_text(build_optimize_report(r, figures), encoding="utf-8")
    return path


__all__ += ["OPTIMIZE_CAPTIONS", "build_optimize_report", "write_optimize_report"]
