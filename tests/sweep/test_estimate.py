"""The one P(failure) estimator: the sweep's episodes, one interval, and every command agrees."""

from __future__ import annotations

import json

import pytest
from sweepdata import comparable as _comparable

from pushsafe.cli import main
from pushsafe.design import design
from pushsafe.errors import PushsafeError
from pushsafe.planning import Case, make_plan
from pushsafe.rig.campaign import Campaign
from pushsafe.sampling import load_uncertainty
from pushsafe.sweep import SweepInterrupted, SweepSpec, read_episodes, run_sweep
from pushsafe.sweep.backends import make_backend
from pushsafe.sweep.estimate import (
    FailureEstimate,
    estimate_failures,
    interval95,
    plan_failure_probabilities,
)
from pushsafe.zones import ModelZones

pytest.importorskip("pyarrow")


def test_the_estimate_counts_the_sweep_s_episodes(paper, unc, tmp_path):
    cases = [(60.0, 20.0), (30.0, 5.0), (60.0, 20.0), (-90.0, -10.0)]
    est = estimate_failures(paper, cases, unc, samples=12, seed=5)
    assert [(e.beta_deg, e.phi_deg) for e in est] == [(60, 20), (30, 5), (60, 20), (90, 10)]
    assert est[0] == est[2]  # a repeated case is one estimate, listed where asked
    spec = SweepSpec.build(
        betas="30,60,90", phis="5,10,20", samples=12, seed=5, platform=paper, uncertainty=unc,
        backend=make_backend("static"),
    )  # fmt: skip
    run_sweep(spec, paper, unc, make_backend("static"), tmp_path / "s", workers=1)
    rows = read_episodes(tmp_path / "s").to_pylist()
    for e in est:
        mine = [r for r in rows if (r["beta_deg"], r["phi_deg"]) == (e.beta_deg, e.phi_deg)]
        assert _comparable(e.episodes) == _comparable(mine)  # the sweep's rows at that point
        k = sum(r["outcome"] != "success" for r in mine)
        assert (e.failures, e.samples) == (k, 12) and (e.low, e.high) == interval95(k, 12)


def test_the_estimate_names_the_model_behind_it(paper, unc):
    """Each backend says what it is; one this module does not know is not called MuJoCo."""
    from dataclasses import replace

    est = estimate_failures(paper, [(60.0, 20.0)], unc, samples=4, seed=0)[0]
    assert "perturbed statics, model = consistent" in est.model_text()
    assert "MuJoCo episodes" in replace(est, backend="sim").model_text()
    other = replace(est, backend="rotorpy").model_text()
    assert "'rotorpy' backend" in other and "MuJoCo" not in other


def test_a_store_makes_the_estimate_resumable(paper, unc, tmp_path):
    cases = [(60.0, 20.0), (30.0, 5.0), (90.0, 10.0)]
    ref = estimate_failures(paper, cases, unc, samples=100, seed=1)
    seen = []

    def stop_after_one(done, total):
        seen.append(done)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as info:
        estimate_failures(
            paper, cases, unc, samples=100, seed=1, store=tmp_path / "e", workers=1,
            progress=stop_after_one,
        )  # fmt: skip
    assert info.value.stored == 256 == read_episodes(tmp_path / "e").num_rows  # one chunk kept
    seen.clear()
    again = estimate_failures(
        paper,
        cases,
        unc,
        samples=100,
        seed=1,
        store=tmp_path / "e",
        progress=lambda done, total: seen.append(done),
    )
    assert again == ref and seen[0] == 256  # only the missing episodes ran
    with pytest.raises(PushsafeError, match="differs in samples"):
        estimate_failures(paper, cases, unc, samples=50, seed=1, store=tmp_path / "e")


def test_the_estimate_runs_on_dask_like_a_sweep(paper, unc):
    pytest.importorskip("distributed")
    cases = [(60.0, 20.0), (30.0, 5.0)]
    here = estimate_failures(paper, cases, unc, samples=300, seed=3, workers=1)
    there = estimate_failures(
        paper, cases, unc, samples=300, seed=3, scheduler="dask-local", workers=2
    )
    assert there == here and [e.samples for e in there] == [300, 300]


@pytest.mark.parametrize(
    ("kwargs", "param"),
    [
        ({"samples": 0}, "samples"),
        ({"seed": -5}, "seed"),
        ({"workers": 0}, "workers"),
        ({"cases": [(30.0, 45.0)]}, "cases"),
        ({"cases": [("a", 1)]}, "cases"),
        ({"cases": []}, "cases"),
    ],
)
def test_bad_settings_are_refused_naming_the_input(paper, kwargs, param):
    args = {"cases": [(60.0, 10.0)]} | kwargs
    with pytest.raises(PushsafeError) as info:
        estimate_failures(paper, args.pop("cases"), **args)
    assert info.value.param == param


def _same(a: FailureEstimate, k: int, n: int, lo: float, hi: float) -> None:
    assert (a.failures, a.samples, a.low, a.high) == (k, n, lo, hi)


def test_every_command_gives_the_same_k_n_and_interval(paper, tmp_path, capsys):
    """design, the rig's state, plan, campaign and calibrate: one estimator, one answer."""
    pytest.importorskip("mujoco")
    unc = load_uncertainty()
    # static backend: design, the rig, calibrate --backend static
    point = design(paper, 60, 14.0)  # critical: some of the episodes fail
    case = (60.0, point.phi_deg)
    ref = estimate_failures(paper, [case], unc, samples=30, seed=2)[0]
    assert 0 < ref.failures < ref.samples  # a count that a wrong estimator would miss
    want = [ref.failures, ref.samples, ref.low, ref.high]

    def got(d):
        return [d["failures"], d["samples"], *d["ci95"]]

    argv = ["design", "--beta", "60", "--force", "14", "--uncertainty", "default", "--samples"]
    assert main([*argv, "30", "--seed", "2", "--format", "json"]) == 0
    assert got(json.loads(capsys.readouterr().out)["p_failure"]) == want
    rig = Campaign(paper, [Case(*case)], ModelZones(paper)).with_failure_probability(
        "default", 30, seed=2
    )
    assert got(rig.state([])["cases"][0]["p_failure"]) == want

    outcomes = tmp_path / "o.csv"
    outcomes.write_text(f"beta_deg,phi_deg,outcome\n{case[0]!r},{case[1]!r},success\n90,5,failed\n")
    cal = ["calibrate", "--outcomes", str(outcomes), "--params", "thrust_scale", "--samples", "30"]
    cal += ["--seed", "2", "--format", "json", "--workers", "1"]

    def cal_case(backend):
        assert main([*cal, "--backend", backend, "--out", str(tmp_path / backend)]) == 0
        c = json.loads(capsys.readouterr().out)["details"]["cases"][0]
        return [c["failures_prior"], c["episodes_prior"], c["prior_low"], c["prior_high"]]

    assert cal_case("static") == want

    # sim backend: plan --uncertainty, campaign --uncertainty, calibrate
    sim = estimate_failures(paper, [(30.0, 10.0)], unc, backend="sim", samples=4, seed=2)[0]
    assert 0 < sim.failures < sim.samples
    want = [sim.failures, sim.samples, sim.low, sim.high]
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n30,10\n")
    common = ["--cases", str(cases), "--uncertainty", "default", "--samples", "4", "--seed", "2"]

    def row(doc):
        r = doc["p_failure"][0]
        return [r["failures"], r["episodes"], r["p_failure_low"], r["p_failure_high"]]

    assert main(["plan", *common, "--format", "json"]) == 0
    assert row(json.loads(capsys.readouterr().out)) == want
    camp = ["campaign", *common, "--out", str(tmp_path / "camp"), "--duration", "6"]
    assert main([*camp, "--no-render", "--no-progress", "--format", "json"]) == 0
    assert row(json.loads(capsys.readouterr().out)) == want
    plan = make_plan([Case(30, 10)], ModelZones(paper))
    lib = plan_failure_probabilities(paper, plan, unc, samples=4, seed=2)
    assert row({"p_failure": lib}) == want
    outcomes.write_text("beta_deg,phi_deg,outcome\n30,10,failed\n90,5,success\n")
    cal[cal.index("--samples") + 1] = "4"
    assert cal_case("sim") == want
