"""Shared fixtures: the paper's platform and the optional ../shared folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from pushsafe import paper_platform
from pushsafe.sim.render import choose_headless_gl

# before any test imports mujoco: a headless GL backend that is installed, or none
choose_headless_gl()

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


@pytest.fixture(scope="session")
def paper():
    return paper_platform()


@pytest.fixture(scope="session")
def shared() -> Path:
    """``../shared`` beside the repository; skips the test where it is absent."""
    if not (SHARED / "data").is_dir():
        pytest.skip(f"{SHARED} is absent (it exists in the project's CI, not in a user's clone)")
    return SHARED


def _mount_tmpfs(where: Path, options: str) -> None:
    import subprocess

    where.mkdir(parents=True, exist_ok=True)
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True, text=True
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {res.stderr.strip()}")


def _umount(where: Path) -> None:
    import subprocess

    subprocess.run(["umount", "-l", str(where)], capture_output=True)


@pytest.fixture
def readonly_dir(tmp_path) -> Path:
    """An existing folder on a read-only file system (chmod means nothing to root)."""
    where = tmp_path / "ro"
    _mount_tmpfs(where, "ro,size=64k")
    yield where
    _umount(where)


@pytest.fixture
def full_dir(tmp_path) -> Path:
    """A folder on a 64 KiB file system: small files fit, a set of figures does not."""
    where = tmp_path / "full"
    _mount_tmpfs(where, "size=64k")
    yield where
    _umount(where)
