"""The one-by-one runner flies the same episodes, bit for bit, as the recorded reference.

``data/runner_reference.json`` holds, for a set of episodes, a SHA-256 of the
whole logged series (``Series.table()``, float64) and of the final state, the
outcome, the reason and the simulated seconds, and a sweep's rows (``repr``
of every float) from the one-by-one path. It was recorded from the runner
before its per-period Python was made cheaper (issue 14: the stop rule on
blocks of periods, logs flushed per block, the law without a closure), so a
change that should be invisible to every number must leave it as it is.

The episodes cover the loop's branches: a settled push, saturations, a
mirrored push, a hexarotor, a plugged-in controller that crashes, one whose
commands turn NaN (the engine's warning ends the run inside a block), a
frame that hits the board in the first period, and sampled physics with
gusts along both axes and attitude noise.

Floating point is only reproducible on the same engine and NumPy builds and
the same kind of CPU: elsewhere the test skips, naming what it was recorded
with. Re-record (only from a commit whose numbers are right) with
``python tests/sim/test_runner_reference.py --record``.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform as _platform
import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pyarrow")

from sweepdata import WIDE  # noqa: E402

from pushsafe import paper_platform  # noqa: E402
from pushsafe.platform import load_platform, platform_from_dict  # noqa: E402
from pushsafe.sampling import Task, uncertainty_from_dict  # noqa: E402
from pushsafe.sim.episode import EpisodeConfig, run_episode  # noqa: E402
from pushsafe.sweep.backends.sim import SimBackend  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data" / "runner_reference.json"


class _Hover:
    """Hover thrust on every rotor (the same list every period)."""

    def reset(self, scene, platform, control_dt):
        self.u = [platform.total_weight / platform.n_rotors] * platform.n_rotors

    def update(self, t, qpos, qvel, sensors):
        return self.u


class _TurnsNaN(_Hover):
    """Hover, then NaN commands from 0.3 s: the engine warns and the run ends there."""

    def update(self, t, qpos, qvel, sensors):
        return [math.nan] * len(self.u) if t > 0.3 else self.u


def _short_link():
    return platform_from_dict(
        {
            "name": "short link",
            "vehicle": {"mass": 2.1, "lever_arm": 0.266},
            "manipulator": {"mass": 0.1, "b1": 0.113, "b2": 0.1},
            "thrust": {"max_per_rotor": 8.8},
            "simulation": {"tip_distance": 0.15},
        }
    )


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()


def _episodes() -> dict[str, dict]:
    p = paper_platform()
    short = EpisodeConfig.for_case(5, 5.0)
    runs = {
        "settled 90/10": lambda: run_episode(p, 90, 10),
        "settled 60/15 seed 3": lambda: run_episode(p, 60, 15, seed=3),
        "saturated 30/15": lambda: run_episode(p, 30, 15),
        "mirrored -60/-5 seed 1": lambda: run_episode(p, -60, -5, seed=1),
        "hexarotor 60/10": lambda: run_episode(
            load_platform(REPO / "examples/hexarotor.toml"), 60, 10
        ),
        "hover controller": lambda: run_episode(p, 90, 5, short, controller=_Hover()),
        "NaN commands": lambda: run_episode(p, 90, 5, short, controller=_TurnsNaN()),
        "frame hits the board": lambda: run_episode(_short_link(), 90, 5),
    }
    out = {}
    for name, run in runs.items():
        ep = run()
        out[name] = {
            "outcome": ep.outcome.value,
            "reason": ep.reason,
            "sim_seconds": repr(ep.sim_seconds),
            "periods": len(ep.series.time),
            "series_sha256": _digest(ep.series.table()),
            "final_qpos_sha256": _digest(ep.final_qpos),
        }
    return out


def _rows() -> dict[str, list]:
    p = paper_platform()
    unc = uncertainty_from_dict(WIDE)
    tasks = [Task(b, f, s) for b, f in ((60.0, 5.0), (90.0, 10.0), (30.0, 20.0)) for s in (0, 1)]
    out = {}
    for axes in ("y", "xy"):
        rows = SimBackend(batched=False, gust_axes=axes).run(p, unc, tasks, 11)
        out[axes] = [{k: repr(v) for k, v in r.items()} for r in rows]
    return out


def _environment() -> dict[str, str]:
    return {"mujoco": mujoco.__version__, "numpy": np.__version__, "machine": _platform.machine()}


@pytest.fixture(scope="module")
def reference():
    ref = json.loads(DATA.read_text())
    if ref["environment"] != _environment():
        pytest.skip(
            f"reference recorded with {ref['environment']}, this is {_environment()}: "
            "bits are only comparable on the same builds"
        )
    return ref


@pytest.mark.slow
def test_episodes_are_the_recorded_ones_bit_for_bit(reference, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the engine logs its warning to ./MUJOCO_LOG.TXT
    got = _episodes()
    assert got.keys() == reference["episodes"].keys()
    for name, want in reference["episodes"].items():
        assert got[name] == want, name


@pytest.mark.slow
def test_sweep_rows_are_the_recorded_ones_bit_for_bit(reference):
    got = _rows()
    for axes, want in reference["rows"].items():
        assert got[axes] == want, axes


def test_reference_rolls_are_reference_roll_at_each_time(paper):
    """The runner's one call after the flight gives what one call per period gave."""
    from pushsafe.sim.control import InteractionController
    from pushsafe.sim.scene import build_scene

    c = InteractionController(math.radians(12.0), t_switch=2.0, t_ramp=1.7)
    c.reset(build_scene(paper, math.radians(60.0), math.radians(12.0)), paper, 0.008)
    t = np.concatenate([np.arange(0, 2.0, 0.008), 2.0 + np.arange(700) * 0.008 + 1e-13])
    assert (c.reference_rolls(t) == 0.0).all()  # before the ramp starts: hover
    c.start_ramp(0.01, 0.99)  # the roll at the switch
    one = np.array([c.reference_roll(float(x)) for x in t])
    assert np.array_equal(c.reference_rolls(t), one)
    assert one[0] == 0.0 and one[-1] == pytest.approx(math.radians(12.0), abs=1e-15)
    assert np.ptp(one) > 0.2  # the ramp is in the times asked


def test_the_divergence_counters_are_adjacent():
    """The runner reads the four counters that end a run through one slice of them."""
    from pushsafe.sim.rollout import _BAD_WARNINGS

    idx = sorted(int(getattr(mujoco.mjtWarning, n)) for n in _BAD_WARNINGS)
    assert idx == list(range(idx[0], idx[0] + 4))


if __name__ == "__main__" and sys.argv[1:] == ["--record"]:
    DATA.parent.mkdir(exist_ok=True)
    record = {"environment": _environment(), "episodes": _episodes(), "rows": _rows()}
    DATA.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {DATA}")
