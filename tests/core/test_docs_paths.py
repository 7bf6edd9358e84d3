"""What the docs cite exists: a file moved or renamed, or a name gone from the library, fails here.

Checked in ``docs/architecture.md`` (every backticked token that looks like a path: with a
slash, or ending in ``.py``), the README's Development section and ``docs/*.md`` (backticked
paths under a folder of the repository, or ending in ``.py``): each exists in the repository or
under ``src/pushsafe/``. In all of them every backticked ``pushsafe.x.y`` name imports, and
every relative Markdown link points at a file.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ROOTS = (REPO, REPO / "src" / "pushsafe")
TICKED = re.compile(r"`([^`\n]+)`")
LINK = re.compile(r"\]\(([^)\s]+)\)")
NAME = re.compile(r"pushsafe(?:\.[A-Za-z_]\w*)+")
#: Top-level folders of the repository: a path starting with one is a repository path.
FOLDERS = ("src/", "tests/", "docs/", "benchmarks/", "examples/", ".ci/")


def _path_like(token: str, strict: bool) -> bool:
    """A path the text cites: plain characters, not outside the repository, not a placeholder."""
    if not re.fullmatch(r"[\w.\-/]+", token) or token.startswith("../"):
        return False
    if token.split("/")[0].isupper():  # DIR/sweep.json: a placeholder
        return False
    if strict:
        return "/" in token or token.endswith(".py")
    return token.startswith(FOLDERS) or token.endswith(".py")


def _resolves(name: str) -> bool:
    """``pushsafe.a.b.c``: the longest importable module, then attributes."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def missing(doc: str, text: str, *, strict: bool) -> list[str]:
    """What ``text`` (of the file ``doc``) cites that does not exist, one line each."""
    out = []
    for m in TICKED.finditer(text):
        token = m.group(1)
        if _path_like(token, strict) and not any((r / token).exists() for r in ROOTS):
            out.append(f"{doc}: path {token}")
        if NAME.fullmatch(token) and not _resolves(token):
            out.append(f"{doc}: name {token}")
    for m in LINK.finditer(text):
        target = m.group(1).split("#")[0]
        if target and "://" not in target and not (REPO / doc).parent.joinpath(target).exists():
            out.append(f"{doc}: link {target}")
    return out


def development_section() -> str:
    return (REPO / "README.md").read_text().split("\n## Development", 1)[1].split("\n## ", 1)[0]


def test_architecture_cites_only_what_exists():
    assert (
        missing("docs/architecture.md", (REPO / "docs/architecture.md").read_text(), strict=True)
        == []
    )


def test_the_readme_development_section_cites_only_what_exists():
    text = development_section()
    assert "docs/architecture.md" in text
    assert missing("README.md", text, strict=False) == []


STALE: dict[str, str] = {}  # doc -> why it may cite a missing path (a strict xfail)


@pytest.mark.parametrize(
    "doc",
    [
        pytest.param(d, marks=pytest.mark.xfail(strict=True, reason=STALE[d]) if d in STALE else ())
        for d in sorted(
            str(p.relative_to(REPO))
            for p in (REPO / "docs").glob("*.md")
            if p.name != "architecture.md"
        )
    ],
)
def test_each_doc_cites_only_what_exists(doc):
    assert missing(doc, (REPO / doc).read_text(), strict=False) == []


@pytest.mark.parametrize(
    ("text", "strict", "found"),
    [
        ("`sim/nosuch.py` and `sim/scene.py`", True, ["path sim/nosuch.py"]),
        ("`nosuch.py`, `report.html`, `DIR/x.json`, `../shared/x`", True, ["path nosuch.py"]),
        ("`tests/sim/test_nosuch.py` and `a/b` (a ROS topic)", False,
         ["path tests/sim/test_nosuch.py"]),
        ("`pushsafe.sweep.backends.Backend.from_settings`", False,
         ["name pushsafe.sweep.backends.Backend.from_settings"]),
        ("`pushsafe.sweep.estimate.estimate_failures`, [m](model.md), [x](nosuch.md#a)", False,
         ["link nosuch.md"]),
    ],
)  # fmt: skip
def test_a_stale_citation_is_found(text, strict, found):
    """Planted: each kind of stale citation is reported, and only those."""
    assert missing("docs/x.md", text, strict=strict) == [f"docs/x.md: {f}" for f in found]


def test_architecture_names_every_module():
    """docs/architecture.md says where every module of the package lives (issue 21.6)."""
    root = Path(__file__).resolve().parents[2]
    doc = (root / "docs" / "architecture.md").read_text(encoding="utf-8")
    pkg = root / "src" / "pushsafe"
    missing = [
        p.relative_to(pkg).as_posix()
        for p in sorted(pkg.rglob("*.py"))
        if p.name not in ("__init__.py", "__main__.py")
        and f"`{p.relative_to(pkg).as_posix()}`" not in doc
    ]
    assert not missing, f"docs/architecture.md does not name {missing}"
