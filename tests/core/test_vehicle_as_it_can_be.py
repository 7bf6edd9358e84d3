"""The vehicle as it can be: per-rotor ceilings, a thrust-stand table, battery sag, log noise.

Zones and design with ``thrust.rotor_scale`` are checked by invariants: every boundary is a
point where some rotor's thrust equals its own ceiling (or eta of it); a point's zone is
the one its rotors' shares of their own ceilings give; all-ones is the file without it.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from pushsafe import paper_platform
from pushsafe.errors import PlatformError
from pushsafe.platform import ThrustTable, load_platform, platform_from_dict
from pushsafe.statics import equilibrium
from pushsafe.zones import ZoneSettings, zone_at, zone_intervals

WEAK = (1.0, 0.85, 1.0, 1.0)


@pytest.fixture(scope="module")
def weak():
    return replace(paper_platform(), rotor_scale=WEAK)


def test_the_new_keys_read_back_and_say_what_is_allowed(tmp_path):
    f = tmp_path / "v.toml"
    base = (
        'name = "v"\n[vehicle]\nmass = 2.1\nlever_arm = 0.266\n'
        "[manipulator]\nmass = 0.1\nb1 = 0.113\nb2 = 0.593\n"
    )
    f.write_text(
        base + "[thrust]\nmax_per_rotor = 8.8\nrotor_scale = [1, 0.85, 1, 1]\n"
        "curve_table = [[0, 0], [0.5, 0.3], [1, 1]]\nsag = 0.15\nbattery_s = 300\n"
        "[simulation]\nlog_noise = {command = 0.004, attitude_deg = 0.2, force_n = 0.1}\n"
    )
    p = load_platform(f)
    assert p.rotor_scale == WEAK and p.sag == 0.15 and p.battery_s == 300
    assert isinstance(p.thrust_curve, ThrustTable) and p.simulation.log_noise == (0.004, 0.2, 0.1)
    np.testing.assert_allclose(p.rotor_t_max, [8.8, 7.48, 8.8, 8.8])
    assert platform_from_dict(p.to_dict()) == p
    for bad, words in (
        ("rotor_scale = [1, 0.85, 1]", "one factor per rotor (4)"),
        ("rotor_scale = [1, 3, 1, 1]", "[0.5, 1.5]"),
        ("curve_table = [[0, 0], [0.6, 0.5], [0.5, 0.7], [1, 1]]", "strictly increasing"),
        ("curve_table = [[0, 0], [1, 0.9]]", "from [0, 0] to [1, 1]"),
        ("sag = 0.7", "allowed [0, 0.5]"),
        ("battery_s = 2", ">= 10 s"),
        ("curve = 0.3\ncurve_table = [[0, 0], [1, 1]]", "give one"),
    ):
        f.write_text(base + f"[thrust]\nmax_per_rotor = 8.8\n{bad}\n")
        with pytest.raises(PlatformError, match=None) as e:
            load_platform(f)
        assert words in str(e.value), (bad, str(e.value))


def test_a_table_maps_both_ways_and_has_a_nearest_quadratic():
    t = ThrustTable(((0, 0), (0.25, 0.1), (0.5, 0.3), (0.75, 0.6), (1, 1)))
    u = np.linspace(0, 1, 101)
    np.testing.assert_allclose(t.command(t.ratio(u)), u, atol=1e-12)
    # the nearest quadratic of the exact quadratic table is its own k
    q = ThrustTable(tuple((x, 0.6 * x + 0.4 * x * x) for x in np.linspace(0, 1, 11)))
    assert q.k == pytest.approx(0.4, abs=1e-9)


def test_commands_are_shares_of_each_rotor_s_own_ceiling(weak):
    t = np.array([[4.0, 4.0, 4.0, 4.0]])
    np.testing.assert_allclose(weak.command(t), [[4 / 8.8, 4 / 7.48, 4 / 8.8, 4 / 8.8]])
    np.testing.assert_allclose(weak.thrust_at(weak.command(t)), t)


def test_all_ones_is_the_file_without_it():
    p = paper_platform()
    same = replace(p, rotor_scale=(1.0, 1.0, 1.0, 1.0))
    assert same.rotor_scale is None and same == p
    for b in (30.0, 60.0, 90.0):
        assert zone_intervals(p, math.radians(b)) == zone_intervals(same, math.radians(b))


@pytest.mark.parametrize("beta", [30.0, 60.0, 90.0])
def test_zone_boundaries_are_where_a_rotor_reaches_its_own_ceiling(weak, beta):
    s = ZoneSettings()
    zi = zone_intervals(weak, math.radians(beta), s)
    edges = sorted({e for iv in (*zi.safe, *zi.critical, *zi.failure) for e in iv})
    inner = [e for e in edges if 1e-9 < e < math.radians(beta) - 1e-9]
    assert inner
    caps = weak.rotor_t_max
    for e in inner:
        t = equilibrium(weak, math.radians(beta), e).thrust
        levels = np.concatenate([s.eta * caps, caps]) - np.concatenate([t, t])
        assert np.min(np.abs(levels)) < 1e-6 * weak.t_max, (beta, math.degrees(e))
    # and every point's zone is what its rotors' own shares say
    for f in np.linspace(0.001, math.radians(beta) - 0.001, 301):
        share = equilibrium(weak, math.radians(beta), f).thrust / caps
        want = "failure" if share.max() > 1 else "critical" if share.max() > s.eta else "safe"
        assert zone_at(weak, math.radians(beta), f).value == want
        assert zi.zone_of(f).value == want  # the exact intervals say the same


def test_a_weaker_rotor_shrinks_the_zones_and_is_named(weak):
    p = paper_platform()
    b = math.radians(90.0)
    safe = zone_intervals(p, b).safe[0][1]
    assert zone_intervals(weak, b).safe[0][1] < safe


def test_more_rotors_of_their_own_ceiling_are_refused():
    hexa = load_platform("examples/hexarotor.toml")
    with pytest.raises(PlatformError, match="four-rotor layouts"):
        replace(hexa, rotor_scale=(1, 0.9, 1, 1, 1, 1))
