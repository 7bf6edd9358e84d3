"""The simulator's commands (simulate, campaign): output shapes, files, exit codes, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the simulator extra (pushsafe[sim]) is not installed")

from pushsafe.cli import main  # noqa: E402


def test_cli_simulate_json_and_files(tmp_path, capsys):
    out = tmp_path / "ep"
    rc = main(
        [
            "simulate",
            "--beta",
            "80",
            "--phi",
            "10",
            "--out",
            str(out),
            "--format",
            "json",
            "--no-render",
        ]
    )
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    for key in (
        "outcome",
        "reason",
        "f_e_measured",
        "f_e_predicted",
        "roll_measured_deg",
        "roll_reference_deg",
        "rotor_thrust_measured",
        "rotor_thrust_predicted",
        "saturated_rotors",
        "sim_seconds",
        "wall_seconds",
        "realtime_factor",
    ):
        assert key in d
    assert d["outcome"] == "success"
    assert len(d["rotor_thrust_measured"]) == 4
    assert d["realtime_factor"] == pytest.approx(d["sim_seconds"] / d["wall_seconds"])
    for name in ("episode.json", "timeseries.csv", "plots.png"):
        assert (out / name).is_file()
    on_disk = json.loads((out / "episode.json").read_text())
    assert on_disk["f_e_measured"] == d["f_e_measured"]
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and "f_e_N" in header and "thrust1_N" in header
    rows = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert rows.shape[1] == len(header)


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--beta", "90", "--phi", "95"], "phi0 must be below beta0"),
        (["--beta", "90", "--phi", "5", "--duration", "-1"], "--duration -1"),
        (["--beta", "90", "--phi", "5", "--platform", "nope.toml"], "nope.toml"),
    ],
)
def test_cli_simulate_bad_input(tmp_path, capsys, args, needle):
    out = tmp_path / "never"
    rc = main(["simulate", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_campaign_short_case_list(tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n90,5\n60,30\n80,10\n")
    out = tmp_path / "camp"
    rc = main(
        [
            "campaign",
            "--cases",
            str(cases),
            "--out",
            str(out),
            "--duration",
            "6",
            "--no-render",
        ]
    )
    captured = capsys.readouterr()
    text = captured.out
    assert rc == 0
    assert captured.err == ""  # no progress bar when stderr is not a terminal
    assert "done: success" in text
    assert (out / "campaign.csv").is_file()
    assert (out / "evaluation.png").is_file()
    csv = (out / "campaign.csv").read_text()
    assert "not_run_failure_zone" in csv  # (60, 30) is never flown
    flown = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert len(flown) == 2
    for f in flown:
        assert (out / f / "episode.json").is_file()


def test_cli_campaign_bad_cases_file_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("beta,phi\n90,5\n")
    out = tmp_path / "camp"
    rc = main(["campaign", "--cases", str(bad), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "beta_deg" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_campaign_json(tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n80,5\n")
    out = tmp_path / "camp"
    argv = ["campaign", "--cases", str(cases), "--out", str(out), "--duration", "6"]
    rc = main([*argv, "--no-render", "--no-progress", "--format", "json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["cases"][0]["outcome"] == "success"
    assert d["episodes"][0]["f_e_measured"] > 0
    assert Path(d["files"]["evaluation"]).is_file()


def test_cli_campaign_with_uncertainty_shows_p_failure_beside_lambda(tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n80,5\n60,30\n")
    unc = tmp_path / "u.toml"
    unc.write_text('[mass_scale]\ndist = "uniform"\nlow = 0.98\nhigh = 1.02\n')
    out = tmp_path / "camp"
    argv = ["campaign", "--cases", str(cases), "--out", str(out), "--duration", "6"]
    argv += ["--uncertainty", str(unc), "--samples", "2", "--no-render", "--no-progress"]
    assert main([*argv, "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    rows = {(r["beta_deg"], r["phi_deg"]): r for r in d["p_failure"]}
    assert 0 <= rows[(80.0, 5.0)]["p_failure_low"] <= rows[(80.0, 5.0)]["p_failure"] <= 1
    assert rows[(60.0, 30.0)]["p_failure"] > 0.5  # the failure zone saturates
    assert "u.toml" in rows[(80.0, 5.0)]["model"] and "2 samples" in rows[(80.0, 5.0)]["model"]
