"""The backend template (sweep/backends/template.py) follows the Backend protocol and runs:
through the sweep's runner on worker processes, and, registered by this test only, by name
through the one P(failure) estimator; it is not in the shipped registry."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("pyarrow")

from sweepdata import comparable, rows  # noqa: E402

from pushsafe.outcomes import EpisodeOutcome  # noqa: E402
from pushsafe.sampling import Task, draw, uncertainty_from_dict  # noqa: E402
from pushsafe.statics import equilibrium  # noqa: E402
from pushsafe.sweep import SweepSpec, read_episodes, run_sweep  # noqa: E402
from pushsafe.sweep.backends import BACKENDS, BackendEntry, base_row, make_backend  # noqa: E402
from pushsafe.sweep.backends.template import ThrustMarginBackend  # noqa: E402
from pushsafe.sweep.estimate import estimate_failures, interval95  # noqa: E402
from pushsafe.zones import Zone, zone_at  # noqa: E402

SUCCESS = EpisodeOutcome.SUCCESS.value
ENTRY = BackendEntry("template", ".template", "ThrustMarginBackend", "thrust margin (a template)")


@pytest.fixture
def registered(monkeypatch):
    """The template in the registry, for this test only."""
    monkeypatch.setitem(BACKENDS, "template", ENTRY)


def test_the_template_is_not_shipped_and_has_every_part_of_the_protocol():
    assert "template" not in BACKENDS
    assert all(e.module != ".template" for e in BACKENDS.values())
    be = ThrustMarginBackend()
    for attr in ("name", "default_chunk", "columns", "options", "check", "run"):
        assert hasattr(be, attr), attr
    assert ThrustMarginBackend.from_settings(model="paper", duration=5.0) == ThrustMarginBackend(
        "paper"
    )


def test_rows_start_with_the_base_row_then_the_declared_columns(paper, unc):
    tasks = [Task(60.0, 10.0, s) for s in range(3)] + [Task(30.0, 5.0, 0)]
    be = ThrustMarginBackend()
    rows = be.run(paper, unc, tasks, 2)
    assert len(rows) == len(tasks)
    for (task, _rng, values), row in zip(draw(tasks, 2, unc), rows, strict=True):
        head = base_row(task, 2, values, be.name)  # each episode's own draws, in task order
        assert {k: row[k] for k in head} == head
        assert list(row) == [*head, *be.columns]


@pytest.mark.parametrize("ceiling", [1.0, 0.7])
def test_through_the_runner_on_workers_the_outcome_is_the_zone(paper, tmp_path, ceiling):
    """With the ceiling fixed at ``eta`` of T_max, success is the zone's safe (eta = 0.7);
    at T_max itself, anything but its failure zone: the zones say it independently."""
    unc = uncertainty_from_dict({"thrust_scale": {"dist": "fixed", "value": ceiling}})
    sp = SweepSpec.build(betas="30,60,90", phis="0:28:4", samples=2, seed=1, platform=paper,
                         uncertainty=unc, backend=ThrustMarginBackend())  # fmt: skip
    run_sweep(sp, paper, unc, ThrustMarginBackend(), tmp_path / "s", workers=2, chunk_size=5)
    rows = read_episodes(tmp_path / "s").to_pylist()
    assert len(rows) == sp.n_tasks
    for r in rows:
        zone = zone_at(paper, math.radians(r["beta_deg"]), math.radians(r["phi_deg"]))
        ok = zone is Zone.SAFE if ceiling == 0.7 else zone is not Zone.FAILURE
        assert (r["outcome"] == SUCCESS) == ok, r
    assert {r["outcome"] for r in rows} == {SUCCESS, EpisodeOutcome.ROTOR_SATURATION.value}


def test_registered_it_runs_by_name_through_the_estimator(paper, unc, registered, tmp_path):
    assert isinstance(make_backend("template", model="consistent"), ThrustMarginBackend)
    cases = [(60.0, 5.0), (60.0, 20.0), (30.0, 10.0)]
    est = estimate_failures(paper, cases, unc, backend="template", samples=30, seed=4)
    for e in est:
        need = equilibrium(paper, math.radians(e.beta_deg), math.radians(e.phi_deg))
        share = float(need.thrust.max()) / paper.t_max  # of the nominal ceiling
        k = sum(r["thrust_scale"] < share for r in e.episodes)
        assert (e.failures, e.samples, e.backend) == (k, 30, "template")
        assert (e.low, e.high) == interval95(k, 30)
    assert est[0].failures < est[1].failures  # a harder push fails more often
    # the estimate's episodes are the rows a sweep of the same seed writes at those points
    sp = SweepSpec.build(betas="30,60", phis="5,10,20", samples=30, seed=4, platform=paper,
                         uncertainty=unc, backend=ThrustMarginBackend())  # fmt: skip
    run_sweep(sp, paper, unc, ThrustMarginBackend(), tmp_path / "s", workers=1)
    table = rows(read_episodes(tmp_path / "s"))
    for e in est:
        mine = [r for r in table if (r["beta_deg"], r["phi_deg"]) == (e.beta_deg, e.phi_deg)]
        assert comparable(e.episodes) == sorted(mine, key=lambda r: r["sample"])
