"""report.html: one file, every figure inline, nothing loaded from outside, the differences said."""

from __future__ import annotations

import html
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from pushsafe.assessment import assess
from pushsafe.platform import load_platform
from pushsafe.report_html import build_report


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


def parse(text: str) -> _Tags:
    t = _Tags()
    t.feed(text)
    return t


def external_refs(t: _Tags) -> list[str]:
    """Every URL the page would load that is not inside the file."""
    out = []
    for tag, attrs in t.tags:
        for key in ("src", "href", "xlink:href", "data", "poster"):
            v = attrs.get(key)
            if v and not v.startswith(("#", "data:")):
                out.append(f"<{tag} {key}={v}>")
        if tag in ("link", "script", "iframe", "object", "embed"):
            out.append(f"<{tag}>")
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("assess")
    a = assess(load_platform("x500-paper"))
    files = a.write(out)
    return a, out, files


def test_assess_writes_one_self_contained_report(written):
    a, out, files = written
    report = out / "report.html"
    assert report in files
    text = report.read_text(encoding="utf-8")
    t = parse(text)
    assert external_refs(t) == []
    assert not re.search(r"url\((?!#)", text), "no CSS or SVG url() to anything outside"
    svgs = [tag for tag, _ in t.tags if tag == "svg"]
    pngs = sorted(out.glob("fig_*.png"))
    assert len(svgs) == len(pngs) >= 5  # every figure, fig_force included
    # ids are unique across the inlined figures
    ids = [attrs["id"] for _, attrs in t.tags if "id" in attrs]
    assert len(ids) == len(set(ids))
    assert "Content-Security-Policy" in text


def test_report_has_zones_table1_differences_and_plan(written):
    a, out, _ = written
    t = parse((out / "report.html").read_text(encoding="utf-8"))
    words = " ".join(t.text)
    raw = (out / "report.html").read_text(encoding="utf-8")
    diffs = a.zones.differences()
    assert diffs  # the paper's platform: Table 1 differs from the model
    for d in diffs:
        assert d in words  # as a reader sees it ("->" and all) ...
        assert html.escape(d, quote=True) in raw  # ... because the page escapes it
    assert "Table 1 safe" in words and "does not follow" in words
    tables = [tag for tag, _ in t.tags if tag == "table"]
    assert len(tables) == 2
    rows = [tag for tag, _ in t.tags if tag == "tr"]
    assert len(rows) == (1 + len(a.zones.zones)) + (1 + len(a.plan.cases))
    for pc in a.plan.cases:
        assert pc.status_text in words


def test_report_of_another_platform_has_no_table1_and_no_figures(tmp_path):
    from dataclasses import replace

    p = replace(load_platform("x500-paper"), source="custom.toml", name="custom")
    a = assess(p)
    a.write(tmp_path, figures=False)
    text = (tmp_path / "report.html").read_text(encoding="utf-8")
    t = parse(text)
    assert "Table 1 safe" not in text and "No figures" in text
    assert external_refs(t) == []
    assert [tag for tag, _ in t.tags if tag == "svg"] == []


def test_text_is_escaped():
    from dataclasses import replace

    p = replace(load_platform("x500-paper"), name="<b>X</b> & co", source="x.toml")
    text = build_report(assess(p))
    assert "<b>X</b>" not in text and "&lt;b&gt;X&lt;/b&gt; &amp; co" in text


def test_every_figure_of_the_report_is_readable_printed(tmp_path, monkeypatch):
    """Printed on A4 (the report's @page), no text of any figure is under 7 pt.

    A figure wider than the page is scaled down with its text: the zones figure was 15.7 in wide
    with 8 pt labels, 3.7 pt on paper.
    """
    from matplotlib.figure import Figure

    from pushsafe.viz import _mpl

    sizes = {}
    save = Figure.savefig

    def measured(fig, fname, *args, **kwargs):
        stem = Path(fname).name.lstrip(".").split(".")[0]
        sizes[stem] = _mpl.printed_text_pt(fig)
        return save(fig, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", measured)
    assess(load_platform("x500-paper")).write(tmp_path)
    assert set(sizes) == {"fig_fe", "fig_zones", "fig_evaluation", "fig_envelope", "fig_force"}
    small = {k: round(v, 2) for k, v in sizes.items() if v < _mpl.MIN_PRINT_PT}
    assert not small, f"text under {_mpl.MIN_PRINT_PT} pt when printed: {small}"
    assert "@page { margin: 12mm; }" in (tmp_path / "report.html").read_text()
    assert _mpl.PRINT_WIDTH_IN == pytest.approx((210 - 24) / 25.4)  # A4 less those margins


def test_printed_text_size_scales_with_a_figure_wider_than_the_page():
    """The size on paper is the drawn size times page width over the width of the saved image."""
    import io

    from matplotlib.image import imread

    from pushsafe.viz import _mpl

    plt = _mpl.pyplot()
    fig, ax = plt.subplots(figsize=(2 * _mpl.PRINT_WIDTH_IN, 3))
    ax.set_title("wide", fontsize=10)
    ax.tick_params(labelsize=10)
    wide = _mpl.printed_text_pt(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")  # as save() writes it
    saved_in = imread(io.BytesIO(buf.getvalue())).shape[1] / 100
    fig.set_size_inches(_mpl.PRINT_WIDTH_IN / 2, 3)
    narrow = _mpl.printed_text_pt(fig)
    plt.close(fig)
    assert saved_in > _mpl.PRINT_WIDTH_IN
    assert wide == pytest.approx(10 * _mpl.PRINT_WIDTH_IN / saved_in, rel=0.02)
    assert narrow == pytest.approx(10)  # fits the page: printed as drawn
