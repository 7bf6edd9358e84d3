"""Fixtures of the rig tests: a tiny tmpfs (a disk that fills up)."""

from __future__ import annotations

import subprocess

import pytest


@pytest.fixture
def tmpfs(tmp_path):
    """A 512 KiB tmpfs at tmp_path/fs, unmounted afterwards; skips where mounting fails (not root)."""
    d = tmp_path / "fs"
    d.mkdir()
    args = ["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(d)]
    try:
        subprocess.run(args, check=True, capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"this test needs a tmpfs mount ({' '.join(args)}): {exc}")
    yield d
    subprocess.run(["umount", "-l", str(d)], check=False, capture_output=True)
