"""Small utilities shared across pushsafe: JSON-safe values, TOML presets, runs of True,
and atomic file writes."""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import tomllib
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OutputError, PushsafeError

__all__ = [
    "atomic_path",
    "atomic_write",
    "json_ready",
    "longest_run",
    "prepare_out_dir",
    "read_toml",
    "staged_dir",
    "true_runs",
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


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    Whatever writes to the temporary path (a figure library, a bag writer) either
    completes and replaces ``path`` in one rename, or leaves ``path`` as it was.
    Any OS error (read-only folder, full disk, a folder where a file is wanted) is
    raised as :class:`~pushsafe.errors.OutputError`, one line naming ``path``.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, a file is wanted")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write there ({exc.strerror})") from None
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; a result is a normal file
        os.replace(tmp_path, path)
    except OSError as exc:
        raise OutputError(f"{path}: cannot be written ({exc.strerror})") from None
    finally:
        with contextlib.suppress(OSError):
            tmp_path.unlink()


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
    """Create the output folder (and parents) and check that it can be written, before any work.

    Raises
    ------
    OutputError
        One line naming ``path`` and the reason (read-only, not a folder, ...).
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{param} = {path}: exists and is not a folder", param=param)
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".pushsafe-probe-", dir=p)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(
            f"{param} = {path}: cannot write there ({exc.strerror or exc})", param=param
        ) from None
    return p


@contextlib.contextmanager
def staged_dir(out: str | Path) -> Iterator[Path]:
    """Yield a staging folder inside ``out``; on success move everything in it into ``out``.

    All or nothing: if the body raises (a full disk while writing a figure, say),
    the staging folder is removed and ``out`` keeps what it had. An OS error
    becomes one :class:`~pushsafe.errors.OutputError` naming the file.
    """
    import shutil

    out = Path(out)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=".pushsafe-staging-", dir=out))
    except OSError as exc:
        raise OutputError(f"{out}: cannot write there ({exc.strerror})") from None
    try:
        try:
            yield tmp
        except OSError as exc:
            where = exc.filename or out
            raise OutputError(
                f"{where}: cannot be written ({exc.strerror or exc})"
            ) from None
        for f in sorted(tmp.iterdir()):
            target = out / f.name
            if target.is_dir() and not f.is_dir():
                raise OutputError(f"{target}: is a folder, a file is wanted")
            if f.is_dir() and target.is_dir():  # a complete new folder replaces the old one
                shutil.rmtree(target)
            os.replace(f, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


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
        raise OutputError(f"{param} {p}: already exists; set force to replace it", param=param)
    prepare_out_dir(p.parent if str(p.parent) else ".", param=param)
    return p


def write_files(files: dict[Path, bytes], *, param: str = "out") -> list[Path]:
    """Write several files together, each atomically: all are replaced, or none is.

    Every file's content goes to a temporary file beside it first (:func:`atomic_path`);
    the renames happen only once all were written. Unlike :func:`staged_dir`, the files
    may lie in different folders and an error names the file, not a staging folder.

    Raises
    ------
    OutputError
        One line naming the file that could not be written and the reason.
    """
    with contextlib.ExitStack() as stack:
        tmps = {Path(p): stack.enter_context(atomic_path(p)) for p in files}
        for (path, data), tmp in zip(files.items(), tmps.values(), strict=True):
            try:
                with open(tmp, "wb") as fh:
                    fh.write(data)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OSError as exc:
                raise OutputError(
                    f"{path}: cannot be written ({exc.strerror})", param=param
                ) from None
    return list(tmps)


__all__ += ["check_out_file", "write_files"]
