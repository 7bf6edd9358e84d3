"""Messages name what the user can type: the command's options, not the library's parameters.

The library names a switch as its parameter (``force=True``, ``allow_damaged=True``), in a
clause of its own; the command line names it by its flag (``--force``, ``--allow-damaged``),
and leaves the clause out in a command that has no such flag (``pushsafe.cli.with_switches``).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import click
import pytest

from pushsafe.cli import cli as root
from pushsafe.errors import PushsafeError

SRC = Path(__file__).resolve().parents[2] / "src" / "pushsafe"


def flag_options():
    """``(command path, option)`` for every on/off flag of every command."""
    out = []

    def walk(cmd, path):
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk(sub, [*path, name])
            return
        for p in cmd.params:
            if isinstance(p, click.Option) and p.is_flag and p.name != "help":
                out.append((" ".join(path), p))

    walk(root, [])
    return out


def test_no_message_names_a_flag_s_parameter_bare():
    """A message (the text of a ``raise``) names a flag's parameter only as ``name=True``."""
    names = {p.name for _, p in flag_options() if "_" in p.name}
    assert {"allow_damaged", "no_render"} <= names
    found = []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if not isinstance(node, ast.Raise) or node.exc is None:
                continue
            text = " ".join(
                c.value
                for c in ast.walk(node.exc)
                if isinstance(c, ast.Constant) and isinstance(c.value, str)
            )
            for name in names:
                for m in re.finditer(rf"\b{name}\b(=True)?", text):
                    if not m.group(1):
                        found.append(f"{path.relative_to(SRC)}:{node.lineno}: {name}")
    assert not found, found


def test_an_existing_out_file_names_force(tmp_path, cli, one_line):
    pytest.importorskip("pyulog")
    from logsynth import EVENTS, NO_LOGS

    if not EVENTS.is_file():
        pytest.skip(NO_LOGS)
    out = tmp_path / "p.toml"
    out.write_text("old")
    code, _, err = cli("identify", "geometry", EVENTS, "--out", out)
    line = one_line(err)
    assert code == 2 and "already exists; --force replaces it" in line, line
    assert "force=True" not in line and "set force" not in line
    assert out.read_text() == "old"
    # the library speaks its parameter
    from pushsafe.logs.geometry import identify_geometry

    with pytest.raises(PushsafeError, match=r"already exists; force=True replaces it"):
        identify_geometry(EVENTS, out=out)


@pytest.fixture
def cut_ulog(tmp_path):
    pytest.importorskip("pyulog")
    from logsynth import EVENTS, NO_LOGS

    if not EVENTS.is_file():
        pytest.skip(NO_LOGS)
    cut = tmp_path / "cut.ulg"
    data = EVENTS.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    return cut


@pytest.mark.parametrize("command", ["hover", "geometry", "validate"])
def test_a_damaged_log_names_allow_damaged_where_the_command_has_it(
    tmp_path, cut_ulog, command, cli, one_line
):
    w = tmp_path / "w.csv"
    w.write_text("time_s,fx,fy,fz\n0,0,0,0\n1,0,0,0\n")
    args = {
        "hover": ["identify", "hover", cut_ulog, "--mass", "2"],
        "geometry": ["identify", "geometry", cut_ulog],
        "validate": ["validate", "--ulog", cut_ulog, "--wrench", w, "--beta", "60"],
    }[command]
    code, _, err = cli(*args)
    line = one_line(err)
    assert code == 2 and "truncated or damaged; --allow-damaged reads what could be read" in line
    assert "allow_damaged" not in line


def test_a_damaged_log_offers_no_flag_a_command_lacks(tmp_path, cut_ulog, cli, one_line):
    """``learn`` has no --allow-damaged: its refusal does not offer one."""
    assert "allow_damaged" not in {p.name for c, p in flag_options() if c == "learn"}
    wrench = tmp_path / "wrench.csv"
    wrench.write_text("time_s,fx,fy,fz\n0,0,0,0\n1,0,0,0\n")
    manifest = tmp_path / "flights.csv"
    manifest.write_text(f"beta_deg,phi_deg,outcome,logs\n60,10,success,{cut_ulog};{wrench}\n")
    code, _, err = cli("learn", manifest)
    line = one_line(err)
    assert code == 2 and "truncated or damaged" in line, line
    assert "allow_damaged" not in line and "--allow-damaged" not in line
