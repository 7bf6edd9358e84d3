"""The judge's attitude-lost rule on constructed series (no MuJoCo run).

``pushsafe.sim.judge``, rule 4: a sustained saturation is ``rotor saturation``, and "the
reason says whether the attitude was lost (roll error above ``attitude_lost_deg``)". The
series here saturate rotor 1 after the roll ramp and carry a roll error of a chosen peak,
either side of the threshold (the default 3 deg and another), of either sign.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushsafe.outcomes import EpisodeOutcome
from pushsafe.sim.judge import LIMITS, Limits, Series, judge
from pushsafe.sim.scene import build_scene

BETA, PHI = 60.0, 15.0
DT = 0.008
T_SWITCH, T_RAMP, DURATION = 2.0, 2.5, 7.0


def saturating_series(paper, peak_error_deg: float) -> Series:
    """Rotor 1 above T_max for 1 s after the ramp; the roll off its reference by a smooth bump
    of ``peak_error_deg`` (its largest magnitude) in that second."""
    t = np.arange(0.0, DURATION + DT / 2, DT)
    k, n = t.size, paper.n_rotors
    ref = PHI * np.clip((t - T_SWITCH) / T_RAMP, 0.0, 1.0)
    bump = np.where(
        (t > 4.8) & (t < 5.8), np.sin(np.pi * np.clip((t - 4.8) / 1.0, 0.0, 1.0)) ** 2, 0.0
    )
    bump *= 1.0 / bump.max()
    command = np.full((k, n), 0.7 * paper.t_max)
    command[(t > 4.8) & (t < 5.8), 0] = 1.2 * paper.t_max  # 1 s: far beyond the 0.25 s rule
    return Series(
        time=t,
        position=np.zeros((k, 3)),
        quaternion=np.tile([1.0, 0.0, 0.0, 0.0], (k, 1)),
        velocity=np.zeros((k, 3)),
        omega=np.zeros((k, 3)),
        roll_deg=ref + peak_error_deg * bump,
        roll_reference_deg=ref,
        command=command,
        thrust=np.minimum(command, paper.t_max),
        wrench=np.zeros((k, 6)),
        f_e=np.zeros(k),
        contact=np.ones(k, bool),
        tip=np.zeros((k, 3)),
    )


def verdict(paper, peak, limits=LIMITS):
    scene = build_scene(paper, math.radians(BETA), math.radians(PHI))
    s = saturating_series(paper, peak)
    assert np.max(np.abs(s.roll_deg - s.roll_reference_deg)) == pytest.approx(abs(peak))
    return judge(
        paper,
        scene,
        s,
        t_switch=T_SWITCH,
        t_ramp=T_RAMP,
        duration=DURATION,
        stop=None,
        beta_deg=BETA,
        phi_deg=PHI,
        limits=limits,
    )


@pytest.mark.parametrize("threshold", [LIMITS.attitude_lost_deg, 7.5])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_attitude_is_lost_above_the_threshold_and_held_below(paper, threshold, sign):
    limits = Limits(attitude_lost_deg=threshold)
    for peak in (0.0, 0.5 * threshold, 0.97 * threshold):
        v = verdict(paper, sign * peak, limits)
        assert v.outcome is EpisodeOutcome.ROTOR_SATURATION and v.saturated_rotors == [1]
        assert v.details["attitude_lost"] is False, (peak, v.reason)
        assert "attitude still held" in v.reason and "attitude lost" not in v.reason
    for peak in (1.03 * threshold, 2.0 * threshold, 30.0):
        v = verdict(paper, sign * peak, limits)
        assert v.outcome is EpisodeOutcome.ROTOR_SATURATION and v.saturated_rotors == [1]
        assert v.details["attitude_lost"] is True, (peak, v.reason)
        assert f"attitude lost (roll error up to {peak:.1f} deg)" in v.reason, v.reason


def test_the_threshold_is_the_limits_not_a_constant(paper):
    """One series, two limits: lost under the default 3 deg, held under 7.5 deg."""
    peak = 5.0
    assert verdict(paper, peak).details["attitude_lost"] is True
    assert verdict(paper, peak, Limits(attitude_lost_deg=7.5)).details["attitude_lost"] is False
