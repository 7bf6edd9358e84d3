"""Closing the loop: a simulated push, written in the validator's formats, validated.

Needs the ``sim`` extra (MuJoCo) and the ``logs`` extra (rosbags); skipped without them.
"""

from __future__ import annotations

import json

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("rosbags")

from pushsafe.logs.writers import (  # noqa: E402
    write_attitude_csv,
    write_episode_mcap,
    write_motors_csv,
    write_wrench_csv,
)
from pushsafe.platform import load_platform  # noqa: E402
from pushsafe.sim.episode import run_episode  # noqa: E402


@pytest.fixture(scope="module")
def episode():
    ep = run_episode(load_platform("x500-paper"), 60.0, 10.0, seed=0)
    assert ep.outcome.ok, ep.reason
    return ep


def _check(out: str, ep) -> dict:
    d = json.loads(out)
    assert d["stats"]["n_windows"] == 1
    w = d["windows"][0]
    # the validator recovers the simulated force (the episode's hold-window mean)
    assert w["f_meas"] == pytest.approx(ep.f_e_measured, rel=0.02)
    assert w["phi0_deg"] == pytest.approx(abs(ep.roll_measured_deg), abs=0.5)
    assert w["f_pred"] == pytest.approx(ep.f_e_predicted, rel=0.05)
    return d


def test_simulate_mcap_validate(episode, tmp_path, cli):
    s = episode.series
    bag = write_episode_mcap(tmp_path / "episode", s.time, s.wrench, s.quaternion)
    # the simulated sensor reads the push on -z of the board frame
    rc, out, err = cli(
        "validate",
        "--wrench",
        bag,
        "--attitude",
        bag,
        "--beta",
        "60",
        "--normal-axis",
        "-z",
        "--format",
        "json",
    )
    assert rc == 0, err
    _check(out, episode)


def test_simulate_csv_validate(episode, tmp_path, cli):
    s = episode.series
    t_max = load_platform("x500-paper").t_max
    w = write_wrench_csv(tmp_path / "wrench.csv", s.time, s.wrench)
    a = write_attitude_csv(tmp_path / "attitude.csv", s.time, s.quaternion)
    m = write_motors_csv(tmp_path / "motors.csv", s.time, s.thrust / t_max)
    args = ["--wrench", w, "--attitude", a, "--motors", m, "--beta", "60"]
    rc, out, err = cli("validate", *args, "--normal-axis", "-z", "--format", "json")
    assert rc == 0, err
    d = _check(out, episode)
    win = d["windows"][0]
    # the simulated rotors (thrust / T_max) against the prediction
    for logged, pred in zip(win["u_logged"], win["u_pred"], strict=True):
        assert logged == pytest.approx(pred, abs=0.03)


def test_simulator_timeseries_csv_reads_with_column_names(episode, tmp_path, cli):
    s = episode.series
    p = tmp_path / "timeseries.csv"
    s.write_csv(p)
    cols = [x for k in ("fx", "fy", "fz") for x in ("--column", f"{k}=ft_{k}_N")]
    rc, out, err = cli(
        "validate",
        "--wrench",
        p,
        "--attitude",
        p,
        "--beta",
        "60",
        "--normal-axis",
        "-z",
        "--format",
        "json",
        *cols,
    )
    assert rc == 0, err
    _check(out, episode)
