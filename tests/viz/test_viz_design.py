"""viz/design.py: the force envelope figure (``ForceEnvelope.plot``)."""

from __future__ import annotations

import numpy as np

from pushsafe.design import force_envelope
from pushsafe.zones import ZoneSettings


def test_envelope_figure_is_written(paper, tmp_path):
    env = force_envelope(
        paper, np.arange(2, 91, 2), settings=ZoneSettings(model="paper")
    )  # NaN where no safe ramp
    files = env.plot(tmp_path / "fig_force", marks=[(60, 4.0)])
    assert [f.suffix for f in files] == [".png", ".svg"]
    assert all(f.stat().st_size > 5_000 for f in files)
    assert "<svg" in files[1].read_text()
