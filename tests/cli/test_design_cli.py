"""The ``design`` command: JSON keys, the lock-angle table, P(failure), figure, bad input."""

from __future__ import annotations

import json

import pytest


def test_design_command_json_and_table(cli):
    code, out, err = cli("design", "--beta", "60", "--force", "4", "--format", "json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["zone"] == "safe" and doc["alpha_deg"] + doc["phi_deg"] == pytest.approx(60)
    code, out, _ = cli("design", "--beta", "30", "--force", "500")
    assert code == 0 and "zone: failure" in out and "largest critical force" in out
    code, out, _ = cli("design", "--beta", "30,60,90", "--force", "2,4,6")
    assert code == 0 and "Joint lock angle alpha0" in out and len(out.splitlines()) == 7


def test_design_command_pfail_and_figure(cli, tmp_path):
    fig = tmp_path / "env.png"
    code, out, err = cli(
        "design", "--beta", "60", "--force", "4", "--uncertainty", "default",
        "--samples", "10", "--figure", str(fig), "--format", "json",
    )  # fmt: skip
    assert code == 0, err
    p = json.loads(out)["p_failure"]
    assert p["samples"] == 10 and p["backend"] == "static" and p["uncertainty"] == "default"
    assert fig.exists() and fig.with_suffix(".svg").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["--beta", "60", "--force", "0"],
        ["--beta", "60", "--force", "-3"],
        ["--beta", "60", "--force", "abc"],
        ["--beta", "60", "--force", "nan"],
        ["--beta", "0", "--force", "3"],
        ["--beta", "60", "--force", "3", "--uncertainty", "default", "--samples", "0"],
    ],
)
def test_design_command_bad_input_is_one_line_exit_2(cli, argv):
    code, out, err = cli("design", *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("pushsafe")
