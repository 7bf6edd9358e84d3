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

Then the same two jobs on a hexarotor (``examples/hexarotor.toml``), whose
allocation minimises the largest rotor thrust. Vectorised: the exact
piecewise-linear min-max table (built once per platform, timed as part of the
first call) with the companion-matrix roots. Baseline: the previous method, a
linear programme per point (``scipy.optimize.linprog``): a 400-point scan plus
bisection per beta0 for the intervals and one LP per map point, run on a small
subset (``--hex-lp-beta``, ``--hex-lp-points``) and scaled per beta0 / point.
Same answer: the interval ends agree within 1e-9 rad and the map codes are
equal on the subset.

Prints the timings and ratios; the last lines are ``name=<ratio>``, the last
``speedup_vs_python_loop=<map ratio>``. ``--quick`` does both sides of every
comparison on small sizes (a few seconds; the ratios are then not the ones to quote).
Run: ``python benchmarks/bench_zones.py [--n-beta 1000] [--n-map 1000] [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from pushsafe import load_platform, paper_platform
from pushsafe.statics import Allocator, domain, forces
from pushsafe.zones import (
    CODE_CRITICAL,
    CODE_FAILURE,
    CODE_SAFE,
    ZoneSettings,
    classify,
    zone_intervals,
)

HEX = Path(__file__).resolve().parents[1] / "examples" / "hexarotor.toml"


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


def lp_codes(p, alloc, eta, beta, phi):
    """Zone codes with one linear programme per point (the method before the table)."""
    dom = domain(beta, phi)
    _, t_sum, tau = forces(p, *dom)
    t = alloc.lp_thrust(t_sum, tau)
    with np.errstate(invalid="ignore"):
        hi, lo = t.max(-1), t.min(-1)
        code = np.where(
            (lo < p.t_min) | (hi > p.t_max),
            CODE_FAILURE,
            np.where(hi > eta * p.t_max, CODE_CRITICAL, CODE_SAFE),
        )
    return np.where(dom[3], code, -1)


def lp_ends(p, alloc, eta, beta0, n_scan=400):
    """Interval ends by a scan + bisection (to 1e-13 rad) on LP thrusts."""
    grid = np.linspace(0.0, beta0, n_scan + 1)[:-1]
    c = lp_codes(p, alloc, eta, np.full(grid.shape, beta0), grid)
    ends = []
    for j in np.flatnonzero(c[1:] != c[:-1]):
        lo, hi, clo = grid[j], grid[j + 1], c[j]
        while hi - lo > 1e-13:
            mid = 0.5 * (lo + hi)
            if lp_codes(p, alloc, eta, np.array([beta0]), np.array([mid]))[0] == clo:
                lo = mid
            else:
                hi = mid
        ends.append(0.5 * (lo + hi))
    return ends


def hexarotor(args, eta):
    """The min-max cases; returns (intervals ratio, map ratio)."""
    p = load_platform(HEX)  # nothing before has used it: the first call pays for the table
    betas = np.radians(np.linspace(0.5, 90, args.n_beta))
    t0 = time.perf_counter()
    zis = zone_intervals(p, betas, ZoneSettings(eta))
    t_vec = time.perf_counter() - t0
    alloc = Allocator(p)
    sub = np.linspace(0, args.n_beta - 1, args.hex_lp_beta).astype(int)
    t0 = time.perf_counter()
    old = [lp_ends(p, alloc, eta, float(betas[k])) for k in sub]
    t_lp = (time.perf_counter() - t0) * args.n_beta / sub.size
    worst = 0.0
    for k, ends in zip(sub, old, strict=True):
        ours = [hi for _, hi, _ in zis[k].pieces()[:-1]]
        assert len(ours) == len(ends), (zis[k], ends)
        worst = max([worst] + [abs(a - b) for a, b in zip(ours, ends, strict=True)])
    assert worst < 1e-9, worst
    r_int = t_lp / t_vec
    print(
        f"hexarotor intervals, {args.n_beta} beta0: exact {t_vec * 1e3:.1f} ms (table included), "
        f"LP scan {t_lp:.1f} s (from {sub.size} beta0), ratio {r_int:.0f}x "
        f"(max end-point difference {worst:.1e} rad)"
    )
    n = args.n_map
    bg, fg = np.meshgrid(np.radians(np.linspace(0.05, 90, n)), np.radians(np.linspace(0, 90, n)))
    t_map, codes = best_of(lambda: classify(p, bg, fg, ZoneSettings(eta)), 3)
    rng = np.random.default_rng(0)
    pick = rng.choice(bg.size, args.hex_lp_points, replace=False)
    t0 = time.perf_counter()
    ref = lp_codes(p, alloc, eta, bg.ravel()[pick], fg.ravel()[pick])
    t_lp_map = (time.perf_counter() - t0) * bg.size / pick.size
    assert np.array_equal(ref, codes.ravel()[pick])
    r_map = t_lp_map / t_map
    print(
        f"hexarotor map, {n} x {n}: exact {t_map * 1e3:.1f} ms, LP per point {t_lp_map:.0f} s "
        f"(from {pick.size} points, same codes), ratio {r_map:.0f}x"
    )
    return r_int, r_map


def best_of(fn, repeat):
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-beta", type=int, default=1000)
    ap.add_argument("--n-map", type=int, default=1000)
    ap.add_argument(
        "--loop-rows", type=int, default=None, help="map rows the Python loop does (default: all)"
    )
    ap.add_argument("--hex-lp-beta", type=int, default=4, help="beta0 the LP baseline does")
    ap.add_argument("--hex-lp-points", type=int, default=2000, help="map points the LP does")
    ap.add_argument("--quick", action="store_true", help="small sizes: a check that it runs")
    args = ap.parse_args(argv)
    if args.quick:
        args.n_beta, args.n_map, args.loop_rows = 40, 100, 20
        args.hex_lp_beta, args.hex_lp_points = 1, 50
    p = paper_platform()
    eta = 0.7
    pinv = Allocator(p).pinv.tolist()

    betas = np.radians(np.linspace(0.5, 90, args.n_beta))
    t_vec, zis = best_of(lambda: zone_intervals(p, betas, ZoneSettings(eta)), 3)
    t_one, _ = best_of(lambda: zone_intervals(p, math.radians(60.0), ZoneSettings(eta)), 20)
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
    t_map, codes = best_of(lambda: classify(p, bg, fg, ZoneSettings(eta)), 3)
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
    h_int, h_map = hexarotor(args, eta)
    print(f"hexarotor_intervals_speedup_vs_lp={h_int:.0f}")
    print(f"hexarotor_map_speedup_vs_lp={h_map:.0f}")
    print(f"intervals_speedup_vs_python_loop={r_int:.1f}")
    print(f"speedup_vs_python_loop={r_map:.1f}")


if __name__ == "__main__":
    main()
