"""Every benchmark runs: each ``benchmarks/*.py`` with ``--quick``, as a user would start it.

A benchmark prints ratios against a baseline measured in the same run, and
ends with machine-readable ``name=<number>`` lines (``realtime_factor=...``,
``batched_speedup=...``). Here each script found in ``benchmarks/`` (a new
one is picked up by the glob) runs in its own process on this checkout's
``src``; the test asserts that it exits 0 and that its ``name=<number>``
lines are there and finite, and that each holds the direction its README or
docs sentence states (:data:`CLAIMS`: learning flies no more saturations than
the paper's rule, the optimiser is within its stated distance of the dense
grid, the engine's share of the batched sweep's time). Claims that are timings
(a speed-up, the episode against the engine) are not asserted: the machine is
shared, and ``--quick`` sizes are too small to quote.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = sorted((REPO / "benchmarks").glob("*.py"))
#: A result line: ``name=<number>``, the whole line.
RESULT = re.compile(r"^([a-z][a-z0-9_]*)=(\S+)$")


#: script -> (the claim, a test on its ``name=<number>`` results); the directions the
#: README and docs state, not sizes.
CLAIMS = {
    # timing only: a ratio of two timings in one run is noisy on a shared machine (1.24
    # seen under load where a quiet machine gives 0.83-0.85), and timings are never asserted
    "bench_sim": [],
    "bench_sweep": [
        ("the batched path spends a share of its time in the engine",
         lambda r: 0.0 < r["engine_share"] <= 1.0),
    ],
    "bench_zones": [],  # timing only (speed-ups); both sides' answers are checked in the script
    "bench_optimize": [
        ("the optimiser is within 1e-3 N of the dense grid, or above it",
         lambda r: r["optimiser_minus_grid_b1_n"] >= -1e-3),
    ],
    "reality_gap": [
        ("learning flies no more saturations than the paper's rule",
         lambda r: r["saturations_learning"] <= r["saturations_paper"]),
        ("with the guard no saturation is flown",
         lambda r: r["saturations_guard"] == 0),
        ("with the guard at least 90 % of the allowed cases are flown",
         lambda r: r["allowed_flown_share_guard"] >= 0.9),
        ("with the guard no fewer allowed cases are flown than by learning alone",
         lambda r: r["allowed_flown_share_guard"] >= r["allowed_flown_share_learning"]),
    ],
}  # fmt: skip


def results(stdout: str) -> dict[str, str]:
    """The ``name=<number>`` lines of a benchmark's output, as printed."""
    return {m[1]: m[2] for m in map(RESULT.match, stdout.splitlines()) if m}


def test_results_are_read_from_the_whole_line_only():
    out = "ratio episode / engine: 0.81\nratio_episode_engine=0.812\nx = 3\nspeedup=nan\n"
    assert results(out) == {"ratio_episode_engine": "0.812", "speedup": "nan"}


def test_every_benchmark_is_found():
    names = {p.name for p in SCRIPTS}
    assert {"bench_sim.py", "bench_sweep.py", "bench_zones.py"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_benchmark_runs_quick_and_prints_finite_ratios(script: Path):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO / "src")] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    env["MPLBACKEND"] = "Agg"
    res = subprocess.run(
        [sys.executable, str(script), "--quick"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, f"{script.name} --quick failed:\n{res.stdout}\n{res.stderr}"
    found = results(res.stdout)
    assert found, f"{script.name} printed no name=<number> line:\n{res.stdout}"
    for name, value in found.items():
        try:
            x = float(value)
        except ValueError:
            pytest.fail(f"{script.name}: {name}={value} is not a number")
        assert math.isfinite(x), f"{script.name}: {name}={value} is not finite"
    values = {k: float(v) for k, v in found.items()}
    for claim, holds in CLAIMS.get(script.stem, []):
        assert holds(values), f"{script.name}: {claim}: not so in {values}"


def test_every_benchmark_states_a_claim():
    assert {p.stem for p in SCRIPTS} <= set(CLAIMS), "a benchmark without a stated claim"
