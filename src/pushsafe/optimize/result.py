"""What :func:`~pushsafe.optimize.optimize` found: the optimum, the baseline, the grid
cross-check and the plateau, with its text, JSON, files and figures.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._util import json_ready, prepare_out_dir, staged_dir
from ..errors import PushsafeError
from ..zones import (
    ZoneSettings,
)
from .keys import Vary

__all__ = ["GridCheck", "OptimizeResult", "Plateau", "SurfaceForce"]


# -- results -------------------------------------------------------------------
@dataclass(frozen=True)
class SurfaceForce:
    """Largest ramp force on one surface before and after (N)."""

    beta_deg: float
    baseline_n: float
    best_n: float

    def to_dict(self) -> dict[str, Any]:
        return {"beta_deg": self.beta_deg, "baseline_n": self.baseline_n, "best_n": self.best_n}


@dataclass(frozen=True, eq=False)
class GridCheck:
    """The dense grid of the same objective, beside the optimiser.

    Attributes
    ----------
    axes : tuple of ndarray
        The grid's values of each varied key.
    values : ndarray
        Objective at every grid point, N, shape ``(len(axes[0]), ...)``; NaN where skipped.
    forces : ndarray
        Per-surface ramp limits, N, shape ``values.shape + (surfaces,)``.
    best : dict
        The grid point with the largest objective (key -> value).
    best_value_n : float
        Its objective, N.
    gap : float
        Optimiser's value minus the grid's best, N (>= 0: the optimiser found at least as much).
    """

    axes: tuple[np.ndarray, ...]
    values: np.ndarray
    forces: np.ndarray
    best: dict[str, float]
    best_value_n: float
    gap: float

    @property
    def points(self) -> int:
        return int(self.values.size)

    def to_dict(self) -> dict[str, Any]:
        return {"points": self.points, "best_value_n": self.best_value_n, "gap": self.gap}


@dataclass(frozen=True)
class Plateau:
    """Where the optimum is not one point: the equally good points found and their extent.

    Attributes
    ----------
    extent : dict
        Key -> ``(low, high)`` of the equally good points (within 1e-6 relative).
    samples : tuple of tuple of float
        The distinct equally good points found (flat grid points, local optima), in the
        order of the varied keys.
    """

    extent: dict[str, tuple[float, float]]
    samples: tuple[tuple[float, ...], ...]

    @property
    def points(self) -> int:
        """How many equally good points were found."""
        return len(self.samples)

    def to_dict(self) -> dict[str, Any]:
        return {"extent": {k: list(v) for k, v in self.extent.items()}, "points": self.points}

    def describe(self) -> str:
        """One sentence: where the equally good points lie."""
        ext = ", ".join(f"{k} in [{a:.6g}, {b:.6g}]" for k, (a, b) in self.extent.items())
        return (
            f"equally good values (within 1e-6) span {ext} "
            f"({self.points} points found; the set may reach further); the one reported "
            "keeps the most on the next-worst surface, then the next (leximin)"
        )


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """The platform values that give the largest safe push, with the evidence beside them.

    Attributes
    ----------
    platform, source : str
        The platform's name and where it came from.
    settings : ZoneSettings
        How zones were judged.
    objective, limit : str
        ``worst`` or ``mean`` over the surfaces, of the ``safe`` or ``critical`` ramp limit.
    betas_deg : tuple of float
        The surfaces served, deg.
    vary : tuple of Vary
        The varied keys and their bounds.
    best : dict
        Key -> value at the optimum (the plateau's middle where there is one).
    value_n : float
        The objective there, N.
    baseline : dict
        Key -> the file's value (None where the file leaves it to its default).
    baseline_value_n : float
        The objective of the file's platform, N.
    per_surface : tuple of SurfaceForce
        Each surface's ramp limit before and after.
    grid : GridCheck
        The dense-grid cross-check.
    plateau : Plateau or None
        The optimum's flat extent, where it is flat.
    evaluated : int
        Distinct candidates evaluated (optimiser and grid).
    skipped : tuple of (str, int)
        Why candidates were skipped (one message of each kind) and how many.
    method : str
        The optimisation method, in words.
    notes : tuple of str
        What the run changed or found that a reader must know.
    toml_text : str
        ``optimized.toml``: the platform file with the optimum applied.
    optimizer_s, grid_s : float
        Wall time of the optimiser and of the grid, s (not in :meth:`to_dict`).
    """

    platform: str
    source: str
    settings: ZoneSettings
    objective: str
    limit: str
    betas_deg: tuple[float, ...]
    vary: tuple[Vary, ...]
    best: dict[str, float]
    value_n: float
    baseline: dict[str, float | None]
    baseline_value_n: float
    per_surface: tuple[SurfaceForce, ...]
    grid: GridCheck
    plateau: Plateau | None
    evaluated: int
    skipped: tuple[tuple[str, int], ...]
    method: str
    notes: tuple[str, ...] = ()
    toml_text: str = ""
    optimizer_s: float = field(default=0.0, compare=False)
    grid_s: float = field(default=0.0, compare=False)

    @property
    def objective_text(self) -> str:
        """The objective in words."""
        return _objective_text(self.objective, self.limit, self.betas_deg)

    def to_dict(self) -> dict[str, Any]:
        """The ``optimize --format json`` document (forces in N, angles in deg)."""
        return json_ready(
            {
                "objective": self.objective,
                "limit": self.limit,
                "surfaces": list(self.betas_deg),
                "vary": {v.key: [v.low, v.high] for v in self.vary},
                "best": dict(self.best),
                "value_n": self.value_n,
                "baseline": {**self.baseline, "value_n": self.baseline_value_n},
                "per_surface": [s.to_dict() for s in self.per_surface],
                "grid_check": self.grid.to_dict(),
                "method": self.method,
                "plateau": None if self.plateau is None else self.plateau.to_dict(),
                "skipped": {
                    "count": sum(n for _, n in self.skipped),
                    "of": self.evaluated,
                    "reasons": [{"reason": r, "count": n} for r, n in self.skipped],
                },
                "platform": self.platform,
                **self.settings.to_dict(),
                "notes": list(self.notes),
            }
        )

    def to_table(self) -> str:
        """The text ``optimize`` prints."""

        def pct(new, old):
            return f" ({100 * (new / old - 1):+.1f} %)" if old and math.isfinite(old) else ""

        keys = [v.key for v in self.vary]
        lines = [
            f"{self.platform} ({self.source}); {self.settings.describe()}",
            f"Objective: {self.objective_text}.",
            "Varied: " + ", ".join(f"{v.key} in [{v.low:g}, {v.high:g}]" for v in self.vary),
            "",
        ]
        rows = [["", *keys, "objective"]]
        rows.append(
            ["baseline (the file)"]
            + ["default" if self.baseline[k] is None else f"{self.baseline[k]:.6g}" for k in keys]
            + [f"{self.baseline_value_n:.3f} N"]
        )
        rows.append(
            ["best"]
            + [f"{self.best[k]:.6g}" for k in keys]
            + [f"{self.value_n:.3f} N{pct(self.value_n, self.baseline_value_n)}"]
        )
        lines.append(_text_table(rows))
        lines.append("")
        surf = [["beta0 (deg)", "baseline (N)", "best (N)"]]
        surf += [
            [
                f"{s.beta_deg:g}",
                f"{s.baseline_n:.3f}",
                f"{s.best_n:.3f}{pct(s.best_n, s.baseline_n)}",
            ]
            for s in self.per_surface
        ]
        what = "safe" if self.limit == "safe" else "critical"
        lines.append(f"Largest ramp-{what} force per surface:")
        lines.append(_text_table(surf))
        lines.append("")
        g = self.grid
        lines.append(
            f"Grid check: {g.points} points, best {g.best_value_n:.4f} N; the optimiser's "
            f"{self.value_n:.4f} N is {g.gap:+.2g} N from it."
        )
        lines.append(
            f"Plateau: the optimum is not one point: {self.plateau.describe()}."
            if self.plateau is not None
            else "Plateau: none (the optimum is one point at the grid's resolution)."
        )
        n_skip = sum(n for _, n in self.skipped)
        lines.append(f"Skipped candidates: {n_skip} of {self.evaluated}")
        lines += [f"  {n} x {r}" for r, n in self.skipped]
        lines.append(f"Method: {self.method}")
        lines += [f"Note: {n}" for n in self.notes]
        lines.append(
            "Statics only: a longer or heavier link also changes the inertia and the dynamics; "
            "rehearse the optimised platform with `pushsafe campaign` before building it."
        )
        return "\n".join(lines)

    def write(self, out: str | Path, *, figures: bool = True) -> list[Path]:
        """Write ``optimized.toml``, ``optimize.json``, the figures and ``report.html``.

        All or nothing (a staging folder inside ``out``); returns the files written.
        """
        from ..report_html import write_optimize_report

        out = prepare_out_dir(out)
        with staged_dir(out) as tmp:
            (tmp / "optimized.toml").write_text(self.toml_text, encoding="utf-8")
            (tmp / "optimize.json").write_text(json.dumps(self.to_dict(), indent=2) + "\n")
            figs: list[Path] = []
            if figures:
                if len(self.vary) <= 2:
                    figs += self.plot(tmp / "fig_objective.png", kind="objective")
                figs += self.plot(tmp / "fig_surfaces.png", kind="surfaces")
            write_optimize_report(
                self, tmp / "report.html", [f for f in figs if f.suffix == ".png"]
            )
            names = sorted(f.name for f in tmp.iterdir())
        return [out / n for n in names]

    def plot(self, path: str | Path, *, kind: str = "objective", formats=("png", "svg")):
        """Draw the objective over the varied keys (``kind="objective"``: a line for one key,
        a map for two) or each surface's force before and after (``"surfaces"``); the files
        written (:mod:`pushsafe.viz.optimize`)."""
        from ..viz.optimize import objective_figure, surfaces_figure

        if kind == "objective":
            return objective_figure(self, path, formats=formats)
        if kind == "surfaces":
            return surfaces_figure(self, path, formats=formats)
        raise PushsafeError(f"kind = {kind!r}: allowed objective, surfaces", param="kind")


def _objective_text(objective: str, limit: str, betas_deg: Sequence[float]) -> str:
    how = "the smallest" if objective == "worst" else "the mean"
    what = "ramp-safe force" if limit == "safe" else "ramp-critical force"
    surfaces = ", ".join(f"{b:g}" for b in betas_deg)
    return f"{how} over beta0 = {surfaces} deg of the largest {what}"


def _text_table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [
        "  " + "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows
    ]
    lines.insert(1, "  " + "  ".join("-" * w for w in widths))
    return "\n".join(lines)
