"""Zones in integer degrees, as the paper's Table 1 prints them: runs like ``0 -> 7, 12 -> 14``."""

from __future__ import annotations

import math

from .intervals import ZoneIntervals
from .pointwise import Zone

__all__ = ["format_runs", "integer_degree_zones", "integer_ranges"]


def integer_ranges(values: list[int]) -> list[tuple[int, int]]:
    """Group sorted integers into ``(first, last)`` runs of consecutive values."""
    runs: list[tuple[int, int]] = []
    for v in values:
        if runs and v == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], v)
        else:
            runs.append((v, v))
    return runs


def integer_degree_zones(zi: ZoneIntervals) -> dict[Zone, list[tuple[int, int]]]:
    """The integer ``phi0`` (deg) in each zone, as runs like the paper's Table 1."""
    beta_deg = math.degrees(zi.beta0)
    ints = [d for d in range(0, math.ceil(beta_deg)) if d < beta_deg - 1e-9]
    by_zone: dict[Zone, list[int]] = {Zone.SAFE: [], Zone.CRITICAL: [], Zone.FAILURE: []}
    for d in ints:
        by_zone[zi.zone_of(math.radians(d))].append(d)
    return {z: integer_ranges(v) for z, v in by_zone.items()}


def format_runs(runs: list[tuple[int, int]]) -> str:
    """``"0 -> 7, 12 -> 14"``; ``"-"`` when empty."""
    if not runs:
        return "-"
    return ", ".join(f"{a} -> {b}" if a != b else f"{a}" for a, b in runs)
