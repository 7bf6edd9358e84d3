"""Atomic, staged and replaced writes: all or nothing, no folder left by a failure, normal file
modes, one-line errors; CSV, TOML and path names the standard library refuses."""

from __future__ import annotations

import csv
import json
import os
import stat

import pytest

from pushsafe._util import (
    WRITTEN_LIST,
    atomic_write,
    check_path_name,
    csv_records,
    csv_row,
    prepare_out_dir,
    read_toml,
    replacing_dir,
    staged_dir,
)
from pushsafe.errors import InputFileError, OutputError, PushsafeError


def test_atomic_write_makes_a_normal_file(tmp_path):
    p = atomic_write(tmp_path / "a.txt", "hello")
    assert p.read_text() == "hello"
    mask = os.umask(0o022)
    os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.txt"]  # no temporary left


def test_atomic_write_refuses_a_folder(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputError, match="is a folder"):
        atomic_write(tmp_path / "d", "x")


def test_staged_dir_moves_everything_or_nothing(tmp_path):
    (tmp_path / "keep.txt").write_text("old")
    with pytest.raises(OutputError, match="No space"), staged_dir(tmp_path) as tmp:
        (tmp / "keep.txt").write_text("new")
        raise OSError(28, "No space left on device", str(tmp / "big.png"))
    assert (tmp_path / "keep.txt").read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["keep.txt"]
    with staged_dir(tmp_path) as tmp:
        (tmp / "keep.txt").write_text("new")
        (tmp / "more.txt").write_text("more")
    assert (tmp_path / "keep.txt").read_text() == "new"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["keep.txt", "more.txt"]


def test_prepare_out_dir_names_the_parameter(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(OutputError) as info:
        prepare_out_dir(f, param="out")
    assert info.value.param == "out" and "not a folder" in str(info.value)


# -- folders made only when written, and removed again on failure ---------------------------
def test_prepare_out_dir_checks_and_makes_nothing(tmp_path):
    target = tmp_path / "a" / "b"
    assert prepare_out_dir(target) == target
    assert not (tmp_path / "a").exists()
    assert sorted(tmp_path.iterdir()) == []  # no probe left either


def test_staged_dir_makes_the_folder_only_when_it_writes(tmp_path):
    target = tmp_path / "a" / "b"
    with pytest.raises(OutputError, match="No space"), staged_dir(target) as tmp:
        (tmp / "x.txt").write_text("x")
        raise OSError(28, "No space left on device", str(tmp / "big.png"))
    assert not (tmp_path / "a").exists()  # the folders made for it are gone again
    with pytest.raises(KeyboardInterrupt), staged_dir(target):
        raise KeyboardInterrupt
    assert not (tmp_path / "a").exists()
    with staged_dir(target) as tmp:
        (tmp / "x.txt").write_text("x")
    assert sorted(x.name for x in target.iterdir()) == ["x.txt"]


def test_atomic_write_makes_missing_folders_and_removes_them_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "new" / "f.txt"
    real = os.replace

    def full(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OutputError, match="No space"):
        atomic_write(target, "x")
    assert not (tmp_path / "new").exists()
    monkeypatch.setattr(os, "replace", real)
    assert atomic_write(target, "x").read_text() == "x"


# -- a used folder is replaced as a whole -------------------------------------------------------
def _names(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


def test_replacing_dir_replaces_an_earlier_runs_files_as_a_whole(tmp_path):
    out = tmp_path / "out"
    with replacing_dir(out) as d:
        assert d == out
        (d / "a.csv").write_text("first")
        (d / "old-only.csv").write_text("first")
        (d / "sub").mkdir()
        (d / "sub" / "x").write_text("first")
    (out / "mine.txt").write_text("the user's")  # not pushsafe's: left alone
    with replacing_dir(out) as d:
        (d / "a.csv").write_text("second")
    assert _names(out) == ["a.csv", "mine.txt"]
    assert (out / "a.csv").read_text() == "second"
    assert (out / "mine.txt").read_text() == "the user's"
    assert not list(out.glob(".pushsafe-previous-*"))


@pytest.mark.parametrize("stop", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_a_failed_run_leaves_the_earlier_one_as_it_was(tmp_path, stop):
    out = tmp_path / "out"
    with replacing_dir(out) as d:
        (d / "a.csv").write_text("first")
    (out / "mine.txt").write_text("the user's")
    with pytest.raises(type(stop)), replacing_dir(out) as d:
        assert _names(d) == ["mine.txt"]  # the earlier run's files wait aside meanwhile
        (d / "a.csv").write_text("second, half")
        (d / "b.csv").write_text("second, half")
        raise stop
    assert _names(out) == ["a.csv", "mine.txt"]
    assert (out / "a.csv").read_text() == "first"
    assert not list(out.glob(".pushsafe-previous-*"))
    with replacing_dir(out) as d:  # and the list still says what the first run wrote
        pass
    assert _names(out) == ["mine.txt"]


def test_a_failed_run_into_a_new_folder_leaves_no_folder(tmp_path):
    with pytest.raises(OutputError), replacing_dir(tmp_path / "a" / "b") as d:
        (d / "x.csv").write_text("x")
        raise OutputError("no space")
    assert list(tmp_path.iterdir()) == []


def test_keep_on_interrupt_keeps_what_was_written_as_the_run(tmp_path):
    out = tmp_path / "out"
    with replacing_dir(out) as d:
        (d / "old.csv").write_text("first")
    with pytest.raises(KeyboardInterrupt), replacing_dir(out, keep_on_interrupt=True) as d:
        (d / "case-1").mkdir()
        raise KeyboardInterrupt
    assert _names(out) == ["case-1"]
    with replacing_dir(out):
        pass
    assert _names(out) == []


def test_a_doctored_list_cannot_reach_outside_the_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "precious").write_text("keep")
    (out / "here.txt").write_text("keep")
    names = ["../precious", str(tmp_path / "precious"), ".", "..", "", 3]
    (out / WRITTEN_LIST).write_text(json.dumps({"entries": names}))
    with replacing_dir(out) as d:
        (d / "new.csv").write_text("x")
    assert (tmp_path / "precious").read_text() == "keep"
    assert _names(out) == ["here.txt", "new.csv"]
    (out / WRITTEN_LIST).write_text("not json")
    with replacing_dir(out):
        pass
    assert _names(out) == ["here.txt", "new.csv"]  # an unreadable list: nothing is pushsafe's


# -- inputs that the csv, tomllib and os modules refuse: one line naming the input --------------
def test_a_csv_field_over_the_csv_limit_names_the_file_and_row():
    big = "1" * (csv.field_size_limit() + 1)
    with pytest.raises(InputFileError, match=r"^cases x\.csv: data row 2: a field is longer"):
        csv_records(["beta_deg,phi_deg", "60,5", f"60,{big}"], "cases x.csv")
    with pytest.raises(InputFileError, match=r"^cases x\.csv: the header: "):
        csv_records([f"beta_deg,{big}"], "cases x.csv")
    with pytest.raises(InputFileError, match=r"^w\.csv: line 7: a field is longer than 128 KiB"):
        csv_row(f"0,{big}", "w.csv", 7)
    assert csv_records(["a,b", "1,2"], "x") == (["a", "b"], [{"a": "1", "b": "2"}])


def test_a_deeply_nested_toml_is_one_line(tmp_path):
    p = tmp_path / "deep.toml"
    p.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(PushsafeError, match=r"^platform file .*deep\.toml: .* nested too deeply"):
        read_toml(p, {}, "platform", PushsafeError)
    p.write_text("a = " + "[" * 20 + "]" * 20 + "\n")  # modest nesting still reads
    assert read_toml(p, {}, "platform", PushsafeError)[0]["a"]


def test_names_too_long_for_the_file_system_are_refused_up_front(tmp_path):
    long = "a" * 300
    with pytest.raises(OutputError, match=r"^out = .*: a name of 300 bytes") as info:
        prepare_out_dir(tmp_path / long / "x")
    assert info.value.param == "out" and long not in str(info.value)  # shortened in the line
    with pytest.raises(OutputError, match="a name of 304 bytes"):
        atomic_write(tmp_path / f"{long}.csv", "x")
    assert check_path_name(tmp_path / ("a" * 255)) == tmp_path / ("a" * 255)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_run_that_wrote_nothing_leaves_no_new_folder(tmp_path):
    with pytest.raises(KeyboardInterrupt), replacing_dir(tmp_path / "new", keep_on_interrupt=True):
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
