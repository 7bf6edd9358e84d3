"""Benchmark: exact zone intervals and the (beta0, phi0) zone map, vectorised vs a Python loop.

Both sides do the same work in the same run on the paper's platform:

* intervals: every safe / critical / failure interval of phi0 for N_BETA values
  of beta0. Vectorised: ``pushsafe.zones.zone_intervals`` (companion-matrix
  roots, all beta0 at once). Baseline: a plain-Python loop per beta0 that scans
  each rotor's thrust for sign changes against each level and refines each
  bracket with ``scipy.optimize.brentq``, then classifies the pieces.
* map: the zone code of every point of an N x N grid. Vectorised:
  ``pushsafe.zones.classify``. Baseline: a Python loop with ``math`` over the
  whole grid (``--loop-rows`` can limit it to a slice, scaled per point).

Prints the timings and ratios; the last line is ``speedup_vs_python_loop=<map ratio>``.
Run: ``python benchmarks/bench_zones.py [--n-beta 1000] [--n-map 1000]``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.optimize import brentq

from pushsafe import paper_platform
from pushsafe.statics import Allocator
from pushsafe.zones import classify, zone_intervals


def python_thrusts(p, pinv, beta0, phi0):
    """Per-rotor thrusts with plain floats (same model as pushsafe.statics)."""
    s = math.sin(beta0 - phi0)
    t_sum = p.total_weight * math.sin(beta0) / s
    tau = p.m_e * p.g * p.b2 * math.sin(beta0) - p.mass * p.g * p.b1 * math.sin(phi0)
    return [row[0] * t_sum + row[1] * tau for row in pinv]


def python_code(p, pinv, eta, beta0, phi0):
    if not (0 < beta0 <= math.pi / 2 and 0 <= phi0 < beta0):
        return -1
    t = python_thrusts(p, pinv, beta0, phi0)
    hi, lo = max(t), min(t)
    if lo < p.t_min or hi > p.t_max:
        return 2
    return 1 if hi > eta * p.t_max else 0


def python_intervals(p, pinv, eta, beta0, n_scan=200):
    levels = (p.t_min, eta * p.t_max, p.t_max)
    grid = [beta0 * k / n_scan for k in range(n_scan)]
    roots = []
    for i in range(len(pinv)):
        for lv in levels:

            def f(phi, i=i, lv=lv):
                return python_thrusts(p, pinv, beta0, phi)[i] - lv

            vals = [f(x) for x in grid]
            for k in range(n_scan - 1):
                if vals[k] == 0.0:
                    roots.append(grid[k])
                elif vals[k] * vals[k + 1] < 0:
                    roots.append(brentq(f, grid[k], grid[k + 1], xtol=1e-13))
            if vals[-1] * f(beta0 * (1 - 1e-12)) < 0:
                roots.append(brentq(f, grid[-1], beta0 * (1 - 1e-12), xtol=1e-13))
    edges = [0.0] + sorted(r for r in roots if 0 < r < beta0) + [beta0]
    pieces = []
    for a, b in zip(edges, edges[1:], strict=False):
        c = python_code(p, pinv, eta, beta0, 0.5 * (a + b))
        if pieces and pieces[-1][2] == c:
            pieces[-1] = (pieces[-1][0], b, c)
        else:
            pieces.append((a, b, c))
    return pieces


def best_of(fn, repeat):
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-beta", type=int, default=1000)
    ap.add_argument("--n-map", type=int, default=1000)
    ap.add_argument(
        "--loop-rows", type=int, default=None, help="map rows the Python loop does (default: all)"
    )
    args = ap.parse_args()
    p = paper_platform()
    eta = 0.7
    pinv = Allocator(p).pinv.tolist()

    betas = np.radians(np.linspace(0.5, 90, args.n_beta))
    t_vec, zis = best_of(lambda: zone_intervals(p, betas, eta), 3)
    t_one, _ = best_of(lambda: zone_intervals(p, math.radians(60.0), eta), 20)
    t_py, py = best_of(lambda: [python_intervals(p, pinv, eta, float(b)) for b in betas], 1)
    # same work, same answer: compare the interval end points
    worst = 0.0
    for zi, pieces in zip(zis, py, strict=True):
        ours = [hi for _, hi, _ in zi.pieces()]
        theirs = [hi for _, hi, _ in pieces]
        assert len(ours) == len(theirs), (zi, pieces)
        worst = max(worst, max(abs(a - b) for a, b in zip(ours, theirs, strict=True)))
    r_int = t_py / t_vec
    print(
        f"intervals, {args.n_beta} beta0: vectorised {t_vec * 1e3:.1f} ms, "
        f"python loop {t_py * 1e3:.1f} ms, ratio {r_int:.1f}x "
        f"(max end-point difference {worst:.2e} rad)"
    )
    print(f"intervals, one beta0: {t_one * 1e3:.3f} ms")

    n = args.n_map
    bg, fg = np.meshgrid(np.radians(np.linspace(0.05, 90, n)), np.radians(np.linspace(0, 90, n)))
    t_map, codes = best_of(lambda: classify(p, bg, fg, eta), 3)
    rows = n if args.loop_rows is None else min(args.loop_rows, n)

    def loop():
        return [
            [python_code(p, pinv, eta, bg[i, j], fg[i, j]) for j in range(n)] for i in range(rows)
        ]

    t_loop, loop_codes = best_of(loop, 1)
    assert np.array_equal(np.array(loop_codes), codes[:rows])
    t_loop_full = t_loop * n / rows
    r_map = t_loop_full / t_map
    print(
        f"map, {n} x {n}: vectorised {t_map * 1e3:.1f} ms, python loop {t_loop * 1e3:.1f} ms "
        f"for {rows} rows -> {t_loop_full:.2f} s for all, ratio {r_map:.1f}x"
    )
    print(f"intervals_speedup_vs_python_loop={r_int:.1f}")
    print(f"speedup_vs_python_loop={r_map:.1f}")


if __name__ == "__main__":
    main()
