"""Platform files: the preset, derived values and every refusal."""

from __future__ import annotations

import math

import pytest

from pushsafe import PlatformError, load_platform
from pushsafe.platform import PRESETS, platform_from_dict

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
