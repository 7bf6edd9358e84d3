"""A write that fails halfway leaves the old files as they were: failed for real, not mocked.

docs/architecture.md, "Outputs are written or refused, never half": ``atomic_write`` replaces
one file in one rename or leaves it as it was, ``write_files`` replaces all its files or none,
``staged_dir`` moves a set of files into a folder only when every one was written. Here each is
made to fail in the middle of writing by the kernel or by the serialiser, with nothing of
pushsafe or of ``os`` replaced:

* the file-size limit (``RLIMIT_FSIZE``, in a child process; ``SIGXFSZ`` ignored, so the
  write returns ``EFBIG``): a write stops after the limit's bytes, as on a full disk;
* a serialiser that raises after it has written part of its output (``json.dump`` meeting a
  value it cannot encode);
* where the tests may mount file systems (root): a full 64 KiB tmpfs (``ENOSPC`` in the
  middle of a file), and a tmpfs remounted read-only after the files were staged.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pushsafe._util import atomic_path, atomic_write, staged_dir, write_files
from pushsafe.errors import OutputError

SRC = Path(__file__).resolve().parents[2] / "src"
LIMIT = 64 * 1024  # bytes a child may write to any one file
BIG = 1024 * 1024  # what it tries to write


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every entry of ``folder`` (hidden ones too), with the bytes of each file."""
    return {
        p.name: (p.read_bytes() if p.is_file() else b"<folder>") for p in sorted(folder.iterdir())
    }


def in_child(body: str, folder: Path) -> dict:
    """Run ``body`` in a child whose files may not grow past ``LIMIT`` bytes; its JSON result.

    ``body`` runs with ``folder`` as ``F`` (a ``Path``) and sets ``result`` (a dict). The child
    first writes a plain file past the limit, to show the kernel really stops it halfway.
    """
    script = (
        textwrap.dedent(
            f"""
        import json, resource, signal, sys
        from pathlib import Path
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({LIMIT}, resource.RLIM_INFINITY))
        F = Path(sys.argv[1])
        probe = F.parent / "probe.bin"
        try:
            with open(probe, "wb") as fh:
                fh.write(b"p" * {BIG})
            cut = None
        except OSError as exc:
            cut = (exc.errno, probe.stat().st_size)
        probe.unlink()
        result = {{"probe": cut}}
        """
        )
        + textwrap.dedent(body)
        + "\nprint(json.dumps(result))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(SRC))
    res = subprocess.run(
        [sys.executable, "-c", script, str(folder)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout.strip().splitlines()[-1])
    assert doc["probe"] == [errno.EFBIG, LIMIT], doc  # a write cut off after LIMIT bytes
    return doc


@pytest.fixture
def old(tmp_path):
    """A folder holding an earlier run's files (and a file pushsafe did not write)."""
    f = tmp_path / "out"
    f.mkdir()
    (f / "a.csv").write_text("old a\n" * 100)
    (f / "b.png").write_bytes(b"\x89PNG old b" * 50)
    (f / "mine.txt").write_text("the user's own")
    return f


# -- the kernel stops the write halfway ---------------------------------------------------------
def test_atomic_write_cut_off_halfway_leaves_the_old_file(old):
    before = snapshot(old)
    doc = in_child(
        f"""
        from pushsafe._util import atomic_write
        from pushsafe.errors import OutputError
        try:
            atomic_write(F / "a.csv", "new a\\n" * {BIG // 6})
            result["raised"] = None
        except OutputError as exc:
            result["raised"] = str(exc)
        """,
        old,
    )
    assert doc["raised"] is not None and "a.csv" in doc["raised"] and "\n" not in doc["raised"]
    assert "File too large" in doc["raised"]
    assert snapshot(old) == before  # the old file, and no temporary file beside it


def test_write_files_cut_off_in_the_second_file_replaces_neither(old):
    before = snapshot(old)
    doc = in_child(
        f"""
        from pushsafe._util import write_files
        from pushsafe.errors import OutputError
        try:
            write_files({{F / "a.csv": b"new a\\n" * 100, F / "b.png": b"n" * {BIG}}})
            result["raised"] = None
        except OutputError as exc:
            result["raised"] = str(exc)
        """,
        old,
    )
    assert doc["raised"] is not None and "b.png" in doc["raised"]
    assert snapshot(old) == before  # a.csv was written in full, and still not put in place


def test_staged_dir_cut_off_in_a_figure_moves_nothing(old):
    before = snapshot(old)
    doc = in_child(
        f"""
        from pushsafe._util import staged_dir
        from pushsafe.errors import OutputError
        try:
            with staged_dir(F) as tmp:
                (tmp / "a.csv").write_text("new a")
                (tmp / "new.json").write_text("{{}}")
                (tmp / "b.png").write_bytes(b"n" * {BIG})
            result["raised"] = None
        except OutputError as exc:
            result["raised"] = str(exc)
        """,
        old,
    )
    assert doc["raised"] is not None and "File too large" in doc["raised"]
    assert snapshot(old) == before  # nothing moved in, no staging folder left


def test_the_same_writes_succeed_without_the_limit(old):
    """The writes above fail only by the fault: unlimited, each replaces what it should."""
    atomic_write(old / "a.csv", "new a\n" * (BIG // 6))
    write_files({old / "a.csv": b"A", old / "b.png": b"n" * BIG})
    with staged_dir(old) as tmp:
        (tmp / "new.json").write_text("{}")
    assert snapshot(old) == {
        "a.csv": b"A",
        "b.png": b"n" * BIG,
        "mine.txt": b"the user's own",
        "new.json": b"{}",
    }


# -- the serialiser fails halfway ---------------------------------------------------------------
class Unencodable:
    """A value ``json`` cannot encode: ``json.dump`` raises on meeting it."""


def test_a_serialiser_that_raises_halfway_leaves_the_old_file(old):
    target = old / "a.csv"
    before = snapshot(old)
    doc = {"rows": [[i, i * 0.5, "x" * 40] for i in range(5000)] + [Unencodable()]}
    written = {}
    with pytest.raises(TypeError, match="not JSON serializable"):
        with atomic_path(target) as tmp:
            with open(tmp, "w") as fh:
                try:
                    json.dump(doc, fh)  # writes chunk by chunk, then meets the last row
                finally:
                    fh.flush()
                    written["bytes"] = tmp.stat().st_size
    assert written["bytes"] > 100_000  # most of the document was on disk when it failed
    assert snapshot(old) == before


# -- real small file systems (root only; each skips with the reason elsewhere) ------------------
def test_a_full_disk_halfway_through_the_second_file_replaces_neither(full_dir):
    (full_dir / "a.csv").write_bytes(b"old a" * 100)
    (full_dir / "b.png").write_bytes(b"old b" * 100)
    before = snapshot(full_dir)
    with pytest.raises(OutputError, match="No space left") as info:
        write_files({full_dir / "a.csv": b"new a" * 1000, full_dir / "b.png": b"n" * BIG})
    assert "b.png" in str(info.value)
    assert snapshot(full_dir) == before
    with pytest.raises(OutputError, match="No space left"):
        atomic_write(full_dir / "a.csv", b"n" * BIG)
    assert snapshot(full_dir) == before


def test_a_folder_made_read_only_after_staging_keeps_its_files(tmpfs_mounts):
    out = tmpfs_mounts.mount("ro-later", "1m")
    (out / "a.csv").write_text("old a")
    (out / "mine.txt").write_text("the user's own")
    with pytest.raises(OutputError, match="Read-only file system"):
        with staged_dir(out) as tmp:
            (tmp / "a.csv").write_text("new a")
            (tmp / "b.png").write_bytes(b"new b")
            tmpfs_mounts.make_read_only(out)  # every file staged; now nothing can be moved
    assert (out / "a.csv").read_text() == "old a"
    assert (out / "mine.txt").read_text() == "the user's own"
    assert not (out / "b.png").exists()


# -- a rename fails after another has been done -------------------------------------------------
def test_write_files_a_rename_failing_puts_back_what_the_earlier_ones_replaced(
    tmp_path, monkeypatch
):
    """The second rename meets a folder another program made where its file was (a real
    ``EISDIR`` from the kernel; only the moment is arranged): the file the first rename
    replaced is put back (or removed, where the write created it), and nothing is left
    beside them."""
    import pushsafe._util as util

    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir()
    two.mkdir()
    (one / "a.csv").write_bytes(b"old a")
    (two / "b.png").write_bytes(b"old b")
    new = tmp_path / "new" / "deep" / "c.txt"
    real = os.replace
    renamed = []

    def second_meets_a_folder(src, dst):
        if Path(src).suffix == ".tmp":  # a staged file going into place
            renamed.append(Path(dst))
            if len(renamed) == 2:  # another program: a folder where this file was
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(dst)
                os.mkdir(dst)
                (Path(dst) / "theirs").write_bytes(b"x")
        return real(src, dst)

    monkeypatch.setattr(util.os, "replace", second_meets_a_folder)
    files = {one / "a.csv": b"new a", new: b"c", two / "b.png": b"new b"}
    for first in files:  # each file renamed first in its turn
        order = {first: files[first], **{k: v for k, v in files.items() if k != first}}
        renamed.clear()
        with pytest.raises(OutputError) as err:
            write_files(order)
        hit = renamed[1]
        assert str(hit) in str(err.value) and "\n" not in str(err.value)
        assert renamed[0] != hit and renamed[0] in files  # one rename was done before it
        olds = {one / "a.csv": b"old a", two / "b.png": b"old b"}
        for path, old in olds.items():
            if path != hit:  # put back, no temporary or kept file beside it
                assert snapshot(path.parent) == {path.name: old}
        if new != hit:
            assert not (tmp_path / "new").exists()  # created by the write: gone, its folders too
        assert sorted(hit.iterdir()) == [hit / "theirs"]  # the other program's folder, untouched
        for q in (hit / "theirs", hit):  # clear the obstacle for the next turn
            q.unlink() if q.is_file() else q.rmdir()
        if hit in olds:
            hit.write_bytes(olds[hit])
        else:
            for q in (new.parent, new.parent.parent):
                q.rmdir()
    monkeypatch.setattr(util.os, "replace", real)
    write_files(files)  # unhindered, it writes them all
    assert {p: p.read_bytes() for p in files} == files
