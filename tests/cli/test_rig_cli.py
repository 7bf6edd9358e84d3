"""The ``rig`` command refuses what it cannot serve: one line, exit code 2, nothing listening."""

from __future__ import annotations

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")

from pushsafe.cli import main  # noqa: E402
from pushsafe.planning import Case  # noqa: E402
from pushsafe.platform import load_platform  # noqa: E402
from pushsafe.rig import open_console  # noqa: E402
from pushsafe.zones import ModelZones  # noqa: E402


def test_cli_refusals_are_one_line_exit_2(tmp_path, capsys):
    db = tmp_path / "c.sqlite"
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n30,5\n")
    assert main(["rig", "--db", str(db), "--host", "0.0.0.0"]) == 2
    for argv in (
        ["rig", "--db", str(db), "--port", "70000"],
        ["rig", "--db", str(db), "--cases", str(tmp_path / "missing.csv")],
    ):
        assert main(argv) == 2
    c = open_console(load_platform(), [Case(30, 5)], ModelZones(load_platform()), db, port=0)
    c.store.close()
    c.sock.close()
    assert main(["rig", "--db", str(db), "--port", "0"]) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln]
    assert len(lines) == 4 and all(ln.startswith("pushsafe") for ln in lines)
    assert "Traceback" not in err and "other cases" in lines[-1]


def test_learning_options_are_checked_before_anything_listens(tmp_path, capsys):
    db = tmp_path / "c.sqlite"
    for extra, named in (
        (["--headroom", "lots"], "headroom"),
        (["--headroom", "0.9"], "headroom"),
        (["--headroom", "0.05", "--max-risk", "2"], "max-risk"),
        (["--guard", "1.5"], "--guard: 1.5: a level is a normalised motor command in (0, 1)"),
        (["--guard", "lots"], "--guard: 'lots': allowed: off, auto or a level in (0, 1)"),
        (["--guard", "0"], "--guard"),
    ):
        assert main(["rig", "--db", str(db), "--port", "0", *extra]) == 2
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln]
        assert len(lines) == 1 and lines[0].startswith("pushsafe rig: error:"), err
        assert named in lines[0] and "Traceback" not in err
    assert not db.exists()  # nothing made
