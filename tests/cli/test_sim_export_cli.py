"""simulate --export -> validate: the validator recovers the simulated force (issue 4, item 7)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("rosbags")

from pushsafe.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def episode_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "ep"
    argv = [
        "simulate",
        "--beta",
        "60",
        "--phi",
        "10",
        "--out",
        str(out),
        "--no-render",
        "--export",
        "mcap,ros1,csv",
        "--format",
        "json",
    ]
    assert main(argv) == 0
    return out


@pytest.mark.parametrize(
    "source",
    [
        ["--wrench", "episode_mcap", "--attitude", "episode_mcap"],
        ["--wrench", "episode.bag", "--attitude", "episode.bag"],
        ["--wrench", "wrench.csv", "--attitude", "attitude.csv", "--motors", "motors.csv"],
    ],
)
def test_validate_recovers_the_simulated_force(episode_dir, capsys, source):
    capsys.readouterr()
    ep = json.loads((episode_dir / "episode.json").read_text())
    args = [str(episode_dir / a) if i % 2 else a for i, a in enumerate(source)]
    # the exported wrench is the push on the board: the validator's default axis (+z)
    code = main(["validate", *args, "--beta", "60", "--format", "json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(out)
    assert doc["stats"]["n_windows"] >= 1
    w = max(doc["windows"], key=lambda w: w["duration_s"])
    assert w["f_meas"] == pytest.approx(ep["f_e_measured"], rel=0.02)


def test_export_needs_out_and_known_formats(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--beta", "60", "--phi", "10", "--export", "csv"]) == 2
    assert "--export needs --out" in capsys.readouterr().err
    assert main(["simulate", "--beta", "60", "--phi", "10", "--out", "x", "--export", "hdf5"]) == 2
    err = capsys.readouterr().err
    assert "allowed: mcap, sqlite3, ros1, csv" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
