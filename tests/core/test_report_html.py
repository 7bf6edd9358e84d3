"""report.html: one file, every figure inline, nothing loaded from outside, the differences said."""

from __future__ import annotations

import html
import re
from html.parser import HTMLParser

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
