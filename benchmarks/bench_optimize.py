"""Benchmark: ``pushsafe optimize``'s global search against a dense grid of the same objective.

Both run in the same call on the same candidates' objective (the worst over beta0 = 30, 60,
90 deg of the largest ramp-safe force, exact zone intervals, vectorised over candidates):

* optimiser: SciPy's differential evolution (vectorised over its population) and a local
  polish, as ``optimize`` runs it;
* baseline: a dense grid of that objective (``grid_points`` per key), the brute-force answer.

Cases: the paper's platform with ``manipulator.b1`` alone, then with ``manipulator.b1`` and
``manipulator.b2``; then the hexarotor example (min-max allocation) with ``b1``. Prints for
each the optimiser's time and value, the grid's time and value, and their ratio; the last
lines are ``grid_over_optimiser_b1=<ratio>`` and ``optimiser_minus_grid_b1_n=<N>`` (the
optimiser's value less the dense grid's: docs/optimize.md says it is within 1e-3 N or
above). The times include every candidate's platform checks (``platform_from_dict``).
``--quick`` runs smaller grids.

Run: ``python benchmarks/bench_optimize.py [--quick]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pushsafe.optimize import optimize

HEX = Path(__file__).resolve().parents[1] / "examples" / "hexarotor.toml"
BETAS = (30.0, 60.0, 90.0)


def case(name: str, platform, vary: list[str], points: int) -> tuple[float, float]:
    t0 = time.perf_counter()
    r = optimize(platform, BETAS, vary, grid_points=points)
    total = time.perf_counter() - t0
    ratio = r.grid_s / r.optimizer_s
    print(
        f"{name}: optimiser {r.optimizer_s:.2f} s -> {r.value_n:.6f} N "
        f"({r.evaluated - r.grid.points} candidates); dense grid {r.grid.points} points "
        f"{r.grid_s:.2f} s -> {r.grid.best_value_n:.6f} N; grid / optimiser time {ratio:.1f}x, "
        f"optimiser - grid {r.value_n - r.grid.best_value_n:+.2e} N (whole call {total:.2f} s)"
    )
    return ratio, r.value_n - r.grid.best_value_n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller grids (a smoke run)")
    args = ap.parse_args()
    optimize("x500-paper", BETAS, ["manipulator.b1=0.1:0.2"], grid_points=3)  # imports, warm
    n1, n2, nh = (1001, 41, 101) if args.quick else (4001, 121, 401)
    r1, d1 = case("paper, manipulator.b1", "x500-paper", ["manipulator.b1=0.02:0.4"], n1)
    case(
        "paper, manipulator.b1 + b2",
        "x500-paper",
        ["manipulator.b1=0.02:0.4", "manipulator.b2=0.2:0.8"],
        n2,
    )
    case("hexarotor, manipulator.b1", HEX, ["manipulator.b1=0.02:0.4"], nh)
    print(f"grid_over_optimiser_b1={r1:.1f}")
    print(f"optimiser_minus_grid_b1_n={d1:.3e}")


if __name__ == "__main__":
    main()
