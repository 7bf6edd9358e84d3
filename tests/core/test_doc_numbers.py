"""The numbers the docs quote are what the commands print today, and the pictures what they draw.

Each check runs the command the docs name, in a work folder holding the repository's
``examples/`` (as a user's clone has them), with an empty ``PUSHSAFE_CACHE_DIR`` (the control
headroom measured as a newcomer's first run measures it), and compares what the docs say with
what the command printed. The docs are never the reference: a number that drifted fails here,
and the fix is to the docs (or to this test, where the docs changed their words; then the
test says which sentence it no longer finds).

* Every ``console`` block of the README and ``docs/``: each ``$ pushsafe ...`` line is run and
  each line shown under it must appear in its output, in order, as printed, whole words (white
  space aside, so a line the docs wrap still matches; the docs may leave lines out, ``...``
  says so; timing lines are not compared). A ``$ cat FILE`` in the block makes ``FILE`` from
  the lines shown.
* The figures ``docs/simulation.md`` shows are those commands' ``scene.png`` and ``plots.png``.
* The numbers in sentences and tables: ``learn examples/outcomes.csv`` (README and
  ``docs/learning.md``), the two-flight example and the rehearsals of ``docs/learning.md``,
  the simulator-against-statics table of ``docs/simulation.md`` and the README's summary of it,
  the README's boundaries of the printed formula.

Not covered (too slow for the suite: each takes minutes): the agreement tables
(``docs/agreement.md``, 100 episodes per case), the sweep's numbers (``docs/sweep.md``) and the
reality-gap study (``benchmarks/reality_gap.py --truths 24``, about 20 minutes on two cores).
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = ["README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))]
#: Lines of an output that are timings, not results: never compared.
TIMING = re.compile(r"wall time|real time|update time|study wall")


def doc(path: str) -> str:
    return (REPO / path).read_text()


# -- the console examples ---------------------------------------------------------------------
def console_examples() -> list[dict]:
    """Every ``$ pushsafe ...`` of a ``console`` block with the output lines shown under it."""
    found = []
    for path in DOCS:
        text = doc(path)
        for block in re.finditer(r"```console\n(.*?)```", text, flags=re.S):
            first = text[: block.start()].count("\n") + 2
            files: dict[str, str] = {}
            current = None
            for i, line in enumerate(block.group(1).splitlines()):
                if line.startswith("$ "):
                    current = {"doc": path, "line": first + i, "cmd": line[2:].strip()}
                    current |= {"out": [], "files": dict(files)}
                    found.append(current)
                elif current is not None:
                    current["out"].append(line)
                if current is not None and current["cmd"].startswith("cat "):
                    files[current["cmd"].split()[1]] = "\n".join(current["out"]) + "\n"
    return [e for e in found if e["cmd"].startswith("pushsafe ") and any(e["out"])]


def shown_lines(lines: list[str]) -> list[str]:
    """The lines a block shows as output, less ``...`` and timings."""
    return [
        ln
        for ln in lines
        if ln.strip() and ln.strip() not in ("...", "\u2026") and not TIMING.search(ln)
    ]


def missing_lines(shown: list[str], printed: str) -> list[str]:
    """The shown lines not found in ``printed`` in their order, each as whole words
    (white space aside: a line the docs wrap is two lines there, one here)."""
    pos, missing = 0, []
    for line in shown:
        rx = r"(?<!\S)" + r"\s+".join(map(re.escape, line.split())) + r"(?!\S)"
        m = re.compile(rx).search(printed, pos)
        if m is None:
            missing.append(line)
        else:
            pos = m.end()
    return missing


EXAMPLES = console_examples()


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """A work folder with the repository's examples/, and an empty headroom cache."""
    d = tmp_path_factory.mktemp("docs-work")
    shutil.copytree(REPO / "examples", d / "examples")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(d)
        mp.setenv("PUSHSAFE_CACHE_DIR", str(d / "cache"))
        yield d


@pytest.fixture(scope="module")
def run(work, cli):
    """``run(command) -> what it printed`` (stdout, then stderr); each command runs once."""
    done: dict[str, tuple[int, str]] = {}

    def go(command: str, code: int = 0) -> str:
        if command not in done:
            rc, out, err = cli(*shlex.split(command)[1:])
            done[command] = (rc, out + err)
        rc, text = done[command]
        assert rc == code, f"{command}: exit code {rc}, not {code}\n{text[-3000:]}"
        return text

    return go


def test_the_docs_have_console_examples():
    assert len(EXAMPLES) >= 5
    assert any("cases.csv" in e["files"] for e in EXAMPLES)


@pytest.mark.slow
@pytest.mark.parametrize("ex", EXAMPLES, ids=lambda e: f"{e['doc']}:{e['line']}")
def test_a_console_example_prints_what_the_docs_show(ex, work, run):
    for name, content in ex["files"].items():
        (work / name).write_text(content)
    code = 2 if any("error:" in line for line in ex["out"]) else 0
    printed = run(ex["cmd"], code)
    missing = missing_lines(shown_lines(ex["out"]), printed)
    assert not missing, (
        f"{ex['doc']}:{ex['line']}: `{ex['cmd']}` no longer prints these lines the docs show:\n"
        + "\n".join(missing)
        + "\n--- it prints:\n"
        + printed
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "shown, command, drawn",
    [
        (
            "scene.png",
            "pushsafe simulate --beta 60 --phi 15 --out push-60-15",
            "push-60-15/scene.png",
        ),
        (
            "plots.png",
            "pushsafe simulate --beta 60 --phi 15 --out push-60-15",
            "push-60-15/plots.png",
        ),
        (
            "plots-saturation.png",
            "pushsafe simulate --beta 60 --phi 30 --out push-60-30",
            "push-60-30/plots.png",
        ),
    ],
)
def test_the_simulation_pictures_are_what_the_commands_draw(shown, command, drawn, work, run):
    from matplotlib.image import imread

    text = doc("docs/simulation.md")
    assert f"$ {command}" in text and f"img/{shown}" in text
    printed = run(command, 0)
    if not (work / drawn).is_file():
        assert "scene" in drawn, printed
        pytest.skip(f"no headless OpenGL here: the command drew no {drawn} ({printed[-300:]})")
    a = imread(REPO / "docs" / "img" / shown)[..., :3]
    b = imread(work / drawn)[..., :3]
    assert a.shape == b.shape, (shown, a.shape, b.shape)
    # renderers and fonts differ by machine in their edges; a stale picture differs in what it shows
    assert abs(a - b).mean() < 0.02, shown


# -- numbers in sentences and tables ------------------------------------------------------------
NUM = r"([-+]?\d+(?:\.\d+)?)"


def quoted(text: str, pattern: str, where: str) -> tuple[str, ...]:
    """The groups of ``pattern`` (spaces match any white space, ``{N}`` a number) in ``text``."""
    rx = re.escape(pattern).replace(r"\{N\}", NUM).replace(r"\ ", r"\s+")
    m = re.search(rx, text)
    assert m, f"{where} no longer says {pattern!r}: update this test with the docs"
    return m.groups()


def same(shown: str, printed: float | str) -> bool:
    """``shown`` is ``printed`` as the docs round it (to the digits they show)."""
    digits = len(shown.split(".")[1]) if "." in shown else 0
    return round(float(printed), digits) == float(shown)


def check(pairs, where: str) -> None:
    bad = [f"docs {s} vs printed {p}" for s, p in pairs if not same(s, p)]
    assert not bad, f"{where}: " + "; ".join(bad)


def posterior(printed: str, name: str) -> tuple[str, str, str]:
    """``(mean, low, high)`` of ``name``'s posterior in a ``learn`` table."""
    m = re.search(rf"^{name}\s+\S+\s+\S+ \[[^\]]+\]\s+(\S+) \[(\S+), (\S+)\]", printed, re.M)
    assert m, f"no {name} row in:\n{printed}"
    return m.groups()


def prior(printed: str, name: str) -> tuple[str, str, str]:
    m = re.search(rf"^{name}\s+\S+\s+(\S+) \[(\S+), (\S+)\]", printed, re.M)
    assert m, f"no {name} row in:\n{printed}"
    return m.groups()


def prediction(printed: str, beta: int, phi: int) -> tuple[str, ...]:
    """``(command, low, high, limit, headroom, P(failure))`` of a case in a ``learn`` table."""
    m = re.search(
        rf"^\s*{beta}\s+{phi}\s+\d+ \((?:in|out)\)\s+(\S+) \[(\S+), (\S+)\]\s+(\S+)\s+(\S+)\s+(\S+)",
        printed,
        re.M,
    )
    assert m, f"no prediction of ({beta}, {phi}) in:\n{printed}"
    return m.groups()


def headroom(printed: str) -> tuple[str, str]:
    m = re.search(r"largest rotor room (\S+) \.\. (\S+) of T_max", printed)
    assert m, printed
    return m.groups()


@pytest.mark.slow
def test_learning_from_the_paper_s_ten_outcomes(run):
    printed = run("pushsafe learn examples/outcomes.csv")
    ceiling = posterior(printed, "max_per_rotor")
    text = doc("README.md")
    shown = quoted(
        text,
        "`pushsafe learn examples/outcomes.csv` bounds the ceiling to {N} N [{N}, {N}]",
        "README",
    )
    check(zip(shown, ceiling, strict=True), "README, learn examples/outcomes.csv")

    text = doc("docs/learning.md")
    shown = quoted(
        text,
        "gives `max_per_rotor` {N} N [{N}, {N}] (`thrust_scale` {N} [{N}, {N}], from the prior's "
        "{N} [{N}, {N}]), the curve {N} [{N}, {N}] and the CoM offset {N} mm [{N}, {N}]",
        "docs/learning.md",
    )
    com = [str(float(v) * 1000) for v in posterior(printed, "com_offset_y")]
    printed_values = [
        *ceiling,
        *posterior(printed, "thrust_scale"),
        *prior(printed, "thrust_scale"),
        *posterior(printed, "thrust_curve"),
        *com,
    ]
    check(zip(shown, printed_values, strict=True), "docs/learning.md, learn examples/outcomes.csv")
    check(
        zip(quoted(text, "the simulator's headroom ({N}-{N} of `T_max`)", "docs/learning.md"),
              headroom(printed), strict=True),
        "docs/learning.md, the headroom",
    )  # fmt: skip
    # "about N times wider than two logged flights give (M N [lo, hi] above)"
    times, *two = quoted(
        text, "about {N} times wider than two logged flights give ({N} N [{N}, {N}] above)", "docs"
    )
    flights = learn_two_flights(run)
    two_printed = posterior(flights, "max_per_rotor")
    check(zip(two, two_printed, strict=True), "docs/learning.md, the two flights' ceiling")
    ratio = (float(ceiling[2]) - float(ceiling[1])) / (
        float(two_printed[2]) - float(two_printed[1])
    )
    assert abs(float(times) / ratio - 1) <= 0.1, f"about {times} times wider: it is {ratio:.1f}"


def learn_two_flights(run) -> str:
    """learning.md's first example, as it shows it: the two flights, then learn."""
    text = doc("docs/learning.md")
    block = re.search(r"```\n(cp examples/truth.toml .*?)```", text, flags=re.S)
    assert block, "docs/learning.md no longer starts with the cp / simulate / learn example"
    lines = [re.split(r"\s+#\s", ln)[0].strip() for ln in block.group(1).splitlines()]
    assert lines[0] == "cp examples/truth.toml examples/flights.csv ."
    for name in ("truth.toml", "flights.csv"):
        shutil.copy(Path("examples") / name, name)
    for cmd in lines[1:]:
        if cmd.startswith("pushsafe simulate"):
            run(cmd)
    assert "pushsafe learn flights.csv --out learned" in lines
    return run("pushsafe learn flights.csv --out learned")


@pytest.mark.slow
def test_learning_from_two_logged_flights(run):
    printed = learn_two_flights(run)
    text = doc("docs/learning.md")
    shown = quoted(
        text,
        "Two safe flights give `max_per_rotor` {N} N [{N}, {N}] (the curve {N} [{N}, {N}]) and "
        "`(60, 15)`, critical at lambda {N} for the belief, a largest command of {N} [{N}, {N}] "
        "against a limit of {N}: P(failure) {N},",
        "docs/learning.md",
    )
    c, lo, hi, limit, _, p = prediction(printed, 60, 15)
    plan = run("pushsafe plan --learned learned")
    risk = re.search(r"^60\s+15\s+critical\s+(\S+)", plan, re.M)
    assert risk, plan
    want = [
        *posterior(printed, "max_per_rotor"),
        *posterior(printed, "thrust_curve"),
        risk.group(1),
        c,
        lo,
        hi,
        limit,
        p,
    ]
    check(zip(shown, want, strict=True), "docs/learning.md, two flights")
    (p30,) = quoted(text, "while `(30, 5)` ({N}) and every safe case", "docs/learning.md")
    check([(p30, prediction(printed, 30, 5)[5])], "docs/learning.md, (30, 5)")
    # "so plan --learned does not fly it": (60, 15) held back, (30, 5) kept
    assert re.search(r"^60\s+15\s+critical.*not run: predicted P\(failure\) above", plan, re.M)
    assert re.search(r"^30\s+5\s+critical\s+\S+\s+\d+\s+to run", plan, re.M), plan


#: A row of a rehearsal's table (a ``guard`` column, ``-`` or a level, may stand before the reason).
REHEARSAL_ROW = re.compile(
    r"^\s*\((\d+), (\d+)\)\s+(yes|no)\s+(\S+)\s+(\S+) \[(\S+), (\S+)\]\s+(\S+)\s+(\S+)"
    r"\s+(?:(?:-|\d+(?:\.\d+)?)\s+)?(.*)$",
    re.M,
)


def rehearsal_rows(printed: str) -> list[dict]:
    keys = ("beta", "phi", "flown", "outcome", "pred", "low", "high", "measured", "p", "reason")
    return [dict(zip(keys, m.groups(), strict=True)) for m in REHEARSAL_ROW.finditer(printed)]


@pytest.mark.slow
def test_the_rehearsals_against_a_weaker_vehicle(run):
    learn_two_flights(run)  # truth.toml in the work folder, as the page has it by then
    text = doc("docs/learning.md")
    assert "pushsafe campaign --cases paper --truth truth.toml --out rehearsal" in text

    rows = rehearsal_rows(run("pushsafe campaign --cases paper --truth truth.toml --out rehearsal"))
    flown = [r for r in rows if r["flown"] == "yes"]
    assert len(flown) == 10 and all(r["outcome"] == "success" for r in flown[:9])
    last = flown[9]
    assert (last["beta"], last["phi"], last["outcome"]) == ("60", "15", "failed")
    assert last["reason"].startswith("rotor saturation")
    shown = quoted(
        text,
        "the paper's rule flies nine cases, then (60, 15), which fails by rotor saturation (its "
        "prior prediction {N} [{N}, {N}], P(saturation) {N}; measured {N})",
        "docs/learning.md",
    )
    want = [last["pred"], last["low"], last["high"], last["p"], last["measured"]]
    check(zip(shown, want, strict=True), "docs/learning.md, the paper's rule")

    rows = rehearsal_rows(
        run("pushsafe campaign --cases paper --truth truth.toml --learn --out rehearsal-learn")
    )
    learned = [r for r in rows if r["flown"] == "yes"]
    assert [(r["beta"], r["phi"]) for r in learned] == [(r["beta"], r["phi"]) for r in flown[:9]]
    assert all(r["outcome"] == "success" for r in learned)
    (within,) = quoted(
        text, "predicts each from the flights before it within {N} of what it then measures from "
        "the second flight on", "docs/learning.md",
    )  # fmt: skip
    worst = max(abs(float(r["pred"]) - float(r["measured"])) for r in learned[1:])
    assert worst <= float(within) + 1e-9, f"within {within}: the largest miss is {worst:.3f}"
    shown = quoted(
        text,
        "holds back (60, 15) at P(failure) {N} (largest command {N} [{N}, {N}]) and (30, 10) at {N}.",
        "docs/learning.md",
    )
    held = {(r["beta"], r["phi"]): r for r in rows if r["reason"].startswith("P(failure)")}
    assert set(held) == {("60", "15"), ("30", "10")}, held
    a, b = held["60", "15"], held["30", "10"]
    check(zip(shown, [a["p"], a["pred"], a["low"], a["high"], b["p"]], strict=True), "held back")


ARBITER = re.compile(
    r"^\| \((\d+), (\d+)\) \| (\S+) / (\S+) \| (\S+) % \| ([^|]+) \| (\S+) % \| (\S+) % \| (\S+) \| (\S+) \|$",
    re.M,
)


@pytest.mark.slow
def test_the_simulator_against_the_statics_table(run):
    text = doc("docs/simulation.md")
    rows = ARBITER.findall(text)
    assert len(rows) >= 7, "docs/simulation.md's table of the simulator against the statics"
    errors = {"consistent": [], "paper": [], "f_e": [], "impact": []}
    for beta, phi, fe_sim, fe_stat, fe_err, thrusts, e_cons, e_paper, roll_err, impact in rows:
        d = json.loads(run(f"pushsafe simulate --beta {beta} --phi {phi} --format json"))
        meas = d["rotor_thrust_measured"]

        def worst(pred, meas=meas):
            return 100 * max(abs(m - q) / q for m, q in zip(meas, pred, strict=True))

        got = {
            "f_e sim": (fe_sim, d["f_e_measured"]),
            "f_e statics": (fe_stat, d["f_e_predicted"]),
            "f_e error": (fe_err, 100 * (d["f_e_measured"] / d["f_e_predicted"] - 1)),
            "vs consistent": (e_cons, worst(d["rotor_thrust_predicted"])),
            "vs paper": (e_paper, worst(d["rotor_thrust_predicted_paper"])),
            "roll error": (roll_err, d["roll_measured_deg"] - d["roll_reference_deg"]),
            "impact": (impact, d["details"]["impact_speed_m_s"]),
        }
        shown_thrusts = [t.strip() for t in thrusts.split(",")]
        got |= {
            f"rotor {i + 1}": (s, m)
            for i, (s, m) in enumerate(zip(shown_thrusts, meas, strict=True))
        }
        bad = [f"{k}: docs {s}, now {v:.4f}" for k, (s, v) in got.items() if not same(s, v)]
        assert not bad, f"docs/simulation.md, ({beta}, {phi}): " + "; ".join(bad)
        errors["consistent"].append(got["vs consistent"][1])
        errors["paper"].append(got["vs paper"][1])
        errors["f_e"].append(abs(got["f_e error"][1]))
        errors["impact"].append(d["details"]["impact_speed_m_s"])
    # the README's summary of the same cases
    readme = doc("README.md")
    within, p_lo, p_hi, fe = quoted(
        readme,
        "the simulated rotors match the `consistent` allocation within {N} % and miss the printed "
        "`paper` formula by {N}-{N} %; the simulated `f_e` is within {N} % of the statics",
        "README",
    )
    assert max(errors["consistent"]) <= float(within)
    check([(p_lo, min(errors["paper"])), (p_hi, max(errors["paper"]))], "README, the paper formula")
    assert max(errors["f_e"]) <= float(fe)
    lo, hi = quoted(readme, "whose impact speed, {N}-{N} m/s, is a result", "README")
    check([(lo, min(errors["impact"])), (hi, max(errors["impact"]))], "README, the impact speeds")


def test_the_readme_s_boundaries_of_the_printed_formula(cli):
    readme = doc("README.md")
    shown = quoted(
        readme,
        "With the printed formula and the `T_out` criterion the safe/critical boundary is at "
        "{N}, {N}, {N}, {N} and {N} deg for beta0 = 10 ... 90",
        "README",
    )
    code, out, err = cli(
        "zones", "--beta", "10,30,60,80,90", "--model", "paper", "--rotors", "outer",
        "--format", "json",
    )  # fmt: skip
    assert code == 0, err
    ends = [z["safe"][0][1] for z in json.loads(out)["zones"]]
    check(zip(shown, ends, strict=True), "README, Table 1's boundaries")


# -- the files learning.md shows ----------------------------------------------------------------
@pytest.mark.parametrize("name, kind", [("truth.toml", "toml"), ("flights.csv", "csv")])
def test_learning_md_shows_its_files_as_they_are(name, kind):
    blocks = re.findall(rf"```{kind}\n(.*?)```", doc("docs/learning.md"), flags=re.S)
    assert (REPO / "examples" / name).read_text() in blocks, f"docs/learning.md's {name}"
