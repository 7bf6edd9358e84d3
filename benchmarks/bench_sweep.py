"""Episodes per second of the simulator sweep backend: batched path against one by one.

The same tasks (the paper's platform, the default uncertainty, a few grid
points times ``--samples``) run through the one-by-one path (a Python loop
per episode, scalar controller, ``mj_step``) and through the batched path
(``mujoco.rollout`` over all episodes once per control period, the
controller vectorised in NumPy), **both in this one process on one core**;
then the batched path again with two rollout threads (for reference: that
uses both cores, the one-by-one figure does not). The outcomes must agree
row for row. It also reports the share of the batched wall time spent
inside the rollout calls (the engine: no batching removes it).

With ``--sweep500`` it then times a 510-episode ``run_sweep`` end to end
(sim backend, ``local`` scheduler with 2 worker processes), batched and one
by one.

    python benchmarks/bench_sweep.py [--samples 12] [--repeat 3] [--sweep500] [--quick]

``--quick``: one sample per grid point, 2 s holds, one run of each path (a few seconds).

The paths take turns, ``--repeat`` rounds; episodes per second are each
path's best round. The last lines are ``batched_speedup=<ratio>`` (one core
each, the median over the rounds of one by one / batched) and
``engine_share=<fraction>``: the share of the batched path's wall time spent
inside ``mujoco.rollout`` (the engine), median over the rounds.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time

from mujoco import rollout as mj_rollout

from pushsafe.platform import load_platform
from pushsafe.sampling import Task, load_uncertainty
from pushsafe.sweep import SweepSpec, run_sweep
from pushsafe.sweep.backends.sim import SimBackend

GRID = [(60.0, 5.0), (60.0, 20.0), (90.0, 10.0), (30.0, 10.0)]


def _same(a, b) -> bool:
    def norm(r):
        return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}

    return [norm(r) for r in a] == [norm(r) for r in b]


def timed(backend, platform, unc, tasks, inside=None):
    """Wall time of one run, its rows, and the time inside the rollout calls."""
    if inside is not None:
        inside[0] = 0.0
    t0 = time.perf_counter()
    rows = backend.run(platform, unc, tasks, 0)
    wall = time.perf_counter() - t0
    return wall, rows, (inside[0] if inside is not None else 0.0)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=12, help="episodes per grid point")
    ap.add_argument("--repeat", type=int, default=3, help="rounds of the three paths")
    ap.add_argument("--sweep500", action="store_true", help="also time a 500-episode sweep")
    ap.add_argument("--quick", action="store_true", help="4 episodes, one run each")
    args = ap.parse_args(argv)
    if args.quick:
        args.samples, args.repeat, args.sweep500 = 1, 1, False
    p = load_platform("x500-paper")
    unc = load_uncertainty()
    tasks = [Task(b, f, s) for b, f in GRID for s in range(args.samples)]
    n = len(tasks)
    kw = {"settle": 2.0} if args.quick else {}  # quick: shorter holds
    SimBackend(**kw).run(p, unc, tasks[:2], 0)  # warm up: imports, first compile

    # time inside the rollout calls (the engine) of the batched runs
    inside = [0.0]
    orig = mj_rollout.Rollout.rollout

    def counting(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return orig(self, *a, **k)
        finally:
            inside[0] += time.perf_counter() - t0

    # the three paths take turns, so that each round's ratio compares runs under one load
    ones, bats, twos, shares = [], [], [], []
    for _ in range(args.repeat):
        t_one, one, _ = timed(SimBackend(batched=False, **kw), p, unc, tasks)
        mj_rollout.Rollout.rollout = counting
        try:
            t_bat, bat, engine = timed(SimBackend(batched=True, **kw), p, unc, tasks, inside)
        finally:
            mj_rollout.Rollout.rollout = orig
        t_two, two, _ = timed(SimBackend(batched=True, threads=2, **kw), p, unc, tasks)
        ones.append(t_one)
        bats.append(t_bat)
        twos.append(t_two)
        shares.append(engine / t_bat)
    speedups = [a / b for a, b in zip(ones, bats, strict=True)]
    speedup, share = statistics.median(speedups), statistics.median(shares)
    t_one, t_bat, t_two = min(ones), min(bats), min(twos)
    if not (_same(one, bat) and _same(one, two)):
        raise SystemExit("the batched and one-by-one paths disagree")
    outcomes: dict[str, int] = {}
    for r in one:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    sim_s = sum(r["sim_seconds"] for r in one)
    print(
        f"{n} episodes ({len(GRID)} grid points x {args.samples}, default uncertainty, "
        f"{sim_s / n:.1f} s simulated each); outcomes {outcomes}; both paths agree row for row"
    )
    print(f"one by one, 1 core:            {n / t_one:7.1f} episodes/s ({t_one:.2f} s)")
    print(
        f"batched, 1 core:               {n / t_bat:7.1f} episodes/s ({t_bat:.2f} s; "
        f"{100 * share:.0f} % of it inside mujoco.rollout)"
    )
    print(
        f"batched, 2 rollout threads:    {n / t_two:7.1f} episodes/s ({t_two:.2f} s; "
        f"{t_one / t_two:.2f}x the one-core one-by-one path)"
    )
    if args.sweep500:
        betas = (30.0, 60.0, 90.0)
        phis = tuple(float(f) for f in range(0, 30, 3))
        samples = math.ceil(500 / sum(1 for b in betas for f in phis if f < b))
        spec = SweepSpec(betas, phis, samples, 0, "sim", p.to_dict(), unc.to_dict(), {})
        total = len(spec.tasks())
        walls = {}
        for label, be in (("batched", SimBackend()), ("one by one", SimBackend(batched=False))):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run_sweep(spec, p, unc, be, tmp, workers=2, chunk_size=32)
                walls[label] = time.perf_counter() - t0
            print(
                f"sweep of {total} episodes end to end ({label}, local, 2 workers): "
                f"{walls[label]:.1f} s, {total / walls[label]:.1f} episodes/s"
            )
        print(f"sweep speedup, 2 workers each: {walls['one by one'] / walls['batched']:.2f}")
    print(
        f"batched / one by one, round by round: median {speedup:.2f} "
        f"({min(speedups):.2f}-{max(speedups):.2f} over {len(speedups)} rounds)"
    )
    print(f"batched_speedup={speedup:.2f}")
    print(f"engine_share={share:.3f}")


if __name__ == "__main__":
    main()
