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


def _npz_format():
    """A format to register: the logs as one NumPy file (what a new writer plugs in as)."""
    import numpy as np

    from pushsafe.logs.writers import LogFormat

    def write(logs, out):
        p = out / "episode.npz"
        np.savez(p, t=logs.t, wrench=logs.wrench, quat=logs.quat, u=logs.commands)
        return {"npz": p}

    return LogFormat("npz", write, "NumPy arrays")


def test_one_registry_of_formats_for_simulate_and_the_campaigns_case_folders(
    tmp_path, monkeypatch, cli
):
    """A format registered once is written by ``simulate --export`` and by a case folder of a
    campaign flown against a truth, both from the same records (the push on +z, the vehicle's
    commands); an unknown name is refused before anything flies."""
    import numpy as np

    from pushsafe.logs import writers
    from pushsafe.planning import Case, make_plan
    from pushsafe.platform import load_platform
    from pushsafe.sim import executor
    from pushsafe.zones import ModelZones

    monkeypatch.setitem(writers.LOG_FORMATS, "npz", _npz_format())
    out = tmp_path / "ep"
    code, text, err = cli("simulate", "--beta", "60", "--phi", "10", "--out", out, "--no-render",
                          "--export", "npz", "--format", "json")  # fmt: skip
    assert code == 0, err
    assert json.loads(text)["files"]["npz"] == str(out / "episode.npz")
    a = np.load(out / "episode.npz")
    ep = json.loads((out / "episode.json").read_text())
    hold = a["t"] > a["t"][-1] - 1.0
    assert np.mean(a["wrench"][hold, 2]) == pytest.approx(ep["f_e_measured"], rel=0.02)

    paper = load_platform("x500-paper")
    ex = executor.SimulationExecutor(
        paper, None, 0, tmp_path / "camp", render=False, truth=paper, log_formats=("npz",)
    )
    ex.execute(make_plan([Case(60, 10)], ModelZones(paper)).to_run()[0])
    b = np.load(tmp_path / "camp" / "case-01_beta60_phi10" / "episode.npz")
    for k in ("t", "wrench", "quat", "u"):
        assert np.array_equal(a[k], b[k]), k

    code, _, err = cli("simulate", "--beta", "60", "--phi", "10", "--out", tmp_path / "no",
                       "--export", "hdf5")  # fmt: skip
    assert code == 2 and "--export 'hdf5': allowed: mcap, sqlite3, ros1, csv, ulog, npz" in err
    assert not (tmp_path / "no").exists()
