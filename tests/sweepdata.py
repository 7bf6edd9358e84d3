"""Helpers of the sweep tests: a small static spec and comparable rows."""

from __future__ import annotations

from pushsafe.sweep import SweepSpec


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
