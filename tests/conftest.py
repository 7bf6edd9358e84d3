"""Shared fixtures: the paper's platform, the optional ../shared folder, ``pushsafe`` run in
this process (and its one-line refusals), small file systems (read-only, full) and the system
Chromium for the browser tests."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from pushsafe import paper_platform
from pushsafe.sim.render import choose_headless_gl

# before any test imports mujoco: a headless GL backend that is installed, or none
choose_headless_gl()

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
#: The Chromium the browser tests drive (``.ci/browser`` installs it in CI).
CHROMIUM = os.environ.get("PUSHSAFE_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="session")
def paper():
    return paper_platform()


@pytest.fixture(scope="session")
def shared() -> Path:
    """``../shared`` beside the repository; skips the test where it is absent."""
    if not (SHARED / "data").is_dir():
        pytest.skip(f"{SHARED} is absent (it exists in the project's CI, not in a user's clone)")
    return SHARED


# -- the command line, run in this process -------------------------------------------------------
def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="session")
def cli():
    """``cli(*argv) -> (exit code, stdout, stderr)``: ``pushsafe ARGV...`` run in this process.

    Arguments may be paths or numbers (each is passed as its ``str``). Session-scoped, so a
    module's fixture can run a command once for all its tests.
    """
    from pushsafe.cli import main

    def run(*argv):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([str(a) for a in argv])
        return code, out.getvalue(), err.getvalue()

    return run


@pytest.fixture(scope="session")
def one_line():
    """``one_line(err) -> str``: ``err`` is one line and holds no traceback; that line."""
    return _one_line


@pytest.fixture(scope="session")
def one_line_error(cli):
    """``one_line_error(argv, *needles) -> str``: ``pushsafe ARGV`` exits with code 2 and one
    line on stderr (no traceback) holding every needle; that line."""

    def check(argv, *needles: str) -> str:
        code, out, err = cli(*argv)
        assert code == 2, (out, err)
        line = _one_line(err)
        for n in needles:
            assert n in line, line
        return line

    return check


# -- small file systems: a disk that fills up, a read-only one -----------------------------------
class Tmpfs:
    """Mounts tmpfs file systems below ``root`` and unmounts them all at :meth:`close`.

    Mounting needs root; where it fails, the test skips with the reason.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self.mounted: list[Path] = []

    def _mount(self, *args: str) -> None:
        cmd = ["mount", *args]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=20)
        except (OSError, subprocess.SubprocessError) as exc:
            pytest.skip(f"this test needs a tmpfs mount ({' '.join(cmd)}): {exc}")
        if res.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here (needs root): {res.stderr.strip()}")

    def mount(self, name: str, size: str, *, read_only: bool = False) -> Path:
        """A new folder ``root/name`` on a tmpfs of ``size`` (``"64k"``, ``"1m"``)."""
        where = self.root / name
        where.mkdir(parents=True, exist_ok=True)
        self._mount("-t", "tmpfs", "-o", f"{'ro,' if read_only else ''}size={size}", "tmpfs",
                    str(where))  # fmt: skip
        self.mounted.append(where)
        return where

    def make_read_only(self, where: Path) -> None:
        """Remount the tmpfs at ``where`` read-only (what was written there stays)."""
        self._mount("-o", "remount,ro", str(where))

    def close(self) -> None:
        for where in reversed(self.mounted):
            subprocess.run(["umount", "-l", str(where)], check=False, capture_output=True)
        self.mounted.clear()


@pytest.fixture
def tmpfs_mounts(tmp_path):
    """A :class:`Tmpfs` below ``tmp_path``; every file system it mounted is unmounted after."""
    mounts = Tmpfs(tmp_path)
    yield mounts
    mounts.close()


@pytest.fixture
def readonly_dir(tmpfs_mounts) -> Path:
    """An existing folder on a read-only file system (chmod means nothing to root)."""
    return tmpfs_mounts.mount("ro", "64k", read_only=True)


@pytest.fixture
def full_dir(tmpfs_mounts) -> Path:
    """A folder on a 64 KiB file system: small files fit, a set of figures does not."""
    return tmpfs_mounts.mount("full", "64k")


@pytest.fixture
def tmpfs(tmpfs_mounts) -> Path:
    """A folder on a 1 MiB file system (room for a database or a report, then filled)."""
    return tmpfs_mounts.mount("fs", "1m")


# -- the browser tests ----------------------------------------------------------------------------
@pytest.fixture(scope="session")
def chromium() -> str:
    """The system Chromium; skips where it is absent, fails in CI (there they must run)."""
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI") == "true":
            pytest.fail(
                f"no Chromium at {CHROMIUM}: in CI the browser tests must run", pytrace=False
            )
        pytest.skip(
            f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium; .ci/run installs it)"
        )
    return CHROMIUM


@pytest.fixture(scope="module")
def browser(chromium):
    """A headless Chromium driven by Playwright, one per test module."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture(autouse=True)
def _sigint_as_found(request):
    """Each test starts with the SIGINT handler the one before it found: a test (or the code it
    runs in this process) that leaves another behind is named on stderr and the handler put
    back, so no later test depends on the order (a leaked handler made a Ctrl-C test fail)."""
    import signal
    import sys

    before = signal.getsignal(signal.SIGINT)
    yield
    after = signal.getsignal(signal.SIGINT)
    if after is not before:
        print(f"\n{request.node.nodeid}: left SIGINT handler {after!r}", file=sys.stderr)
        signal.signal(signal.SIGINT, before)
