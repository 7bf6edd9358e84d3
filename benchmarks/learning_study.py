"""Study: a campaign that learns from its logs against the paper's rule, on the same truths.

Each *truth* is the belief (the paper's platform, ``x500-paper``) with another rotor
ceiling, thrust curve and CoM offset, drawn independently and uniformly from the
stated ranges (seeded by ``--seed``):

* ceiling ``max_per_rotor``: 0.7 to 1.15 of the belief's;
* thrust curve ``k`` (``T / T_max = (1 - k) u + k u^2``): 0 to 0.5;
* CoM offset along body ``y``: -15 to +15 mm.

For each truth the simulator flies (controller believing the belief, scene and judge the
truth's; :func:`pushsafe.sim.executor.run_truth_episode`) every case the belief's plan
would run, once: the same deterministic episode whichever campaign asks for it. Then

* (a) the paper's rule: plan with the belief's zones, fly in the risk order, stop at the
  first failure (:func:`pushsafe.planning.run_campaign`);
* (b) the learning campaign (``campaign --truth --learn``): the same order and stop
  rule, but after every flight the vehicle is learned from the logs and a case whose
  predicted P(failure) exceeds 0.05 is not run (:func:`pushsafe.learn.rehearse.rehearse`).

Reported, summed over the truths: saturation failures flown (the baseline is (a)); cases
flown that the truth allowed (the truth's own simulation holds them), of those it allows;
the error of the learned zones' safe and critical ends (the largest ``phi0`` of the safe
interval from 0, and of the critical interval after it, at ``beta0`` = 30, 60, 80, 90 deg,
the posterior-mean platform against the truth's own zones) before each flight (0: the
prior = the belief) and after the last; and one learning update's wall time (windows
read, sampler run), against one simulated episode's.

Every number is simulated: the truth is a simulated vehicle, its rotors make the thrust
asked up to its ceiling (MuJoCo, first-order motors; see docs/simulation.md), the
control headroom is the one the simulator measures for the belief.

Run: ``python benchmarks/learning_study.py [--quick] [--truths N] [--seed S]``.
``--quick``: 2 truths and 5 cases.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pushsafe.learn import measure_headroom
from pushsafe.learn.rehearse import rehearse
from pushsafe.planning import (
    Case,
    CaseResult,
    Outcome,
    Status,
    make_plan,
    paper_cases,
    run_campaign,
)
from pushsafe.platform import ThrustCurve, load_platform
from pushsafe.sim.executor import SimulationExecutor
from pushsafe.zones import ModelZones, zone_intervals

BELIEF = load_platform("x500-paper")
CEILING = (0.7, 1.15)
CURVE = (0.0, 0.5)
COM = (-0.015, 0.015)
MAX_RISK = 0.05
END_BETAS = (30.0, 60.0, 80.0, 90.0)
QUICK_CASES = [Case(80, 15), Case(60, 10), Case(60, 15), Case(30, 5), Case(30, 10)]


def draw_truths(n: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        s = rng.uniform(*CEILING)
        k = rng.uniform(*CURVE)
        c = rng.uniform(*COM)
        t = replace(
            BELIEF,
            name=f"truth {i}",
            t_max=s * BELIEF.t_max,
            thrust_curve=ThrustCurve(float(k)),
            com_offset=float(c),
        )
        out.append((float(s), float(k), float(c), t))
    return out


def ends(platform) -> np.ndarray:
    """Safe and critical ends (deg) at END_BETAS: rows (safe, critical)."""
    zi = zone_intervals(platform, np.radians(END_BETAS))
    out = np.full((2, len(END_BETAS)), np.nan)
    for j, z in enumerate(zi):
        pieces = z.pieces()
        safe = pieces[0][1] if pieces and pieces[0][2].value == "safe" else 0.0
        crit = next((hi for lo, hi in z.critical if abs(lo - safe) < 1e-12), safe)
        out[:, j] = math.degrees(safe), math.degrees(crit)
    return out


def end_error(platform, truth_ends: np.ndarray) -> tuple[float, float]:
    e = np.abs(ends(platform) - truth_ends)
    return float(np.mean(e[0])), float(np.mean(e[1]))


@dataclass
class Replay:
    """Returns each case's episode, flown once against the truth."""

    results: dict

    def execute(self, pc) -> CaseResult:
        return self.results[pc.case]


def saturations(results) -> int:
    return sum(1 for r in results if r.outcome is Outcome.FAILED and "saturat" in r.reason)


def study_truth(i, s, k, c, truth, plan, headroom, root: Path, seed: int) -> dict:
    ex = SimulationExecutor(BELIEF, None, seed, root / f"truth-{i:02d}", render=False, truth=truth)
    t0 = time.perf_counter()
    results = {pc.case: ex.execute(pc) for pc in plan.to_run()}
    episode_s = (time.perf_counter() - t0) / max(1, len(results))
    allowed = {c_ for c_, r in results.items() if r.outcome is Outcome.SUCCESS}
    replay = Replay(results)
    # (a) the paper's rule
    pa = run_campaign(plan, replay)
    a_flown = [pc for pc in pa.cases if pc.status is Status.DONE]
    # (b) learning after every flight
    reh = rehearse(plan, replay, BELIEF, learn_each=True, headroom=headroom, max_risk=MAX_RISK)
    b_flown = [c_ for c_ in reh.cases if c_.flown]
    te = ends(truth)
    errs = [end_error(lv.to_platform(), te) for lv in reh.history]
    errs.append(end_error(reh.learned.to_platform(), te))
    return {
        "i": i,
        "scale": s,
        "k": k,
        "c": c,
        "allowed": len(allowed),
        "a_flown": len(a_flown),
        "a_sat": saturations([pc.result for pc in a_flown]),
        "a_fail": sum(1 for pc in a_flown if pc.outcome is Outcome.FAILED),
        "a_allowed": sum(1 for pc in a_flown if pc.case in allowed),
        "b_flown": len(b_flown),
        "b_sat": saturations([results[c_.case] for c_ in b_flown]),
        "b_fail": sum(1 for c_ in b_flown if c_.outcome == "failed"),
        "b_allowed": sum(1 for c_ in b_flown if c_.case in allowed),
        "belief_err": end_error(BELIEF, te),
        "errs": errs,
        "updates": list(reh.update_seconds),
        "episode_s": episode_s,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 truths, 5 cases")
    ap.add_argument("--truths", type=int, default=20, help="number of truths (default 20)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the truths' draw")
    args = ap.parse_args()
    n = 2 if args.quick else args.truths
    cases = QUICK_CASES if args.quick else paper_cases()
    plan = make_plan(cases, ModelZones(BELIEF))
    t_start = time.perf_counter()
    headroom = measure_headroom(
        BELIEF, [(pc.case.beta_deg, pc.case.phi_deg) for pc in plan.to_run()]
    )
    print(
        f"belief {BELIEF.name}: {len(plan.to_run())} of {len(cases)} cases to run; "
        f"{n} truths (seed {args.seed}): ceiling U{CEILING} x {BELIEF.t_max:g} N, curve U{CURVE}, "
        f"CoM offset U(-15, 15) mm; max risk {MAX_RISK}; simulated (MuJoCo), not flown"
    )
    print(
        f"{'truth':>5} {'ceiling':>7} {'curve':>5} {'CoM mm':>6} {'allowed':>7} | "
        f"{'paper: flown sat ok':>19} | {'learning: flown sat ok':>22}"
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, s, k, c, truth in ((i, *t) for i, t in enumerate(draw_truths(n, args.seed))):
            r = study_truth(i, s, k, c, truth, plan, headroom, Path(tmp), args.seed)
            rows.append(r)
            print(
                f"{i:>5} {s:>7.3f} {k:>5.2f} {1000 * c:>6.1f} {r['allowed']:>7} | "
                f"{r['a_flown']:>9} {r['a_sat']:>4} {r['a_allowed']:>4} | "
                f"{r['b_flown']:>12} {r['b_sat']:>4} {r['b_allowed']:>4}",
                flush=True,
            )
    tot = {k: sum(r[k] for r in rows) for k in rows[0] if isinstance(rows[0][k], int)}
    print(
        f"saturation failures flown: paper's rule {tot['a_sat']}, learning {tot['b_sat']} "
        f"(all failures: {tot['a_fail']}, {tot['b_fail']}) over {n} truths"
    )
    print(
        f"cases flown that the truth allowed: paper's rule {tot['a_allowed']}, learning "
        f"{tot['b_allowed']}, of {tot['allowed']} allowed "
        f"(learning / paper {tot['b_allowed'] / max(1, tot['a_allowed']):.2f}x)"
    )
    depth = max(len(r["errs"]) for r in rows)
    print("error of the learned ends vs the truth's (deg, mean over truths; 0 = the prior):")
    print(f"{'after flight':>12} {'truths':>6} {'safe end':>8} {'critical end':>12}")
    for j in range(depth):
        have = [r["errs"][j] for r in rows if len(r["errs"]) > j]
        se, ce = np.mean([e[0] for e in have]), np.mean([e[1] for e in have])
        print(f"{j:>12} {len(have):>6} {se:>8.2f} {ce:>12.2f}")
    last = [r["errs"][-1] for r in rows]
    be = [r["belief_err"] for r in rows]
    print(
        f"after the last flight: safe end {np.mean([e[0] for e in last]):.2f}, critical end "
        f"{np.mean([e[1] for e in last]):.2f} deg; the belief's (the paper's rule learns "
        f"nothing): {np.mean([e[0] for e in be]):.2f}, {np.mean([e[1] for e in be]):.2f} deg"
    )
    ups = [u for r in rows for u in r["updates"]]
    ep = statistics.median(r["episode_s"] for r in rows)
    print(
        f"one learning update: median {statistics.median(ups):.2f} s, max {max(ups):.2f} s over "
        f"{len(ups)} updates; one simulated episode {ep:.2f} s (update / episode "
        f"{statistics.median(ups) / ep:.1f}x)"
    )
    print(f"study wall time {time.perf_counter() - t_start:.0f} s")
    # machine-readable results (tests/benchmarks reads the name=<number> lines)
    print(f"saturations_paper={tot['a_sat']}")
    print(f"saturations_learning={tot['b_sat']}")
    print(f"allowed_flown_learning_over_paper={tot['b_allowed'] / max(1, tot['a_allowed']):.4g}")
    print(f"update_over_episode={statistics.median(ups) / ep:.4g}")


if __name__ == "__main__":
    main()
