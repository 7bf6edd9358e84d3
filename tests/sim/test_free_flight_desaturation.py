"""Free flight's allocation trades collective thrust for attitude, as the flight controller's does.

Before the switch (the position controller's approach) a rotor asked for more than its
ceiling is not clipped on its own: the collective is taken off along the allocation's
collective direction until none is above, the torques kept (PX4's default,
``MC_REDUCE_THRUST``). After the switch the paper's procedure is judged as it was: the
engine clips and a command beyond the limits is the saturation. Checked by invariants:
the wrench of the thrusts flown against the wrench asked, the ceilings, and the episode
with the desaturation taken out.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import pushsafe.sim.rollout as rollout  # noqa: E402
from pushsafe.sim.control import (  # noqa: E402
    collective_direction,
    desaturate,
    desaturate_batch,
    yaw_axis,
)
from pushsafe.sim.episode import nominal_plan  # noqa: E402
from pushsafe.statics import Allocator  # noqa: E402

thrusts = st.lists(st.floats(-2.0, 14.0, allow_nan=False), min_size=4, max_size=4)
ceilings = st.lists(st.floats(4.0, 10.0, allow_nan=False), min_size=4, max_size=4)


@settings(max_examples=200, deadline=None)
@given(thrusts, ceilings, st.booleans())
def test_desaturation_keeps_roll_and_pitch_and_gives_collective_then_yaw(paper, u, hi, with_yaw):
    """Roll and pitch always as asked; s N of collective given up first; yaw only where
    collective could not do it, never turned round, never making the worst excursion worse."""
    a = collective_direction(paper)
    yaw = yaw_axis(paper) if with_yaw else None
    b = Allocator(paper).matrix  # wrench of rotor thrusts: [T, tau_x, tau_y, tau_z]
    lo = paper.t_min
    out, s, y = desaturate(u, hi, lo, a, yaw)
    w0, w1 = b @ np.asarray(u), b @ np.asarray(out)
    assert s >= 0.0 and y >= 0.0
    np.testing.assert_allclose(w1[1:3], w0[1:3], atol=1e-9)  # roll and pitch kept
    np.testing.assert_allclose(w0[0] - w1[0], s, atol=1e-9)  # s N of collective given up
    np.testing.assert_allclose(abs(w0[3] - w1[3]), y, atol=1e-9)  # y N*m of yaw given up
    assert abs(w1[3]) <= abs(w0[3]) + 1e-9  # yaw only reduced, never turned round
    if s == 0.0 and y == 0.0:
        assert out == u  # nothing to do, or nothing that helps: as given
    room = min((x - lo) / c for x, c in zip(u, a, strict=True))
    over = max((x - h) / c for x, h, c in zip(u, hi, a, strict=True))
    if over > 0 and over <= room:  # collective enough: yaw untouched, none above its ceiling
        assert y == 0.0
        assert max(x - h for x, h in zip(out, hi, strict=True)) <= 1e-9
    if not with_yaw:
        assert y == 0.0

    def worst(v):  # the largest excursion out of [lo, hi], N
        return max(max(x - h, lo - x, 0.0) for x, h in zip(v, hi, strict=True))

    first, s_only, _ = desaturate(u, hi, lo, a)  # collective alone
    assert s_only == s
    assert worst(out) <= worst(first) + 1e-9  # yaw given up never makes it worse


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(thrusts, ceilings), min_size=1, max_size=6), st.booleans())
def test_batch_desaturation_is_the_scalar_one_bit_for_bit(paper, rows, with_yaw):
    a = collective_direction(paper)
    yaw = yaw_axis(paper) if with_yaw else None
    u = np.array([r[0] for r in rows], float)
    hi = np.array([r[1] for r in rows], float)
    got, s, y = desaturate_batch(u, hi, paper.t_min, np.array(a), yaw)
    for i in range(len(rows)):
        one, s_one, y_one = desaturate(u[i].tolist(), hi[i].tolist(), paper.t_min, a, yaw)
        assert got[i].tolist() == one
        assert float(s[i]) == s_one and float(y[i]) == y_one


class Recording:
    """The controller, recording each period's thrusts as it asked for them."""

    def __init__(self, inner, asked):
        self._inner, self.asked = inner, asked

    def reset(self, *a):
        return self._inner.reset(*a)

    def update(self, t, qpos, qvel, sensors):
        u = self._inner.update(t, qpos, qvel, sensors)
        self.asked.append((t, list(u)))
        return u

    def __getattr__(self, k):
        return getattr(self._inner, k)


def weak_rotor_flight(paper, monkeypatch=None):
    """(60, 5) with rotor 1 at 0.64 of the ceiling: its hover share is above what it can make."""
    weak = replace(paper, rotor_scale=(0.64, 1.0, 1.0, 1.0))
    plan, vehicle = nominal_plan(weak, 60.0, 5.0)
    asked: list = []
    inner = plan.controller
    plan = replace(plan, controller=lambda: Recording(inner(), asked))
    ep = rollout.run_one(vehicle, plan)
    return ep, asked[1:], plan  # the first call sets the rotors' start (initial_state)


def test_a_weak_rotor_in_free_flight_is_desaturated_not_clipped(paper):
    ep, asked, plan = weak_rotor_flight(paper)
    t_sw = plan.config.t_switch
    b = Allocator(paper).matrix
    hi = np.asarray(plan.t_max_true, float)
    flown = ep.series.command
    assert len(asked) >= len(flown)  # the periods flown after a stop are not logged
    asked = asked[: len(flown)]
    n_free = n_desat = 0
    for (t, u), c in zip(asked, flown, strict=True):
        w_ask, w_fly = b @ np.asarray(u), b @ c
        if t < t_sw:
            n_free += 1
            assert np.all(c <= hi + 1e-9)  # never beyond a ceiling: nothing for the engine to clip
            np.testing.assert_allclose(w_fly[1:3], w_ask[1:3], atol=1e-9)  # roll, pitch asked
            assert w_fly[0] <= w_ask[0] + 1e-12
            n_desat += bool(np.any(np.asarray(u) > hi))
        else:  # the push: flown as asked (the engine clips; the judge reads the command)
            assert c.tolist() == u
    assert n_desat > 0.5 * n_free  # the weak rotor is beyond its ceiling most of the approach
    assert ep.details["free_flight_desaturated_s"] == pytest.approx(n_desat * plan.dt_c)
    assert (
        f"on the approach a rotor was at its ceiling for {n_desat * plan.dt_c:.2f} s" in ep.reason
    )


def test_without_it_the_weak_rotor_is_clipped_and_the_torque_lost(paper, monkeypatch):
    """The test above can fail: with the desaturation taken out, torque asked is not flown."""
    monkeypatch.setattr(rollout, "desaturate", lambda u, hi, lo, a, yaw: (u, 0.0, 0.0))
    ep, asked, plan = weak_rotor_flight(paper)
    hi = np.asarray(plan.t_max_true, float)
    over = [t for t, u in asked if t < plan.config.t_switch and np.any(np.asarray(u) > hi)]
    assert over  # asked beyond the ceiling; the engine clips it, the roll torque lost
    assert ep.details["free_flight_desaturated_s"] == 0.0
    assert "on the approach" not in ep.reason


def test_the_paper_s_platform_never_needs_it_in_its_planned_cases(paper):
    """Nominal, no rotor of the paper's platform reaches its ceiling before the switch: the
    paper's planned cases (the 13 in the model's domain) fly as before it existed."""
    from pushsafe.planning import paper_cases
    from pushsafe.sim.episode import EpisodeConfig, run_episode

    flown = 0
    for case in paper_cases():
        if case.phi_deg >= case.beta_deg:  # outside the domain: not flown
            continue
        cfg = EpisodeConfig.for_case(case.phi_deg)
        ep = run_episode(paper, case.beta_deg, case.phi_deg, cfg)
        assert ep.details["free_flight_desaturated_s"] == 0.0, case
        assert np.all(ep.series.command[ep.series.time < cfg.t_switch] < paper.t_max)
        flown += 1
    assert flown == 13  # the 15 but (10, 10) and (10, 15)
