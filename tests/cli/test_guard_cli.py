"""--guard and --explore on the command line: outputs, files, refusals (issue 23)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

pytest.importorskip("mujoco", reason="the simulator extra (pushsafe[sim]) is not installed")

from pushsafe.cli import main  # noqa: E402
from pushsafe.guard import LEVEL_CAP  # noqa: E402

PRESET = Path(__file__).resolve().parents[2] / "src/pushsafe/presets/x500-paper.toml"


def _weak(tmp_path: Path, scale=0.78, curve=0.3) -> Path:
    """The paper's platform file with another ceiling and curve: a truth."""
    lines = []
    for line in PRESET.read_text().splitlines():
        if line.startswith("max_per_rotor"):
            line = f"max_per_rotor = {8.8 * scale:.4f}"
        elif line.startswith("curve"):
            line = f"curve = {curve}"
        elif line.startswith("hover_ratio"):
            continue
        lines.append(line)
    p = tmp_path / "truth.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


def test_simulate_guarded_aborts_and_says_where(tmp_path, capsys):
    out = tmp_path / "ep"
    rc = main(["simulate", "--beta", "60", "--phi", "15", "--guard", "0.8", "--out", str(out),
               "--no-render", "--format", "json"])  # fmt: skip
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["outcome"] == "aborted" and not d["success"]
    assert 0 < d["details"]["aborted_at_phi_deg"] < 15
    assert d["details"]["guard_level"] == 0.8 and d["details"]["abort_command"] > 0.8
    assert "0.8" in d["guard"] and "Hz" in d["guard"]
    saved = json.loads((out / "episode.json").read_text())
    assert saved["outcome"] == "aborted"


def test_simulate_guard_off_is_the_papers_procedure(capsys):
    assert main(["simulate", "--beta", "60", "--phi", "15", "--format", "json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(["simulate", "--beta", "60", "--phi", "15", "--guard", "off", "--format",
                 "json"]) == 0  # fmt: skip
    off = json.loads(capsys.readouterr().out)
    assert "guard_level" not in off["details"]
    for k in ("outcome", "f_e_measured", "roll_measured_deg", "rotor_thrust_measured"):
        assert off[k] == plain[k]


@pytest.mark.parametrize(
    "cmd,value,needle",
    [
        ("simulate", "1.2", "in (0, 1)"),
        ("simulate", "often", "off, auto or a level"),
        ("campaign", "0", "in (0, 1)"),
    ],
)
def test_a_bad_guard_is_one_line_exit_2(tmp_path, capsys, cmd, value, needle):
    out = tmp_path / "never"
    args = ["--beta", "60", "--phi", "15"] if cmd == "simulate" else ["--cases", "paper"]
    rc = main([cmd, *args, "--guard", value, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "--guard" in err and needle in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_explore_needs_learning_and_a_guard(tmp_path, capsys):
    truth = _weak(tmp_path)
    for extra in ([], ["--truth", str(truth), "--learn"], ["--truth", str(truth), "--guard",
                                                           "auto"]):  # fmt: skip
        rc = main(["campaign", "--explore", *extra, "--out", str(tmp_path / "c")])
        err = capsys.readouterr().err
        assert rc == 2 and "--explore" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "c").exists()


def test_campaign_guarded_writes_levels_and_aborts(tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n90,5\n30,10\n")
    out = tmp_path / "c"
    rc = main(["campaign", "--cases", str(cases), "--guard", "0.9", "--out", str(out),
               "--no-render", "--format", "json"])  # fmt: skip
    assert rc == 0
    rows = list(csv.DictReader((out / "campaign.csv").open()))
    flown = [r for r in rows if r["status"].startswith("done")]
    assert len(flown) == 2 and all(r["guard_level"] == "0.900" for r in flown)
    ab = [r for r in flown if r["outcome"] == "aborted"]
    assert ab, "the paper's vehicle reaches 0.9 at (30, 10)"
    for r in ab:
        assert 0 <= float(r["aborted_at_phi_deg"]) < float(r["phi_deg"])
        assert "aborted at roll" in r["note"]
    d = json.loads(capsys.readouterr().out)
    assert {c["guard_level"] for c in d["cases"] if c["order"]} == {0.9}


@pytest.mark.slow
def test_the_78_percent_vehicle_with_the_guard_flies_what_it_holds(tmp_path, capsys):
    """Issue 23's vehicle: (60, 10) and (30, 5) flown, succeeded or aborted; (60, 15) never fails."""
    out = tmp_path / "c"
    rc = main(["campaign", "--truth", str(_weak(tmp_path)), "--learn", "--guard", "auto",
               "--out", str(out), "--no-render", "--format", "json"])  # fmt: skip
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    rows = {(c["beta_deg"], c["phi_deg"]): c for c in d["cases"]}
    assert all(c["outcome"] != "failed" for c in d["cases"])
    assert all(c["guard_level"] is None or c["guard_level"] <= LEVEL_CAP for c in d["cases"])
    for case in ((60, 10), (30, 5)):
        assert rows[case]["flown"] and rows[case]["outcome"] in ("success", "aborted"), rows[case]
    assert rows[(60, 15)]["outcome"] in (None, "aborted")
    for c in d["cases"]:
        if c["outcome"] == "aborted":
            assert c["aborted_at_phi_deg"] is not None


def test_the_docs_guard_example_is_what_the_command_prints(capsys):
    doc = (Path(__file__).resolve().parents[2] / "docs/simulation.md").read_text()
    start = doc.index("$ pushsafe simulate --beta 60 --phi 15 --guard 0.8\n")
    block = doc[start:].split("```", 1)[0].splitlines()[1:]
    assert main(["simulate", "--beta", "60", "--phi", "15", "--guard", "0.8"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert block and all(line in printed for line in block if line.strip()), block


def test_plan_guard_writes_the_abort_level(tmp_path, capsys):
    out = tmp_path / "plan.csv"
    assert main(["plan", "--guard", "0.9", "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    for r in rows:
        assert r["guard_level"] == ("0.900" if r["status"] == "to run" else "")
        assert r["ramp_deg_s"] == "6"
    assert "abort >" in capsys.readouterr().out
