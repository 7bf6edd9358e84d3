"""Write or refuse, never half: read-only, full and used output folders, for every writing command.

A failed or interrupted run leaves no new folder; a used ``--out`` is replaced as a whole (the
files an earlier run wrote there), never mixed with the new run's, and files pushsafe did not
write are left alone.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

needs_sim = pytest.mark.skipif(
    importlib.util.find_spec("mujoco") is None, reason="the simulator extra (pushsafe[sim])"
)
needs_logs = pytest.mark.skipif(
    importlib.util.find_spec("rosbags") is None, reason="the logs extra (pushsafe[logs])"
)


def test_assess_refuses_a_read_only_folder_before_printing(readonly_dir, cli, one_line):
    code, out, err = cli("assess", "--out", str(readonly_dir), "--no-figures")
    assert code == 2
    line = one_line(err)
    assert str(readonly_dir) in line and "Read-only" in line
    assert out == ""  # nothing printed before the refusal


def test_assess_on_a_full_disk_leaves_the_previous_state(full_dir, cli, one_line):
    (full_dir / "zones.json").write_text("previous\n")
    code, out, err = cli("assess", "--out", str(full_dir))
    assert code == 2
    line = one_line(err)
    assert str(full_dir) in line and "No space left" in line
    # all or nothing: the old file is untouched, no staging folder or partial figure is left
    assert (full_dir / "zones.json").read_text() == "previous\n"
    assert sorted(p.name for p in full_dir.iterdir()) == ["zones.json"]


def test_assess_into_a_fresh_full_folder_leaves_nothing(full_dir, cli, one_line):
    target = full_dir / "sub"
    code, _, err = cli("assess", "--out", str(target))
    assert code == 2
    one_line(err)
    assert not target.exists()  # not even the empty folder


@pytest.mark.parametrize("name", ["plan.csv", "plan.json"])
def test_plan_out_read_only(readonly_dir, cli, one_line, name):
    code, out, err = cli("plan", "--out", str(readonly_dir / name))
    assert code == 2
    assert "--out" in one_line(err)
    assert out == ""


def test_plan_out_full_disk_keeps_the_old_plan(full_dir, cli, one_line):
    big = full_dir / "filler"
    with pytest.raises(OSError):
        big.write_bytes(b"x" * (1 << 20))  # fill the 64 KiB file system
    old = full_dir / "plan.csv"
    old.write_text("")  # an empty old plan fits; the new one does not
    code, _, err = cli("plan", "--out", str(old))
    assert code == 2
    assert "No space left" in one_line(err)
    assert old.read_text() == ""
    assert sorted(p.name for p in full_dir.iterdir()) == ["filler", "plan.csv"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["plan", "--out", "."], "is a folder"),
        (["plan", "--out", "plan.txt"], ".csv or .json"),
        (["plan", "--out", "no/such/folder/plan.csv"], "does not exist"),
    ],
)
def test_plan_out_bad_targets(cli, one_line, args, needle):
    code, out, err = cli(*args)
    assert code == 2
    assert needle in one_line(err)
    assert out == ""


@pytest.mark.parametrize("where", ["readonly_dir", "full_dir"])
def test_design_figure_is_written_whole_or_not_at_all(where, request, cli, one_line):
    folder = request.getfixturevalue(where)
    argv = ["design", "--beta", "30,60,90", "--force", "2,4,6", "--figure", str(folder / "f.png")]
    code, _, err = cli(*argv)
    assert code == 2
    assert str(folder) in one_line(err)
    assert list(folder.iterdir()) == []  # neither the PNG nor the SVG


def test_calibrate_refuses_a_read_only_folder_before_flying(readonly_dir, tmp_path, cli, one_line):
    pytest.importorskip("mujoco", reason="calibrate flies the simulator (pushsafe[sim])")
    outcomes = tmp_path / "o.csv"
    outcomes.write_text("beta_deg,phi_deg,outcome\n60,15,failed\n90,5,success\n")
    code, out, err = cli(
        "calibrate", "--outcomes", str(outcomes), "--params", "thrust_scale",
        "--samples", "2", "--out", str(readonly_dir / "cal"),
    )  # fmt: skip
    assert code == 2 and out == ""
    assert "Read-only" in one_line(err)


# -- a failed or interrupted run leaves no new folder, in every writing command -----------------
def _one_case(tmp_path):
    cases = tmp_path / "one.csv"
    cases.write_text("beta_deg,phi_deg\n60,5\n")
    return str(cases)


def _validate(tmp_path):
    from logsynth import push

    from pushsafe.logs.writers import write_attitude_csv, write_wrench_csv

    t, w, q = push(dt=0.01)
    wrench = write_wrench_csv(tmp_path / "w.csv", t, w)
    attitude = write_attitude_csv(tmp_path / "a.csv", t, q)
    return ["validate", "--beta", "60", "--wrench", str(wrench), "--attitude", str(attitude)]


def _outcomes(tmp_path):
    p = tmp_path / "o.csv"
    p.write_text("beta_deg,phi_deg,outcome\n60,15,failed\n90,5,success\n")
    return str(p)


WRITERS = {  # command -> argv before --out (tmp_path -> list)
    "assess": lambda tmp: ["assess"],
    "simulate": lambda tmp: ["simulate", "--beta", "60", "--phi", "5", "--no-render"],
    "campaign": lambda tmp: ["campaign", "--cases", _one_case(tmp), "--no-render"],
    "validate": _validate,
    "calibrate": lambda tmp: [
        "calibrate",
        "--outcomes",
        _outcomes(tmp),
        "--params",
        "thrust_scale",
        "--samples",
        "2",
    ],  # fmt: skip
}
NEEDS = {"simulate": needs_sim, "campaign": needs_sim, "validate": needs_logs}
NEEDS["calibrate"] = needs_sim


@pytest.mark.parametrize("command", [pytest.param(c, marks=NEEDS.get(c, ())) for c in WRITERS])
def test_a_run_that_fails_on_a_full_disk_leaves_no_new_folder(
    command, full_dir, tmp_path, cli, one_line
):
    argv = WRITERS[command](tmp_path)
    code, out, err = cli(*argv, "--out", str(full_dir / "new" / "deeper"))
    assert code == 2, (out, err)
    assert "No space left" in one_line(err)
    assert list(full_dir.iterdir()) == []  # neither "new" nor "new/deeper"


@needs_sim
@pytest.mark.parametrize("command", ["simulate", "campaign"])
def test_an_interrupted_run_leaves_no_new_folder(command, tmp_path, monkeypatch, cli):
    from pushsafe.sim import episode, executor

    def interrupted(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(episode, "run_episode", interrupted)  # Ctrl-C during the flight
    monkeypatch.setattr(executor, "run_episode", interrupted)
    code, _, err = cli(*WRITERS[command](tmp_path), "--out", str(tmp_path / "new"))
    assert code == 130, err
    assert "interrupted" in err or "aborted" in err
    assert not (tmp_path / "new").exists()


# -- a used --out is replaced as a whole: never two runs' files mixed ----------------------------
def _visible(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


def test_assess_replaces_an_earlier_runs_files_as_a_whole(tmp_path, cli):
    out = tmp_path / "res"
    assert cli("assess", "--out", str(out))[0] == 0
    assert "fig_zones.png" in _visible(out)
    (out / "notes.txt").write_text("mine")
    code, stdout, err = cli("assess", "--out", str(out), "--no-figures")
    assert code == 0, err
    assert _visible(out) == ["notes.txt", "plan.csv", "report.html", "zones.csv", "zones.json"]
    assert (out / "notes.txt").read_text() == "mine"
    assert "Wrote to" in stdout and "fig_" not in stdout


@needs_sim
def test_simulate_into_a_used_folder_leaves_no_file_of_the_earlier_run(tmp_path, cli):
    """The issue's case: the first run's wrench.csv made `validate` report a 28 % error."""
    mix = str(tmp_path / "mix")
    code, _, err = cli(
        "simulate", "--beta", "60", "--phi", "10", "--out", mix, "--export", "csv",
        "--no-render",
    )  # fmt: skip
    assert code == 0, err
    assert {"wrench.csv", "attitude.csv", "motors.csv"} <= set(_visible(tmp_path / "mix"))
    code, _, err = cli("simulate", "--beta", "90", "--phi", "20", "--out", mix, "--no-render")
    assert code == 0, err
    assert _visible(tmp_path / "mix") == ["episode.json", "plots.png", "timeseries.csv"]
    assert json.loads((tmp_path / "mix" / "episode.json").read_text())["beta_deg"] == 90


@needs_sim
def test_a_second_campaign_replaces_the_first_ones_case_folders(tmp_path, cli):
    out = str(tmp_path / "camp")
    first = tmp_path / "first.csv"
    first.write_text("beta_deg,phi_deg\n90,5\n")
    second = tmp_path / "second.csv"
    second.write_text("beta_deg,phi_deg\n80,5\n")
    for cases in (first, second):
        code, _, err = cli(
            "campaign", "--cases", str(cases), "--out", out, "--no-render",
            "--duration", "5",
        )  # fmt: skip
        assert code == 0, err
    names = _visible(tmp_path / "camp")
    assert names == ["campaign.csv", "case-01_beta80_phi5", "evaluation.png"], names


@pytest.mark.parametrize("command", ["optimize", "learn"])
def test_a_used_out_is_replaced_as_a_whole_and_a_users_file_kept(command, tmp_path, cli):
    out = tmp_path / "res"
    argv = {
        "optimize": ["optimize", "--beta", "60,90", "--vary", "manipulator.b1=0.08:0.2"],
        "learn": ["learn", str(REPO / "examples" / "outcomes.csv"), "--headroom", "0.05",
                  "--no-figure"],
    }[command]  # fmt: skip
    assert cli(*argv, "--out", out)[0] == 0
    first = _visible(out)
    (out / "notes.txt").write_text("mine")
    (out / first[0]).write_text("stale")  # a file of the earlier run, changed since
    code, _, err = cli(*argv, "--out", out)
    assert code == 0, err
    assert _visible(out) == sorted([*first, "notes.txt"])
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / first[0]).read_bytes() != b"stale"
    listed = json.loads((out / ".pushsafe-written.json").read_text())["entries"]
    assert "notes.txt" not in listed and set(first) <= set(listed)


@pytest.mark.parametrize("command", ["assess", "simulate", "campaign", "optimize", "learn",
                                     "calibrate"])  # fmt: skip
def test_help_says_a_used_out_is_replaced_as_a_whole(command, cli):
    code, out, _ = cli(command, "--help")
    assert code == 0
    assert "replaced as a whole" in " ".join(out.split())
