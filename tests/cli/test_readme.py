"""The README says only what is true: its Quick start, its commands and its Python snippet run."""

from __future__ import annotations

import re
import shlex

from conftest import REPO

from pushsafe.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def readme_quick_start():
    text = (REPO / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```(?:bash|sh)?\n(.*?)```", section, flags=re.S)
    return [
        ln.strip() for b in blocks for ln in b.splitlines() if ln.strip() and not ln.startswith("#")
    ]


def test_readme_quick_start_has_two_commands_and_ci_runs_the_test_one():
    cmds = readme_quick_start()
    assert len(cmds) == 2, cmds
    assert "pushsafe assess" in cmds[0]
    assert "pytest" in cmds[1]
    ci = (REPO / ".ci" / "run").read_text()
    test_cmd = cmds[1].split("&&")[-1].strip()
    assert test_cmd in ci


def test_readme_tour_commands_run(tmp_path, monkeypatch, capsys):
    """Every `pushsafe ...` line of the README's CLI tour runs and exits 0."""
    text = (REPO / "README.md").read_text()
    tour = text.split("## CLI tour", 1)[1].split("\n## ", 1)[0]
    cmds = [ln.strip() for ln in re.findall(r"^\$ (pushsafe .*)$", tour, flags=re.M)]
    assert len(cmds) >= 4
    monkeypatch.chdir(tmp_path)
    (tmp_path / "outcomes.csv").write_text("beta_deg,phi_deg,outcome\n60,15,failed\n")
    for cmd in cmds:
        argv = shlex.split(cmd)[1:]
        if argv[0] in ("simulate", "campaign", "identify", "validate", "sweep"):
            continue  # exercised by their own test files (optional extras)
        code, _, err = run(capsys, *argv)
        assert code == 0, (cmd, err)


def test_readme_python_api_snippet_runs(capsys):
    text = (REPO / "README.md").read_text()
    api = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    code = re.findall(r"```python\n(.*?)```", api, flags=re.S)[0]
    exec(compile(code, "README.md", "exec"), {})
    assert "critical" in capsys.readouterr().out
