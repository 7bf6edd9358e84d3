"""``ZoneSettings``: the one value in which eta, the per-rotor model and the checked rotors
travel, from ``--eta/--model/--rotors`` through every library signature to every output."""

from __future__ import annotations

import ast
import json
import math
from pathlib import Path

import pytest

from pushsafe.design import design, force_envelope, force_limits
from pushsafe.zones import ROTORS, ModelZones, ZoneSettings, zone_at, zone_intervals

SRC = Path(__file__).resolve().parents[2] / "src" / "pushsafe"
#: Loose zone parameters: none of them may appear in a signature beside another.
LOOSE = {"eta", "model", "criterion", "rotors"}
#: Where the three options of the command line become one ``ZoneSettings``: the only place.
ALLOWED = {("cli/_options.py", "command")}


def _loose_signatures(src: Path) -> list[str]:
    """Public functions and dataclasses under ``src`` that take the zone settings loose.

    Loose: a ``criterion``, or ``eta`` beside ``model`` or ``rotors``. Only ``ZoneSettings``
    holds them; the private breakpoint solvers (``_``) take the numbers their caller unpacked.
    """
    offenders = []
    for path in sorted(src.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            name = getattr(node, "name", "")
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                a = node.args
                names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
            elif isinstance(node, ast.ClassDef):
                names = [
                    s.target.id
                    for s in node.body
                    if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)
                ]
            else:
                continue
            rel = str(path.relative_to(src))
            if name == "ZoneSettings" or name.startswith("_") or (rel, name) in ALLOWED:
                continue
            loose = LOOSE.intersection(names)
            if "criterion" in loose or ("eta" in loose and len(loose) > 1):
                offenders.append(f"{rel}:{node.lineno} {name} {sorted(loose)}")
    return offenders


def test_no_signature_takes_the_zone_settings_loose():
    assert _loose_signatures(SRC) == []


def test_the_rule_catches_a_loose_signature(tmp_path):
    """The check finds a planted ``f(platform, eta, model)`` and a planted ``criterion``."""
    (tmp_path / "planted.py").write_text(
        "def f(platform, eta=0.7, model='consistent'):\n    pass\n\n\n"
        "class C:\n    criterion: str = 'all'\n"
    )
    assert [o.split()[1] for o in _loose_signatures(tmp_path)] == ["f", "C"]


def test_settings_check_themselves_and_name_the_parameter():
    for kw, param in (
        ({"eta": 0.0}, "eta"),
        ({"model": "x"}, "model"),
        ({"rotors": "x"}, "rotors"),
    ):
        with pytest.raises(ValueError, match=param) as info:
            ZoneSettings(**kw)
        assert info.value.param == param
    assert ROTORS == ("all", "outer")


def test_one_value_gives_the_same_answer_everywhere(paper):
    """The settings reach the statics, the zones and the design, and they say so."""
    s = ZoneSettings(eta=0.8, model="paper", rotors="outer")
    b = math.radians(60)
    zi = zone_intervals(paper, b, s)
    assert zi.settings is s
    d = design(paper, 60, 3.0, s)
    assert d.settings is s and d.zone is zone_at(paper, b, math.radians(d.phi_deg), s)
    assert d.zone is zi.zone_of(math.radians(d.phi_deg))
    assert force_limits(paper, 60, s) == d.limits
    assert force_envelope(paper, [60], s).settings is s
    assert ModelZones(paper, s).description.endswith("model = paper, rotors = outer)")
    assert s.zone_source(paper).settings is s
    doc = d.to_dict()
    assert (doc["eta"], doc["model"], doc["rotors"]) == (0.8, "paper", "outer")
    # and other settings give other zones (so the value is read, not dropped)
    assert zone_intervals(paper, b, ZoneSettings()) != zi


def test_the_cli_flags_are_the_settings_and_the_outputs_say_them(cli):
    """``--rotors`` is ``ZoneSettings.rotors`` is the ``"rotors"`` of every JSON output."""
    flags = ["--eta", "0.8", "--model", "paper", "--rotors", "outer"]
    want = {"eta": 0.8, "model": "paper", "rotors": "outer"}
    for argv in (
        ["point", "--beta", "60", "--phi", "10"],
        ["zones", "--beta", "30,60"],
        ["design", "--beta", "60", "--force", "3"],
        ["design", "--beta", "30,60", "--force", "2,3"],
    ):
        code, out, err = cli(*argv, *flags, "--format", "json")
        assert code == 0, err
        doc = json.loads(out)
        doc = doc.get("settings", doc)
        assert {k: doc[k] for k in want} == want, argv
    code, out, _ = cli("plan", *flags)
    assert code == 0 and "eta = 0.8, model = paper, rotors = outer" in out


def test_a_bad_eta_is_refused_also_beside_a_zone_table(one_line_error):
    """``--zones paper`` does not use eta, but a bad --eta is still a bad input (0.2 let it by)."""
    one_line_error(["plan", "--zones", "paper", "--eta", "5"], "--eta", "(0, 0.9]")
    one_line_error(["point", "--beta", "60", "--phi", "10", "--eta", "0"], "--eta 0.0")


def test_what_users_construct_takes_none_for_the_defaults_and_refuses_loose_values(paper):
    """``ModelZones`` and the rig's ``Campaign`` read None as the defaults, as the functions do."""
    from pushsafe.planning import paper_cases
    from pushsafe.rig.campaign import Campaign

    assert ModelZones(paper, None).settings == ZoneSettings()
    assert ModelZones(paper, None).description == ModelZones(paper).description
    zones = ModelZones(paper)
    assert Campaign(paper, paper_cases(), zones, None).settings == ZoneSettings()
    with pytest.raises(TypeError, match="ZoneSettings"):
        ModelZones(paper, 0.7)
    with pytest.raises(TypeError, match="ZoneSettings"):  # the 0.2 call: eta, model, criterion
        Campaign(paper, paper_cases(), zones, 0.7, "consistent", "all")
