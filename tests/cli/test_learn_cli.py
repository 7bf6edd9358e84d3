"""``pushsafe learn`` and ``plan --learned``: outputs, files and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import learnsynth as ls
import pytest

from pushsafe.learn import read_flights
from pushsafe.platform import load_platform
from pushsafe.sampling import load_uncertainty

REPO = Path(__file__).resolve().parents[2]

TRUTH = ls.truth(0.85, 0.3, 0.006)


@pytest.fixture(scope="module")
def learned(tmp_path_factory, cli):
    """Three flights with logs, one failure without, learned once with --out and JSON."""
    root = tmp_path_factory.mktemp("learn")
    manifest = ls.write_manifest(
        root / "flights",
        TRUTH,
        [
            (80, 15, "success", "", True),
            (60, 10, "success", "", True),
            (30, 5, "success", "", True),
            (30, 10, "failed", "rotor saturation", False),
        ],
    )
    cases = root / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n80,15\n60,10\n60,15\n90,10\n10,15\n")
    out = root / "out"
    rc, stdout, err = cli(*["learn", manifest, "--headroom", "0.05", "--cases", cases, "--out", out, "--format",
         "json"]
    )  # fmt: skip
    assert rc == 0, err
    return manifest, out, json.loads(stdout)


def test_json_says_what_was_learned_and_predicts_the_rest(learned):
    _, _, d = learned
    q = d["learned"]
    for name in ("max_per_rotor", "thrust_curve", "com_offset_y", "command_noise"):
        assert q[name]["low"] <= q[name]["mean"] <= q[name]["high"], name
    assert q["max_per_rotor"]["low"] <= TRUTH.t_max <= q["max_per_rotor"]["high"]
    assert q["com_offset_y"]["low"] <= TRUTH.com_offset <= q["com_offset_y"]["high"]
    # remaining cases only, in the order given; the one outside the domain says so
    got = [(p["beta_deg"], p["phi_deg"]) for p in d["predictions"]]
    assert got == [(60.0, 15.0), (90.0, 10.0), (10.0, 15.0)]
    assert d["predictions"][2]["p_failure"] is None
    # per flown window and rotor: measured against predicted
    fits = d["fits"]
    assert {f["kind"] for f in fits} == {"hover", "contact"}
    assert len(fits) == 4 * sum(len(f["windows"]) for f in d["flights"])
    assert all(abs(f["measured"] - f["predicted"]) < 0.02 for f in fits)
    assert "given" in d["headroom"]["method"] and d["seconds"] > 0


def test_files_load_back(learned):
    _, out, d = learned
    p = load_platform(out / "learned.toml")
    assert p.t_max == pytest.approx(d["learned"]["max_per_rotor"]["mean"])
    assert p.thrust_curve.k == pytest.approx(d["learned"]["thrust_curve"]["mean"])
    u = load_uncertainty(out / "learned-uncertainty.toml")
    assert u.get("thrust_scale").p("mean") == pytest.approx(1.0)
    assert (out / "learn.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "learn.json").read_text())["learned"] == d["learned"]


def test_the_table(learned, cli):
    manifest, _, _ = learned
    rc, out, err = cli(*["learn", manifest, "--headroom", "0.05", "--cases", "paper"])
    assert rc == 0, err
    for words in (
        "max_per_rotor",
        "thrust_curve",
        "com_offset_y",
        "Predictions",
        "update time",
        "measured / predicted",
        "rotor saturation",
    ):
        assert words in out, words


def test_plan_holds_back_what_the_learned_vehicle_would_not_hold(learned, cli):
    _, out, _ = learned
    rc, text, err = cli(*["plan", "--learned", out, "--format", "json"])
    assert rc == 0, err
    d = json.loads(text)
    pred = {(p["beta_deg"], p["phi_deg"]): p["p_failure"] for p in d["predicted"]}
    held = [c for c in d["cases"] if c["outcome"] == "not_run_predicted"]
    assert held, "the learned ceiling (85 %) rules out cases the belief would run"
    for c in held:
        assert pred[(c["beta_deg"], c["phi_deg"])] > 0.05 and c["order"] is None
    for c in d["cases"]:
        if c["status"] == "to run":
            assert pred[(c["beta_deg"], c["phi_deg"])] <= 0.05
    # the order of what is run is the paper's: held-back cases leave gaps, nothing moves
    rc, plain, _ = cli(*["plan", "--format", "json"])
    base = {(c["beta_deg"], c["phi_deg"]): c["order"] for c in json.loads(plain)["cases"]}
    for c in d["cases"]:
        if c["status"] == "to run":
            assert c["order"] == base[(c["beta_deg"], c["phi_deg"])]
    # a higher limit runs more
    rc, text2, _ = cli(*["plan", "--learned", out, "--max-risk", "1", "--format", "json"])
    assert not [c for c in json.loads(text2)["cases"] if c["outcome"] == "not_run_predicted"]


def test_a_campaign_folder_is_read(tmp_path):
    root = tmp_path / "camp"
    root.mkdir()
    (root / "campaign.csv").write_text(
        "beta_deg,phi_deg,zone,risk,order,status,outcome,note\n"
        "80,15,safe,,1,done: success,success,\n"
        "60,15,critical,0.58,2,done: failed,failed,rotor saturation (rotors 2 (out))\n"
        "30,10,critical,0.85,,not run: campaign stopped,not_run_stopped,\n"
    )
    ls.write_flight(root / "case-01_beta80_phi15", TRUTH, 80, 15)
    fl = read_flights(root)
    assert [(f.beta_deg, f.phi_deg, f.outcome.value) for f in fl] == [
        (80.0, 15.0, "success"),
        (60.0, 15.0, "failed"),
    ]
    assert fl[0].logs is not None and fl[0].logs.motors.name == "motors.csv"
    assert fl[1].logs is None and fl[1].saturation is True


@pytest.mark.parametrize(
    "args, words",
    [
        (["--headroom", "lots"], "--headroom"),
        (["--samples", "0"], "--samples"),
        (["--seed", "-1"], "seed"),
    ],
)
def test_bad_options_are_one_line(learned, args, words, cli):
    manifest, _, _ = learned
    rc, out, err = cli(*["learn", manifest, *args])
    assert rc == 2 and out == ""
    assert err.startswith("pushsafe learn: error: ") and words in err
    assert len(err.strip().splitlines()) == 1


def test_bad_inputs_write_nothing(tmp_path, learned, cli):
    manifest, _, _ = learned
    out = tmp_path / "never"
    prior = tmp_path / "prior.toml"
    prior.write_text('[thrust_curve]\ndist = "uniform"\nlow = 0.8\nhigh = 0.2\n')
    for args, words in (
        ([tmp_path / "missing.csv"], "no such file"),
        ([manifest, "--prior", prior], "thrust_curve"),
        ([tmp_path], "campaign.csv"),
    ):
        rc, _, err = cli(*["learn", *args, "--headroom", "0.05", "--out", out])
        assert rc == 2 and words in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists()


def test_plan_learned_errors(tmp_path, learned, cli):
    _, out, _ = learned
    rc, _, err = cli(*["plan", "--learned", tmp_path / "nothing"])
    assert rc == 2 and "pushsafe plan: error:" in err and "learn --out" in err
    rc, _, err = cli(*["plan", "--learned", out, "--max-risk", "1.5"])
    assert rc == 2 and "--max-risk" in err


def test_the_rigs_export_is_a_manifest_without_logs(tmp_path, cli):
    f = tmp_path / "outcomes.csv"
    f.write_text(
        "beta_deg,phi_deg,outcome,f_measured_n,note,recorded_at\n"
        "80,15,success,6.1,,2026-01-01T10:00:00\n"
        "-60,-15,failed,,rotor saturation seen,2026-01-01T10:05:00\n"
    )
    fl = read_flights(f)
    assert [(x.beta_deg, x.phi_deg, x.side) for x in fl] == [(80, 15, 1.0), (-60, -15, -1.0)]
    assert fl[1].saturation is True and all(x.logs is None for x in fl)
    f.write_text("beta_deg,phi_deg,outcome\n60,15,maybe\n")
    rc, _, err = cli(*["learn", f, "--headroom", "0.05"])
    assert rc == 2 and "outcome = 'maybe'" in err


def test_a_campaign_folder_predicts_its_own_cases_unless_told(tmp_path, cli):
    """The remaining cases of a campaign folder are its campaign.csv's, not the paper's 15."""
    root = tmp_path / "camp"
    root.mkdir()
    (root / "campaign.csv").write_text(
        "beta_deg,phi_deg,zone,risk,order,status,outcome,note\n"
        "80,15,safe,,1,done: success,success,\n"
        "70,12,safe,,2,to run,to_run,\n"
        "45,9,critical,0.6,3,to run,to_run,\n"
    )
    ls.write_flight(root / "case-01_beta80_phi15", TRUTH, 80, 15)
    common = ["learn", root, "--headroom", "0.05", "--format", "json"]
    rc, out, err = cli(*common)
    assert rc == 0, err
    assert [(p["beta_deg"], p["phi_deg"]) for p in json.loads(out)["predictions"]] == [
        (70.0, 12.0),
        (45.0, 9.0),
    ]
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n60,10\n80,15\n")
    rc, out, err = cli(*common, "--cases", cases)
    assert rc == 0, err
    assert [(p["beta_deg"], p["phi_deg"]) for p in json.loads(out)["predictions"]] == [(60.0, 10.0)]


def test_plan_refuses_a_folder_learned_for_another_vehicle(learned, one_line_error):
    """F11: a folder learned on the paper's quadrotor does not judge a hexarotor's plan."""
    _, out, _ = learned
    hexa = REPO / "examples" / "hexarotor.toml"
    line = one_line_error(
        ["plan", "--learned", out, "--platform", hexa], "--learned", "6 rotors", "4 rotors"
    )
    assert "learn again with this --platform" in line


def test_max_risk_without_learned_says_it_does_not_act(one_line_error):
    one_line_error(["plan", "--max-risk", "0.1"], "--max-risk", "acts only with --learned")
