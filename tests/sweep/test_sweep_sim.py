"""The simulator sweep backend: it flies simulate's episode, sweeps are reproducible.

(The runner's own bit-exact tests, batched against one by one, are in
``tests/sim/test_rollout.py``.)

Episodes are short real pushes of the paper's platform (a few hundredths of
a second of wall time each); every check is an invariant (same result two
ways) or a physical expectation at a point far from any boundary.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pyarrow")

from sweepdata import rows as rows_of  # noqa: E402

from pushsafe.cli import main  # noqa: E402
from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.sampling import Task, Uncertainty  # noqa: E402
from pushsafe.sim.episode import run_episode  # noqa: E402
from pushsafe.sweep import SweepSpec, read_episodes, run_sweep  # noqa: E402
from pushsafe.sweep.backends.sim import SimBackend  # noqa: E402

OUTCOMES = {o.value for o in EpisodeOutcome}


def test_empty_uncertainty_sweep_episode_is_simulate(paper):
    """Sample 0 of a sweep with nothing uncertain is `pushsafe simulate` at the same seed."""
    for b, f in ((90.0, 10.0), (60.0, 15.0)):
        for batched in (True, False):
            row = SimBackend(batched=batched).run(paper, Uncertainty(), [Task(b, f, 0)], 3)[0]
            ep = run_episode(paper, b, f, seed=3)
            assert row["outcome"] == ep.outcome.value
            assert row["f_e_measured"] == ep.f_e_measured
            assert row["roll_measured_deg"] == ep.roll_measured_deg
            assert row["impact_speed_m_s"] == ep.details["impact_speed_m_s"]


def test_nominal_pushes_succeed_in_the_safe_zone_and_saturate_beyond(paper):
    rows = SimBackend().run(paper, Uncertainty(), [Task(60.0, 5.0, 0), Task(60.0, 30.0, 0)], 0)
    safe, far = rows
    assert safe["outcome"] == "success", safe["reason"]
    assert safe["f_e_measured"] == pytest.approx(safe["f_e_predicted"], rel=0.05)
    assert safe["max_thrust_share"] < 1
    assert far["outcome"] == "rotor saturation", far["reason"]
    assert far["saturated_rotors"] and far["max_thrust_share"] > 1


def spec(paper, unc, backend: SimBackend) -> SweepSpec:
    return SweepSpec(
        betas_deg=(60.0, 90.0),
        phis_deg=(5.0,),
        samples=2,
        seed=4,
        backend="sim",
        platform=paper.to_dict(),
        uncertainty=unc.to_dict(),
        options={"settle": backend.settle},
    )


SHORT = SimBackend(settle=2.0)  # short pushes: only the bookkeeping is under test here


def test_sim_sweep_same_rows_for_any_scheduler(paper, unc, tmp_path):
    sp = spec(paper, unc, SHORT)
    tables = []
    for i, (sched, workers, chunk) in enumerate(
        [("local", 1, 4), ("local", 2, 1), ("dask-local", 2, 3)]
    ):
        run_sweep(
            sp,
            paper,
            unc,
            SHORT,
            tmp_path / f"s{i}",
            scheduler=sched,
            workers=workers,
            chunk_size=chunk,
        )
        tables.append(rows_of(read_episodes(tmp_path / f"s{i}")))
    assert len(tables[0]) == 4
    assert tables[0] == tables[1] == tables[2]
    # and the one-by-one path writes the same rows
    slow = SimBackend(settle=SHORT.settle, batched=False)
    run_sweep(sp, paper, unc, slow, tmp_path / "one", workers=1, chunk_size=4)
    assert rows_of(read_episodes(tmp_path / "one")) == tables[0]


@dataclass(frozen=True)
class Interrupted:
    """A sim backend that dies on its second chunk (an interrupted sweep)."""

    inner: SimBackend
    name: str = "sim"

    def run(self, platform, uncertainty, tasks, seed):
        if any(t.beta_deg == 90.0 for t in tasks):
            raise KeyboardInterrupt
        return self.inner.run(platform, uncertainty, tasks, seed)


def test_sim_sweep_resumes_after_an_interruption(paper, unc, tmp_path):
    sp = spec(paper, unc, SHORT)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sp, paper, unc, Interrupted(SHORT), out, workers=1, chunk_size=2)
    assert read_episodes(out).num_rows == 2  # the finished chunk was kept
    run = run_sweep(sp, paper, unc, SHORT, out, workers=1, resume=True, chunk_size=2)
    assert (run.ran, run.skipped) == (2, 2)
    run_sweep(sp, paper, unc, SHORT, tmp_path / "whole", workers=1, chunk_size=4)
    assert rows_of(read_episodes(out)) == rows_of(read_episodes(tmp_path / "whole"))


def test_sweep_cli_default_backend_is_the_simulator(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "--beta", "60", "--phi", "5", "--samples", "2", "--workers", "1"]
    assert main([*argv, "--out", str(out)]) == 0
    assert "P(failure) inside the safe zone" in capsys.readouterr().out
    t = read_episodes(out)
    cols = set(t.column_names)
    assert {"outcome", "reason", "f_e_measured", "f_e_predicted", "max_thrust_share"} <= cols
    assert {"roll_measured_deg", "saturated_rotors", "friction", "gust_std"} <= cols
    assert set(t.column("backend").to_pylist()) == {"sim"}
    assert set(t.column("outcome").to_pylist()) <= OUTCOMES
    assert (out / "report.md").exists() and "backend: sim" in (out / "report.md").read_text()


def test_sweep_cli_refuses_a_too_short_duration_and_a_missing_mujoco(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", "--beta", "60", "--phi", "0:30:10", "--samples", "1"]
    assert main([*argv, "--duration", "4"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--duration 4" in err
    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "pushsafe[sim]" in err
    assert not (tmp_path / "pushsafe-sweep").exists()
