"""The simulator flies the vehicle as it can be: one rotor weaker, a thrust-stand curve, battery
sag with swaps, noisy logs, and PX4's own log format."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pyulog")

from pushsafe import paper_platform  # noqa: E402
from pushsafe.cli import main  # noqa: E402
from pushsafe.logs.writers import EpisodeLogs  # noqa: E402
from pushsafe.platform import ThrustTable  # noqa: E402
from pushsafe.sim.episode import EpisodeConfig  # noqa: E402
from pushsafe.sim.executor import run_truth_episode  # noqa: E402
from pushsafe.statics import equilibrium  # noqa: E402

BELIEF = paper_platform()
TABLE = ThrustTable(((0, 0), (0.25, 0.12), (0.5, 0.33), (0.75, 0.62), (1, 1)))


@pytest.fixture(scope="module")
def weak_episode():
    """(60, 20): the outer rotors (2, 3) carry 0.86 of T_max, the inner 0.79; rotor 2 at 80 %."""
    truth = replace(BELIEF, rotor_scale=(1.0, 0.8, 1.0, 1.0))
    return truth, run_truth_episode(truth, BELIEF, 60, 20, EpisodeConfig.for_case(20, None))


def test_the_weaker_rotor_saturates_alone(weak_episode):
    truth, ep = weak_episode
    share = equilibrium(BELIEF, math.radians(60), math.radians(20)).thrust / truth.rotor_t_max
    assert share[1] > 1.0 > max(share[[0, 2, 3]])  # the statics: only rotor 2 beyond its own
    assert ep.outcome.value == "rotor saturation" and 2 in ep.saturated_rotors
    cmd = np.asarray(ep.series.command)
    first = [np.argmax(cmd[:, i] >= truth.rotor_t_max[i] * (1 - 1e-9)) for i in range(4)]
    reached = [i + 1 for i in range(4) if np.any(cmd[:, i] >= truth.rotor_t_max[i] * (1 - 1e-9))]
    assert min(reached, key=lambda r: first[r - 1]) == 2  # the weak one reaches its own first
    same = run_truth_episode(BELIEF, BELIEF, 60, 20, EpisodeConfig.for_case(20, None))
    assert same.outcome.value != "rotor saturation"


def test_logged_commands_follow_the_table_and_each_rotor_s_ceiling(weak_episode):
    truth, ep = weak_episode
    t = replace(truth, thrust_curve=TABLE)
    logs = EpisodeLogs.of(ep.series, t)
    thrust = np.asarray(ep.series.thrust)
    np.testing.assert_allclose(TABLE.ratio(logs.commands) * t.rotor_t_max, thrust, atol=1e-9)


def test_log_noise_is_white_seeded_and_of_the_stated_size(weak_episode):
    truth, ep = weak_episode
    noisy = replace(truth, simulation=replace(truth.simulation, log_noise=(0.01, 0.5, 0.2)))
    a, b = EpisodeLogs.of(ep.series, noisy, 3), EpisodeLogs.of(ep.series, noisy, 3)
    clean = EpisodeLogs.of(ep.series, truth)
    np.testing.assert_array_equal(a.commands, b.commands)  # the same seed, the same noise
    inside = (clean.commands > 0.05) & (clean.commands < 0.95)
    du = (a.commands - clean.commands)[inside]
    assert np.std(du) == pytest.approx(0.01, rel=0.1) and abs(np.mean(du)) < 1e-3
    df = a.wrench[:, :3] - clean.wrench[:, :3]
    assert np.std(df) == pytest.approx(0.2, rel=0.1)
    np.testing.assert_array_equal(a.wrench[:, 3:], clean.wrench[:, 3:])
    from pushsafe.geometry import quat_to_roll

    dr = np.degrees(quat_to_roll(a.quat) - quat_to_roll(clean.quat))
    assert np.std(dr) == pytest.approx(0.5, rel=0.1)


def _truth_file(tmp_path: Path, extra: str) -> Path:
    f = tmp_path / "truth.toml"
    f.write_text(
        'name = "truth"\n[vehicle]\nmass = 2.1\nlever_arm = 0.266\n'
        "[manipulator]\nmass = 0.1\nb1 = 0.113\nb2 = 0.593\n"
        f"[thrust]\nmax_per_rotor = 8.4\n{extra}\n"
    )
    return f


@pytest.mark.slow
def test_a_campaign_swaps_batteries_records_them_and_logs_in_ulog(tmp_path, capsys):
    truth = _truth_file(tmp_path, "sag = 0.2\nbattery_s = 25")
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n90,5\n80,5\n90,10\n")
    out = tmp_path / "camp"
    rc = main(["campaign", "--cases", str(cases), "--truth", str(truth), "--headroom", "0.05",
               "--log-format", "ulog", "--no-render", "--out", str(out), "--format", "json"])  # fmt: skip
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    rows = list(csv.DictReader((out / "campaign.csv").open()))
    flights = [r for r in rows if r["outcome"] == "success"]
    assert len(flights) == 3
    # 9-second flights on a 25-second battery: two per battery, then a fresh one
    assert [r["battery"] for r in flights] == ["1", "1", "2"]
    charge = [float(r["charge"]) for r in flights]
    assert charge[0] == 1.0 and charge[1] == pytest.approx(1 - 9 / 25, abs=0.02)
    assert charge[2] == 1.0
    folders = sorted(p for p in out.iterdir() if p.is_dir())
    for f in folders:
        assert (f / "flight.ulg").is_file() and (f / "wrench.csv").is_file()
        assert not (f / "motors.csv").exists()
    # the learner reads the ULog folders back, through PX4's semantics
    rc = main(["learn", str(out), "--headroom", "0.05", "--format", "json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    d = json.loads(cap.out)
    assert all(f["windows"] for f in d["flights"])
    assert all("flight.ulg" in f["logs"]["attitude"] for f in d["flights"])


def test_log_format_without_a_truth_is_refused(one_line_error):
    one_line_error(["campaign", "--log-format", "ulog"], "--log-format", "--truth")
