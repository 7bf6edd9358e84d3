"""Every command that flies episodes runs them on the sweep's scheduler: Ctrl-C is one line
and exit 130 within seconds, kill -9 of the main process leaves no worker, a bad seed is one
line and exit 2 (sweep's own are in test_sweep_cli.py)."""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import procs
import pytest

from pushsafe.cli import main

REPO = Path(__file__).resolve().parents[2]
OUTCOMES = REPO / "docs" / "agreement" / "paper-outcomes.csv"

#: Each command with enough episodes to be stopped halfway (two workers where it takes them).
LONG = {
    "calibrate": ["calibrate", "--outcomes", str(OUTCOMES), "--params", "thrust_scale",
                  "--samples", "60", "--workers", "2", "--out", "{tmp}/cal"],
    "plan": ["plan", "--cases", "paper", "--uncertainty", "default", "--samples", "60"],
    "campaign": ["campaign", "--uncertainty", "default", "--samples", "60", "--no-render",
                 "--out", "{tmp}/camp"],
    "design": ["design", "--beta", "30,60,90", "--force", "2,4", "--uncertainty", "default",
               "--samples", "150000"],
    "rig": ["rig", "--cases", "paper", "--db", "{tmp}/rig.sqlite", "--uncertainty", "default",
            "--samples", "60000", "--port", "0"],
}  # fmt: skip
NEEDS_SIM = {"calibrate", "plan", "campaign"}


def _start(name: str, tmp: Path):
    if name in NEEDS_SIM:
        pytest.importorskip("mujoco")
    if name == "rig":
        pytest.importorskip("starlette")
    argv = [a.replace("{tmp}", str(tmp)) for a in LONG[name]]
    proc = procs.start(*argv, cwd=tmp)
    # the main process and two workers, then a moment for the workers to set themselves up
    procs.wait_for(lambda: len(procs.group(proc.pid)) >= 3, proc, 300)
    time.sleep(1.5)
    return proc


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("name", list(LONG))
def test_ctrl_c_stops_the_workers_with_one_line_and_exit_130(name, tmp_path):
    proc = _start(name, tmp_path)
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends: the whole foreground group
    _, err = proc.communicate(timeout=60)
    took = time.monotonic() - t0
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "interrupted" in lines[0], lines
    assert took < 20, took  # the workers are stopped, not waited for (it was 36 s)
    assert not procs.wait_until_empty(proc.pid)  # no worker outlives the command
    left = [p for p in tmp_path.rglob("*")]
    assert left == []  # nothing written, and no folder made for a run that flew nothing


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("name", list(LONG))
def test_kill_9_of_the_main_process_leaves_no_worker(name, tmp_path):
    proc = _start(name, tmp_path)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert not procs.wait_until_empty(proc.pid)


@pytest.mark.parametrize(
    "argv",
    [
        ["calibrate", "--outcomes", str(OUTCOMES), "--params", "thrust_scale", "--out", "c"],
        ["plan", "--cases", "paper", "--uncertainty", "default"],
        ["campaign", "--uncertainty", "default", "--out", "camp", "--no-render"],
        ["design", "--beta", "60", "--force", "4", "--uncertainty", "default"],
    ],
    ids=lambda a: a[0],
)
def test_a_negative_seed_is_one_line_and_exit_2(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--seed", "-5"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"pushsafe {argv[0]}: error: --seed -5"), err
    assert list(tmp_path.iterdir()) == []  # nothing made
