"""The run-time guard in the simulator: it watches, trips, backs off; and changes nothing else.

Invariants, not re-typed formulas: an untripped guard leaves the flight bit for bit as
the paper's procedure; a tripped one stops before the saturation the same vehicle
flies unguarded; the trip is where the stated filter of the logged commands first
crosses the level (recomputed here from the series, through the vehicle's curve);
after the trip the commands stay within the cap by giving up collective thrust alone
(the allocation's torques unchanged), and that is what keeps the back-off of a vehicle
whose back-off saturated from saturating.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from pushsafe.guard import FILTER_HZ, LEVEL_CAP, desaturation_cap
from pushsafe.outcomes import EpisodeOutcome, Outcome
from pushsafe.platform import Rotor, load_platform
from pushsafe.statics import Allocator

pytest.importorskip("mujoco")

from pushsafe.sim.control import Mixer  # noqa: E402
from pushsafe.sim.episode import nominal_plan, run_episode  # noqa: E402
from pushsafe.sim.executor import run_truth_episode  # noqa: E402
from pushsafe.sim.guard import Guard, GuardWatch  # noqa: E402
from pushsafe.sim.rollout import run_batch  # noqa: E402


@pytest.fixture(scope="module")
def belief():
    return load_platform()


@pytest.fixture(scope="module")
def weak(belief):
    """78 % of the believed ceiling and curve 0.3: (60, 15) saturates unguarded."""
    return replace(belief, t_max=belief.t_max * 0.78, thrust_curve=0.3)


def _filtered_trip(ep, vehicle, level, t_switch):
    """First time the stated low-pass of the logged commands exceeds ``level`` (or None)."""
    s = ep.series
    u = np.clip(vehicle.command(np.clip(s.command, 0.0, None)), 0.0, 1.0)
    dt = float(s.time[1] - s.time[0])
    a = 1.0 - math.exp(-2.0 * math.pi * FILTER_HZ * dt)
    y = u[0].copy()
    t0 = s.time[0] - dt  # the command of a period is logged with the period's end
    for k in range(1, len(u)):
        y = y + a * (u[k] - y)
        tk = t0 + (k + 1) * dt
        if tk >= t_switch - 1e-9 and y.max() > level:
            return tk, int(np.argmax(y)) + 1
    return None


def test_a_guard_that_never_trips_changes_nothing(belief):
    plain = run_episode(belief, 60, 15)
    guarded = run_episode(belief, 60, 15, guard=Guard(0.99))
    assert guarded.outcome is plain.outcome is EpisodeOutcome.SUCCESS
    np.testing.assert_array_equal(guarded.series.table(), plain.series.table())
    assert guarded.details["guard_level"] == 0.99
    assert guarded.details["aborted_at_phi_deg"] is None
    assert guarded.details["guard_peak_command"] < 0.99


def test_the_guard_stops_before_the_saturation_the_vehicle_flies_unguarded(belief, weak):
    plain = run_truth_episode(weak, belief, 60, 15)
    assert plain.outcome is EpisodeOutcome.ROTOR_SATURATION
    ep = run_truth_episode(weak, belief, 60, 15, guard=Guard(LEVEL_CAP))
    assert ep.outcome is EpisodeOutcome.ABORTED, ep.reason
    assert ep.outcome.to_outcome() is Outcome.ABORTED
    assert ep.saturated_rotors == []
    d = ep.details
    assert 0.0 < d["aborted_at_phi_deg"] < 15.0
    assert d["abort_command"] > LEVEL_CAP
    assert f"rotor {weak.rotor_labels()[d['abort_rotor'] - 1]} command" in ep.reason
    # it backed off and left: level and off the surface at the end
    s = ep.series
    end = s.time >= s.time[-1] - 1.0
    assert not s.contact[end].any()
    assert np.max(np.abs(s.roll_deg[end])) < 2.0
    assert np.all(s.roll_reference_deg[end] == 0.0)


def test_the_trip_is_where_the_stated_filter_of_the_commands_crosses_the_level(belief, weak):
    level = 0.9
    ep = run_truth_episode(weak, belief, 30, 5, guard=Guard(level))
    assert ep.outcome is EpisodeOutcome.ABORTED
    plan, _ = nominal_plan(weak, 30, 5)
    found = _filtered_trip(ep, weak, level, plan.config.t_switch)
    assert found is not None
    t_trip, rotor = found
    # the watch sees the period's command at the period's start; the log has its end
    assert abs(t_trip - ep.details["abort_time_s"]) <= 1.5 * plan.dt_c
    assert rotor == ep.details["abort_rotor"]


def test_a_lower_level_aborts_earlier(belief, weak):
    hi = run_truth_episode(weak, belief, 60, 15, guard=Guard(0.93))
    lo = run_truth_episode(weak, belief, 60, 15, guard=Guard(0.85))
    assert hi.outcome is lo.outcome is EpisodeOutcome.ABORTED
    assert lo.details["abort_time_s"] < hi.details["abort_time_s"]
    assert lo.details["aborted_at_phi_deg"] < hi.details["aborted_at_phi_deg"]


def test_the_batched_runner_refuses_a_guarded_plan(belief):
    plan, _ = nominal_plan(belief, 60, 15, guard=Guard(0.9))
    with pytest.raises(ValueError, match="one by one"):
        run_batch(belief, [plan], {plan.key: plan.scene.compile()})


def test_a_level_outside_0_1_is_refused():
    for bad in (0.0, 1.0, 1.2, math.nan):
        with pytest.raises(ValueError, match="guard"):
            Guard(bad)


def _lopsided(belief):
    """Rotor 2 at 0.80 of the others, arm 1 3 % long, CoM 15 mm off: its back-off at the
    wall loads the rotor the push already loads (found in the reality-gap study)."""
    rotors = list(belief.rotors)
    r = rotors[0]
    rotors[0] = Rotor(r.px * 1.03, r.py * 1.03, r.km)
    return replace(
        belief, name="lopsided", rotor_scale=(1.0, 0.8, 1.0, 1.0), rotors=tuple(rotors),
        lever_arm=None, com_offset=-0.015,
    )  # fmt: skip


@pytest.mark.parametrize("level", [0.8, 0.95, 0.97])
def test_desaturate_gives_up_collective_thrust_only_and_keeps_every_rotor_in_range(belief, level):
    a = Allocator(belief)
    w = np.linalg.pinv(a.pinv)  # rotor thrusts -> body wrench (T, tau_x, tau_y, tau_z)
    watch = GuardWatch(Guard(level), belief, belief.t_max, 0.004, 0.0, Mixer(belief).collective)
    hi = belief.t_max * float(belief.thrust_curve.ratio(desaturation_cap(level)))
    rng = np.random.default_rng(3)
    for _ in range(200):
        thrust = list(rng.uniform(belief.t_min, 1.3 * belief.t_max, belief.n_rotors))
        out = np.array(watch.desaturate(thrust))
        before, after = w @ np.array(thrust), w @ out
        np.testing.assert_allclose(after[1:], before[1:], atol=1e-9)  # the torques kept
        assert after[0] <= before[0] + 1e-9  # only collective given up
        assert out.min() >= belief.t_min - 1e-9
        if max(thrust) <= hi:
            assert out.tolist() == thrust  # within the cap: untouched
        elif (np.array(thrust) - belief.t_min).min() >= max(thrust) - hi:
            assert out.max() == pytest.approx(hi)  # room below: exactly at the cap
    assert watch.collective_given > 0.0 and watch.desaturated_periods > 0


def test_desaturation_is_what_keeps_this_back_off_from_saturating(belief, monkeypatch):
    vehicle = _lopsided(belief)
    assert run_truth_episode(vehicle, belief, 90, 5).outcome is EpisodeOutcome.ROTOR_SATURATION
    ep = run_truth_episode(vehicle, belief, 90, 5, guard=Guard(LEVEL_CAP))
    assert ep.outcome is EpisodeOutcome.ABORTED, ep.reason
    d = ep.details
    assert d["guard_desaturated_s"] > 0.0 and d["guard_collective_given_N"] > 0.0
    assert "collective thrust" in ep.reason and "height lost" in ep.reason
    s = ep.series
    after = s.time > d["abort_time_s"] + 0.01
    hi = vehicle.rotor_t_max * float(vehicle.thrust_curve.ratio(desaturation_cap(LEVEL_CAP)))
    assert np.all(s.command[after] <= hi + 1e-9)  # the commands sent stay within the cap
    # the same flight without it: the back-off saturates the rotor the push loads
    monkeypatch.setattr(GuardWatch, "desaturate", lambda self, thrust: thrust)
    bare = run_truth_episode(vehicle, belief, 90, 5, guard=Guard(LEVEL_CAP))
    assert bare.outcome is EpisodeOutcome.ROTOR_SATURATION, bare.reason
    assert "too late" in bare.reason
    assert bare.details["abort_time_s"] == d["abort_time_s"]  # the same trip


def test_a_collective_column_not_positive_everywhere_splits_evenly(belief):
    watch = GuardWatch(Guard(0.9), belief, belief.t_max, 0.004, 0.0, (0.5, 0.5, 0.0, 0.0))
    out = watch.desaturate([belief.t_max, 1.0, 1.0, 1.0])
    assert len(set(np.round(np.subtract([belief.t_max, 1.0, 1.0, 1.0], out), 12))) == 1
    with pytest.raises(ValueError, match="collective"):
        GuardWatch(Guard(0.9), belief, belief.t_max, 0.004, 0.0, (0.5, 0.5))


def test_the_back_off_reference_follows_a_roll_that_falls_faster(paper):
    """Backing off, the reference never lies more than BACKOFF_FOLLOW above the roll read:
    where the roll falls faster than the back-off the ramp starts again from it, the integral
    shrinks with it, and the references logged after the flight are those flown; a roll
    that follows the back-off leaves it the smoothstep from the roll at the abort."""
    from pushsafe.sim.control import BACKOFF_FOLLOW, InteractionController
    from pushsafe.sim.scene import build_scene

    scene = build_scene(paper, math.radians(90.0), math.radians(20.0))
    dt, t_ab = 0.008, 4.0

    def fly(roll_of_t):
        c = InteractionController(math.radians(20.0), t_switch=2.0, t_ramp=3.0)
        c.reset(scene, paper, dt)
        times, used, integ = [], [], []
        for k in range(int(8.0 / dt)):
            t = k * dt
            r = roll_of_t(t, c)  # rad, towards the surface: a turn about -x
            q = [math.cos(0.5 * r), -math.sin(0.5 * r), 0.0, 0.0]
            c.update(t, [0.0, 0.0, 1.0, *q], [0.0] * 6, [0.0] * 12)
            if c.t_abort is not None and t >= c.t_abort and not c.leaving:
                times.append(t)
                used.append(c.reference_roll(t))
                integ.append(c.integral)
            if t >= t_ab and c.t_abort is None:
                c.integral = 0.05
                c.abort(t)
        return c, np.array(times), np.array(used), np.array(integ)

    def ramp(t, c):  # the roll follows the reference to the abort, then holds
        return c.reference_roll(min(t, t_ab)) if t < t_ab + dt else c.reference_roll(t)

    c, t, used, _ = fly(ramp)
    phi_a = c.phi_abort
    u = np.clip((t - c.t_abort) / c.t_back, 0.0, 1.0)
    assert np.array_equal(used, phi_a * (1.0 - u * u * (3.0 - 2.0 * u)))  # the smoothstep
    assert c.t_back0 == c.t_abort

    def falls(t, c):  # after the abort the roll falls to level at 40 deg/s
        if c.t_abort is None:
            return c.reference_roll(t)
        return max(0.0, c.phi_abort - math.radians(40.0) * (t - c.t_abort))

    c, t, used, integ = fly(falls)
    seen = np.array([falls(x, c) for x in t])
    assert np.all(used <= seen + BACKOFF_FOLLOW + 1e-12)
    assert used[-1] == 0.0 and c.leaving  # level, then it leaves
    # shrinks with it (then the period's own roll error, at most BACKOFF_FOLLOW, is added)
    assert np.allclose(integ, 0.05 * used / c.phi_abort, rtol=0, atol=1.01 * BACKOFF_FOLLOW * dt)
    assert np.array_equal(c.reference_rolls(t), used)  # the log is what was flown


@pytest.mark.parametrize("curve", ["quadratic", "table"])
def test_the_watch_on_floats_is_its_numpy_form_to_the_last_bit(belief, curve):
    """GuardWatch.step (plain floats, every period) against commands() and the filter in NumPy."""
    from pushsafe.platform.vehicle import ThrustTable

    v = belief
    if curve == "table":
        pts = tuple((u / 10, (u / 10) ** 1.7) for u in range(11))
        v = replace(belief, thrust_curve=ThrustTable(pts))
    t_max = v.t_max * np.array([1.0, 0.9, 1.05, 0.97])
    dt = 0.008
    w = GuardWatch(Guard(0.9), v, t_max, dt, t_switch=0.5)
    a = 1.0 - math.exp(-2.0 * math.pi * FILTER_HZ * dt)
    rng = np.random.default_rng(3)
    thrusts = rng.uniform(-1.0, 1.3, (400, 4)) * v.t_max  # beyond both ends of [0, 1] too
    thrusts[200:] += 0.6 * v.t_max  # then high enough for the filtered command to cross 0.9
    ref = None
    for k, th in enumerate(thrusts):
        tripped = w.step(k * dt, th.tolist())
        u = w.commands(th)
        ref = u if ref is None else ref + a * (u - ref)
        assert w.filtered == ref.tolist()
        if tripped:
            assert w.command == float(np.max(ref)) and w.rotor == int(np.argmax(ref)) + 1
    assert w.t_trip is not None  # the sequence crosses 0.9: the trip was checked


def test_after_the_trip_yaw_gives_way_where_collective_has_no_room(belief):
    """A rotor above the cap while another is at T_min (a push holding a yaw torque): collective
    cannot help; part of the yaw torque goes, roll and pitch as asked, every rotor in range."""
    from pushsafe.sim.control import collective_direction, yaw_axis

    w = GuardWatch(
        Guard(0.9), belief, belief.t_max, 0.008, 0.5,
        collective=collective_direction(belief), yaw=yaw_axis(belief),
    )  # fmt: skip
    cap = w._hi[0]
    alloc = Allocator(belief)
    # rotor 1 above the cap, rotor 3 at T_min: no room for collective; the yaw torque
    # (rotors 1 and 2 against 3 and 4) is what loads both
    thrust = np.array([cap + 0.5, 2.0, belief.t_min, 1.0])
    assert (alloc.matrix @ thrust)[3] != 0.0
    out = np.array(w.desaturate(thrust.tolist()))
    b = alloc.matrix
    np.testing.assert_allclose((b @ out)[1:3], (b @ thrust)[1:3], atol=1e-9)  # roll, pitch kept
    assert abs((b @ out)[3]) < abs((b @ thrust)[3])  # yaw given up
    assert out.max() <= cap + 1e-9 and out.min() >= belief.t_min - 1e-9
    assert w.yaw_given > 0.0 and w.report()["yaw_given"] == w.yaw_given
