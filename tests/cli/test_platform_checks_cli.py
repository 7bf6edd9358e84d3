"""Impossible vehicles are refused by every command with one line naming the key (issue 17, item 7)."""

from __future__ import annotations

import pytest

from pushsafe.cli import main

GOOD = (
    "[vehicle]\nmass = 2.1\nlever_arm = 0.266\n"
    "[manipulator]\nmass = 0.1\nb1 = 0.113\nb2 = 0.593\n"
    "[thrust]\nmax_per_rotor = 8.8\n"
)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda t: t.replace("lever_arm = 0.266", "lever_arm = 1e-9"), "vehicle.lever_arm"),
        (lambda t: t.replace("b2 = 0.593", "b2 = 0"), "manipulator.b2"),
        (lambda t: t + "[simulation]\ninertia = [1e9, 1e9, 1e9]\n", "simulation.inertia"),
        (lambda t: t.replace("mass = 2.1", "mass = 2.1\ncom_offset = 0.3"), "vehicle.com_offset"),
    ],
)
@pytest.mark.parametrize(
    "command", [["point", "--beta", "60", "--phi", "5"], ["simulate", "--beta", "60", "--phi", "5"]]
)
def test_impossible_vehicle_is_one_line_and_exit_2(
    tmp_path, capsys, monkeypatch, edit, key, command
):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "vehicle.toml"
    path.write_text(edit(GOOD))
    code = main([*command, "--platform", str(path)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pushsafe {command[0]}: error: ")
    assert key in lines[0] and "allowed" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vehicle.toml"]  # nothing written
