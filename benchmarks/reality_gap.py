"""Study: learning against simulated vehicles that are not the model, beside the paper's rule.

Each *truth* is the belief (the paper's platform, ``x500-paper``) changed in every way the
platform file can say, and in ways the learner does not model, drawn independently from
the stated ranges (seeded by ``--seed``):

* common ceiling ``max_per_rotor``: 0.75 to 1.15 of the belief's;
* rotors: in half of the truths one rotor (any) at 0.80 to 0.97 of the others' ceiling, in
  the other half every rotor within 3 % (``thrust.rotor_scale``);
* thrust curve: in half a quadratic, ``k`` 0 to 0.5; in the other half a thrust-stand-like
  table ``T/T_max = u^p``, ``p`` 1.3 to 2.2, at 11 points (``thrust.curve_table``: no
  quadratic of the learner's family is it);
* battery: sag 0 to 0.25 of the ceiling from full to empty, 90 to 300 s per battery (the
  campaign swaps it when the next flight would not fit);
* logs: white noise of 0 to 0.005 on each command, 0 to 0.3 deg on the roll, 0 to 0.2 N on
  each force axis (``simulation.log_noise``);
* CoM offset -15 to +15 mm; one arm 0.96 to 1.04 of its length (a motor mount clamped a
  centimetre off: with one arm 10 % off the belief's fixed allocation loses the attitude in
  the simulator); the vehicle's mass 0.95 to
  1.05 of the belief's.

Every episode also samples the simulator's own episode uncertainty (the shipped default's
friction, stand-off, drag, spring damping, gusts, attitude bias and noise, board angle:
everything but the vehicle's quantities, which the truth sets), seeded per truth and case.

For each truth three campaigns fly the belief's plan (its zones, the paper's order, the stop
rule at the first failure), each against its own batteries:

* (a) the paper's rule;
* (b) learning (``campaign --truth --learn``): after every flight the vehicle is learned
  from the flights' logs, and a case is held back whose predicted P(failure) exceeds 0.05,
  or, while the logs do not fit (the prequential check), whose predicted command lies
  beyond the largest measured one by more than the step;
* (c) learning with the run-time guard (``--guard auto``): every case flown guarded, its
  abort level from its prediction (:func:`pushsafe.guard.auto_level`); a case above 0.05
  flies guarded when its P(saturation before the guard acts), measured by guarded episodes
  of the learned vehicle, is within it; an abort is a censored observation;
* (d) (c) with ``--explore``: once the plan is flown, the cases of its surfaces that the
  belief put in the failure zone or outside the plan and the learned vehicle holds, the
  most information per risk first, at most 10.

Reported over the truths: saturations flown; aborts; allowed cases flown over allowed
(allowed: the truth holds the case in the simulator on a full battery, whatever the
belief's zones say; an aborted case counts as flown); coverage: the share of learning's
flown cases whose measured command (the predicted critical rotor's) lies inside its 95 %
interval predicted before the flight; truths whose logs the fit check found not to fit; one
learning update's wall time (median and largest); flights flown and the plan's surfaces
whose critical end the learned vehicle knows within 1 deg at the end (the 95 % interval
over the posterior's draws, :func:`pushsafe.learn.rehearse.critical_end`), for the paper's
order (c) and with exploration (d). Then the guard's own risk, measured for the belief
(:func:`pushsafe.sweep.estimate.estimate_guard_risk`), and the named vehicle of issue 23
(78 % of the believed ceiling, curve 0.3): what (c) does at (60, 10), (30, 5) and (60, 15).

Every number is simulated: MuJoCo, first-order motors, the simulator's contact and judge
(docs/simulation.md); the control headroom is the one the simulator measures for the belief.

Run: ``python benchmarks/reality_gap.py [--quick] [--truths N] [--seed S]``.
``--quick``: 1 truth and 3 cases, (d) at most 2 flights beyond the plan, the guard's risk on
2 cases. ``--workers``: truths flown in parallel processes (default 2); ``--explore-max``:
(d)'s flights beyond the plan per truth (default 6).
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from pushsafe.guard import LEVEL_CAP, GuardSettings
from pushsafe.learn import measure_headroom
from pushsafe.learn.rehearse import EXPLORE_KNOWN_DEG, Rehearsing, end_known, rehearse
from pushsafe.planning import (
    Case,
    CaseResult,
    Outcome,
    Status,
    make_plan,
    paper_cases,
    run_campaign,
)
from pushsafe.platform import Rotor, ThrustCurve, ThrustTable, load_platform
from pushsafe.sampling import Task, Uncertainty, draw, load_uncertainty
from pushsafe.sim.episode import EpisodeConfig, check_angles, write_episode
from pushsafe.sim.executor import Battery, case_folder_name
from pushsafe.sim.guard import Guard
from pushsafe.sim.rollout import plan_episode, run_one
from pushsafe.sim.scene import build_scene
from pushsafe.sweep.estimate import estimate_guard_risk
from pushsafe.zones import ModelZones

BELIEF = load_platform("x500-paper")
MAX_RISK = 0.05
QUICK_CASES = [Case(80, 15), Case(60, 10), Case(60, 15), Case(30, 5), Case(30, 10)]
#: The vehicle's own quantities: the truth sets them, the episode does not sample them.
VEHICLE = ("mass_scale", "thrust_scale", "com_offset_y", "com_offset_z", "motor_time_constant")


def episode_uncertainty() -> Uncertainty:
    """The shipped default uncertainty without the vehicle's quantities (module docstring)."""
    u = load_uncertainty()
    keep = tuple(d for d in u.distributions if d.name not in VEHICLE)
    return Uncertainty(keep, "default, episode quantities only")


def draw_truths(n: int, seed: int) -> list[tuple[dict, object]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        d: dict = {"ceiling": rng.uniform(0.75, 1.15)}
        scale = np.ones(4)
        if rng.uniform() < 0.5:
            j = int(rng.integers(4))
            scale[j] = rng.uniform(0.80, 0.97)
            d["weak"] = f"rotor {j + 1} at {scale[j]:.2f}"
        else:
            scale = rng.uniform(0.97, 1.03, 4)
            d["weak"] = "none"
        if rng.uniform() < 0.5:
            k = rng.uniform(0.0, 0.5)
            curve: ThrustCurve | ThrustTable = ThrustCurve(float(k))
            d["curve"] = f"k {k:.2f}"
        else:
            p = rng.uniform(1.3, 2.2)
            u = np.linspace(0, 1, 11)
            curve = ThrustTable(tuple((float(a), float(a**p)) for a in u))
            d["curve"] = f"u^{p:.2f}"
        sag, battery = rng.uniform(0.0, 0.25), rng.uniform(90.0, 300.0)
        noise = (rng.uniform(0, 0.005), rng.uniform(0, 0.3), rng.uniform(0, 0.2))
        com = rng.uniform(-0.015, 0.015)
        arm_j, arm = int(rng.integers(4)), rng.uniform(0.96, 1.04)
        mass = rng.uniform(0.95, 1.05)
        rotors = list(BELIEF.rotors)
        r = rotors[arm_j]
        rotors[arm_j] = Rotor(r.px * arm, r.py * arm, r.km)
        d.update(sag=sag, battery_s=battery, com_mm=1000 * com, arm=f"{arm_j + 1}x{arm:.2f}")
        t = replace(
            BELIEF,
            name=f"truth {i}",
            t_max=float(d["ceiling"] * BELIEF.t_max),
            rotor_scale=tuple(float(x) for x in scale),
            thrust_curve=curve,
            sag=float(sag),
            battery_s=float(battery),
            simulation=replace(BELIEF.simulation, log_noise=tuple(float(x) for x in noise)),
            com_offset=float(com),
            rotors=tuple(rotors),
            lever_arm=None,
            mass=float(BELIEF.mass * mass),
        )
        out.append((d, t))
    return out


class Flying:
    """Flies each case live against the truth, on its own batteries, with sampled physics."""

    def __init__(self, truth, root: Path, seed: int, unc: Uncertainty) -> None:
        self.truth, self.root, self.seed, self.unc = truth, root, seed, unc
        self.battery = Battery()
        self.root.mkdir(parents=True, exist_ok=True)

    def fly(self, case: Case, vehicle, level: float | None = None):
        b, f = case.beta_deg, case.phi_deg
        cfg = EpisodeConfig.for_case(f, None)
        b0, f0 = check_angles(b, f)
        ((_, rng, v),) = list(draw([Task(b, f, 0)], self.seed, self.unc))
        plan = plan_episode(
            vehicle, build_scene(vehicle, b0, f0), beta_deg=b, phi_deg=f, rng=rng, values=v,
            config=cfg, seed=self.seed, guard=None if level is None else Guard(level),
        )  # fmt: skip
        told = build_scene(BELIEF, b0, f0).with_standoff(plan.scene.standoff)
        return run_one(vehicle, plan, belief=(told, BELIEF)), cfg

    def execute(self, pc) -> CaseResult:
        cfg = EpisodeConfig.for_case(pc.case.phi_deg, None)
        vehicle, battery = self.battery.fly(self.truth, cfg.duration)
        ep, _ = self.fly(pc.case, vehicle, pc.guard_level)
        folder = self.root / case_folder_name(pc)
        write_episode(ep, folder, render=False, logs=("csv",), vehicle=vehicle)
        details = {"folder": str(folder), **battery}  # the charge at the start: the learner's
        if pc.guard_level is not None:
            details |= {
                "guard_level": pc.guard_level,
                "aborted_at_phi_deg": ep.details.get("aborted_at_phi_deg"),
            }
        return CaseResult(ep.outcome.to_outcome(), reason=ep.outcome.value, details=details)


def saturated(result: CaseResult | None) -> bool:
    return result is not None and result.outcome is Outcome.FAILED and "saturat" in result.reason


def _learning_row(reh, allowed: set, betas, key: str) -> dict:
    """The numbers of one learning campaign (b, c or d)."""
    flown = [c for c in reh.cases if c.flown]
    inside = [
        c.prediction.command_low <= c.measured <= c.prediction.command_high
        for c in flown
        if c.measured is not None and c.prediction is not None
        and c.prediction.command is not None
    ]  # fmt: skip
    misfit = any(not lv.fit().ok for lv in reh.history[1:]) or (
        reh.learned is not None and not reh.learned.fit().ok
    )
    by_case = {pc.case: pc for pc in reh.plan.cases}
    known = 0
    if reh.learned is not None and betas:
        known = sum(end_known(reh.learned, b) for b in betas)
    return {
        f"{key}_flown": len(flown),
        f"{key}_sat": sum(1 for c in flown if saturated(by_case[c.case].result)),
        f"{key}_aborted": sum(1 for c in flown if c.outcome == Outcome.ABORTED.value),
        f"{key}_allowed": sum(1 for c in flown if c.case in allowed),
        f"{key}_inside": sum(inside),
        f"{key}_checked": len(inside),
        f"{key}_misfit": int(misfit),
        f"{key}_known": known,
        f"{key}_updates": list(reh.update_seconds),
    }


def study_truth(i, d, truth, plan, headroom, root: Path, seed: int, unc, explore_max: int) -> dict:
    full = Flying(truth, root / "allowed", seed, unc)
    allowed = set()
    for pc in plan.to_run():
        ep, _ = full.fly(pc.case, truth)  # a full battery: what the vehicle can hold
        if ep.outcome.ok:
            allowed.add(pc.case)
    # (a) the paper's rule
    pa = run_campaign(plan, Flying(truth, root / "paper", seed, unc))
    a_flown = [pc for pc in pa.cases if pc.status is Status.DONE]
    row = {
        "i": i,
        "d": d,
        "allowed": len(allowed),
        "a_flown": len(a_flown),
        "a_sat": sum(1 for pc in a_flown if saturated(pc.result)),
        "a_allowed": sum(1 for pc in a_flown if pc.case in allowed),
    }
    betas = sorted({pc.case.beta_deg for pc in plan.cases if pc.status is Status.TO_RUN})
    kw = {"learn_each": True, "headroom": headroom, "max_risk": MAX_RISK}
    # (b) learning after every flight; (c) with the guard; (d) and exploring
    runs = [("b", {}), ("c", {"guard": GuardSettings("auto")})]
    if explore_max:
        zones = ModelZones(BELIEF)
        runs.append(("d", {"guard": GuardSettings("auto"), "explore": True, "zones": zones}))
    for key, extra in runs:
        step = Rehearsing(
            BELIEF, **kw, **extra, **({"explore_max": explore_max} if key == "d" else {})
        )
        done = run_campaign(plan, Flying(truth, root / key, seed, unc), steps=(step,))
        row |= _learning_row(step.rehearsal(done), allowed, betas if key != "b" else (), key)
    return row


def _one(args) -> dict:
    i, d, truth, plan, headroom, seed, unc, explore_max = args
    with tempfile.TemporaryDirectory() as tmp:
        return study_truth(i, d, truth, plan, headroom, Path(tmp), seed, unc, explore_max)


class _Serial:
    """A pool of one: the truths in this process."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def imap(self, f, jobs):
        return map(f, jobs)


def _share(a: int, b: int) -> str:
    return f"{a / max(1, b):.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 truths, 5 cases")
    ap.add_argument("--truths", type=int, default=24, help="number of truths (default 24)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the truths' draw")
    ap.add_argument("--workers", type=int, default=2, help="processes, one truth each")
    ap.add_argument(
        "--explore-max", type=int, default=6, help="(d): flights beyond the plan per truth"
    )
    args = ap.parse_args()
    n = 1 if args.quick else args.truths
    cases = QUICK_CASES[:3] if args.quick else paper_cases()
    explore_max = 2 if args.quick else args.explore_max
    plan = make_plan(cases, ModelZones(BELIEF))
    unc = episode_uncertainty()
    t_start = time.perf_counter()
    headroom = measure_headroom(
        BELIEF, [(pc.case.beta_deg, pc.case.phi_deg) for pc in plan.to_run()]
    )
    print(
        f"belief {BELIEF.name}: {len(plan.to_run())} of {len(cases)} cases to run; {n} truths "
        f"(seed {args.seed}, ranges in the module docstring); max risk {MAX_RISK}; every "
        "episode samples the simulator's episode uncertainty; simulated (MuJoCo), not flown"
    )
    print(
        f"{'truth':>5} {'ceiling':>7} {'weak rotor':>16} {'curve':>8} {'sag':>4} {'CoM':>5} "
        f"{'arm':>6} {'allowed':>7} | {'paper fl sat':>12} | {'learn fl sat in/chk fit':>23} | "
        f"{'guard fl sat abt':>16} | {'explore fl sat abt known':>24}"
    )
    rows = []
    jobs = [
        (i, d, truth, plan, headroom, args.seed + i, unc, explore_max)
        for i, (d, truth) in enumerate(draw_truths(n, args.seed))
    ]
    workers = max(1, min(args.workers, len(jobs)))
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(workers) if workers > 1 else _Serial() as pool:
        for r in pool.imap(_one, jobs):
            i, d = r["i"], r["d"]
            rows.append(r)
            print(
                f"{i:>5} {d['ceiling']:>7.3f} {d['weak']:>16} {d['curve']:>8} {d['sag']:>4.2f} "
                f"{d['com_mm']:>5.1f} {d['arm']:>6} {r['allowed']:>7} | {r['a_flown']:>8} "
                f"{r['a_sat']:>3} | {r['b_flown']:>8} {r['b_sat']:>3} "
                f"{r['b_inside']:>3}/{r['b_checked']:<3} "
                f"{'misfit' if r['b_misfit'] else 'holds':>6} | {r['c_flown']:>8} "
                f"{r['c_sat']:>3} {r['c_aborted']:>3} | {r['d_flown']:>11} {r['d_sat']:>3} "
                f"{r['d_aborted']:>3} {r['d_known']:>5}",
                flush=True,
            )
    tot = {k: sum(r[k] for r in rows) for k in rows[0] if isinstance(rows[0][k], int)}
    al = tot["allowed"]
    ups = [u for r in rows for k in ("b", "c") for u in r[f"{k}_updates"]]
    betas = len({pc.case.beta_deg for pc in plan.cases if pc.status is Status.TO_RUN})
    print(
        f"saturations flown: paper's rule {tot['a_sat']}, learning {tot['b_sat']}, learning "
        f"with the guard {tot['c_sat']} ({tot['c_aborted']} aborted), with the guard and "
        f"exploring {tot['d_sat']} ({tot['d_aborted']} aborted); over {n} truths"
    )
    print(
        f"allowed cases flown: paper's rule {tot['a_allowed']}, learning {tot['b_allowed']}, "
        f"with the guard {tot['c_allowed']} of {al} allowed ({_share(tot['a_allowed'], al)}, "
        f"{_share(tot['b_allowed'], al)}, {_share(tot['c_allowed'], al)}; the aim with the "
        "guard: at least 0.90)"
    )
    for k, what in (("b", "learning"), ("c", "learning with the guard")):
        print(
            f"coverage, {what}: {tot[k + '_inside']} of {tot[k + '_checked']} flown cases "
            f"measured inside their 95 % interval predicted before the flight "
            f"({_share(tot[k + '_inside'], tot[k + '_checked'])}; the aim is at least 0.9)"
        )
    print(
        f"truths whose logs the fit check found not to fit: learning {tot['b_misfit']}, with the "
        f"guard {tot['c_misfit']} of {n}"
    )
    print(
        f"one learning update: median {statistics.median(ups):.2f} s, max {max(ups):.2f} s "
        f"over {len(ups)} updates of (b) and (c) (the aim: at most 1 s and 10 s on two cores)"
    )
    print(
        f"critical ends known within {EXPLORE_KNOWN_DEG:g} deg at the end, of {betas} surfaces "
        f"x {n} truths: the paper's order with the guard {tot['c_known']} after {tot['c_flown']} "
        f"flights, exploring {tot['d_known']} after {tot['d_flown']} flights"
    )
    risk = estimate_guard_risk(
        BELIEF,
        [(pc.case.beta_deg, pc.case.phi_deg) for pc in plan.to_run()][: 2 if args.quick else None],
        LEVEL_CAP,
        samples=4 if args.quick else 8,
        seed=args.seed,
    )
    print(f"the guard's own risk for the belief: {risk.describe()}")
    weak = replace(
        BELIEF, name="78 % ceiling, curve 0.3", t_max=0.78 * BELIEF.t_max,
        thrust_curve=ThrustCurve(0.3),
    )  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        reh = rehearse(
            plan, Flying(weak, Path(tmp), args.seed, unc), BELIEF, learn_each=True,
            headroom=headroom, max_risk=MAX_RISK, guard=GuardSettings("auto"),
        )  # fmt: skip
    named = {c.case: c for c in reh.cases}
    said = []
    for c in (Case(60, 10), Case(30, 5), Case(60, 15)):
        r = named.get(c)
        said.append(
            f"{c.label()} "
            + ("not planned" if r is None else (r.outcome or "not run") if r.flown else "held back")
        )
    print(f"the 78 % vehicle (ceiling 0.78, curve 0.3) with the guard: {', '.join(said)}")
    print(f"study wall time {time.perf_counter() - t_start:.0f} s")
    # machine-readable results (tests/benchmarks reads the name=<number> lines)
    print(f"saturations_paper={tot['a_sat']}")
    print(f"saturations_learning={tot['b_sat']}")
    print(f"saturations_guard={tot['c_sat']}")
    print(f"aborts_guard={tot['c_aborted']}")
    print(f"allowed_flown_share_learning={tot['b_allowed'] / max(1, al):.4g}")
    print(f"allowed_flown_share_paper={tot['a_allowed'] / max(1, al):.4g}")
    print(f"allowed_flown_share_guard={tot['c_allowed'] / max(1, al):.4g}")
    print(f"coverage_learning={tot['b_inside'] / max(1, tot['b_checked']):.4g}")
    print(f"misfits_detected={tot['b_misfit']}")
    print(f"update_median_s={statistics.median(ups):.4g}")
    print(f"update_max_s={max(ups):.4g}")
    print(f"ends_known_paper_order={tot['c_known']}")
    print(f"ends_known_explore={tot['d_known']}")
    print(f"guard_risk_high={risk.high:.4g}")


if __name__ == "__main__":
    main()
