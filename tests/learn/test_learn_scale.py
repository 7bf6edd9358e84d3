"""Learning from many flights: memory flat in their number, repeats counted, limits stated.

Issue 24 (F6): each outcome row cost about 0.3 MB (its own ``(particles, rotors)``
arrays in every likelihood call), 10,000 rows 3.2 GB and 20 minutes. Outcomes at one
point are now one term with their counts, and windows and points are evaluated in
chunks.
"""

from __future__ import annotations

import math
import tracemalloc

import learnsynth as ls
import numpy as np
import pytest

from pushsafe.errors import PushsafeError
from pushsafe.learn import default_prior, forward, learn, read_flights
from pushsafe.learn import flights as flights_module
from pushsafe.learn.forward import _design, roll_direction
from pushsafe.learn.likelihood import _Likelihood, _Space
from pushsafe.learn.model import MAX_OUTCOME_POINTS

PAPER = [
    "90,5,success", "90,10,success", "80,5,success", "80,10,success", "60,5,success",
    "90,15,success", "60,10,success", "30,5,success", "80,15,success", "60,15,failed",
]  # fmt: skip


def _manifest(path, rows):
    path.write_text("beta_deg,phi_deg,outcome\n" + "".join(r + "\n" for r in rows))
    return path


def _lik(points, hits, misses, charge=None, windows=()):
    p = ls.BELIEF
    n = p.n_rotors
    grid = np.linspace(-0.04, 0.04, 9)
    wpts = [(math.radians(b), math.radians(f)) for b, f, _ in windows]
    u = np.array([w for _, _, w in windows], float).reshape(-1, n)
    kinds = np.arange(len(windows)) % 2
    return _Likelihood(
        p.t_max,
        roll_direction(p),
        _design(p, wpts, grid, "consistent"),
        u,
        tuple(np.flatnonzero(kinds == k) for k in (0, 1)),
        _design(p, [(math.radians(b), math.radians(f)) for b, f in points], grid, "consistent"),
        np.full((len(points), n), 0.05 * p.t_max),
        np.array(hits, float),
        np.array(misses, float),
        0.01,
        np.full(len(points), math.nan),
        None if charge is None else np.full(len(windows), charge),
        None if charge is None else np.full(len(points), charge),
    )


@pytest.fixture(scope="module")
def draws():
    return _Space(default_prior(ls.BELIEF)).prior_draws(300, np.random.default_rng(4))


def test_outcomes_at_one_point_are_one_term_with_their_count(draws):
    """Three successes and two saturations at (60, 15) as rows, or as one point's counts."""
    rows = _lik([(60, 15)] * 5, [0, 1, 0, 1, 0], [1, 0, 1, 0, 1])
    counted = _lik([(60, 15)], [2], [3])
    assert np.allclose(rows(draws), counted(draws), rtol=1e-12, atol=1e-9)
    assert not np.allclose(counted(draws), _lik([(60, 15)], [1], [4])(draws))


def test_chunks_give_the_likelihood_of_one_pass(draws, monkeypatch):
    tr = ls.truth()
    rng = np.random.default_rng(2)
    windows = [(b, f, ls.commands(tr, b, f) + rng.normal(0, 0.003, 4)) for b, f in
               [(80, 15), (60, 10), (90, 10), (30, 5), (60, 5)]]  # fmt: skip
    pts = [(60, 15), (30, 10), (80, 10), (90, 5)]
    one = _lik(pts, [1, 1, 0, 0], [0, 2, 1, 3], 0.6, windows)(draws)
    monkeypatch.setattr(forward, "CHUNK_VALUES", 4 * draws.shape[1])  # one point per chunk
    assert len(forward.chunks(len(pts), draws.shape[1], 4)) == len(pts)
    many = _lik(pts, [1, 1, 0, 0], [0, 2, 1, 3], 0.6, windows)(draws)
    assert np.allclose(one, many, rtol=1e-12, atol=1e-9)


def test_2000_outcome_rows_learn_in_flat_memory(tmp_path):
    """Before: 0.31 MB per row by tracemalloc (1,000 rows peaked at 314 MB)."""
    m = _manifest(tmp_path / "many.csv", PAPER * 200)
    tracemalloc.start()
    try:
        lv = learn(read_flights(m), ls.BELIEF, headroom=0.05)
        lv.predict([(60, 15), (30, 10)])
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 64e6, f"peak {peak / 1e6:.0f} MB"
    assert "2000 outcome(s) at 10 distinct point(s)" in lv.method
    # said once, naming the rows, not 200 times
    sat = [n for n in lv.notes if "taken as a saturation" in n]
    assert sat == [f"flights file {m}: rows 10, 20, 30 and 197 more: failed with no reason "
                   "given: taken as a saturation"]  # fmt: skip
    table = lv.to_table()
    assert table.count("(60, 15) failed: outcome only") == 1
    assert "x 200 flights" in table


def test_repeats_tell_more_than_one_row(tmp_path):
    """A count is evidence: 20 copies of the paper's outcomes narrow the ceiling."""
    one = learn(read_flights(_manifest(tmp_path / "a.csv", PAPER)), ls.BELIEF, headroom=0.05)
    many = learn(read_flights(_manifest(tmp_path / "b.csv", PAPER * 20)), ls.BELIEF, headroom=0.05)
    w1, w20 = (v.quantities()["max_per_rotor"] for v in (one, many))
    assert w20.high - w20.low < 0.8 * (w1.high - w1.low)  # 0.60 here


def test_too_many_distinct_outcome_points_are_one_line(tmp_path, one_line_error):
    rows = [
        f"{30 + 60 * i / MAX_OUTCOME_POINTS:.4f},5,success" for i in range(MAX_OUTCOME_POINTS + 1)
    ]
    m = _manifest(tmp_path / "wide.csv", rows)
    line = one_line_error(
        ["learn", m, "--headroom", "0.05"],
        str(m),
        f"{MAX_OUTCOME_POINTS + 1:,} distinct",
        "at most",
    )
    assert f"{MAX_OUTCOME_POINTS:,}" in line
    # the library says the same
    with pytest.raises(PushsafeError, match="distinct points"):
        learn(read_flights(m), ls.BELIEF, headroom=0.05)


def test_a_file_of_more_flights_than_the_limit_is_one_line(tmp_path, monkeypatch, one_line_error):
    monkeypatch.setattr(flights_module, "MAX_FLIGHTS", 50)
    m = _manifest(tmp_path / "long.csv", PAPER * 6)
    one_line_error(["learn", m, "--headroom", "0.05"], str(m), "row 51", "at most 50")
    assert len(read_flights(_manifest(tmp_path / "ok.csv", PAPER * 5))) == 50
