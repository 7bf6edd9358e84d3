"""Write or refuse, never half: read-only and full output folders for the assessment commands."""

from __future__ import annotations

import pytest

from pushsafe.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_assess_refuses_a_read_only_folder_before_printing(readonly_dir, capsys):
    code, out, err = run(capsys, "assess", "--out", str(readonly_dir), "--no-figures")
    assert code == 2
    line = _one_line(err)
    assert str(readonly_dir) in line and "Read-only" in line
    assert out == ""  # nothing printed before the refusal


def test_assess_on_a_full_disk_leaves_the_previous_state(full_dir, capsys):
    (full_dir / "zones.json").write_text("previous\n")
    code, out, err = run(capsys, "assess", "--out", str(full_dir))
    assert code == 2
    line = _one_line(err)
    assert str(full_dir) in line and "No space left" in line
    # all or nothing: the old file is untouched, no staging folder or partial figure is left
    assert (full_dir / "zones.json").read_text() == "previous\n"
    assert sorted(p.name for p in full_dir.iterdir()) == ["zones.json"]


def test_assess_into_a_fresh_full_folder_leaves_nothing(full_dir, capsys):
    target = full_dir / "sub"
    code, _, err = run(capsys, "assess", "--out", str(target))
    assert code == 2
    _one_line(err)
    assert list(target.iterdir()) == []


@pytest.mark.parametrize("name", ["plan.csv", "plan.json"])
def test_plan_out_read_only(readonly_dir, capsys, name):
    code, out, err = run(capsys, "plan", "--out", str(readonly_dir / name))
    assert code == 2
    assert "--out" in _one_line(err)
    assert out == ""


def test_plan_out_full_disk_keeps_the_old_plan(full_dir, capsys):
    big = full_dir / "filler"
    with pytest.raises(OSError):
        big.write_bytes(b"x" * (1 << 20))  # fill the 64 KiB file system
    old = full_dir / "plan.csv"
    old.write_text("")  # an empty old plan fits; the new one does not
    code, _, err = run(capsys, "plan", "--out", str(old))
    assert code == 2
    assert "No space left" in _one_line(err)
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
def test_plan_out_bad_targets(capsys, args, needle):
    code, out, err = run(capsys, *args)
    assert code == 2
    assert needle in _one_line(err)
    assert out == ""


@pytest.mark.parametrize("where", ["readonly_dir", "full_dir"])
def test_design_figure_is_written_whole_or_not_at_all(where, request, capsys):
    folder = request.getfixturevalue(where)
    argv = ["design", "--beta", "30,60,90", "--force", "2,4,6", "--figure", str(folder / "f.png")]
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert str(folder) in _one_line(err)
    assert list(folder.iterdir()) == []  # neither the PNG nor the SVG


def test_calibrate_refuses_a_read_only_folder_before_flying(readonly_dir, tmp_path, capsys):
    pytest.importorskip("mujoco", reason="calibrate flies the simulator (pushsafe[sim])")
    outcomes = tmp_path / "o.csv"
    outcomes.write_text("beta_deg,phi_deg,outcome\n60,15,failed\n90,5,success\n")
    code, out, err = run(
        capsys, "calibrate", "--outcomes", str(outcomes), "--params", "thrust_scale",
        "--samples", "2", "--out", str(readonly_dir / "cal"),
    )  # fmt: skip
    assert code == 2 and out == ""
    assert "Read-only" in _one_line(err)
