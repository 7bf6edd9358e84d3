"""Calibration from outcomes: it recovers a known thrust ceiling; files and CLI."""

from __future__ import annotations

import json

import pytest

from pushsafe.calibrate import calibrate, case_failure_probabilities
from pushsafe.cli import main
from pushsafe.outcomes import Outcome
from pushsafe.planning import Case
from pushsafe.sweep.backends.static import StaticBackend
from pushsafe.sweep.core import Task
from pushsafe.sweep.uncertainty import load_uncertainty, uncertainty_from_dict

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
        paper, outcomes, prior, ["thrust_scale"], samples=60, seed=1, backend="static", workers=0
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
        workers=0,
    )
    files = cal.write(tmp_path)
    u = load_uncertainty(files["calibrated"])
    assert set(u.names()) == set(PRIOR)
    assert u.get("thrust_scale").dist == "truncnorm"
    assert u.get("mass_scale") == prior.get("mass_scale")
    assert files["figure"].stat().st_size > 0
    probs = case_failure_probabilities(
        paper, CASES[:3], u, samples=20, seed=0, backend="static", workers=0
    )
    assert all(0 <= c.low <= c.p_failure <= c.high <= 1 for c in probs)
    assert "samples" in probs[0].model and "calibrated" in probs[0].model


def test_calibrate_refuses_what_it_cannot_calibrate(paper):
    prior = uncertainty_from_dict(PRIOR, "test prior")
    out = outcomes_at(paper, 0.8)
    for bad, word in ((["friction"], "not uncertain"), (["nope"], "unknown"), ([], "at least")):
        with pytest.raises(ValueError, match=word):
            calibrate(paper, out, prior, bad, samples=5, backend="static", workers=0)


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
