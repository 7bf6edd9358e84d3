"""The rig console in a real browser: record through the page, kill -9, restart, see the records."""

from __future__ import annotations

import os
import re
import shutil
from datetime import datetime, timedelta
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")

from rigserver import RigProcess, call, settled  # noqa: E402

PHONE = {"width": 390, "height": 844}
LAPTOP = {"width": 1366, "height": 900}
LEARN = 180_000  # ms: a request that learns takes seconds (more on a loaded test machine)


def watch_texts(page, element_id: str) -> None:
    """Keep every text the element shows from now on in ``window.__texts[element_id]`` (a text
    shown for a moment is seen, however briefly)."""
    page.evaluate(
        """(id) => {
          window.__texts = window.__texts || {};
          const seen = window.__texts[id] = [document.getElementById(id).textContent];
          new MutationObserver(() => seen.push(document.getElementById(id).textContent))
            .observe(document.getElementById(id), {childList: true, characterData: true,
                                                   subtree: true});
        }""",
        element_id,
    )


def rows(page):
    return page.locator("#plan tbody tr")


def done_cases(page) -> list[tuple[str, str, str]]:
    out = []
    for i in range(rows(page).count()):
        r = rows(page).nth(i)
        outcome = r.get_attribute("data-outcome")
        if outcome in ("success", "failed", "aborted"):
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


def pause_refreshes(page) -> None:
    """Stop the page's own 10 s refresh (a fake clock, paused): the test says when it reads."""
    page.clock.pause_at(datetime.now() + timedelta(seconds=1))


def test_a_later_case_is_refused_through_the_page(browser, tmp_path):
    """The next-case rule through the page: a stale page posts a case after the next one."""
    rig = RigProcess("--db", str(tmp_path / "c.sqlite"))
    page = browser.new_page(viewport=PHONE)
    page.clock.install()
    try:
        page.goto(rig.url + "/")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 1")
        page.click("#btn-success")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 2")
        page.click("#btn-success")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 3")
        pause_refreshes(page)
        # another client undoes case 2: case 2 is next again, the page still offers case 3
        assert call(rig.url, "DELETE", "/api/outcomes/last")[0] == 200
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 3")
        page.click("#btn-success")
        sync_api.expect(page.locator("#message")).to_contain_text("the next case is")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 2")
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("1 recorded")
        state = call(rig.url, "GET", "/api/state")[1]
        assert state["records"] == 1 and [c["order"] for c in state["cases"] if c["outcome"]
                                          == "success"] == [1]  # fmt: skip
    finally:
        page.close()
        rig.stop()


def test_the_token_is_asked_for_pasted_and_kept_for_the_tab(browser, tmp_path):
    token = "pasted-token-of-24-chars"
    rig = RigProcess("--db", str(tmp_path / "c.sqlite"), "--host", "0.0.0.0", "--token", token)
    context = browser.new_context(viewport=PHONE, accept_downloads=True)
    try:
        page = context.new_page()
        page.goto(rig.url + "/")  # opened without the link's #token=...
        sync_api.expect(page.locator("#token-section")).to_be_visible()
        sync_api.expect(page.locator("#token-why")).to_contain_text("guarded by a token")
        sync_api.expect(page.locator("#campaign-status")).to_have_text("token needed")
        sync_api.expect(page.locator("#next")).to_be_hidden()  # nothing to show before the token
        page.screenshot(path=str(tmp_path / "phone-token.png"))
        page.fill("#token", rig.link)  # the whole link, pasted
        page.click("#btn-token")
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("0 recorded")
        sync_api.expect(page.locator("#token-section")).to_be_hidden()
        page.fill("#note", "held")
        page.click("#btn-success")  # a write carries the token too
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("1 recorded")
        assert page.evaluate("sessionStorage.getItem('pushsafe-rig-token')") == token

        # a note with a lone surrogate (a broken paste): the server says 400, the page says why
        page.evaluate("document.getElementById('note').value = 'bad \\ud800 paste'")
        page.click("#btn-success")
        sync_api.expect(page.locator("#message")).to_contain_text("surrogate")
        assert call(rig.url, "GET", "/api/state", headers=rig.headers)[1]["records"] == 1

        # outcomes.csv through the page: the download carries the token as well
        with page.expect_download() as dl:
            page.click("#csv")
        text = Path(dl.value.path()).read_text()
        assert text.splitlines()[0].startswith("beta_deg,phi_deg,outcome")
        assert ",success," in text and "held" in text

        # another tab: nothing in its sessionStorage; the link pasted into its address bar
        # only changes the fragment (no reload), and the page takes the token from it
        other = context.new_page()
        other.goto(rig.url + "/")
        sync_api.expect(other.locator("#token-section")).to_be_visible()
        other.evaluate(f"window.location.hash = '#token={token}'")
        sync_api.expect(other.locator("#campaign-status")).to_contain_text("1 recorded")
        assert "token" not in other.url  # the token does not stay in the address bar

        # a wrong token is asked again, with the reason
        third = context.new_page()
        third.goto(rig.url + "/#token=" + "x" * 20)
        sync_api.expect(third.locator("#token-why")).to_contain_text("not this console's")
    finally:
        context.close()
        rig.stop()


def test_the_page_says_when_the_file_is_gone(browser, tmp_path):
    db = tmp_path / "c.sqlite"
    rig = RigProcess("--db", str(db))
    page = browser.new_page(viewport=PHONE)
    try:
        page.goto(rig.url + "/")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 1")
        db.unlink()
        page.click("#btn-success")
        sync_api.expect(page.locator("#message")).to_contain_text("not recorded")
        sync_api.expect(page.locator("#message")).to_contain_text("was deleted")
        sync_api.expect(page.locator("#message")).to_contain_text(str(db))
        page.screenshot(path=str(tmp_path / "phone-file-gone.png"))
        assert call(rig.url, "GET", "/api/state")[0] == 503
    finally:
        page.close()
        rig.stop()


_OVERFLOW = """() => {
  const w = document.documentElement.clientWidth;
  const out = [];
  for (const e of document.querySelectorAll("body *")) {
    const r = e.getBoundingClientRect();
    if (r.width > 1 && (r.right > w + 0.5 || r.left < -0.5)) out.push(`${e.tagName}.${e.className}`);
  }
  const wrap = document.querySelector("#plan").parentElement;
  return {page: document.documentElement.scrollWidth, width: w, outside: out,
          plan: wrap.scrollWidth, wrap: wrap.clientWidth};
}"""


def assert_fits(page, width: int, *, plan: bool = False) -> None:
    """No sideways scrolling at ``width``: the page, and no element outside it; with
    ``plan``, the plan's table does not scroll inside its card either."""
    fit = page.evaluate(_OVERFLOW)
    assert fit["page"] <= fit["width"] == width, fit
    assert fit["outside"] == [], fit
    if plan:
        assert fit["plan"] <= fit["wrap"], fit


def keep_shots(tmp_path, *names: str) -> None:
    """Copy the screenshots ``names`` to ``$PUSHSAFE_SHOTS``, where it is set (to look at)."""
    shots = os.environ.get("PUSHSAFE_SHOTS")
    if shots:
        for name in names:
            shutil.copy(tmp_path / name, Path(shots) / name)


def test_the_page_fits_a_phone_and_a_laptop(browser, tmp_path):
    """No sideways scrolling at 390 px (the plan's rows stack) nor at 1366 px; screenshots."""
    rig = RigProcess("--db", str(tmp_path / "c.sqlite"), "--uncertainty", "default")
    notes = {0: "first contact, sandpaper held", 3: "slight wobble on approach"}
    try:
        s = call(rig.url, "GET", "/api/state")[1]
        for i, force in enumerate([1.8, 2.1, 3.6, 2.2, 3.9, 5.2, 5.9]):  # the seven safe cases
            assert s["next"]["zone"] == "safe"
            body = {"beta_deg": s["next"]["beta_deg"], "phi_deg": s["next"]["phi_deg"]}
            body |= {"outcome": "success", "f_measured_n": force, "note": notes.get(i, "")}
            status, s, _ = call(rig.url, "POST", "/api/outcomes", body)
            assert status == 201
        assert s["next"]["zone"] == "critical"
        for viewport, name in ((PHONE, "rig-console-390.png"), (LAPTOP, "rig-console.png")):
            page = browser.new_page(viewport=viewport)
            try:
                page.goto(rig.url + "/")
                sync_api.expect(page.locator("#campaign-status")).to_contain_text("7 recorded")
                sync_api.expect(page.locator("#next-case")).to_contain_text("critical")
                assert_fits(page, viewport["width"], plan=True)
                head = page.locator("#plan th").first.bounding_box()
                if viewport is LAPTOP:  # a table with its header row where there is room
                    assert head["height"] > 10
                page.screenshot(path=str(tmp_path / name), full_page=True)
                assert (tmp_path / name).stat().st_size > 20_000
            finally:
                page.close()
    finally:
        rig.stop()


def test_logs_uploaded_in_the_page_are_learned_and_fit_a_phone_and_a_laptop(browser, tmp_path):
    """Record, upload the case's logs through the file input, see the learned ceiling and the
    predictions; the page still fits 390 px and 1366 px (screenshots)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import learnsynth as ls

    truth = ls.truth(scale=0.85, k=0.3, c=0.008)
    rig = RigProcess("--db", str(tmp_path / "c.sqlite"), "--headroom", "0.05")
    page = browser.new_page(viewport=PHONE)
    page.set_default_timeout(LEARN)
    try:
        page.goto(rig.url + "/")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 1")
        sync_api.expect(page.locator("#upload-none")).to_be_visible()
        s = call(rig.url, "GET", "/api/state")[1]
        b, f = s["next"]["beta_deg"], s["next"]["phi_deg"]
        page.click("#btn-success")
        sync_api.expect(page.locator("#campaign-status")).to_contain_text(
            "1 recorded", timeout=LEARN
        )
        logs = ls.write_flight(tmp_path / "logs", truth, b, f)
        page.set_input_files("#log-files", [str(logs.wrench), str(logs.attitude), str(logs.motors)])
        watch_texts(page, "learn-status")
        page.click("#btn-upload")
        # answered once kept, before the learning: the page says it learns, then the update
        sync_api.expect(page.locator("#message")).to_contain_text(
            "Kept 3 log file(s)", timeout=LEARN
        )
        sync_api.expect(page.locator("#message")).to_contain_text("learning from them…")
        first = page.locator(f'#predictions tr[data-beta="{b:g}"][data-phi="{f:g}"]')
        sync_api.expect(first.locator("td.p-4")).to_have_text(re.compile(r"^\d"), timeout=LEARN)
        seen = page.evaluate("window.__texts['learn-status']")
        assert any(t.startswith("Learning from 1 flown case(s)…") for t in seen), seen
        sync_api.expect(page.locator("#learn-status")).to_contain_text("Learned from 1 flown case")
        sync_api.expect(page.locator("#next-learning")).to_be_hidden()
        sync_api.expect(page.locator("#learned")).to_contain_text("Thrust ceiling per rotor")
        sync_api.expect(page.locator("#learn-model")).to_contain_text("Predicted, not measured")
        measured = float(first.locator("td.p-4").text_content())
        assert measured == pytest.approx(ls.commands(truth, b, f).max(), abs=0.01)
        q = settled(rig.url)["learned"]["max_per_rotor"]
        sync_api.expect(page.locator("#learned")).to_contain_text(f"{q['mean']:.2f} N")
        # the page's next case is the state's, which obeys the rule
        nxt = call(rig.url, "GET", "/api/state")[1]["next"]
        sync_api.expect(page.locator("#next-case")).to_contain_text(f"β₀ = {nxt['beta_deg']}°")
        sync_api.expect(page.locator("#plan")).to_contain_text("predicted P(failure)")
        # a file the readers refuse: the page names it, nothing more is kept
        bad = tmp_path / "bad" / "wrench.csv"
        bad.parent.mkdir()
        bad.write_text("when,what\n1,2\n")
        page.set_input_files("#log-files", [str(bad), str(logs.attitude), str(logs.motors)])
        page.click("#btn-upload")
        sync_api.expect(page.locator("#message")).to_contain_text("wrench.csv", timeout=LEARN)
        for viewport, name in ((PHONE, "rig-learn-390.png"), (LAPTOP, "rig-learn-1366.png")):
            page.set_viewport_size(viewport)
            assert_fits(page, viewport["width"])
            wrap = page.evaluate(
                "() => { const w = document.querySelector('#predictions-wrap');"
                " return [w.scrollWidth, w.clientWidth]; }"
            )
            assert wrap[0] <= wrap[1], wrap
            page.screenshot(path=str(tmp_path / name), full_page=True)
            assert (tmp_path / name).stat().st_size > 20_000
        keep_shots(tmp_path, "rig-learn-390.png", "rig-learn-1366.png")
    finally:
        page.close()
        rig.stop()


def test_each_upload_in_one_open_page_goes_to_the_case_just_recorded(browser, tmp_path):
    """F2: in one open page, record a case, upload its logs with "Flown case" as the page
    sets it, three times: each case's stored logs are its own (every upload after the first
    went to the first case). The page keeps a choice the person made, says where each upload
    went, and which of a case's uploads is used."""
    import sqlite3
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import learnsynth as ls

    truth = ls.truth(scale=0.85, k=0.3, c=0.008)
    db = tmp_path / "c.sqlite"
    rig = RigProcess("--db", str(db))
    page = browser.new_page(viewport=PHONE)
    page.clock.install()
    sent = {}  # (beta, phi) -> the bytes of its files, by name
    try:
        page.goto(rig.url + "/")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 1")
        for i in range(3):
            nxt = call(rig.url, "GET", "/api/state")[1]["next"]
            b, f = nxt["beta_deg"], nxt["phi_deg"]
            page.click("#btn-success")
            sync_api.expect(page.locator("#campaign-status")).to_contain_text(f"{i + 1} recorded")
            logs = ls.write_flight(tmp_path / f"logs{i}", truth, b, f, seed=i)
            paths = [logs.wrench, logs.attitude, logs.motors]
            sent[(b, f)] = {p.name: p.read_bytes() for p in paths}
            page.set_input_files("#log-files", [str(p) for p in paths])
            page.click("#btn-upload")  # the select left as the page set it
            sync_api.expect(page.locator("#message")).to_have_text(
                f"Kept 3 log file(s) for β₀ = {b:g}°, φ₀ = {f:g}° (its first upload)."
            )
        with sqlite3.connect(db) as con:
            rows = con.execute(
                "SELECT r.beta_deg, r.phi_deg, l.name, l.data FROM log_files l "
                "JOIN records r ON r.id = l.record_id ORDER BY l.id"
            ).fetchall()
        got = {}
        for b, f, name, data in rows:
            got.setdefault((b, f), {})[name] = bytes(data)
        assert got == sent  # each case's logs, and only its own

        # a choice the person made stays through a refresh with no new record
        first = next(iter(sent))
        key = f"{first[0]:g},{first[1]:g}"
        page.select_option("#log-case", key)
        logs = ls.write_flight(tmp_path / "again", truth, *first, seed=9)
        again = [logs.wrench, logs.attitude]
        page.set_input_files("#log-files", [str(p) for p in again])
        page.click("#btn-upload")
        sync_api.expect(page.locator("#message")).to_contain_text(
            f"Kept 2 log file(s) for β₀ = {first[0]:g}°, φ₀ = {first[1]:g}° (upload 2 of 2 for "
            "this case: the latest, the one used)"
        )
        page.clock.run_for(10_500)  # the page's own refresh
        row = page.locator(f'#logs-kept li[data-beta="{first[0]:g}"][data-phi="{first[1]:g}"]')
        sync_api.expect(row).to_contain_text(
            "wrench.csv, attitude.csv — upload 2 of 2 used (the latest)"
        )
        assert page.locator("#log-case").input_value() == key
        sync_api.expect(page.locator("#log-case option:checked")).to_contain_text(
            "logs: upload 2 of 2 used (the latest)"
        )
        page.screenshot(path=str(tmp_path / "phone-uploads.png"), full_page=True)
        fit = page.evaluate(_OVERFLOW)
        assert fit["page"] <= fit["width"] == PHONE["width"], fit
    finally:
        page.close()
        rig.stop()


def test_a_success_then_an_aborted_case_in_one_open_page(browser, tmp_path):
    """--guard 0.93: the next case shows its abort level and ramp; record a success, then an
    aborted case with the roll it reached (refused without it), in one open page; the file and
    outcomes.csv hold both with their fields, and the page shows the next case's level."""
    import csv
    import io
    import sqlite3

    db = tmp_path / "c.sqlite"
    rig = RigProcess("--db", str(db), "--guard", "0.93")
    page = browser.new_page(viewport=PHONE)
    try:
        page.goto(rig.url + "/")
        guard = page.locator("#guard-line")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 1")
        sync_api.expect(guard).to_have_text(
            "Guard: abort if any motor command > 0.93 · ramp 6 deg/s"
        )
        s = call(rig.url, "GET", "/api/state")[1]
        first = s["next"]
        page.fill("#note", "held")
        page.click("#btn-success")
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 2")
        second = call(rig.url, "GET", "/api/state")[1]["next"]
        page.click("#btn-aborted")  # without the roll reached: the page says what it needs
        sync_api.expect(page.locator("#message")).to_contain_text("Roll reached")
        page.fill("#reached", str(second["phi_deg"] + 1))  # beyond phi0: refused
        page.click("#btn-aborted")
        sync_api.expect(page.locator("#message")).to_contain_text(
            f"0 to φ₀ = {second['phi_deg']:g}°"
        )
        reached = round(second["phi_deg"] * 0.6, 2)
        page.fill("#reached", str(reached))
        page.click("#btn-aborted")
        sync_api.expect(page.locator("#message")).to_contain_text(
            f"Recorded aborted at φ = {reached:g}°"
        )
        sync_api.expect(page.locator("#next-case")).to_contain_text("Case 3")  # not stopped
        sync_api.expect(page.locator("#campaign-status")).to_contain_text("running · 2 recorded")
        sync_api.expect(guard).to_contain_text("abort if any motor command > 0.93")
        row = page.locator(
            f'#plan tr[data-beta="{second["beta_deg"]:g}"][data-phi="{second["phi_deg"]:g}"]'
        )
        sync_api.expect(row.locator("td.c-6")).to_have_text(f"done: aborted at φ = {reached:g}°")
        sync_api.expect(row.locator("td.c-7")).to_have_text("0.93")
        nxt = call(rig.url, "GET", "/api/state")[1]["next"]
        next_row = page.locator(
            f'#plan tr[data-beta="{nxt["beta_deg"]:g}"][data-phi="{nxt["phi_deg"]:g}"]'
        )
        sync_api.expect(next_row).to_have_class("is-next")
        sync_api.expect(next_row.locator("td.c-7")).to_have_text("0.93")
        with sqlite3.connect(db) as con:
            got = con.execute(
                "SELECT beta_deg, phi_deg, outcome, note, aborted_at_phi_deg, guard_level "
                "FROM records ORDER BY id"
            ).fetchall()
        assert got == [
            (first["beta_deg"], first["phi_deg"], "success", "held", None, 0.93),
            (second["beta_deg"], second["phi_deg"], "aborted", "", reached, 0.93),
        ]
        text = call(rig.url, "GET", "/api/outcomes.csv")[1]
        out = list(csv.DictReader(io.StringIO(text)))
        assert [(r["outcome"], r["aborted_at_phi_deg"], r["guard_level"]) for r in out] == [
            ("success", "", "0.93"),
            ("aborted", f"{reached:g}", "0.93"),
        ]
        assert_fits(page, PHONE["width"])
        page.screenshot(path=str(tmp_path / "rig-guard-390.png"), full_page=True)
        page.set_viewport_size(LAPTOP)
        assert_fits(page, LAPTOP["width"], plan=True)  # the guard's column too fits a laptop
        page.screenshot(path=str(tmp_path / "rig-guard-1366.png"), full_page=True)
        keep_shots(tmp_path, "rig-guard-390.png", "rig-guard-1366.png")
    finally:
        page.close()
        rig.stop()
