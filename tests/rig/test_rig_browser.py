"""The rig console in a real browser: record through the page, kill -9, restart, see the records."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")

CHROMIUM = os.environ.get("PUSHSAFE_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip(
        f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium; .ci/run installs it)",
        allow_module_level=True,
    )

from rigserver import RigProcess, call  # noqa: E402

PHONE = {"width": 390, "height": 844}
LAPTOP = {"width": 1366, "height": 900}


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


def rows(page):
    return page.locator("#plan tbody tr")


def done_cases(page) -> list[tuple[str, str, str]]:
    out = []
    for i in range(rows(page).count()):
        r = rows(page).nth(i)
        outcome = r.get_attribute("data-outcome")
        if outcome in ("success", "failed"):
            out.append((r.get_attribute("data-beta"), r.get_attribute("data-phi"), outcome))
    return out


def test_record_kill_restart_and_undo_in_the_page(browser, tmp_path):
    db = str(tmp_path / "campaign.sqlite")
    rig = RigProcess("--db", db)
    page = browser.new_page(viewport=PHONE)
    page.on("dialog", lambda d: d.accept())
    try:
        page.goto(rig.url + "/")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 1")
        sync_api.expect(page.locator("#setpoints")).to_contain_text("Joint lock angle")
        page.screenshot(path=str(tmp_path / "phone-start.png"), full_page=True)

        page.fill("#force", "1.9")
        page.fill("#note", "contact held, sandpaper ok")
        page.click("#btn-success")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 2")
        page.click("#btn-success")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 3")
        page.click("#btn-success")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 4")
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("3 recorded")
        before = done_cases(page)
        assert len(before) == 3
        sync_api.expect(rows(page).first).to_contain_text("contact held, sandpaper ok")
    finally:
        rig.kill()

    # the page notices the server is gone, and the records are all in the file
    rig = RigProcess("--db", db)
    try:
        page.goto(rig.url + "/")
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("3 recorded")
        assert done_cases(page) == before
        sync_api.expect(rows(page).first).to_contain_text("1.90")

        page.click("#btn-undo")
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("2 recorded")
        assert done_cases(page) == before[:2]
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 3")
        state = call(rig.url, "GET", "/api/state")[1]
        assert state["records"] == 2

        # a stale page: another client records the next case; the page is told, not fooled
        nxt = state["next"]
        call(rig.url, "POST", "/api/outcomes",
             {"beta_deg": nxt["beta_deg"], "phi_deg": nxt["phi_deg"], "outcome": "success"})  # fmt: skip
        page.click("#btn-success")
        sync_api.expect(page.locator("#message")).to_contain_text("not to be run now")
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("3 recorded")

        page.screenshot(path=str(tmp_path / "phone.png"), full_page=True)
        page.set_viewport_size(LAPTOP)
        page.screenshot(path=str(tmp_path / "laptop.png"), full_page=True)
        for name in ("phone-start.png", "phone.png", "laptop.png"):
            assert (tmp_path / name).stat().st_size > 10_000
    finally:
        page.close()
        rig.stop()


def test_a_failed_critical_case_stops_the_campaign_in_the_page(browser, tmp_path):
    rig = RigProcess("--db", str(tmp_path / "c.sqlite"))
    page = browser.new_page(viewport=LAPTOP)
    page.on("dialog", lambda d: d.accept())
    try:
        page.goto(rig.url + "/")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 1")
        for _ in range(20):
            text = page.locator("#next-case").text_content()
            if "critical" in text:
                break
            page.click("#btn-success")
            sync_api.expect(page.locator("#next-case")).not_to_have_text(text)
        page.click("#btn-failed")
        sync_api.expect(page.locator("#campaign-status")).to_have_text("stopped")
        sync_api.expect(page.locator("#no-next")).to_contain_text("stop rule")
        sync_api.expect(page.locator("#plan")).to_contain_text("not run: campaign stopped")
    finally:
        page.close()
        rig.stop()
