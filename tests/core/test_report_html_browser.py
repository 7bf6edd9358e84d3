"""report.html in a real browser: it fits a 390 px phone without sideways scrolling.

Screenshots at 390 and 1366 px go to the test's folder (and to ``$PUSHSAFE_SCREENSHOTS`` when
set), to be looked at.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")

from pushsafe.assessment import assess  # noqa: E402
from pushsafe.platform import load_platform  # noqa: E402

PHONE = {"width": 390, "height": 844}
LAPTOP = {"width": 1366, "height": 900}


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assess(load_platform("x500-paper")).write(out)
    return out / "report.html"


def _shot(page, tmp_path, name: str) -> None:
    path = tmp_path / name
    page.screenshot(path=str(path), full_page=True)
    keep = os.environ.get("PUSHSAFE_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(keep) / name)


@pytest.mark.parametrize("viewport", [PHONE, LAPTOP], ids=["390px", "1366px"])
def test_report_fits_the_screen_without_sideways_scrolling(browser, report, tmp_path, viewport):
    page = browser.new_page(viewport=viewport)
    try:
        page.goto(report.as_uri())
        width = viewport["width"]
        assert page.evaluate("document.documentElement.scrollWidth") <= width
        # every table (Table 1 beside the zones, the plan) and figure is inside the screen
        boxes = page.evaluate(
            "[...document.querySelectorAll('table, figure, svg, img')]"
            ".map(e => e.getBoundingClientRect().right)"
        )
        assert len(boxes) >= 2 + 5 and max(boxes) <= width
        _shot(page, tmp_path, f"report-{width}px.png")
        if width == PHONE["width"]:  # the phone shows each cell with its column's name
            first = page.locator("table").first.locator("tr").nth(1).locator("td").first
            label = first.evaluate("e => getComputedStyle(e, '::before').content")
            assert "beta0 (deg)" in label
            assert page.locator("table tr.head").first.is_hidden()
        else:  # a wide screen keeps the plain tables, headers and all
            assert page.locator("table tr.head").first.is_visible()
    finally:
        page.close()
