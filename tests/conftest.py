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
