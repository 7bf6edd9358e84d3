"""The README says only what is true: its Quick start, its commands and its Python snippet run."""

from __future__ import annotations

import csv
import re
import shlex
import shutil
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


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


def shown_commands(path) -> list[str]:
    """Every ``pushsafe ...`` command a Markdown file shows (``$ pushsafe`` or a code line)."""
    text = (REPO / path).read_text()
    cmds = []
    for block in re.findall(r"```[a-z]*\n(.*?)```", text, flags=re.S):
        for ln in block.splitlines():
            ln = ln.strip().removeprefix("$ ")
            ln = re.split(r"\s+#\s", ln, maxsplit=1)[0].strip()
            # a synopsis ("[--g 9.81]", "(A | B)", "LOG.ulg --mass M") is not a command
            synopsis = any(c in ln for c in "[(|") or "..." in ln or re.search(r" [A-Z]\b", ln)
            if ln.startswith("pushsafe ") and not synopsis:
                cmds.append(ln)
    return cmds


DOCS = ["README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))]
#: Commands that run in a few seconds: the test runs them and wants exit code 0.
QUICK = ("assess", "point", "zones", "plan", "design")


def _parse(argv: list[str]) -> None:
    """Resolve ``argv`` down to its command and parse every option (types, choices, names)."""
    import click

    from pushsafe.cli import cli

    def rest(ctx):
        with warnings.catch_warnings():  # click 8.2 deprecates protected_args (9.0: in args)
            warnings.simplefilter("ignore", DeprecationWarning)
            return [*ctx.protected_args, *ctx.args]

    ctx = cli.make_context("pushsafe", list(argv))
    cmd: click.Command = cli
    args = rest(ctx)
    while isinstance(cmd, click.Group):
        name, cmd, args = cmd.resolve_command(ctx, args)
        ctx = cmd.make_context(name, args, parent=ctx)
        args = rest(ctx)


def _placeholders(cmds: list[str], where) -> None:
    """Empty stand-ins for the files the docs name (``flight.ulg``, ``my.toml``, ...)."""
    for cmd in cmds:
        for word in shlex.split(cmd):
            if re.fullmatch(r"[\w./-]+\.(ulg|bag|mcap|csv|toml|sqlite)", word) and "/" not in word:
                p = where / word
                if not p.exists():
                    p.write_text("beta_deg,phi_deg\n60,10\n" if word.endswith(".csv") else "")


def test_every_command_the_docs_show_parses(tmp_path, monkeypatch):
    """Each command in the README and docs/ names only options that exist, with valid values."""
    monkeypatch.chdir(tmp_path)
    cmds = [c for d in DOCS for c in shown_commands(d)]
    assert len(cmds) >= 20
    _placeholders(cmds, tmp_path)
    for cmd in cmds:
        argv = shlex.split(cmd)[1:]
        try:
            _parse(argv)
        except Exception as exc:  # noqa: BLE001 - any parse error is the finding
            raise AssertionError(f"{cmd}: {type(exc).__name__}: {exc}") from None


def test_the_readme_quick_commands_run(tmp_path, monkeypatch, cli):
    """Every assess/point/zones/plan/design command of the README runs and exits 0.

    From a folder holding the repository's examples/ (the files the README names), as a
    user's clone does.
    """
    shutil.copytree(REPO / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    cmds = [c for c in shown_commands("README.md") if shlex.split(c)[1] in QUICK]
    assert len(cmds) >= 8
    for cmd in cmds:
        code, _, err = cli(*shlex.split(cmd)[1:])
        assert code == 0, (cmd, err)
    # the README's images of the model are what `pushsafe assess --out pushsafe-out` draws today
    assert "pushsafe assess --out pushsafe-out" in cmds
    from matplotlib.image import imread

    for shown, drawn in (("zones.png", "fig_zones.png"), ("envelope.png", "fig_envelope.png")):
        a = imread(REPO / "docs" / "img" / shown)
        b = imread(tmp_path / "pushsafe-out" / drawn)
        assert a.shape == b.shape, (shown, a.shape, b.shape)
        assert abs(a - b).mean() < 0.01, shown  # fonts may differ by machine; a layout may not


def test_the_readme_plan_outcomes_example_uses_the_shipped_file(tmp_path, monkeypatch, cli):
    """`plan --outcomes examples/outcomes.csv`: the file exists and gives the paper's campaign."""
    cmds = [c for c in shown_commands("README.md") if "--outcomes" in c and " plan " in f" {c}"]
    assert cmds, "the README shows no plan --outcomes example"
    shutil.copytree(REPO / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    for cmd in cmds:
        argv = shlex.split(cmd)[1:]
        assert argv[argv.index("--outcomes") + 1] == "examples/outcomes.csv"
        code, out, err = cli(*argv)
        assert code == 0, (cmd, err)
        rows = list(csv.DictReader(out.splitlines()))
        assert sum(r["status"].startswith("done") for r in rows) == 10
        stopped = [(r["beta_deg"], r["phi_deg"]) for r in rows if r["outcome"] == "not_run_stopped"]
        assert stopped == [("30", "10")]


def test_readme_python_api_snippet_runs(capsys):
    text = (REPO / "README.md").read_text()
    api = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    code = re.findall(r"```python\n(.*?)```", api, flags=re.S)[0]
    exec(compile(code, "README.md", "exec"), {})
    assert "critical" in capsys.readouterr().out


def _ci_browser(tmp_path, chromium: str, **env):
    """Run .ci/browser with no apt-get in reach (nothing is installed by this test)."""
    import os
    import subprocess

    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    if not (bin_dir / "id").exists():
        (bin_dir / "id").symlink_to(shutil.which("id"))
    env = {"PATH": str(bin_dir), "PUSHSAFE_CHROMIUM": chromium, **env}
    bash = shutil.which("bash") or "/bin/bash"
    res = subprocess.run(
        [bash, str(REPO / ".ci" / "browser")], env=env, capture_output=True, text=True, timeout=60
    )
    assert os.access(REPO / ".ci" / "browser", os.X_OK)
    return res.returncode, res.stderr.strip()


def test_ci_fails_without_chromium_and_a_user_is_told_the_browser_tests_skip(tmp_path):
    ci = (REPO / ".ci" / "run").read_text()
    assert ".ci/browser" in ci.split("python -m pytest")[0]  # checked before the suite runs
    missing = str(tmp_path / "no-chromium")
    code, err = _ci_browser(tmp_path, missing, CI="true")
    assert code == 1 and "in CI the browser tests must run" in err and len(err.splitlines()) == 1
    code, err = _ci_browser(tmp_path, missing)
    assert code == 0 and "will skip" in err
    fake = tmp_path / "chromium"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    assert _ci_browser(tmp_path, str(fake), CI="true") == (0, "")
