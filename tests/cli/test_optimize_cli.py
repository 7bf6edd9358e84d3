"""The ``optimize`` command: JSON and table output, --out files, one-line errors (exit 2)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from pushsafe import load_platform
from pushsafe.cli import main


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


B1 = ("--beta", "30,60,90", "--vary", "manipulator.b1=0.02:0.4")


def test_optimize_json_and_table(capsys):
    code, out, err = _run(capsys, "optimize", *B1, "--format", "json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["vary"] == {"manipulator.b1": [0.02, 0.4]} and doc["surfaces"] == [30, 60, 90]
    assert doc["value_n"] > doc["baseline"]["value_n"]
    code, out, err = _run(capsys, "optimize", *B1, "--grid", "21")
    assert code == 0, err
    assert "Grid check: 21 points" in out and "Method: scipy.optimize.differential_evolution" in out
    assert "model = consistent, rotors checked = all, eta = 0.7" in out
    assert "Statics only" in out


def test_optimize_out_writes_a_platform_file_the_json_figures_and_report(capsys, tmp_path):
    out_dir = tmp_path / "opt"
    code, out, err = _run(capsys, "optimize", *B1, "--rotors", "outer", "--out", str(out_dir))
    assert code == 0, err
    names = {p.name for p in out_dir.iterdir()}
    assert {"optimized.toml", "optimize.json", "report.html", "fig_objective.png",
            "fig_objective.svg", "fig_surfaces.png", "fig_surfaces.svg"} == names  # fmt: skip
    doc = json.loads((out_dir / "optimize.json").read_text())
    assert doc["rotors"] == "outer"
    p = load_platform(out_dir / "optimized.toml")
    assert p.b1 == doc["best"]["manipulator.b1"]
    assert f"Wrote to {out_dir}/" in out
    html = (out_dir / "report.html").read_text()
    assert "<svg" in html and "pushsafe campaign" in html and 'src="http' not in html


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--vary", "manipulator.b3=0:1"], "--vary"),
        (["--vary", "name=0:1"], "--vary"),
        (["--vary", "manipulator.b1=0.3:0.1"], "--vary"),
        (["--vary", "manipulator.b1=0.1:20"], "--vary"),
        (["--vary", "manipulator.b1"], "--vary"),
        (["--vary", "manipulator.b1=0.1:0.2", "--beta", "0"], "--beta"),
        (["--vary", "manipulator.b1=0.1:0.2", "--eta", "2"], "--eta"),
        (["--vary", "manipulator.b1=0.1:0.2", "--grid", "1"], "--grid"),
        (["--vary", "manipulator.b1=0.1:0.2", "--platform", "nope.toml"], "platform"),
        (["--vary", "manipulator.b1=0.1:0.2", "--objective", "best"], "--objective"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, flag):
    argv = list(argv)
    if "--beta" not in argv:
        argv += ["--beta", "30,60"]
    code, out, err = _run(capsys, "optimize", *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("pushsafe optimize: error:") and flag in err


def test_a_bad_out_is_refused_before_the_work(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, out, err = _run(capsys, "optimize", *B1, "--out", str(f))
    assert code == 2 and out == "" and "--out" in err and len(err.strip().splitlines()) == 1


CHROMIUM = os.environ.get("PUSHSAFE_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"


@pytest.mark.browser
def test_the_report_fits_a_phone_without_sideways_scrolling(capsys, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM}")
    out_dir = tmp_path / "a-rather-long-folder-name-for-the-optimised-platform-files"
    argv = ["optimize", "--beta", "30,60,90", "--vary", "manipulator.b1=0.02:0.4",
            "--vary", "manipulator.b2=0.2:0.8", "--grid", "11", "--out", str(out_dir)]  # fmt: skip
    code, _, err = _run(capsys, *argv)
    assert code == 0, err
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 390, "height": 844})
        page.goto((out_dir / "report.html").as_uri())
        width = page.evaluate("document.documentElement.scrollWidth")
        figures = page.locator("figure svg").count()
        browser.close()
    assert width <= 390 and figures == 2
