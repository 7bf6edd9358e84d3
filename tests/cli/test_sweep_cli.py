"""`pushsafe sweep`: parsing, exit codes, output shape, Ctrl-C and kill -9."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")

from sweepdata import rows  # noqa: E402

from pushsafe.cli import main  # noqa: E402
from pushsafe.sweep import read_episodes  # noqa: E402

SMALL = ["sweep", "--backend", "static", "--beta", "30:90:30", "--phi", "0:30:5", "--samples", "5"]


def test_sweep_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = [*SMALL, "--seed", "3", "--out", str(out), "--workers", "1"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    text = captured.out
    assert text.startswith("sweep: 100 episodes run, 0 already done")
    assert "- P(failure) inside the safe zone" in text and text.rstrip().endswith("and figures")
    assert captured.err == ""  # not a terminal: no progress bar
    for name in ("report.md", "analysis.json", "pfailure_map.png", "sweep.json"):
        assert (out / name).exists()
    doc = json.loads((out / "analysis.json").read_text())
    assert {"safe_zone", "critical_zone", "eta_max_for_target", "lambda_at_p5"} <= set(doc)
    assert main(argv) == 2  # already there: refuses, overwrites nothing
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pushsafe sweep: error: --out ")
    assert "already holds a sweep" in err
    assert main([*argv, "--resume"]) == 0
    assert "0 episodes run" in capsys.readouterr().out
    assert main([*argv, "--resume", "--samples", "6"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--resume" in err and "differs in samples" in err


@pytest.mark.parametrize(
    ("extra", "flag"),
    [
        (["--beta", "0:90:10"], "--beta"),
        (["--beta", "90:30:10"], "--beta"),
        (["--phi", "a"], "--phi"),
        (["--phi", "0:30:0.0000001"], "--phi"),
        (["--samples", "0"], "--samples"),
        (["--samples", "100000"], "--samples"),  # over MAX_EPISODES
        (["--seed", "-1"], "--seed"),
        (["--chunk", "0"], "--chunk"),
        (["--chunk", "-5"], "--chunk"),
        (["--workers", "0"], "--workers"),
        (["--scheduler", "udp://x"], "--scheduler"),
        (["--uncertainty", "missing.toml"], "missing.toml"),
        (["--target", "2"], "--target"),
        (["--eta", "1.5"], "eta"),
    ],
)
def test_sweep_bad_input(tmp_path, monkeypatch, capsys, extra, flag):
    monkeypatch.chdir(tmp_path)
    code = main(["sweep", "--backend", "static", "--samples", "2", *extra])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("pushsafe sweep: error: ")
    assert flag in err
    assert not (tmp_path / "pushsafe-sweep").exists()


def test_out_that_is_a_file_is_one_line(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert main([*SMALL, "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "not a folder" in err


def test_backend_choices_come_from_the_registry(capsys):
    from pushsafe.sweep.backends import BACKENDS

    assert main(["sweep", "--backend", "nope"]) == 2
    err = capsys.readouterr().err
    assert all(name in err for name in BACKENDS)


def test_a_full_disk_while_writing_the_report_is_one_line_then_resume_works(
    tmp_path, capsys, monkeypatch
):
    import matplotlib.figure

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    out = tmp_path / "sw"
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    assert main([*SMALL, "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left" in err
    monkeypatch.undo()
    assert main([*SMALL, "--out", str(out), "--workers", "1", "--resume"]) == 0
    assert (out / "report.md").exists()


# -- interrupts, in a subprocess --------------------------------------------------------
#: 12,680 static episodes in chunks of 64: a few seconds on two cores.
BIG = ["--backend", "static", "--samples", "20", "--chunk", "64", "--workers", "2"]


def _start(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "pushsafe", "sweep", *BIG, "--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait_for_chunks(out: Path, proc: subprocess.Popen, n: int = 2) -> None:
    deadline = time.monotonic() + 120
    while not (out / "episodes" / f"part-{n:06d}.parquet").exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.02)


def _group(pgid: int) -> list[int]:
    """Live processes of the process group ``pgid`` (zombies excluded)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("scheduler", ["local", "dask-local"])
def test_ctrl_c_stops_keeps_the_chunks_and_resume_gives_the_uninterrupted_rows(tmp_path, scheduler):
    if scheduler == "dask-local":
        pytest.importorskip("distributed")
    out = tmp_path / "cut"
    proc = _start(out, "--scheduler", scheduler)
    _wait_for_chunks(out, proc)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends: the whole foreground group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    stored = read_episodes(out).num_rows
    assert 0 < stored < 12680 and f"{stored} of 12680 episodes stored" in lines[0]
    resume = lines[0].split("resume with: ", 1)[1]
    assert resume.endswith("--resume") and f"--out {out}" in resume
    deadline = time.monotonic() + 10
    while _group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group(proc.pid)  # no worker outlives the sweep
    argv = resume.split()[1:]
    assert main(argv) == 0
    main(["sweep", *BIG, "--out", str(tmp_path / "whole")])
    a, b = read_episodes(out), read_episodes(tmp_path / "whole")
    assert a.num_rows == b.num_rows == 12680
    assert rows(a) == rows(b)


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_the_main_process_leaves_no_worker(tmp_path):
    out = tmp_path / "k"
    proc = _start(out)
    _wait_for_chunks(out, proc, 1)
    assert len(_group(proc.pid)) >= 3  # the main process and two workers
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    deadline = time.monotonic() + 10
    while _group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group(proc.pid)


def test_progress_bar_only_when_asked_and_never_before_an_error(tmp_path, capsys):
    out = tmp_path / "sw"
    assert main([*SMALL, "--out", str(out), "--workers", "1", "--progress"]) == 0
    assert "episode" in capsys.readouterr().err  # the bar, forced on
    assert main([*SMALL, "--out", str(out), "--progress"]) == 2  # already holds a sweep
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pushsafe sweep: error: --out")
    assert main([*SMALL, "--out", str(tmp_path / "q"), "--workers", "1", "--no-progress"]) == 0
    assert capsys.readouterr().err == ""
