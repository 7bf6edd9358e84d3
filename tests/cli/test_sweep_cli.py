"""`pushsafe sweep`: parsing, exit codes, output shape, Ctrl-C and kill -9."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pyarrow")

import procs  # noqa: E402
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
    return procs.start("sweep", *BIG, "--out", str(out), *extra)


def _wait_for_chunks(out: Path, proc: subprocess.Popen, n: int = 2) -> None:
    procs.wait_for(lambda: (out / "episodes" / f"part-{n:06d}.parquet").exists(), proc)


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
    assert not procs.wait_until_empty(proc.pid)  # no worker outlives the sweep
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
    assert len(procs.group(proc.pid)) >= 3  # the main process and two workers
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    assert not procs.wait_until_empty(proc.pid)


def test_progress_bar_only_when_asked_and_never_before_an_error(tmp_path, capsys):
    out = tmp_path / "sw"
    assert main([*SMALL, "--out", str(out), "--workers", "1", "--progress"]) == 0
    assert "episode" in capsys.readouterr().err  # the bar, forced on
    assert main([*SMALL, "--out", str(out), "--progress"]) == 2  # already holds a sweep
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pushsafe sweep: error: --out")
    assert main([*SMALL, "--out", str(tmp_path / "q"), "--workers", "1", "--no-progress"]) == 0
    assert capsys.readouterr().err == ""


# -- a full disk, bounded workers, nothing lost ------------------------------------------
#: 2,800 static episodes: a part file of 300 episodes fits a 64 KiB file system, two do not.
FILLS = ["--backend", "static", "--samples", "200", "--workers", "1"]


def test_a_full_disk_while_storing_episodes_is_one_line_and_keeps_whole_parts(full_dir, capsys):
    out = full_dir / "x"
    assert main([*SMALL[:-2], *FILLS, "--chunk", "5000", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pushsafe sweep: error: --out ")
    assert "No space left on device" in err and "0 episodes stored" in err
    assert list(full_dir.iterdir()) == []  # the new folder is gone again, nothing half-written
    assert main([*SMALL[:-2], *FILLS, "--chunk", "300", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err
    stored = read_episodes(out).num_rows  # every part left is whole and readable
    assert stored > 0 and f"{stored} episodes stored; resume when there is room" in err
    assert sorted(p.name for p in (out / "episodes").iterdir()) == [
        f"part-{i:06d}.parquet" for i in range(stored // 300)
    ]  # no temporary file left


def test_workers_are_bounded_by_a_multiple_of_the_cores(tmp_path, capsys):
    from pushsafe.sweep.schedulers import WORKERS_PER_CORE

    too_many = WORKERS_PER_CORE * (os.cpu_count() or 1) + 1
    assert main([*SMALL, "--workers", str(too_many), "--out", str(tmp_path / "w")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pushsafe sweep: error: --workers {too_many}")
    assert f"at most {WORKERS_PER_CORE} per core" in err and not (tmp_path / "w").exists()
    assert f"at most {WORKERS_PER_CORE} per core" in main_help("sweep")


def main_help(command: str) -> str:
    res = subprocess.run(
        [sys.executable, "-m", "pushsafe", command, "--help"], capture_output=True, text=True
    )
    return " ".join(res.stdout.split())


#: 32 MuJoCo episodes: two chunks of the sim backend's 16, one worker, one after the other.
SIM_CUT = ["--beta", "60,90", "--phi", "10", "--samples", "16", "--seed", "3", "--workers", "1"]


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_keeps_every_finished_chunk_of_a_sim_sweep_and_resume_runs_only_the_rest(tmp_path):
    """Ctrl-C once the first chunk is stored: it is kept, the resume runs only the rest, and
    the rows are the uninterrupted sweep's, bit for bit."""
    pytest.importorskip("mujoco")
    out = tmp_path / "cut"
    proc = procs.start("sweep", *SIM_CUT, "--out", str(out))
    procs.wait_for(lambda: (out / "episodes" / "part-000000.parquet").exists(), proc, 600)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and len(err.strip().splitlines()) == 1, err
    stored = read_episodes(out).num_rows
    assert stored == 16 and "16 of 32 episodes stored" in err
    resume = err.strip().split("resume with: ", 1)[1].split()[1:]
    done = subprocess.run(
        [sys.executable, "-m", "pushsafe", *resume], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("sweep: 16 episodes run, 16 already done")
    whole = tmp_path / "whole"
    assert main(["sweep", *SIM_CUT, "--out", str(whole)]) == 0
    assert rows(read_episodes(out)) == rows(read_episodes(whole))
