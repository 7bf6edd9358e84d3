"""Fixtures of the sweep library tests."""

from __future__ import annotations

import pytest

pytest.importorskip("pyarrow")

from pushsafe.sampling import load_uncertainty  # noqa: E402


@pytest.fixture(scope="module")
def unc():
    return load_uncertainty()
