"""Atomic and staged writes: all or nothing, normal file modes, one-line errors."""

from __future__ import annotations

import os
import stat

import pytest

from pushsafe._util import atomic_write, prepare_out_dir, staged_dir
from pushsafe.errors import OutputError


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
