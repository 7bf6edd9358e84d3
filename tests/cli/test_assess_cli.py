"""The assessment commands (assess, point, zones, plan): output shapes, exit codes, bad input."""

from __future__ import annotations

import csv
import json
import os

import pytest


def test_assess_writes_everything(tmp_path, cli):
    out_dir = tmp_path / "res"
    code, out, err = cli("assess", "--out", str(out_dir))
    assert code == 0, err
    assert "Table 1" in out and "does not follow" in out
    assert "Plan of the paper's cases" in out
    names = {p.name for p in out_dir.iterdir()}
    for stem in ("fig_fe", "fig_zones", "fig_evaluation", "fig_envelope"):
        assert {f"{stem}.png", f"{stem}.svg"} <= names
    assert {"zones.json", "zones.csv", "plan.csv"} <= names
    doc = json.loads((out_dir / "zones.json").read_text())
    assert [z["beta_deg"] for z in doc["zones"]] == [10, 30, 60, 80, 90]
    plan_rows = list(csv.DictReader((out_dir / "plan.csv").read_text().splitlines()))
    assert len(plan_rows) == 15


def test_assess_other_platform_has_no_table1(tmp_path, cli):
    p = tmp_path / "p.toml"
    p.write_text(
        "[vehicle]\nmass = 1.5\nlever_arm = 0.2\n[manipulator]\nmass = 0.05\nb1 = 0.1\nb2 = 0.4\n"
        "[thrust]\nhover_ratio = 0.5\n"
    )
    code, out, err = cli(
        "assess", "--platform", str(p), "--out", str(tmp_path / "o"), "--no-figures"
    )
    assert code == 0, err
    assert "Table 1 safe" not in out


def test_point_table_and_json(cli):
    code, out, _ = cli("point", "--beta", "60", "--phi", "15")
    assert code == 0 and "f_e" in out and "rotor 1 (in)" in out and "zone: critical" in out
    code, out, _ = cli(
        "point", "--beta", "-60", "--phi", "-15", "--format", "json", "--model", "paper"
    )
    doc = json.loads(out)
    assert doc["model"] == "paper"
    # the zone the rotor shares it printed call for (every rotor checked, eta 0.7, T_min 0)
    shares = doc["rotor_share_of_t_max"]
    want = "failure" if max(shares) > 1 or min(shares) < 0 else None
    want = want or ("critical" if max(shares) > 0.7 else "safe")
    assert doc["zone"] == want
    code, out, _ = cli("point", "--beta", "60", "--phi", "15", "--format", "json")
    assert json.loads(out)["zone"] == "critical"  # the table above, in JSON
    assert len(doc["rotor_thrust"]) == 4
    assert sum(doc["rotor_thrust"]) == pytest.approx(doc["t_sum"])
    assert doc["rotor_share_of_t_max"][0] == pytest.approx(doc["rotor_thrust"][0] / doc["t_max"])


def test_zones_json_shape_and_tiling(cli):
    code, out, _ = cli("zones", "--beta", "10,45.5,90", "--format", "json", "--rotors", "outer")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"platform", "eta", "model", "rotors", "zones"}
    assert doc["rotors"] == "outer" and doc["model"] == "consistent" and doc["eta"] == 0.7
    for z in doc["zones"]:
        assert set(z) == {"beta_deg", "safe", "critical", "failure"}
        ivs = sorted(z["safe"] + z["critical"] + z["failure"])
        assert ivs[0][0] == 0 and ivs[-1][1] == pytest.approx(z["beta_deg"])
        for a, b in zip(ivs, ivs[1:], strict=False):
            assert a[1] == b[0]


def test_zones_csv_and_table(cli):
    code, out, _ = cli("zones", "--beta", "60", "--format", "csv")
    rows = list(csv.DictReader(out.splitlines()))
    assert code == 0 and [r["zone"] for r in rows] == ["safe", "critical", "failure"]
    code, out, _ = cli("zones", "--beta", "60,80")
    assert code == 0 and "beta0" in out


def test_plan_with_table1_and_outcomes(tmp_path, cli):
    o = tmp_path / "o.csv"
    o.write_text("beta_deg,phi_deg,outcome\n60,15,failed\n")
    out_file = tmp_path / "plan.json"
    code, out, err = cli(
        "plan",
        "--zones",
        "paper",
        "--outcomes",
        str(o),
        "--format",
        "json",
        "--out",
        str(out_file),
    )
    assert code == 0, err
    doc = json.loads(out)
    assert json.loads(out_file.read_text()) == doc
    by = {(c["beta_deg"], c["phi_deg"]): c for c in doc["cases"]}
    assert by[(30, 10)]["outcome"] == "not_run_stopped"
    assert by[(60, 15)]["status"] == "done: failed"
    code, out, _ = cli("plan", "--format", "csv")
    assert code == 0 and out.startswith("beta_deg,phi_deg,zone,risk,order,status")


@pytest.mark.parametrize(
    "argv",
    [
        ["point", "--beta", "60", "--phi", "60"],
        ["point", "--beta", "0", "--phi", "0"],
        ["point", "--beta", "60", "--phi", "abc"],
        ["point", "--beta", "60"],
        ["point", "--beta", "60", "--phi", "10", "--eta", "0.95"],
        ["point", "--beta", "60", "--phi", "10", "--platform", "nowhere.toml"],
        ["zones", "--beta", "60,x"],
        ["zones", "--beta", "120"],
        ["zones", "--beta", "60", "--format", "xml"],
        ["plan", "--cases", "missing.csv"],
        ["plan", "--zones", "missing.csv"],
        ["plan", "--outcomes", "missing.csv"],
        ["assess", "--eta", "0"],
        ["assess", "--rotors", "inner"],
        ["nosuchcommand"],
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, monkeypatch, cli, argv):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(*argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "error" in lines[0]
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_bad_platform_file_names_the_key(tmp_path, cli):
    p = tmp_path / "bad.toml"
    p.write_text(
        "[vehicle]\nmass = -1\nlever_arm = 0.2\n[manipulator]\nmass = 0\nb1 = 0\nb2 = 0.4\n[thrust]\nmax_per_rotor = 9\n"
    )
    code, _, err = cli("point", "--beta", "60", "--phi", "5", "--platform", str(p))
    assert (
        code == 2 and "vehicle.mass" in err and "kg" in err and len(err.strip().splitlines()) == 1
    )


def test_bare_commands_print_their_help(cli):
    code, out, err = cli()
    assert code == 0 and out.startswith("Usage: pushsafe") and err == ""
    code, out, _ = cli("identify")
    assert code == 0 and "hover" in out


def test_help_and_version(cli):
    code, out, _ = cli("--help")
    assert code == 0 and "assess" in out
    commands = out.split("Commands:", 1)[1]
    assert "..." not in commands  # each command's first sentence whole, not cut
    code, out, _ = cli("--version")
    assert code == 0 and "pushsafe" in out


# -- inputs the standard library refuses: one line naming the input, exit 2 ----------------------
@pytest.mark.parametrize(
    ("argv", "suffix"),
    [(["assess", "--no-figures"], ""), (["plan"], ".csv"), (["plan", "--format", "json"], ".json")],
)
def test_an_out_name_too_long_for_the_file_system(
    tmp_path, monkeypatch, one_line_error, argv, suffix
):
    monkeypatch.chdir(tmp_path)
    line = one_line_error([*argv, "--out", "n" * 300 + suffix])
    assert "--out" in line and f"a name of {300 + len(suffix)} bytes" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("option", "columns"),
    [
        ("--cases", "beta_deg,phi_deg,outcome"),
        ("--outcomes", "beta_deg,phi_deg,outcome"),
        ("--zones", "beta_deg,safe_from_deg,safe_to_deg,critical_from_deg,critical_to_deg"),
    ],
)
def test_a_csv_field_over_128_kib(tmp_path, one_line_error, option, columns):
    p = tmp_path / "big.csv"
    n = columns.count(",")
    p.write_text(f"{columns}\n60{',5' * n}\n60,{'1' * 140_000}{',9' * (n - 1)}\n")
    line = one_line_error(["plan", option, str(p)])
    assert str(p) in line and "data row 2: a field is longer than 128 KiB" in line


def test_a_wrench_csv_field_over_128_kib(tmp_path, one_line_error):
    pytest.importorskip("rosbags", reason="the logs extra (pushsafe[logs])")
    w = tmp_path / "w.csv"
    w.write_text("time_s,fx,fy,fz\n0,0,0,1\n0.1,0,0," + "1" * 140_000 + "\n")
    a = tmp_path / "a.csv"
    a.write_text("time_s,qw,qx,qy,qz\n0,1,0,0,0\n0.1,1,0,0,0\n")
    line = one_line_error(["validate", "--wrench", str(w), "--attitude", str(a), "--beta", "60"])
    assert str(w) in line and "longer than 128 KiB" in line


def test_a_deeply_nested_platform_file(tmp_path, one_line_error):
    p = tmp_path / "deep.toml"
    p.write_text("name = 'x'\nrotors = " + "[" * 100_000 + "]" * 100_000 + "\n")
    line = one_line_error(["assess", "--platform", str(p), "--out", str(tmp_path / "o")])
    assert str(p) in line and "nested too deeply" in line
    assert not (tmp_path / "o").exists()


def _pushsafe(*argv, **kw):
    import subprocess
    import sys

    return subprocess.Popen(
        [sys.executable, "-m", "pushsafe", *argv], stderr=subprocess.PIPE, text=True, **kw
    )


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full on this system")
def test_stdout_on_a_full_disk_is_one_line_exit_2():
    with open("/dev/full", "w") as full:
        proc = _pushsafe("point", "--beta", "60", "--phi", "5", stdout=full)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    assert err.strip() == (
        "pushsafe point: error: cannot write the output: No space left on device"
    )


def test_a_reader_that_goes_away_is_quiet():
    """`pushsafe point ... | head -0`: no traceback, no message, exit 1 (the reader left)."""
    import subprocess

    proc = _pushsafe("point", "--beta", "60", "--phi", "5", stdout=subprocess.PIPE)
    proc.stdout.close()  # gone before the first line is written
    _, err = proc.communicate(timeout=120)
    assert err == "" and proc.returncode == 1
