"""Calibration from outcomes: it recovers a known thrust ceiling; files and CLI."""

from __future__ import annotations

import json
import math

import pytest

pytest.importorskip("pyarrow")  # the estimator's episodes run through the sweep's store

from pushsafe.calibrate import calibrate, read_trials  # noqa: E402
from pushsafe.cli import main  # noqa: E402
from pushsafe.errors import PushsafeError  # noqa: E402
from pushsafe.outcomes import Outcome  # noqa: E402
from pushsafe.planning import Case  # noqa: E402
from pushsafe.sampling import Task, load_uncertainty, uncertainty_from_dict  # noqa: E402
from pushsafe.sweep.backends.static import StaticBackend  # noqa: E402
from pushsafe.sweep.estimate import estimate_failures, interval95  # noqa: E402

PRIOR = {
    "thrust_scale": {"dist": "uniform", "low": 0.6, "high": 1.3},
    "mass_scale": {"dist": "truncnorm", "mean": 1.0, "std": 0.02, "low": 0.9, "high": 1.1},
}
CASES = [(b, f) for b in (30.0, 45.0, 60.0, 75.0, 90.0) for f in (4.0, 8.0, 12.0, 16.0, 20.0)]


def outcomes_at(paper, thrust_scale: float) -> dict:
    """Outcomes of the static backend with a fixed thrust ceiling (the truth to recover)."""
    truth = uncertainty_from_dict({"thrust_scale": {"dist": "fixed", "value": thrust_scale}})
    rows = StaticBackend().run(paper, truth, [Task(b, f, 0) for b, f in CASES], 0)
    return {
        Case(r["beta_deg"], r["phi_deg"]): Outcome.SUCCESS
        if r["outcome"] == "success"
        else Outcome.FAILED
        for r in rows
    }


@pytest.mark.parametrize("truth", [0.75, 1.0])
def test_calibration_recovers_a_known_thrust_scale(paper, truth):
    outcomes = outcomes_at(paper, truth)
    assert 0 < sum(o is Outcome.FAILED for o in outcomes.values()) < len(outcomes)
    prior = uncertainty_from_dict(PRIOR, "test prior")
    cal = calibrate(
        paper, outcomes, prior, ["thrust_scale"], samples=60, seed=1, backend="static", workers=1
    )
    p = cal.params["thrust_scale"]
    assert p["low"] <= truth <= p["high"], p
    # it learned something: narrower than the prior, and the outcomes got likelier
    assert p["high"] - p["low"] < 0.5 * (p["prior_high"] - p["prior_low"])
    assert cal.log_likelihood["posterior"] > cal.log_likelihood["prior"]
    d = cal.to_dict()
    assert set(d["params"]["thrust_scale"]) == {"mean", "low", "high"}
    assert {"beta_deg", "phi_deg", "outcome", "p_failure_prior", "p_failure_posterior"} == set(
        d["cases"][0]
    )


def test_calibrated_file_is_a_usable_uncertainty(paper, tmp_path):
    prior = uncertainty_from_dict(PRIOR, "test prior")
    cal = calibrate(
        paper,
        outcomes_at(paper, 0.8),
        prior,
        ["thrust_scale"],
        samples=30,
        seed=0,
        backend="static",
        workers=1,
    )
    files = cal.write(tmp_path)
    u = load_uncertainty(files["calibrated"])
    assert set(u.names()) == set(PRIOR)
    assert u.get("thrust_scale").dist == "truncnorm"
    assert u.get("mass_scale") == prior.get("mass_scale")
    assert files["figure"].stat().st_size > 0
    probs = estimate_failures(paper, CASES[:3], u, samples=20, seed=0, backend="static", workers=1)
    assert all(0 <= c.low <= c.p_failure <= c.high <= 1 for c in probs)
    assert "samples" in probs[0].model_text() and "calibrated" in probs[0].model_text()


def test_calibrate_refuses_what_it_cannot_calibrate(paper):
    prior = uncertainty_from_dict(PRIOR, "test prior")
    out = outcomes_at(paper, 0.8)
    for bad, word in ((["friction"], "not uncertain"), (["nope"], "unknown"), ([], "at least")):
        with pytest.raises(ValueError, match=word):
            calibrate(paper, out, prior, bad, samples=5, backend="static", workers=1)


def test_cli_calibrate_json(tmp_path, capsys):
    f = tmp_path / "out.csv"
    f.write_text("beta_deg,phi_deg,outcome\n90,5,success\n60,15,failed\n30,5,success\n")
    prior = tmp_path / "prior.toml"
    prior.write_text('[thrust_scale]\ndist = "uniform"\nlow = 0.6\nhigh = 1.3\n')
    argv = ["calibrate", "--outcomes", f, "--uncertainty", prior, "--params", "thrust_scale"]
    argv += ["--samples", "20", "--backend", "static", "--workers", "1", "--out", tmp_path / "c"]
    assert main([str(a) for a in [*argv, "--format", "json"]]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["cases"]) == 3 and "thrust_scale" in d["params"]
    assert (tmp_path / "c" / "calibrated.toml").exists()
    assert main([str(a) for a in [*argv[:6], "nope", *argv[7:]]]) == 2
    assert "--params nope" in capsys.readouterr().err


def test_the_prior_column_is_the_one_estimator(paper):
    prior = uncertainty_from_dict(PRIOR, "test prior")
    out = outcomes_at(paper, 0.8)
    cal = calibrate(paper, out, prior, ["thrust_scale"], samples=12, seed=4, backend="static")
    est = estimate_failures(
        paper, [(c.beta_deg, c.phi_deg) for c in out], prior, samples=12, seed=4
    )
    for c, e in zip(cal.cases, est, strict=True):
        assert (c["failures_prior"], c["episodes_prior"]) == (e.failures, e.samples)
        assert (c["prior_low"], c["prior_high"]) == (e.low, e.high)
        assert c["p_failure_prior"] == (e.failures + 0.5) / (e.samples + 1)


def test_a_quantity_named_twice_is_refused(paper):
    prior = uncertainty_from_dict(PRIOR, "test prior")
    with pytest.raises(PushsafeError, match="named twice") as info:
        calibrate(paper, outcomes_at(paper, 0.8), prior, ["thrust_scale", "thrust_scale"],
                  samples=5, backend="static")  # fmt: skip
    assert info.value.param == "params"


def test_repeated_flights_are_trials_and_exact_duplicates_are_refused(paper, tmp_path):
    f = tmp_path / "o.csv"
    f.write_text(
        "beta_deg,phi_deg,outcome,recorded_at\n60,15,failed,1\n60,15,success,2\n"
        "60,15,failed,3\n90,5,success,1\n"
    )
    trials = read_trials(f)
    assert [(c.beta_deg, c.phi_deg, o.value) for c, o in trials] == [
        (60, 15, "failed"), (60, 15, "success"), (60, 15, "failed"), (90, 5, "success")
    ]  # fmt: skip
    prior = uncertainty_from_dict(PRIOR, "test prior")
    kw = {"samples": 8, "seed": 2, "backend": "static"}
    cal = calibrate(paper, trials, prior, ["thrust_scale"], **kw)
    rep = {(c["beta_deg"], c["phi_deg"]): c for c in cal.cases}
    assert rep[(60.0, 15.0)]["flights"] == 3 and rep[(60.0, 15.0)]["flights_failed"] == 2
    assert rep[(60.0, 15.0)]["outcome"] == "2/3 failed" and len(cal.cases) == 2
    # three flights are three factors of the likelihood: not one merged case
    p = rep[(60.0, 15.0)]["p_failure_prior"]
    q = rep[(90.0, 5.0)]["p_failure_prior"]
    want = 2 * math.log(p) + math.log1p(-p) + math.log1p(-q)
    assert cal.log_likelihood["prior"] == pytest.approx(want, rel=1e-12)
    once = calibrate(paper, {Case(60, 15): Outcome.FAILED, Case(90, 5): Outcome.SUCCESS}, prior,
                     ["thrust_scale"], **kw)  # fmt: skip
    assert once.log_likelihood["prior"] == pytest.approx(math.log(p) + math.log1p(-q), rel=1e-12)
    f.write_text("beta_deg,phi_deg,outcome\n60,15,failed\n90,5,success\n60,15,failed\n")
    with pytest.raises(PushsafeError, match="row 3 repeats row 1 exactly"):
        read_trials(f)


def test_few_samples_give_an_interval_as_wide_as_the_episodes_allow(paper):
    """0 failures in 10 episodes cannot bound P(failure) below the Jeffreys bound of 0/10."""
    prior = uncertainty_from_dict(PRIOR, "test prior")
    out = outcomes_at(paper, 1.0)
    cal = calibrate(paper, out, prior, ["thrust_scale"], samples=10, seed=0, backend="static")
    zero = [c for c in cal.cases if c["failures_prior"] == 0]
    assert zero, "the test needs a case without a failed episode"
    bound = interval95(0, 10)[1]  # 0.217: what ten episodes allow at best
    for c in zero:
        assert c["posterior_high"] >= bound, c
        assert c["posterior_low"] <= c["p_failure_posterior"] <= c["posterior_high"]
    for c in cal.cases:  # the posterior interval is never narrower than the posterior alone
        assert c["posterior_high"] - c["posterior_low"] > 0.05


def test_calibrate_on_a_full_disk_leaves_nothing(full_dir, tmp_path, capsys):
    f = tmp_path / "o.csv"
    f.write_text("beta_deg,phi_deg,outcome\n90,5,success\n60,15,failed\n")
    argv = ["calibrate", "--outcomes", str(f), "--params", "thrust_scale", "--samples", "40"]
    argv += ["--backend", "static", "--workers", "1"]
    for out in (full_dir, full_dir / "new"):
        assert main([*argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "No space left" in err
        assert list(full_dir.iterdir()) == []  # no calibrated.toml, no empty new folder


def test_calibrate_refuses_before_work_and_leaves_no_new_folder(tmp_path, capsys):
    f = tmp_path / "o.csv"
    f.write_text("beta_deg,phi_deg,outcome\n90,5,success\n60,15,failed\n")
    base = ["calibrate", "--outcomes", str(f), "--backend", "static", "--workers", "1"]
    cases = [
        (["--params", "thrust_scale,thrust_scale"], "--params"),
        (["--params", "thrust_scale", "--seed", "-5"], "--seed -5"),
        (["--params", "thrust_scale", "--samples", "1"], "--samples"),
        (["--params", "thrust_scale", "--workers", "100000"], "--workers 100000"),
    ]
    for extra, flag in cases:
        assert main([*base, *extra, "--out", str(tmp_path / "a" / "b")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("pushsafe calibrate: error: " + flag), err
        assert not (tmp_path / "a").exists()
