"""Helpers of the sweep and simulator tests: a small static spec, comparable rows and an
uncertainty wider than the default in every quantity."""

from __future__ import annotations

from pushsafe.sweep import SweepSpec

#: Every quantity uncertain, wider than the default (exercises every perturbation); the
#: runner reference (tests/sim/data/runner_reference.json) was recorded with it.
WIDE = {
    "mass_scale": {"dist": "truncnorm", "mean": 1.0, "std": 0.03, "low": 0.9, "high": 1.1},
    "com_offset_y": {"dist": "uniform", "low": -0.02, "high": 0.02},
    "com_offset_z": {"dist": "uniform", "low": -0.02, "high": 0.02},
    "thrust_scale": {"dist": "uniform", "low": 0.85, "high": 1.0},
    "motor_time_constant": {"dist": "uniform", "low": 0.02, "high": 0.06},
    "attitude_bias_deg": {"dist": "uniform", "low": -2.0, "high": 2.0},
    "attitude_noise_deg": {"dist": "fixed", "value": 0.5},
    "surface_angle_error_deg": {"dist": "uniform", "low": -4.0, "high": 4.0},
    "friction": {"dist": "uniform", "low": 0.6, "high": 1.5},
    "standoff": {"dist": "uniform", "low": 0.02, "high": 0.2},
    "drag": {"dist": "uniform", "low": 0.0, "high": 1.5},
    "spring_damping": {"dist": "uniform", "low": 5.0, "high": 100.0},
    "gust_std": {"dist": "fixed", "value": 0.5},
}


def spec_for(paper, unc, betas=(30.0, 60.0, 90.0), phis=(0.0, 5.0, 10.0, 20.0, 30.0), samples=6):
    """A static-backend spec on a small grid (14 points)."""
    return SweepSpec(
        betas_deg=tuple(betas),
        phis_deg=tuple(phis),
        samples=samples,
        seed=7,
        backend="static",
        platform=paper.to_dict(),
        uncertainty=unc.to_dict(),
        options={},
    )


def comparable(rows):
    """Rows (dicts) with NaN made comparable (NaN != NaN)."""
    return [
        {k: ("nan" if isinstance(v, float) and v != v else v) for k, v in r.items()} for r in rows
    ]


def rows(table):
    """A table's rows with NaN made comparable."""
    return comparable(table.to_pylist())
