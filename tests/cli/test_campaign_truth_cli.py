"""``pushsafe campaign --truth TRUTH.toml [--learn]``: the JSON, the logs, the rule, bad input.

The truth of the slow test has 80 % of the belief's ceiling (the issue's example): the
paper's rule flies (60, 15) and fails by rotor saturation; the learning campaign, having
read the commands of its safe flights, does not fly it.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pushsafe.learn.model import prior_vehicle
from pushsafe.learn.report import platform_toml
from pushsafe.platform import load_platform
from pushsafe.statics import equilibrium

pytest.importorskip("mujoco", reason="the simulator extra (pushsafe[sim]) is not installed")

from pushsafe.cli import main  # noqa: E402

BELIEF = load_platform("x500-paper")
ROW_KEYS = {
    "beta_deg",
    "phi_deg",
    "flown",
    "outcome",
    "reason",
    "predicted_max_command",
    "predicted_max_command_low",
    "predicted_max_command_high",
    "measured_max_command",
    "p_saturation",
    "guard_level",
    "aborted_at_phi_deg",
    "added_by",
}


def _files(tmp_path, scale: float, cases: list[tuple[int, int]]):
    truth = tmp_path / "truth.toml"
    truth.write_text(platform_toml(replace(BELIEF, t_max=scale * BELIEF.t_max)))
    spec = tmp_path / "cases.csv"
    spec.write_text("beta_deg,phi_deg\n" + "".join(f"{b},{f}\n" for b, f in cases))
    return truth, spec


def _campaign(capsys, truth, spec, out, *extra):
    rc = main(
        ["campaign", "--cases", str(spec), "--truth", str(truth), "--out", str(out),
         "--no-render", "--headroom", "0.05", "--format", "json", *extra]
    )  # fmt: skip
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return json.loads(cap.out)


def test_campaign_truth_json_shape_logs_and_first_prediction(tmp_path, capsys):
    truth, spec = _files(tmp_path, 0.9, [(80, 15), (90, 10)])
    out = tmp_path / "camp"
    d = _campaign(capsys, truth, spec, out, "--learn")
    assert len(d["cases"]) == 2
    for row in d["cases"]:
        assert set(row) == ROW_KEYS
        assert row["flown"] and row["outcome"] == "success"
        lo, mid, hi = (row[f"predicted_max_command{s}"] for s in ("_low", "", "_high"))
        assert lo < mid < hi
        assert 0 < row["measured_max_command"] < 1
        assert 0 <= row["p_saturation"] <= 1
    for q in ("max_per_rotor", "thrust_scale", "thrust_curve", "com_offset_y"):
        assert set(d["learned"][q]) == {"mean", "low", "high"}
        assert d["learned"][q]["low"] <= d["learned"][q]["mean"] <= d["learned"][q]["high"]
    # the first case flown was predicted by the prior alone (nothing had flown)
    first = d["cases"][0]
    order = [(c["beta_deg"], c["phi_deg"]) for c in d["plan"]["cases"] if c["order"]]
    prior = prior_vehicle(BELIEF, headroom=0.05).predict(order)[0]
    assert (first["beta_deg"], first["phi_deg"]) == order[0]
    assert first["predicted_max_command"] == pytest.approx(prior.command, rel=1e-12)
    assert first["p_saturation"] == pytest.approx(prior.p_failure, rel=1e-12, abs=1e-15)
    # each case's folder has the logs the readers take
    folders = sorted(p for p in out.iterdir() if p.is_dir())
    assert len(folders) == 2
    for f in folders:
        for name in ("wrench.csv", "attitude.csv", "motors.csv", "episode.json"):
            assert (f / name).is_file(), (f, name)
    # the truth has 90 % of the belief's ceiling: what it learned says so
    assert d["learned"]["thrust_scale"]["mean"] == pytest.approx(0.9, abs=0.02)


@pytest.mark.slow
def test_learning_does_not_fly_the_saturation_the_paper_rule_flies(tmp_path, capsys):
    truth, spec = _files(tmp_path, 0.8, [(80, 15), (60, 10), (60, 15)])
    plain = _campaign(capsys, truth, spec, tmp_path / "plain")
    # the prior alone (rotors of their own ceiling, the statics' error learned) rates the
    # first case (80, 15) at P 0.058: a limit of 0.1 lets the safe cases fly, and learning
    # from them still holds back the saturation the paper's rule flies
    learned = _campaign(capsys, truth, spec, tmp_path / "learn", "--learn", "--max-risk", "0.1")

    def row(d, b, f):
        return next(c for c in d["cases"] if (c["beta_deg"], c["phi_deg"]) == (b, f))

    r = row(plain, 60, 15)
    assert r["flown"] and r["outcome"] == "failed" and "saturation" in r["reason"]
    r = row(learned, 60, 15)
    assert not r["flown"] and r["outcome"] is None
    assert r["p_saturation"] > 0.1 and "P(failure)" in r["reason"]
    # the safe flights before it flew in both, with the same logs
    for b, f in ((80, 15), (60, 10)):
        assert (
            row(plain, b, f)["measured_max_command"] == row(learned, b, f)["measured_max_command"]
        )
    # what the logs told: the belief's statics command over the truth's share of the ceiling
    t = equilibrium(BELIEF, math.radians(80), math.radians(15)).thrust
    expect = float(np.max(BELIEF.command(t))) / 0.8
    assert row(plain, 80, 15)["measured_max_command"] == pytest.approx(expect, abs=0.02)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--learn"], "--learn needs --truth"),
        (["--truth", "no-such-truth.toml"], "truth"),
        (["--truth", "TRUTH", "--learn", "--max-risk", "1.5"], "--max-risk"),
        (["--truth", "TRUTH", "--learn", "--headroom", "lots"], "headroom"),
        # issue 24, F4: a truth of another rotor count (was a broadcast traceback)
        (["--truth", "HEX", "--headroom", "0.05"], "--truth "),
        (["--truth", "HEX", "--learn", "--headroom", "0.05"], "6 rotors, but the belief"),
    ],
)
def test_campaign_truth_bad_input_one_line_nothing_written(tmp_path, capsys, args, needle):
    truth, spec = _files(tmp_path, 0.8, [(80, 15)])
    hexa = Path(__file__).resolve().parents[2] / "examples" / "hexarotor.toml"
    args = [{"TRUTH": str(truth), "HEX": str(hexa)}.get(a, a) for a in args]
    out = tmp_path / "never"
    rc = main(["campaign", "--cases", str(spec), "--out", str(out), *args])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert err.startswith("pushsafe campaign: error:")
    assert not out.exists()


def test_ctrl_c_while_learning_keeps_and_counts_the_case_flown(tmp_path, capsys, monkeypatch):
    """Issue 24, F13: Ctrl-C in the learning after the first case said "0 of N cases flown"
    with no campaign.csv, the flown case's folder left uncounted."""
    from pushsafe.learn import rehearse

    truth, spec = _files(tmp_path, 0.9, [(80, 15), (90, 10)])
    learned = rehearse.Rehearsing.after

    def learn_then_ctrl_c(self, case, result, plan):
        learned(self, case, result, plan)
        raise KeyboardInterrupt

    monkeypatch.setattr(rehearse.Rehearsing, "after", learn_then_ctrl_c)
    out = tmp_path / "camp"
    rc = main(["campaign", "--cases", str(spec), "--truth", str(truth), "--learn",
               "--headroom", "0.05", "--out", str(out), "--no-render"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 130
    assert err.strip() == (
        f"pushsafe: interrupted: 1 of 2 cases flown and kept in {out / 'campaign.csv'} and "
        "their folders"
    )
    rows = (out / "campaign.csv").read_text().splitlines()
    assert sum(",done: success," in r for r in rows) == 1
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    assert {"wrench.csv", "attitude.csv", "motors.csv"} <= {p.name for p in folder.iterdir()}
