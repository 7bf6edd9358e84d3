"""Real-time factor of a simulated push, against the engine's own limit on the same scene.

Runs one contact episode of the paper's platform (beta0 = 90, phi0 = 10 deg)
with the interaction controller and logging, then steps the same compiled
scene on from the episode's settled end (tip on the board, constant rotor
commands) with no Python in the loop (one ``mj_step(m, d, nstep)`` call):
the engine's own limit here. Each is timed ``--repeat`` times, alternating, and the best is
kept (the machine is shared). The last line is ``realtime_factor=<x>``.

    python benchmarks/bench_sim.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco
import numpy as np

from pushsafe.platform import load_platform
from pushsafe.sim.episode import run_episode
from pushsafe.sim.scene import build_scene

BETA, PHI = 90.0, 10.0


def episode_rtf(platform):
    ep = run_episode(platform, BETA, PHI)
    assert ep.outcome.ok, ep.reason
    contact_share = float(np.mean(ep.series.contact))
    return ep.realtime_factor, contact_share, ep.sim_seconds, ep


def engine_rtf(platform, ep, seconds: float) -> tuple[float, int]:
    """Step the settled episode's final state on, constant commands, no Python per step."""
    m = build_scene(platform, math.radians(BETA), math.radians(PHI)).compile()
    d2 = mujoco.MjData(m)
    d2.qpos[:] = ep.final_qpos
    d2.act[:] = ep.series.thrust[-1]
    d2.ctrl[:] = ep.series.command[-1]
    mujoco.mj_forward(m, d2)
    n = int(round(seconds / m.opt.timestep))
    t0 = time.perf_counter()
    mujoco.mj_step(m, d2, n)
    wall = time.perf_counter() - t0
    return seconds / wall, int(d2.ncon)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    p = load_platform("x500-paper")
    run_episode(p, BETA, PHI)  # warm up (imports, first compile)
    # episode and engine alternate, so both see the same load on the shared machine
    eps, eng = [], []
    for _ in range(args.repeat):
        eps.append(episode_rtf(p))
        eng.append(engine_rtf(p, eps[-1][3], eps[-1][2]))
    best = max(eps, key=lambda e: e[0])
    sim_s = best[2]
    best_eng = max(eng, key=lambda e: e[0])
    print(
        f"episode (beta0={BETA:g}, phi0={PHI:g} deg, {sim_s:.1f} s simulated, tip in contact "
        f"{100 * best[1]:.0f} % of the time): {best[0]:.0f}x real time"
    )
    print(
        f"engine only, the same scene stepped on from the episode's end in contact "
        f"({best_eng[1]} contacts after {sim_s:.1f} s): {best_eng[0]:.0f}x real time"
    )
    print(f"ratio episode / engine: {best[0] / best_eng[0]:.2f}")
    print(f"realtime_factor={best[0]:.1f}")


if __name__ == "__main__":
    main()
