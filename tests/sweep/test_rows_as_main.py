"""Sweep rows stay bit-identical: the rows main wrote before the sampling/sweep split.

``data/rows-main.json`` was written by main at the commit it names (floats as
``float.hex``, so the comparison is exact): the static backend at seeds 0 and 3
on nine points, and six MuJoCo episodes at seed 3.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pushsafe.sampling import Task, load_uncertainty
from pushsafe.sweep.backends import make_backend

REF = json.loads((Path(__file__).parent / "data" / "rows-main.json").read_text())["rows"]


def _enc(row: dict) -> dict:
    return {k: ({"f": v.hex()} if isinstance(v, float) else v) for k, v in row.items()}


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


def test_sim_rows_are_main_s_bit_for_bit(paper):
    pytest.importorskip("mujoco")
    tasks = [Task(b, f, s) for b, f in ((60.0, 15.0), (90.0, 5.0)) for s in range(3)]
    rows = make_backend("sim").run(paper, load_uncertainty(), tasks, 3)
    assert [_enc(r) for r in rows] == REF["sim-seed3"]
