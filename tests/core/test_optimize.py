"""``optimize``: exact and global, checked against independent evaluations and closed forms.

The references here never come from the optimiser: ``design.force_limits`` on platforms built
with ``dataclasses.replace`` (another path than the optimiser's dict and vectorised roots), and
the closed form of the largest safe force a surface allows at all (no roll torque left at the
limit, every rotor at ``eta T_max``).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pushsafe import load_platform
from pushsafe.design import force_limits
from pushsafe.errors import OutputError, PushsafeError
from pushsafe.optimize import optimize, parse_vary, ramp_force
from pushsafe.zones import ZoneSettings

REPO = Path(__file__).resolve().parents[2]
HEX = REPO / "examples" / "hexarotor.toml"
BETAS = (30.0, 60.0, 90.0)


def worst_safe(platform, betas=BETAS, settings=None) -> float:
    return min(ramp_force(lim) for lim in force_limits(platform, list(betas), settings))


def dense_optimum(make, lo, hi, n=201, refine=401):
    """An independent maximum of ``worst_safe(make(x))`` over ``[lo, hi]``: a grid, then a
    finer grid over the two cells beside its best point."""
    xs = np.linspace(lo, hi, n)
    vals = np.array([worst_safe(make(x)) for x in xs])
    i = int(np.argmax(vals))
    fine = np.linspace(xs[max(i - 1, 0)], xs[min(i + 1, n - 1)], refine)
    fvals = np.array([worst_safe(make(x)) for x in fine])
    j = int(np.argmax(fvals))
    return float(fine[j]), float(fvals[j]), vals


@pytest.fixture(scope="module")
def b1_result():
    return optimize("x500-paper", BETAS, ["manipulator.b1=0.02:0.4"])


def test_one_key_is_within_1e3_of_a_dense_independent_optimum(paper, b1_result):
    x_ref, v_ref, coarse = dense_optimum(lambda x: replace(paper, b1=x), 0.02, 0.4)
    r = b1_result
    assert abs(r.value_n - v_ref) <= 1e-3 * v_ref
    assert r.value_n >= v_ref * (1 - 1e-9)  # never below what the dense search found
    assert abs(r.best["manipulator.b1"] - x_ref) <= 1e-3 * x_ref
    assert r.value_n > r.baseline_value_n  # the paper's b1 = 0.113 is not the best
    assert r.baseline_value_n == pytest.approx(worst_safe(paper), rel=1e-12)
    assert np.all(coarse <= r.value_n * (1 + 1e-9))


def test_the_largest_safe_force_of_one_surface_is_the_closed_form_cap(paper):
    """At beta0 = 30 varying b1 alone reaches the cap: no roll torque left at the limit, so
    every rotor is at eta T_max, T_sum = 4 eta T_max; b1 then follows from tau_x = 0."""
    r = optimize("x500-paper", [30], ["manipulator.b1=0.02:0.4"])
    b = math.radians(30)
    t_sum = 4 * 0.7 * paper.t_max
    phi = b - math.asin(paper.total_weight * math.sin(b) / t_sum)
    f_cap = paper.total_weight * math.sin(phi) / math.sin(b - phi)
    b1_cap = paper.m_e * paper.b2 * math.sin(b) / (paper.mass * math.sin(phi))
    assert r.value_n == pytest.approx(f_cap, rel=1e-6)
    assert r.best["manipulator.b1"] == pytest.approx(b1_cap, rel=1e-5)
    assert r.plateau is None


def test_per_surface_and_grid_are_force_limits_of_the_candidate(paper, b1_result):
    r = b1_result
    best = replace(paper, b1=r.best["manipulator.b1"])
    for s, lim in zip(r.per_surface, force_limits(best, list(BETAS)), strict=True):
        assert s.best_n == pytest.approx(lim.max_force_safe_n, rel=1e-12)
    for s, lim in zip(r.per_surface, force_limits(paper, list(BETAS)), strict=True):
        assert s.baseline_n == pytest.approx(lim.max_force_safe_n, rel=1e-12)
    # the vectorised grid against force_limits at every 20th grid point
    axis = r.grid.axes[0]
    for i in range(0, axis.size, 20):
        p = replace(paper, b1=float(axis[i]))
        ref = [ramp_force(lim) for lim in force_limits(p, list(BETAS))]
        np.testing.assert_allclose(r.grid.forces[i], ref, rtol=1e-12)
        assert r.grid.values[i] == pytest.approx(min(ref), rel=1e-12)
    assert r.grid.gap >= -1e-9 and r.grid.best_value_n <= r.value_n + 1e-9
    assert r.grid.points == axis.size


@pytest.mark.parametrize(
    "settings, limit",
    [
        (ZoneSettings(), "critical"),
        (ZoneSettings(0.5, "paper", "outer"), "safe"),
        (ZoneSettings(0.9, "consistent", "outer"), "critical"),
    ],
)
def test_layout_changes_settings_and_limits_agree_with_force_limits(paper, settings, limit):
    """lever_arm changes the allocation per candidate; the grid still equals force_limits."""
    r = optimize(
        "x500-paper", (10, 60, 90), ["vehicle.lever_arm=0.15:0.5"], limit=limit,
        settings=settings, grid_points=21,
    )  # fmt: skip
    for i, a in enumerate(r.grid.axes[0]):
        p = load_platform_with(paper, lever_arm=float(a))
        ref = [ramp_force(lim, limit) for lim in force_limits(p, [10, 60, 90], settings)]
        np.testing.assert_allclose(r.grid.forces[i], ref, rtol=1e-12)


def load_platform_with(paper, lever_arm):
    from pushsafe.platform import symmetric_quad

    return replace(paper, lever_arm=lever_arm, rotors=symmetric_quad(lever_arm))


def test_hexarotor_min_max_allocation_is_exact_and_global():
    hexa = load_platform(HEX)
    r = optimize(HEX, BETAS, ["manipulator.b1=0.02:0.4"], grid_points=41)
    x_ref, v_ref, _ = dense_optimum(lambda x: replace(hexa, b1=x), 0.02, 0.4, n=61, refine=61)
    assert r.value_n >= v_ref * (1 - 1e-9)
    assert abs(r.value_n - v_ref) <= 1e-3 * v_ref
    for i in range(0, 41, 8):  # the vectorised min-max pieces against force_limits
        p = replace(hexa, b1=float(r.grid.axes[0][i]))
        ref = [ramp_force(lim) for lim in force_limits(p, list(BETAS))]
        np.testing.assert_allclose(r.grid.forces[i], ref, rtol=1e-12)


def test_hexarotor_with_a_thrust_floor():
    hexa = load_platform(HEX)
    r = optimize(HEX, (30, 90), ["thrust.min_per_rotor=0:1.5"], grid_points=11)
    for i, t in enumerate(r.grid.axes[0]):
        ref = [ramp_force(lim) for lim in force_limits(replace(hexa, t_min=float(t)), [30, 90])]
        np.testing.assert_allclose(r.grid.forces[i], ref, rtol=1e-12)


@pytest.mark.slow
def test_hexarotor_rotor_position():
    """An explicit rotor's position: a new min-max layout (and table) per candidate."""
    hexa = load_platform(HEX)
    r = optimize(HEX, (30, 90), ["vehicle.rotors[1].py=0.2:0.4"], grid_points=5)
    assert r.vary[0].key == "vehicle.rotors[1].py" and r.value_n >= r.grid.best_value_n - 1e-9
    rotors = list(hexa.rotors)
    rotors[1] = replace(rotors[1], py=r.best["vehicle.rotors[1].py"])
    assert r.value_n == pytest.approx(worst_safe(replace(hexa, rotors=tuple(rotors)), (30, 90)))


def test_a_key_that_does_not_matter_is_a_plateau_over_its_whole_range(b1_result):
    r = optimize("x500-paper", BETAS, ["simulation.motor_time_constant=0.01:0.1"])
    assert r.plateau is not None
    lo, hi = r.plateau.extent["simulation.motor_time_constant"]
    assert lo == pytest.approx(0.01) and hi == pytest.approx(0.1)
    assert r.best["simulation.motor_time_constant"] == pytest.approx(0.055)  # its middle
    assert r.value_n == pytest.approx(r.baseline_value_n, rel=1e-12)
    assert b1_result.plateau is None


def test_b1_and_b2_have_a_ridge_of_equal_optima_on_the_zero_torque_line(paper):
    """The cap of beta0 = 30 is reached wherever tau_x = 0 at its limit: b1 / b2 constant."""
    r = optimize("x500-paper", BETAS, ["manipulator.b1=0.02:0.4", "manipulator.b2=0.2:0.8"])
    assert r.plateau is not None and r.plateau.points >= 3
    b = math.radians(30)
    phi = b - math.asin(paper.total_weight * math.sin(b) / (4 * 0.7 * paper.t_max))
    ratio = paper.m_e * math.sin(b) / (paper.mass * math.sin(phi))  # b1 = ratio * b2
    for b1, b2 in r.plateau.samples:
        assert b1 == pytest.approx(ratio * b2, rel=2e-3)
    ext = r.plateau.extent["manipulator.b2"]
    assert ext[1] - ext[0] > 0.2  # spread along the ridge, not one point
    cap = paper.total_weight * math.sin(phi) / math.sin(b - phi)
    assert r.value_n == pytest.approx(cap, rel=1e-6)


def test_candidates_that_cannot_hover_are_skipped_and_counted(paper):
    r = optimize("x500-paper", BETAS, ["thrust.max_per_rotor=4:12"], grid_points=81)
    axis = r.grid.axes[0]
    cannot = axis * 4 <= paper.total_weight  # four rotors cannot carry the weight
    assert cannot.sum() > 5
    np.testing.assert_array_equal(np.isnan(r.grid.values), cannot)
    d = r.to_dict()["skipped"]
    assert d["count"] == sum(n for _, n in r.skipped) >= cannot.sum()
    assert d["of"] == r.evaluated and all("hover" in x["reason"] for x in d["reasons"])
    assert r.best["thrust.max_per_rotor"] == pytest.approx(12.0)  # more thrust, more force


def test_the_json_shape_is_the_issues(b1_result):
    d = json.loads(json.dumps(b1_result.to_dict(), allow_nan=False))
    listed = {"objective", "limit", "surfaces", "vary", "best", "value_n", "baseline",
              "per_surface", "grid_check", "method"}  # fmt: skip
    extra = {"plateau", "skipped", "platform", "eta", "model", "rotors", "notes"}
    assert set(d) == listed | extra
    assert d["objective"] == "worst" and d["limit"] == "safe" and d["surfaces"] == list(BETAS)
    assert d["vary"] == {"manipulator.b1": [0.02, 0.4]}
    assert set(d["best"]) == {"manipulator.b1"}
    assert set(d["baseline"]) == {"manipulator.b1", "value_n"}
    assert d["baseline"]["manipulator.b1"] == 0.113
    assert [set(s) for s in d["per_surface"]] == [{"beta_deg", "baseline_n", "best_n"}] * 3
    assert set(d["grid_check"]) == {"points", "best_value_n", "gap"}
    assert "differential_evolution" in d["method"] and d["plateau"] is None
    assert d["value_n"] == min(s["best_n"] for s in d["per_surface"])


def test_mean_objective_and_critical_limit(paper):
    r = optimize("x500-paper", BETAS, ["manipulator.b1=0.02:0.4"], objective="mean")
    assert r.value_n == pytest.approx(np.mean([s.best_n for s in r.per_surface]), rel=1e-12)
    assert r.value_n >= np.nanmax(r.grid.values) - 1e-9
    r = optimize("x500-paper", BETAS, ["manipulator.b1=0.02:0.4"], limit="critical")
    best = replace(paper, b1=r.best["manipulator.b1"])
    crit = [lim.max_force_critical_n for lim in force_limits(best, list(BETAS))]
    assert r.value_n == pytest.approx(min(crit), rel=1e-12)


def test_optimized_toml_loads_and_applies_the_optimum(tmp_path, b1_result):
    files = b1_result.write(tmp_path / "out")
    names = {f.name for f in files}
    assert {"optimized.toml", "optimize.json", "report.html", "fig_objective.png",
            "fig_surfaces.png"} <= names  # fmt: skip
    p = load_platform(tmp_path / "out" / "optimized.toml")
    assert p.b1 == b1_result.best["manipulator.b1"]
    assert worst_safe(p) == pytest.approx(b1_result.value_n, rel=1e-12)
    text = (tmp_path / "out" / "optimized.toml").read_text()
    assert text.startswith("# Optimised by pushsafe") and "(was 0.113)" in text
    assert "hover_ratio =" not in text  # left out: it must agree with max_per_rotor
    doc = json.loads((tmp_path / "out" / "optimize.json").read_text())
    assert doc["best"] == b1_result.to_dict()["best"]


def test_write_is_all_or_nothing(readonly_dir, b1_result):
    with pytest.raises(OutputError):
        b1_result.write(readonly_dir / "sub")
    assert not (readonly_dir / "sub").exists()


def test_a_dict_platform_works_too():
    import tomllib

    data = tomllib.loads(HEX.read_text())
    r = optimize(data, (60,), ["manipulator.b2=0.3:0.7"], grid_points=9)
    assert r.source == "<dict>" and 0.3 <= r.best["manipulator.b2"] <= 0.7


@pytest.mark.parametrize(
    "vary, words",
    [
        ("manipulator.b3=0:1", "unknown key manipulator.b3"),
        ("name=0:1", "not a numeric key"),
        ("simulation.inertia=0:1", "not a numeric key"),
        ("manipulator.b1=0.3:0.1", "must be below"),
        ("manipulator.b1=0.2:0.2", "must be below"),
        ("manipulator.b1=0.1:20", "HIGH = 20"),
        ("manipulator.b1=-1:0.2", "LOW = -1"),
        ("manipulator.b1", "expected SECTION.KEY=LOW:HIGH"),
        ("manipulator.b1=a:0.2", "'a' is not a number"),
        ("manipulator.b1=0:inf", "not a finite number"),
    ],
)
def test_a_bad_vary_is_one_line_naming_it(vary, words):
    with pytest.raises(PushsafeError) as exc:
        optimize("x500-paper", BETAS, [vary])
    assert exc.value.param == "vary"
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_a_key_no_candidate_can_use_is_refused():
    with pytest.raises(PushsafeError, match="no candidate is a valid platform") as exc:
        optimize(HEX, BETAS, ["vehicle.lever_arm=0.2:0.3"])
    assert exc.value.param == "vary"


def test_other_bad_inputs_name_their_parameter():
    for kw, param in [
        ({"betas_deg": [0]}, "beta"),
        ({"objective": "best"}, "objective"),
        ({"limit": "failure"}, "limit"),
        ({"grid_points": 2}, "grid_points"),
        ({"vary": ["manipulator.b1=0:1", "manipulator.b1=0:1"]}, "vary"),
    ]:
        args = {"betas_deg": BETAS, "vary": ["manipulator.b1=0.02:0.4"], **kw}
        with pytest.raises(PushsafeError) as exc:
            optimize("x500-paper", **args)
        assert exc.value.param == param


def test_parse_vary_reads_rotor_indices():
    v = parse_vary("vehicle.rotors[2].px=-0.3:-0.1")
    assert v.path == ("vehicle", "rotors", 2, "px") and (v.low, v.high) == (-0.3, -0.1)


def test_the_same_seed_gives_the_same_result(b1_result):
    r = optimize("x500-paper", BETAS, ["manipulator.b1=0.02:0.4"])
    assert r.to_dict() == b1_result.to_dict()


def test_on_a_plateau_ties_break_by_the_next_worst_surface():
    """b1 and b2 give a ridge of equal worst-surface optima; the one reported keeps the most
    on the next-worst surfaces (leximin) of every plateau point found."""
    import numpy as _np

    from pushsafe.optimize import optimize as _optimize

    r = _optimize("x500-paper", (30.0, 60.0, 90.0),
                  ["manipulator.b1=0.02:0.4", "manipulator.b2=0.2:0.8"])  # fmt: skip
    assert r.plateau is not None and "leximin" in r.plateau.describe()
    best = sorted(s.best_n for s in r.per_surface)
    from pushsafe.design import force_limits
    from pushsafe.optimize.objective import (
        _Candidates,  # noqa: F401 - the evaluator's module
        ramp_force,
    )
    from pushsafe.platform import load_platform

    base = load_platform("x500-paper").to_dict()
    for b1, b2 in r.plateau.samples:
        d = dict(base, manipulator=dict(base["manipulator"], b1=b1, b2=b2))
        from pushsafe.platform import platform_from_dict

        lims = force_limits(platform_from_dict(d), [30.0, 60.0, 90.0])
        other = sorted(ramp_force(x) for x in lims)
        assert other[0] <= best[0] + 1e-5  # the same worst surface, within the plateau's 1e-6
        assert tuple(_np.round(other[1:], 6)) <= tuple(_np.round(best[1:], 6))


def test_an_optimum_at_a_bound_says_so_and_non_design_keys_and_repeats_are_refused(
    one_line_error,
):
    from pushsafe.optimize import optimize as _optimize

    r = _optimize("x500-paper", (30.0, 60.0, 90.0), ["manipulator.b1=0.02:0.1"])
    assert r.best["manipulator.b1"] == pytest.approx(0.1)
    assert any("at the upper bound" in n for n in r.notes)
    one_line_error(["optimize", "--vary", "g=9:10", "--beta", "30,60"], "--vary", "gravity, not a design choice")
    one_line_error(["optimize", "--vary", "manipulator.b1=0.05:0.2", "--beta", "30,60,30"],
                   "--beta", "30 deg given twice")  # fmt: skip
