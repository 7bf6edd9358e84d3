"""simulate, campaign and plan --uncertainty: write or refuse, Ctrl-C keeps what was flown."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("mujoco", reason="the simulator extra (pushsafe[sim]) is not installed")


def test_simulate_refuses_a_read_only_folder_before_flying(readonly_dir, cli, one_line):
    t0 = time.perf_counter()
    code, out, err = cli("simulate", "--beta", "60", "--phi", "10", "--out", str(readonly_dir))
    assert code == 2 and out == ""
    assert "Read-only" in one_line(err)
    assert time.perf_counter() - t0 < 30  # refused up front (generous: a shared machine)


def test_simulate_on_a_full_disk_leaves_the_folder_as_it_was(full_dir, cli, one_line):
    (full_dir / "note.txt").write_text("keep me")
    code, _, err = cli(
        "simulate", "--beta", "60", "--phi", "10", "--out", str(full_dir), "--no-render"
    )
    assert code == 2
    assert "No space left" in one_line(err)
    assert sorted(p.name for p in full_dir.iterdir()) == ["note.txt"]


def test_campaign_refuses_a_read_only_folder(readonly_dir, cli, one_line):
    code, out, err = cli("campaign", "--out", str(readonly_dir), "--no-render")
    assert code == 2 and out == ""
    assert "Read-only" in one_line(err)


@pytest.mark.slow
def test_ctrl_c_keeps_the_cases_flown(tmp_path, one_line):
    """Ctrl-C after the first case: exit 130 with one line, every flown case kept.

    Each case flies 60 simulated seconds, so the ten left cannot finish before the
    signal lands: an ignored Ctrl-C ends with exit 0 here, and fails."""
    out = tmp_path / "camp"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pushsafe", "campaign", "--out", str(out), "--no-render",
         "--duration", "60"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.time() + 300
    while not (out / "campaign.csv").exists() and time.time() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    assert (out / "campaign.csv").exists(), "no case was flown in time"
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 20  # stopped in the case, not after the campaign
    line = one_line(err)
    assert "interrupted" in line and "cases flown" in line
    rows = list(csv.DictReader((out / "campaign.csv").read_text().splitlines()))
    done = [r for r in rows if r["status"].startswith("done")]
    assert done, rows
    folders = sorted(p for p in out.iterdir() if p.is_dir())
    assert len(folders) == len(done)  # every flown case has its folder, and nothing else
    for f in folders:
        assert json.loads((f / "episode.json").read_text())["outcome"]
        assert not f.name.startswith(".")


def test_plan_with_uncertainty_shows_p_failure_beside_lambda(tmp_path, cli):
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n60,15\n10,15\n")
    code, out, err = cli(
        "plan", "--cases", str(cases), "--uncertainty", "default", "--samples", "4",
        "--format", "json",
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads(out)
    rows = {(r["beta_deg"], r["phi_deg"]): r for r in doc["p_failure"]}
    crit = rows[(60, 15)]
    assert crit["lambda"] is not None and 0 <= crit["p_failure_low"] <= crit["p_failure"]
    assert crit["p_failure"] <= crit["p_failure_high"] <= 1 and "sim backend" in crit["model"]
    assert rows[(10, 15)]["p_failure"] is None  # outside the domain: not simulated
