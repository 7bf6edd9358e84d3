"""Small utilities shared across pushsafe: JSON-safe values, TOML presets, CSV rows, runs of
True, and output written whole or not at all (atomic files, staged and replaced folders)."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Iterator, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputFileError, OutputError, PushsafeError

__all__ = [
    "atomic_path",
    "atomic_write",
    "check_path_name",
    "csv_records",
    "csv_row",
    "json_ready",
    "longest_run",
    "make_dirs",
    "prepare_out_dir",
    "read_toml",
    "remove_dirs",
    "replacing_dir",
    "staged_dir",
    "true_runs",
    "check_out_file",
    "write_files",
]


def json_ready(obj: Any) -> Any:
    """Nested dicts/lists made JSON-safe: NaN/inf -> None, NumPy scalars -> Python."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def read_toml(
    spec: str | Path, presets: dict[str, str], what: str, error: type[PushsafeError]
) -> tuple[dict, str]:
    """Parse a preset (``presets`` maps names to files in ``pushsafe.presets``) or a file.

    Returns the parsed data and its source (the preset name or the path).

    Raises
    ------
    error
        One line naming the file: missing, unreadable or not TOML.
    """
    name = str(spec)
    if name in presets:
        text = resources.files("pushsafe.presets").joinpath(presets[name]).read_text()
        source = name
    else:
        path = Path(name)
        if not path.is_file():
            known = ", ".join(presets)
            raise error(f"{what} {name!r} is neither a preset ({known}) nor a file")
        try:
            text = path.read_text(encoding="utf-8-sig")  # a BOM from an editor is fine
        except (OSError, UnicodeDecodeError) as exc:
            raise error(f"{what} file {name}: cannot be read ({exc})") from None
        source = str(path)
    try:
        return tomllib.loads(text), source
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} file {source}: not valid TOML ({exc})") from None
    except RecursionError:  # tomllib parses nested arrays and tables by recursion
        raise error(f"{what} file {source}: arrays or tables nested too deeply to read") from None


def _csv_error(exc: csv.Error) -> str:
    if "field larger than field limit" in str(exc):
        return f"a field is longer than {csv.field_size_limit() // 1024} KiB"
    return f"not a CSV row ({exc})"


def csv_row(line: str, source: str | Path, lineno: int | None = None) -> list[str]:
    """The fields of one CSV line; a line the ``csv`` module refuses is one line naming the file.

    Raises
    ------
    InputFileError
        ``"{source}: line {lineno}: a field is longer than 128 KiB"`` and the like.

    Examples
    --------
    >>> csv_row('60,"a, b"', "cases.csv")
    ['60', 'a, b']
    """
    try:
        return next(csv.reader([line]), [])
    except csv.Error as exc:
        where = f"{source}: line {lineno}" if lineno is not None else f"{source}"
        raise InputFileError(f"{where}: {_csv_error(exc)}") from None


def csv_records(lines: Sequence[str], source: str) -> tuple[list[str], list[dict[str, str]]]:
    """The header and the records of a CSV (as :class:`csv.DictReader` reads them), checked.

    ``lines`` are the CSV's lines (comments and blank lines already dropped);
    ``source`` names the file in the error (``"cases file x.csv"``).

    Raises
    ------
    InputFileError
        A line the ``csv`` module refuses (a field over its 128 KiB limit, ...),
        naming the record.
    """
    reader = csv.DictReader(lines)
    try:
        header = list(reader.fieldnames or [])
        records = list(reader)
    except csv.Error as exc:
        n = max(reader.reader.line_num - 1, 0)  # DictReader's own count lags on an error
        where = "the header" if n == 0 else f"data row {n}"
        raise InputFileError(f"{source}: {where}: {_csv_error(exc)}") from None
    return header, records


def true_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indices (stop exclusive) of every run of True in ``mask``.

    Examples
    --------
    >>> true_runs(np.array([0, 1, 1, 0, 1], bool))
    (array([1, 4]), array([3, 5]))
    """
    m = np.asarray(mask, dtype=bool).ravel()
    edges = np.flatnonzero(np.diff(np.concatenate([[False], m, [False]]).astype(np.int8)))
    return edges[0::2], edges[1::2]


def longest_run(mask: np.ndarray) -> tuple[int, int]:
    """Length and end index (exclusive) of the longest run of True in ``mask``; ``(0, 0)`` if none.

    Examples
    --------
    >>> longest_run(np.array([1, 1, 0, 1, 1, 1, 0], bool))
    (3, 6)
    """
    start, stop = true_runs(mask)
    if not start.size:
        return 0, 0
    j = int(np.argmax(stop - start))
    return int(stop[j] - start[j]), int(stop[j])


def check_path_name(path: str | Path, *, param: str | None = None) -> Path:
    """Refuse, in one line, a path the file system cannot hold (a name or a path too long).

    Checked before any work, so that ``--out`` with a 300-character name is a clear
    error rather than ``OSError: File name too long`` after the work is done.

    Raises
    ------
    OutputError
        Naming ``param`` (when given) and the part that is too long.
    """
    p = Path(path)
    base = _existing_ancestor(p)
    try:
        name_max = os.pathconf(base, "PC_NAME_MAX")
        path_max = os.pathconf(base, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096  # the Linux and macOS limits
    head = f"{param} = {_shorten(str(p))}" if param else _shorten(str(p))
    for part in p.parts:
        if len(os.fsencode(part)) > name_max:
            raise OutputError(
                f"{head}: a name of {len(os.fsencode(part))} bytes; this file system allows "
                f"{name_max}",
                param=param,
            )
    if len(os.fsencode(os.path.abspath(p))) >= path_max:
        raise OutputError(
            f"{head}: the path is longer than the {path_max} bytes allowed", param=param
        )
    return p


def _shorten(text: str, keep: int = 60) -> str:
    return text if len(text) <= keep else f"{text[: keep // 2]}...{text[-keep // 2 :]}"


def _existing_ancestor(p: Path) -> Path:
    """``p`` or the nearest of its parents that exists (``.`` for a relative path)."""
    for q in (p, *p.parents):
        try:
            if q.exists():
                return q
        except OSError:  # a name too long to look up
            continue
    return Path(".") if not p.is_absolute() else Path(p.anchor)


def make_dirs(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; returns those created, outermost first."""
    missing = []
    for q in (folder, *folder.parents):
        if q.is_dir() or q == q.parent:
            break
        missing.append(q)
    created = []
    try:
        for q in reversed(missing):
            q.mkdir()
            created.append(q)
    except BaseException:
        remove_dirs(created)
        raise
    return created


def remove_dirs(created: list[Path]) -> None:
    """Remove the folders :func:`make_dirs` created, innermost first, where still empty."""
    for q in reversed(created):
        with contextlib.suppress(OSError):
            q.rmdir()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    Whatever writes to the temporary path (a figure library, a bag writer) either
    completes and replaces ``path`` in one rename, or leaves ``path`` as it was.
    Missing folders on the way are made, and removed again if the write fails.
    Any OS error (read-only folder, full disk, a folder where a file is wanted) is
    raised as :class:`~pushsafe.errors.OutputError`, one line naming ``path``.
    """
    path = Path(path)
    tmp_path, created = _stage(path)
    done = False
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; a result is a normal file
        os.replace(tmp_path, path)
        done = True
    except OSError as exc:
        raise OutputError(f"{path}: cannot be written ({exc.strerror})") from None
    finally:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        if not done:
            remove_dirs(created)


def _stage(path: Path, param: str | None = None) -> tuple[Path, list[Path]]:
    """An empty temporary file beside ``path`` and the folders made for it (outermost
    first), after the checks every write makes: a name the file system can hold, not a
    folder. One line naming ``path`` (:class:`~pushsafe.errors.OutputError`) otherwise."""
    check_path_name(path, param=param)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, a file is wanted", param=param)
    created: list[Path] = []
    try:
        created = make_dirs(path.parent)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        remove_dirs(created)
        raise OutputError(f"{path}: cannot write there ({exc.strerror})", param=param) from None
    return Path(tmp), created


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` atomically; see :func:`atomic_path`."""
    with atomic_path(path) as tmp:
        try:
            with open(tmp, "wb") as fh:
                fh.write(data.encode("utf-8") if isinstance(data, str) else data)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise OutputError(f"{path}: cannot be written ({exc.strerror})") from None
    return Path(path)


def prepare_out_dir(path: str | Path, *, param: str = "out") -> Path:
    """Check, before any work, that the output folder can be made and written; make nothing.

    The folder (and any missing parents) is made by the writing itself
    (:func:`staged_dir`, :func:`atomic_path`, :func:`replacing_dir`), and removed
    again if that fails, so a run that fails or is interrupted leaves no new empty
    folder behind.

    Raises
    ------
    OutputError
        One line naming ``path`` and the reason (read-only, not a folder, a name
        too long, ...).
    """
    p = check_path_name(path, param=param)
    try:
        if p.exists() and not p.is_dir():
            raise OutputError(f"{param} = {path}: exists and is not a folder", param=param)
        base = _existing_ancestor(p)
        if not base.is_dir():
            raise OutputError(f"{param} = {path}: {base} is not a folder", param=param)
        fd, probe = tempfile.mkstemp(prefix=".pushsafe-probe-", dir=base)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(
            f"{param} = {path}: cannot write there ({exc.strerror or exc})", param=param
        ) from None
    return p


#: The file in an output folder that lists what the run that made it wrote there.
WRITTEN_LIST = ".pushsafe-written.json"


def _visible(folder: Path) -> dict[str, tuple[int, int]]:
    """The entries of ``folder`` not hidden, each with its inode and mtime (to see a change)."""
    out = {}
    with os.scandir(folder) as it:
        for e in it:
            if not e.name.startswith("."):
                st = e.stat(follow_symlinks=False)
                out[e.name] = (st.st_ino, st.st_mtime_ns)
    return out


def _written_before(folder: Path) -> list[str]:
    """The entries an earlier run listed in ``folder``'s :data:`WRITTEN_LIST` that still exist."""
    try:
        doc = json.loads((folder / WRITTEN_LIST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    names = doc.get("entries") if isinstance(doc, dict) else None
    if not isinstance(names, list):
        return []
    return [  # plain names only: a doctored list must not reach outside the folder
        n
        for n in names
        if isinstance(n, str)
        and n
        and n == Path(n).name
        and not n.startswith(".")
        and os.path.lexists(folder / n)
    ]


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


@contextlib.contextmanager
def replacing_dir(
    out: str | Path, *, param: str = "out", keep_on_interrupt: bool = False
) -> Iterator[Path]:
    """The output folder of one run: a folder an earlier run wrote is replaced as a whole.

    Yields ``out`` itself (made if missing), after moving the files an earlier
    run listed there (:data:`WRITTEN_LIST`) into a hidden folder beside them.
    When the body ends, :data:`WRITTEN_LIST` is rewritten with what this run
    wrote and the earlier files are deleted: the folder never mixes two runs.
    If the body fails (a full disk, an error, Ctrl-C unless ``keep_on_interrupt``),
    what it wrote is removed, the earlier files come back, and a folder made
    here is removed again. Files pushsafe did not write (not in the list) are
    left alone either way.

    ``keep_on_interrupt``: on Ctrl-C keep what was written, as a finished run
    (a campaign keeps the cases it flew).

    Raises
    ------
    OutputError
        One line naming ``out``: it cannot be made or written.
    """
    p = prepare_out_dir(out, param=param)
    created: list[Path] = []
    aside: Path | None = None
    moved: list[str] = []

    def put_back() -> None:
        if aside is not None:
            for n in moved:
                with contextlib.suppress(OSError):
                    os.rename(aside / n, p / n)
            with contextlib.suppress(OSError):
                aside.rmdir()
        remove_dirs(created)

    try:
        created = make_dirs(p)
        earlier = _written_before(p)
        if earlier:
            aside = Path(tempfile.mkdtemp(prefix=".pushsafe-previous-", dir=p))
            for n in earlier:
                os.rename(p / n, aside / n)
                moved.append(n)
        before = _visible(p)
    except OSError as exc:
        put_back()
        raise OutputError(
            f"{param} = {out}: cannot write there ({exc.strerror or exc})", param=param
        ) from None

    def written() -> list[str]:
        return sorted(n for n, st in _visible(p).items() if before.get(n) != st)

    def roll_back() -> None:
        for n in written():
            with contextlib.suppress(OSError):
                _remove(p / n)
        put_back()

    def finish() -> None:
        if created and not written():  # nothing written: no new folder either
            roll_back()
            return
        try:
            note = "what pushsafe wrote here; a later run into this folder replaces it as a whole"
            doc = {"entries": written(), "note": note}
            atomic_write(p / WRITTEN_LIST, json.dumps(doc, indent=1) + "\n")
        except BaseException:
            roll_back()
            raise
        for old in p.glob(".pushsafe-previous-*"):  # this run's, and any a kill -9 left
            shutil.rmtree(old, ignore_errors=True)

    try:
        yield p
    except KeyboardInterrupt:
        if keep_on_interrupt:
            finish()
        else:
            roll_back()
        raise
    except BaseException:
        roll_back()
        raise
    finish()


@contextlib.contextmanager
def staged_dir(out: str | Path) -> Iterator[Path]:
    """Yield a staging folder inside ``out``; on success move everything in it into ``out``.

    All or nothing: if the body raises (a full disk while writing a figure, say),
    the staging folder is removed and ``out`` keeps what it had; ``out`` itself
    (and missing parents) is made here and removed again on failure. An OS error
    becomes one :class:`~pushsafe.errors.OutputError` naming the file.
    """
    out = Path(out)
    created: list[Path] = []
    try:
        created = make_dirs(out)
        tmp = Path(tempfile.mkdtemp(prefix=".pushsafe-staging-", dir=out))
    except OSError as exc:
        remove_dirs(created)
        raise OutputError(f"{out}: cannot write there ({exc.strerror})") from None
    done = False
    try:
        try:
            yield tmp
            for f in sorted(tmp.iterdir()):
                target = out / f.name
                if target.is_dir() and not f.is_dir():
                    raise OutputError(f"{target}: is a folder, a file is wanted")
                if f.is_dir() and target.is_dir():  # a complete new folder replaces the old one
                    shutil.rmtree(target)
                os.replace(f, target)
            done = True
        except OSError as exc:
            where = exc.filename or out
            raise OutputError(f"{where}: cannot be written ({exc.strerror or exc})") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if not done:
            remove_dirs(created)


def check_out_file(path: str | Path, *, force: bool = False, param: str = "out") -> Path:
    """Make sure the file ``path`` can be written (its folder writable; replaced only with force).

    Called before any work, like :func:`prepare_out_dir` for a folder.

    Raises
    ------
    OutputError
        The file exists (without ``force``), is a folder, or its folder cannot be written.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{param} {p}: is a folder, a file is wanted", param=param)
    if p.exists() and not force:
        raise OutputError(f"{param} {p}: already exists; force=True replaces it", param=param)
    prepare_out_dir(p.parent if str(p.parent) else ".", param=param)
    return p


def write_files(files: dict[Path, bytes], *, param: str = "out") -> list[Path]:
    """Write several files together: all are replaced, or none is.

    Every file's content goes to a temporary file beside it first; the renames happen
    only once all were written. Each file it replaces is kept aside (a second link to it,
    else a copy) until the last rename: a rename that fails puts back the files the
    earlier renames replaced and removes those they created. Unlike :func:`staged_dir`,
    the files may lie in different folders and an error names the file, not a staging
    folder.

    Raises
    ------
    OutputError
        One line naming the file that could not be written and the reason.
    """
    paths = [Path(p) for p in files]
    tmps: dict[Path, Path] = {}
    kept: dict[Path, Path | None] = {}  # each replaced target's old file (None: there was none)
    created: list[Path] = []
    done: list[Path] = []

    def fail(path: Path, exc: OSError, what: str) -> OutputError:
        return OutputError(f"{path}: {what} ({exc.strerror})", param=param)

    try:
        for path, data in zip(paths, files.values(), strict=True):
            tmp, made = _stage(path, param)
            created += made
            tmps[path] = tmp
            try:
                with open(tmp, "wb") as fh:
                    fh.write(data)
                    fh.flush()
                    os.fsync(fh.fileno())
                os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a result is a normal file
            except OSError as exc:
                raise fail(path, exc, "cannot be written") from None
        for path, tmp in tmps.items():
            try:
                kept[path] = _keep_aside(path)
                os.replace(tmp, path)
            except OSError as exc:
                raise fail(path, exc, "cannot be written") from None
            done.append(path)
    except BaseException:
        for path in reversed(done):  # put back what the renames before the failure replaced
            with contextlib.suppress(OSError):
                old = kept.pop(path)
                if old is None:
                    path.unlink()
                else:
                    os.replace(old, path)
        for q in (*tmps.values(), *(k for k in kept.values() if k is not None)):
            with contextlib.suppress(OSError):
                q.unlink()
        remove_dirs(created)
        raise
    for old in kept.values():
        if old is not None:
            with contextlib.suppress(OSError):
                old.unlink()
    return paths


def _keep_aside(path: Path) -> Path | None:
    """A second name for ``path``'s current file beside it (a hard link, else a copy), so that
    a rename onto ``path`` can be undone; None where there is no file."""
    if not path.exists():
        return None
    fd, aside = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent)
    os.close(fd)
    os.unlink(aside)
    try:
        os.link(path, aside)
    except OSError:  # a file system without hard links
        try:
            shutil.copy2(path, aside)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(aside)
            raise
    return Path(aside)
