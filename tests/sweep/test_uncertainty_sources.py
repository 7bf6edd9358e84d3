"""Uncertainty files: no silent clipping, and every default has a stated reason."""

from __future__ import annotations

import re
from importlib import resources

import numpy as np
import pytest

from pushsafe.sampling import QUANTITIES, load_uncertainty, uncertainty_from_dict


def test_a_normal_on_a_bounded_quantity_is_refused_not_clipped():
    with pytest.raises(ValueError, match="truncnorm") as info:
        uncertainty_from_dict({"mass_scale": {"dist": "normal", "mean": 1.0, "std": 0.02}})
    assert "never clipped" in str(info.value)


def test_a_truncnorm_with_no_mass_inside_is_refused():
    bad = {"dist": "truncnorm", "mean": 1.0, "std": 0.01, "low": 1.3, "high": 1.4}
    with pytest.raises(ValueError, match="almost nothing"):
        uncertainty_from_dict({"thrust_scale": bad})


def test_samples_stay_inside_their_distribution_without_clipping():
    u = uncertainty_from_dict(
        {"thrust_scale": {"dist": "truncnorm", "mean": 0.7, "std": 0.2, "low": 0.65, "high": 1.25}}
    )
    rng = np.random.default_rng(0)
    x = np.array([u.sample(rng).thrust_scale for _ in range(2000)])
    assert x.min() >= 0.65 and x.max() <= 1.25
    # no pile-up at the bound (a clip would put many draws exactly there)
    assert np.mean(x == 0.65) == 0.0


def test_every_default_distribution_has_a_reason_above_it():
    text = (resources.files("pushsafe.presets") / "uncertainty-default.toml").read_text()
    lines = text.splitlines()
    tables = [i for i, ln in enumerate(lines) if re.match(r"^\[\w+\]", ln)]
    assert tables
    for i in tables:
        assert lines[i - 1].startswith("# ") and len(lines[i - 1]) > 20, lines[i]
    u = load_uncertainty()
    assert set(u.names()) <= set(QUANTITIES)
    assert "approach_speed" not in QUANTITIES  # no imposed approach speed
    # the thrust ceiling admits a hover-ratio estimate well off (both ways)
    d = u.get("thrust_scale")
    assert d.p("low") <= 0.7 and d.p("high") >= 1.2
