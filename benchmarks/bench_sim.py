"""Real-time factor of a simulated push, against the engine's own limit on the same scene.

Episode: one contact push of the paper's platform (beta0 = 90, phi0 = 10 deg,
``pushsafe simulate``'s nominal run). Its time is the runner's loop
(:func:`pushsafe.sim.rollout.run_one`): every control period the controller
(plain Python floats), one ``mj_step(m, d, nstep=8)`` call, the logging and,
every 32 periods, the stop rule; not the scene's compile before it nor the
judge after it (``Episode.wall_seconds``; the whole ``run_episode`` call is
printed beside it). Engine: the same compiled scene stepped on from the
episode's settled end (tip on the board, constant rotor commands) for as many
simulated seconds, in one ``mj_step(m, d, nstep)`` call with no Python in the
loop: what the engine alone can do. The two are timed in ``--repeat``
pairs, one right after the other, so both sides of a pair see the same load
on a shared machine. The ratio is the median over the pairs (their range
beside it); the real-time factors are the best of each side.

    python benchmarks/bench_sim.py [--repeat 9] [--quick]

Guarded: the same episode flown under the run-time guard (``--guard 0.95``, which this
push never trips, so the flight is the plain one's, bit for bit), timed right after the
plain one: what watching every rotor's command costs the loop.

The last lines are ``ratio_episode_engine=<median pair ratio>``,
``ratio_guarded_plain=<median pair ratio of the loops' wall times>`` and
``realtime_factor=<best episode loop>``. ``--quick`` times two pairs (a few seconds).
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco
import numpy as np

from pushsafe.platform import load_platform
from pushsafe.sim.episode import run_episode
from pushsafe.sim.guard import Guard
from pushsafe.sim.scene import build_scene

BETA, PHI = 90.0, 10.0


def episode_rtf(platform, guard=None):
    """The episode, its loop's real-time factor and the whole call's wall time."""
    t0 = time.perf_counter()
    ep = run_episode(platform, BETA, PHI, guard=guard)
    call = time.perf_counter() - t0
    if not ep.outcome.ok:
        raise SystemExit(f"the benchmark's push did not succeed: {ep.reason}")
    return ep.realtime_factor, call, ep


def engine_rtf(platform, ep) -> tuple[float, int]:
    """Step the settled episode's final state on, constant commands, no Python per step."""
    m = build_scene(platform, math.radians(BETA), math.radians(PHI)).compile()
    d2 = mujoco.MjData(m)
    d2.qpos[:] = ep.final_qpos
    d2.act[:] = ep.series.thrust[-1]
    d2.ctrl[:] = ep.series.command[-1]
    mujoco.mj_forward(m, d2)
    n = int(round(ep.sim_seconds / m.opt.timestep))
    t0 = time.perf_counter()
    mujoco.mj_step(m, d2, n)
    wall = time.perf_counter() - t0
    return ep.sim_seconds / wall, int(d2.ncon)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9, help="pairs timed")
    ap.add_argument("--quick", action="store_true", help="two pairs: a check that it runs")
    args = ap.parse_args(argv)
    repeat = 2 if args.quick else max(1, args.repeat)
    p = load_platform("x500-paper")
    run_episode(p, BETA, PHI)  # warm up (imports, first compile)
    # episode and engine alternate, so both see the same load on the shared machine
    eps, eng, guarded = [], [], []
    for _ in range(repeat):
        eps.append(episode_rtf(p))
        eng.append(engine_rtf(p, eps[-1][2]))
        guarded.append(episode_rtf(p, Guard(0.95)))
        if guarded[-1][2].details.get("abort_time_s") is not None:
            raise SystemExit("the benchmark's guarded push tripped: it is not the plain flight")
    best = max(eps, key=lambda e: e[0])
    ep = best[2]
    best_eng = max(eng, key=lambda e: e[0])
    pairs = [a[0] / b[0] for a, b in zip(eps, eng, strict=True)]
    contact = 100 * float(np.mean(ep.series.contact))
    ratio = float(np.median(pairs))
    print(
        f"episode (beta0={BETA:g}, phi0={PHI:g} deg, {ep.sim_seconds:.1f} s simulated, "
        f"{len(ep.series.time)} control periods, tip in contact {contact:.0f} % of the time): "
        f"runner loop {best[0]:.0f}x real time; the whole run_episode call (scene, loop, "
        f"judge) {ep.sim_seconds / min(e[1] for e in eps):.0f}x"
    )
    print(
        f"engine only, the same scene stepped on from the episode's end in contact "
        f"({best_eng[1]} contacts): {best_eng[0]:.0f}x real time"
    )
    print(
        f"ratio episode / engine: {ratio:.2f}, the median of {repeat} pairs "
        f"({min(pairs):.2f}-{max(pairs):.2f}); best / best {best[0] / best_eng[0]:.2f}"
    )
    g_pairs = [a[2].wall_seconds / b[2].wall_seconds for a, b in zip(guarded, eps, strict=True)]
    g_ratio = float(np.median(g_pairs))
    print(
        f"guarded (--guard 0.95, never tripped) / plain, the runner loop's wall time: "
        f"{g_ratio:.2f}, the median of {repeat} pairs ({min(g_pairs):.2f}-{max(g_pairs):.2f})"
    )
    print(f"ratio_episode_engine={ratio:.3f}")
    print(f"ratio_guarded_plain={g_ratio:.3f}")
    print(f"realtime_factor={best[0]:.1f}")


if __name__ == "__main__":
    main()
