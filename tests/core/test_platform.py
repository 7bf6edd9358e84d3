"""Platform files: the preset, derived values and every refusal."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pushsafe import PlatformError, load_platform
from pushsafe.platform import PLAUSIBLE, PRESETS, ThrustCurve, platform_from_dict

HEXAROTOR = Path(__file__).resolve().parents[2] / "examples" / "hexarotor.toml"

GOOD = """
name = "test"
g = 9.8
[vehicle]
mass = 2.1
lever_arm = 0.266
[manipulator]
mass = 0.1
b1 = 0.113
b2 = 0.593
[thrust]
max_per_rotor = 8.8
"""


def write(tmp_path, text):
    p = tmp_path / "p.toml"
    p.write_text(text)
    return p


def test_preset_is_the_papers_platform(paper):
    assert paper.mass == 2.1 and paper.m_e == 0.1 and paper.g == 9.8
    assert paper.n_rotors == 4 and paper.lever_arm == 0.266
    assert sorted(abs(r.py) for r in paper.rotors) == [0.266] * 4
    # C_h = 0.61 from the paper gives T_max = G_t / C_h / 4 within 1 % of 8.8 N
    assert math.isclose(paper.total_weight / 0.61 / 4, paper.t_max, rel_tol=0.01)
    assert set(PRESETS) == {"x500-paper"}


def test_file_equals_preset(tmp_path, paper):
    p = load_platform(write(tmp_path, GOOD))
    assert p.rotors == paper.rotors and p.t_max == paper.t_max


def test_hover_ratio_derives_t_max(tmp_path):
    text = GOOD.replace("max_per_rotor = 8.8", "hover_ratio = 0.61")
    p = load_platform(write(tmp_path, text))
    assert math.isclose(p.hover_ratio, 0.61)
    assert math.isclose(p.t_max, (2.2 * 9.8) / 0.61 / 4)


def test_explicit_hexarotor_layout(tmp_path):
    rotors = "".join(
        f"[[vehicle.rotors]]\npx = {0.3 * math.cos(a):.6f}\npy = {0.3 * math.sin(a):.6f}\n"
        f"km = {0.016 * (-1) ** i}\n"
        for i, a in enumerate([math.radians(30 + 60 * k) for k in range(6)])
    )
    text = GOOD.replace("lever_arm = 0.266\n", "").replace(
        "[manipulator]", rotors + "[manipulator]"
    )
    p = load_platform(write(tmp_path, text))
    assert p.n_rotors == 6 and p.lever_arm is None


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (
            lambda t: t.replace("b2 = 0.593", "b2 = 0.593\nb3 = 1"),
            ["unknown key", "manipulator.b3"],
        ),
        (lambda t: t.replace("b1 = 0.113\n", ""), ["missing key", "manipulator.b1", "m"]),
        (lambda t: t.replace("mass = 2.1", "mass = -2.1"), ["vehicle.mass", "-2.1", "kg", "> 0"]),
        (lambda t: t.replace("mass = 2.1", 'mass = "heavy"'), ["vehicle.mass", "heavy", "kg"]),
        (
            lambda t: t.replace(
                "lever_arm = 0.266", "lever_arm = 0.266\n[[vehicle.rotors]]\npx = 0\npy = 1\nkm = 0"
            ),
            ["lever_arm", "rotors", "both"],
        ),
        (
            lambda t: t.replace(
                "lever_arm = 0.266",
                "".join(
                    f"[[vehicle.rotors]]\npx = {x}\npy = 0.0\nkm = 0.01\n"
                    for x in (1, -1, 0.5, -0.5)
                ),
            ),
            ["vehicle.rotors", "roll torque"],
        ),
        (
            lambda t: t.replace("max_per_rotor = 8.8", "max_per_rotor = 8.8\nhover_ratio = 0.4"),
            ["hover_ratio", "1 %"],
        ),
        (
            lambda t: t.replace("max_per_rotor = 8.8", "max_per_rotor = 5"),
            ["max_per_rotor", "hover", "N"],
        ),
        (
            lambda t: t.replace("max_per_rotor = 8.8", "max_per_rotor = 8.8\nmin_per_rotor = 6.0"),
            ["min_per_rotor", "too large to hover", "< 5.39"],
        ),
        (
            lambda t: t + "\n[simulation]\ninertia = [0.02, 0.02, 0.5]\n",
            ["simulation.inertia", "Ixx + Iyy", "Izz"],
        ),
        (
            lambda t: t + "\n[simulation]\ninertia = [0.02, 0.0, 0.03]\n",
            ["simulation.inertia", "positive"],
        ),
        (lambda t: t.replace("g = 9.8", "g = 0"), ["g = 0", "m/s^2"]),
        # what no vehicle of this kind has (issue 17, item 7)
        (
            lambda t: t.replace("lever_arm = 0.266", "lever_arm = 1e-9"),
            ["vehicle.lever_arm = 1e-09 m", "2.1 kg", "allowed [0.0272, 2.72] m"],
        ),
        (
            lambda t: t.replace("lever_arm = 0.266", "lever_arm = 5"),
            ["vehicle.lever_arm = 5 m", "mass^(1/3)"],
        ),
        (
            lambda t: t.replace("b2 = 0.593", "b2 = 0"),
            ["manipulator.b2 = 0 m", "beyond the joint", "(0, 10] m"],
        ),
        (
            lambda t: t.replace("b2 = 0.593", "b2 = 0.01"),
            ["manipulator.b2 = 0.01 m", "2 b2", "inside the frame's hub", "[0.094, 3.762] m"],
        ),
        (
            lambda t: t + "\n[simulation]\ntip_distance = 4.0\n",
            ["simulation.tip_distance = 4 m", "rigid", "[0.094, 3.762] m"],
        ),
        (
            lambda t: t.replace("b1 = 0.113", "b1 = 1.5"),
            ["manipulator.b1 = 1.5 m", "mounted on the frame", "allowed [0, 1.129] m"],
        ),
        (
            lambda t: t + "\n[simulation]\ninertia = [1e9, 1e9, 1e9]\n",
            ["simulation.inertia", "Ixx", "radius of gyration", "within its frame", "kg*m^2"],
        ),
        (
            lambda t: t + "\n[simulation]\ninertia = [1e-6, 0.02, 0.02]\n",
            ["simulation.inertia", "Ixx", "allowed Ixx in [0.00297, 0.669] kg*m^2"],
        ),
        (
            lambda t: t.replace("lever_arm = 0.266", "lever_arm = 0.266\ncom_offset = 0.1"),
            ["vehicle.com_offset = 0.1 m", "battery", "allowed [-0.094, 0.094] m"],
        ),
        (
            lambda t: t.replace("lever_arm = 0.266", "lever_arm = 0.266\ncom_offset = true"),
            ["vehicle.com_offset", "not a number", "m"],
        ),
        (lambda t: t + "curve = 1.5\n", ["thrust.curve = 1.5", "[0, 1]"]),
        (lambda t: t + 'curve = "quadratic"\n', ["thrust.curve", "not a number"]),
        (lambda t: t + "\n[extra]\nx = 1\n", ["unknown key", "extra"]),
        (lambda t: t.replace("[thrust]", "[thrust\n"), ["not valid TOML"]),
    ],
)
def test_bad_files_are_refused_with_one_line(tmp_path, edit, words):
    path = write(tmp_path, edit(GOOD))
    with pytest.raises(PlatformError) as info:
        load_platform(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert str(path) in msg
    for w in words:
        assert w in msg, (w, msg)


def test_hubs_too_close_for_the_mass_name_the_rotors(tmp_path):
    rotors = "".join(
        f"[[vehicle.rotors]]\npx = {x}\npy = {y}\nkm = {k}\n"
        for x, y, k in (
            (0.01, 0.01, 0.01),
            (-0.01, -0.01, 0.01),
            (0.01, -0.01, -0.01),
            (-0.01, 0.01, -0.01),
        )
    )
    text = GOOD.replace("lever_arm = 0.266\n", rotors).replace("b1 = 0.113", "b1 = 0.01")
    with pytest.raises(PlatformError, match=r"vehicle\.rotors: the farthest hub is 0\.0141 m"):
        load_platform(write(tmp_path, text))


@pytest.mark.parametrize(
    ("mass", "arm", "b1", "b2", "inertia"),
    [
        (0.027, 0.0325, 0.01, 0.05, [1.66e-5, 1.66e-5, 2.93e-5]),  # Crazyflie-sized (27 g, 92 mm)
        (40.0, 0.9, 0.3, 1.0, [2.0, 2.0, 3.8]),  # a heavy lifter
    ],
)
def test_real_vehicles_small_and_large_pass_the_checks(tmp_path, mass, arm, b1, b2, inertia):
    text = (
        f"[vehicle]\nmass = {mass}\nlever_arm = {arm}\n"
        f"[manipulator]\nmass = {0.05 * mass}\nb1 = {b1}\nb2 = {b2}\n"
        f"[thrust]\nhover_ratio = 0.5\n[simulation]\ninertia = {inertia}\n"
    )
    p = load_platform(write(tmp_path, text))
    r = p.frame_radius
    lo, hi = PLAUSIBLE.gyration
    for i in p.simulation.inertia:  # the fixtures themselves lie inside the stated range
        assert lo * r < math.sqrt(i / p.mass) < hi * r


def test_shipped_platforms_pass_the_checks():
    for spec in (*PRESETS, HEXAROTOR):
        p = load_platform(spec)
        assert p.com_offset == 0.0 and p.thrust_curve == ThrustCurve(0.0)


def test_curve_and_com_offset_load_and_round_trip(tmp_path, paper):
    text = GOOD.replace("lever_arm = 0.266", "lever_arm = 0.266\ncom_offset = -0.012")
    text += "curve = 0.35\n[simulation]\ninertia = [0.02, 0.021, 0.039]\ntip_distance = 1.0\n"
    p = load_platform(write(tmp_path, text))
    assert p.com_offset == -0.012 and p.thrust_curve.k == 0.35
    # hubs relative to the CoM: the frame's positions less the offset
    np.testing.assert_array_equal(p.py, p.frame_py + 0.012)
    for q in (p, paper, load_platform(HEXAROTOR)):
        assert platform_from_dict(q.to_dict()) == q
    d = p.to_dict()
    assert d["vehicle"]["com_offset"] == -0.012 and d["thrust"]["curve"] == 0.35


def test_mirroring_moves_the_com_to_the_other_side(paper):
    p = replace(paper, com_offset=0.01)
    m = p.mirrored()
    assert m.com_offset == -0.01
    np.testing.assert_array_equal(m.py, -p.py)
    assert m.mirrored() == p


def test_commands_invert_the_thrust_curve(paper):
    p = replace(paper, thrust_curve=0.3)
    assert isinstance(p.thrust_curve, ThrustCurve)
    t = np.linspace(0.0, p.t_max, 9)
    u = p.command(t)
    np.testing.assert_allclose(p.thrust_at(u), t, rtol=1e-12, atol=1e-12)
    assert u[0] == 0.0 and u[-1] == pytest.approx(1.0, abs=1e-15)
    # proportional: the command is the share of T_max, bit for bit
    np.testing.assert_array_equal(paper.command(t), t / paper.t_max)
    with pytest.raises(ValueError, match="thrust.curve"):
        replace(paper, thrust_curve=2.0)


def test_missing_file_and_unknown_preset():
    with pytest.raises(PlatformError, match="neither a preset"):
        load_platform("no-such-platform")


def test_too_few_rotors():
    with pytest.raises(PlatformError, match=">= 4 rotors"):
        platform_from_dict(
            {
                "vehicle": {
                    "mass": 1.0,
                    "rotors": [{"px": 0.1, "py": s, "km": 0.0} for s in (0.1, -0.1, 0.2)],
                },
                "manipulator": {"mass": 0.1, "b1": 0.1, "b2": 0.5},
                "thrust": {"max_per_rotor": 10.0},
            }
        )


def test_mirrored_platform(paper):
    m = paper.mirrored()
    assert [r.py for r in m.rotors] == [-r.py for r in paper.rotors]
    assert [r.km for r in m.rotors] == [-r.km for r in paper.rotors]


def test_inertia_triangle_limit_is_accepted(tmp_path):
    # a thin flat plate: Izz = Ixx + Iyy exactly is a physical body (the limit case)
    p = load_platform(write(tmp_path, GOOD + "\n[simulation]\ninertia = [0.01, 0.02, 0.03]\n"))
    assert p.simulation.inertia == (0.01, 0.02, 0.03)


def test_min_thrust_just_below_hover_share_is_accepted(tmp_path):
    share = 2.2 * 9.8 / 4
    p = load_platform(
        write(
            tmp_path,
            GOOD.replace(
                "max_per_rotor = 8.8", f"max_per_rotor = 8.8\nmin_per_rotor = {share - 1e-3}"
            ),
        )
    )
    assert p.t_min * p.n_rotors < p.total_weight


def test_a_layout_that_cannot_hover_is_refused(tmp_path):
    # five rotors, yaw moments alternating: the two clockwise ones sit behind the centre, so
    # zero pitch and zero yaw together need a negative thrust
    rotors = [
        (0.10, 0.07, 1),
        (-0.15, 0.48, -1),
        (-0.5, 0.0, 1),
        (-0.15, -0.48, -1),
        (0.10, -0.07, 1),
    ]
    text = GOOD.replace(
        "lever_arm = 0.266",
        "".join(f"[[vehicle.rotors]]\npx = {x}\npy = {y}\nkm = {0.03 * s}\n" for x, y, s in rotors),
    )
    with pytest.raises(PlatformError, match="cannot hover"):
        load_platform(write(tmp_path, text))
