"""The ``optimize`` command: JSON and table output, --out files, one-line errors (exit 2)."""

from __future__ import annotations

import json

import pytest

from pushsafe import load_platform

B1 = ("--beta", "30,60,90", "--vary", "manipulator.b1=0.02:0.4")


def test_optimize_json_and_table(cli):
    code, out, err = cli("optimize", *B1, "--format", "json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["vary"] == {"manipulator.b1": [0.02, 0.4]} and doc["surfaces"] == [30, 60, 90]
    assert doc["value_n"] > doc["baseline"]["value_n"]
    code, out, err = cli("optimize", *B1, "--grid", "21")
    assert code == 0, err
    assert "Grid check: 21 points" in out and "Method: scipy.optimize.differential_evolution" in out
    assert "model = consistent, rotors checked = all, eta = 0.7" in out
    assert "Statics only" in out


def test_optimize_out_writes_a_platform_file_the_json_figures_and_report(cli, tmp_path):
    out_dir = tmp_path / "opt"
    code, out, err = cli("optimize", *B1, "--rotors", "outer", "--out", str(out_dir))
    assert code == 0, err
    names = {
        p.name for p in out_dir.iterdir() if not p.name.startswith(".")
    }  # the written list is hidden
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
def test_bad_input_is_one_line_exit_2(cli, argv, flag):
    argv = list(argv)
    if "--beta" not in argv:
        argv += ["--beta", "30,60"]
    code, out, err = cli("optimize", *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("pushsafe optimize: error:") and flag in err


def test_a_bad_out_is_refused_before_the_work(cli, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, out, err = cli("optimize", *B1, "--out", str(f))
    assert code == 2 and out == "" and "--out" in err and len(err.strip().splitlines()) == 1


@pytest.mark.browser
def test_the_report_fits_a_phone_without_sideways_scrolling(cli, tmp_path, browser):
    out_dir = tmp_path / "a-rather-long-folder-name-for-the-optimised-platform-files"
    argv = ["optimize", "--beta", "30,60,90", "--vary", "manipulator.b1=0.02:0.4",
            "--vary", "manipulator.b2=0.2:0.8", "--grid", "11", "--out", str(out_dir)]  # fmt: skip
    code, _, err = cli(*argv)
    assert code == 0, err
    page = browser.new_page(viewport={"width": 390, "height": 844})
    page.goto((out_dir / "report.html").as_uri())
    width = page.evaluate("document.documentElement.scrollWidth")
    figures = page.locator("figure svg").count()
    page.close()
    assert width <= 390 and figures == 2
