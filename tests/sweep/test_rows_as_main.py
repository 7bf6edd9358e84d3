"""Sweep rows stay what main wrote before the sampling/sweep split.

``data/rows-main.json`` was written by main at the commit it names (floats as
``float.hex``): the static backend at seeds 0 and 3 on nine points, and six
MuJoCo episodes at seed 3 (mujoco 4.1.0).

Bit for bit holds where the arithmetic is ours: the static rows, and the
sampled inputs and predicted force of the simulator's rows (NumPy's seeded
streams and our own statics). What the contact simulation measures is compared
within :data:`SIM_TOLERANCE`, chosen from what a changed engine or CPU moves:

* from mujoco 4.1.0 to 4.2.0 (same machine) the episodes of (60, 15) moved by
  1e-16 to 1e-14 relative, and one episode of (90, 5) by 2.2e-3 N in the
  force, 6e-3 deg in the roll, 5e-5 in the largest thrust share and 7e-6 m in
  the tip slip (a stick/slip step at the tip taken in another period);
* switching the engine's own solver (Newton to CG or PGS) or its tolerance
  tenfold moved them by at most 7e-5 N, 2e-4 deg, 3e-6 and 1e-7 m.

Each tolerance is about ten times the largest of those moves and at least ten
times smaller than the spread the sampled uncertainty makes between two
episodes of one case (0.2 N, 0.5 deg, 0.03 in the share): a change of the
physics or the controller that a user could see fails the test (a planted
one is below), a changed engine build does not. The outcome, its reason and
the saturated rotors must be equal.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pushsafe.sampling import Task, load_uncertainty
from pushsafe.sweep.backends import make_backend

REF = json.loads((Path(__file__).parent / "data" / "rows-main.json").read_text())["rows"]

#: Absolute tolerance of each measured column of the ``sim`` rows (module docstring).
SIM_TOLERANCE = {
    "f_e_measured": 0.02,  # N
    "max_thrust_share": 5e-4,  # of T_max
    "roll_measured_deg": 0.05,  # deg
    "tip_slip_m": 5e-5,  # m
    "contact_gap_share": 0.01,  # share of the hold window
    "impact_speed_m_s": 1e-3,  # m/s
    "sim_seconds": 1e-9,  # s: a held push flies its whole duration
}
SIM_TASKS = [Task(b, f, s) for b, f in ((60.0, 15.0), (90.0, 5.0)) for s in range(3)]


def _enc(row: dict) -> dict:
    return {k: ({"f": v.hex()} if isinstance(v, float) else v) for k, v in row.items()}


def _dec(v):
    return float.fromhex(v["f"]) if isinstance(v, dict) else v


def sim_row_differences(rows: list[dict], ref: list[dict]) -> list[str]:
    """What differs between simulator rows and the reference, beyond :data:`SIM_TOLERANCE`.

    Columns without a tolerance (the case, the sampled inputs, the predicted
    force, the outcome, its reason, the saturated rotors) must be equal, bit
    for bit; NaN equals NaN.
    """
    out = []
    if len(rows) != len(ref):
        return [f"{len(rows)} rows, the reference has {len(ref)}"]
    for i, (row, r) in enumerate(zip(rows, ref, strict=True)):
        if set(row) != set(r):
            out.append(f"row {i}: columns {sorted(set(row) ^ set(r))} differ")
            continue
        for k, v in row.items():
            want = _dec(r[k])
            both_nan = isinstance(v, float) and math.isnan(v) and math.isnan(want)
            if k in SIM_TOLERANCE:
                if not both_nan and not abs(v - want) <= SIM_TOLERANCE[k]:
                    out.append(f"row {i} {k}: {v!r} vs {want!r} (tolerance {SIM_TOLERANCE[k]:g})")
            elif not both_nan and v != want:
                out.append(f"row {i} {k}: {v!r} vs {want!r} (must be equal)")
    return out


@pytest.mark.parametrize("seed", [0, 3])
def test_static_rows_are_main_s_bit_for_bit(paper, seed):
    tasks = [
        Task(b, f, s)
        for b in (30.0, 60.0, 90.0)
        for f in (0.0, 5.0, 20.0)
        if f < b
        for s in range(5)
    ]
    rows = make_backend("static").run(paper, load_uncertainty(), tasks, seed)
    assert [_enc(r) for r in rows] == REF[f"static-seed{seed}"]


def test_sim_rows_are_main_s_within_the_engine_s_tolerance(paper):
    pytest.importorskip("mujoco")
    rows = make_backend("sim").run(paper, load_uncertainty(), SIM_TASKS, 3)
    assert sim_row_differences(rows, REF["sim-seed3"]) == []


def test_a_planted_physics_change_moves_the_sim_rows_beyond_tolerance(paper, monkeypatch):
    """A simulated vehicle 1 % heavier (21 g) than the statics believe: the comparison fails."""
    mujoco = pytest.importorskip("mujoco")
    from pushsafe.sim.scene import Scene

    compile_ = Scene.compile

    def heavier(self):
        m = compile_(self)
        m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")] *= 1.01
        return m

    monkeypatch.setattr(Scene, "compile", heavier)
    rows = make_backend("sim").run(paper, load_uncertainty(), SIM_TASKS, 3)
    moved = sim_row_differences(rows, REF["sim-seed3"])
    assert any("f_e_measured" in m for m in moved), moved
    assert not any("must be equal" in m for m in moved), moved


def test_the_comparison_names_each_column_beyond_its_tolerance():
    ref = REF["sim-seed3"][:1]
    row = {k: _dec(v) for k, v in ref[0].items()}
    assert sim_row_differences([dict(row)], ref) == []
    for k, tol in SIM_TOLERANCE.items():
        if math.isnan(row[k]):
            continue
        inside = dict(row, **{k: row[k] + 0.9 * tol})
        outside = dict(row, **{k: row[k] + 1.1 * tol})
        assert sim_row_differences([inside], ref) == [], k
        assert [m.split(":")[0] for m in sim_row_differences([outside], ref)] == [f"row 0 {k}"]
    assert sim_row_differences([dict(row, outcome="failure")], ref)
    assert sim_row_differences([dict(row, mass_scale=math.nextafter(row["mass_scale"], 2.0))], ref)
