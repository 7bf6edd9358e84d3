"""The declared API: every module says what it exports, documents it, and the layers hold.

- Every module with definitions has ``__all__``; every name in it exists; every public
  function and class defined in a module is exported and has a docstring.
- The model layer never imports figures (``pushsafe.viz``, matplotlib) at import time.
- Every import is parsed with ``ast``: at module level, inside functions and methods, and
  under ``if TYPE_CHECKING:`` (a type is an import too; those never run, so they count
  for the layers, not for the cycles), and relative imports of a module's own package
  (``from . import x``, ``from .. import y``: an import of that package's ``__init__``).
- The layers hold: ``sim/`` and ``logs/`` import nothing from ``sweep/``, ``calibrate``,
  ``design``, ``rig``, ``cli``; the model layer imports nothing above it; figures
  (``viz/``) are imported only by ``viz/``, ``cli/``, ``report_html.py`` and a result's
  view method; nothing imports the root package ``pushsafe`` (its ``__init__`` imports
  the model layer: a module takes a name, the version included, from the module that
  defines it).
- No import cycle, at import time or through function-level imports, a package's
  ``__init__`` included (so no two modules import each other, and no module takes a
  name from a package that imports it). The exceptions, each named: a result's
  ``.plot()``/``.write()`` importing its view in ``viz/`` or ``report_html.py``, and
  ``ZoneSettings.zone_source`` building the ``ModelZones`` those settings judge
  (:data:`BUILDERS`).
- A view (``viz/``, ``report_html.py``) takes each result from the module that defines
  it, not from a module that imports it from there.

Planted knots show each rule fails when broken.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import pushsafe

SRC = Path(pushsafe.__file__).parent
#: Every module, the root package ``pushsafe`` first.
MODULES = ["pushsafe"] + sorted(
    m.name
    for m in pkgutil.walk_packages(pushsafe.__path__, "pushsafe.")
    if not m.name.endswith("__main__")
)
#: Packages that hold only data files.
DATA_PACKAGES = {"pushsafe.data", "pushsafe.presets"}


def _module_file(name: str) -> Path:
    rel = Path(*name.split(".")[1:])
    pkg = SRC / rel / "__init__.py"
    return pkg if pkg.is_file() else (SRC / rel).with_suffix(".py")


@pytest.mark.parametrize("name", [m for m in MODULES if m not in DATA_PACKAGES])
def test_every_module_declares_and_documents_its_api(name):
    mod = importlib.import_module(name)
    assert mod.__doc__, f"{name} has no module docstring"
    assert hasattr(mod, "__all__"), f"{name} has no __all__"
    for export in mod.__all__:
        if f"{name}.{export}" in MODULES:  # a package may export its submodules
            continue
        assert hasattr(mod, export), f"{name}.__all__ names {export!r}, which does not exist"
        obj = getattr(mod, export)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"{name}.{export} has no docstring"
    for attr, obj in vars(mod).items():
        if attr.startswith("_") or not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if getattr(obj, "__module__", None) == name:
            assert attr in mod.__all__, f"{name}.{attr} is public but not in __all__"


#: Where a result's ``.plot()`` / ``.write()`` may import its view (lazily).
VIEWS = ("pushsafe.viz.", "pushsafe.report_html")
#: A value's method that builds the object, above it in its package, which that value
#: configures: ``(module, method) -> module imported``. The one other import up.
BUILDERS = {("pushsafe.zones.pointwise", "zone_source"): "pushsafe.zones.sources"}
#: The model layer and the utilities under it: they import nothing above them.
MODEL = (
    "pushsafe._util",
    "pushsafe._version",
    "pushsafe.errors",
    "pushsafe.estimates",
    "pushsafe.geometry",
    "pushsafe.outcomes",
    "pushsafe.platform",
    "pushsafe.platform.checks",
    "pushsafe.platform.reading",
    "pushsafe.platform.vehicle",
    "pushsafe.sampling",
    "pushsafe.statics",
    "pushsafe.zones",
    "pushsafe.zones.formatting",
    "pushsafe.zones.intervals",
    "pushsafe.zones.pointwise",
    "pushsafe.zones.roots",
    "pushsafe.zones.sources",
    "pushsafe.planning",
    "pushsafe.assessment",
    "pushsafe.design",
    "pushsafe.optimize",
    "pushsafe.optimize.keys",
    "pushsafe.optimize.objective",
    "pushsafe.optimize.result",
    "pushsafe.optimize.search",
)
ABOVE_MODEL = ("sim", "sweep", "cli", "viz", "calibrate", "rig", "logs", "report_html")
#: What the simulator and the log tools must not import (not even inside a function).
ABOVE_SIM_AND_LOGS = ("sweep", "calibrate", "design", "rig", "cli")
#: Who may import figures (``viz/``) outside a result's view method.
FIGURE_USERS = ("viz", "cli", "report_html")
#: The "function" of an import under ``if TYPE_CHECKING:`` (it never runs).
TYPING = "if TYPE_CHECKING"

Edge = tuple[str, str | None]  # (module imported, its function: a name, TYPING or None)


def _target(pkg: str, node: ast.ImportFrom) -> str:
    """The module ``node`` imports from, relative imports resolved against ``pkg``."""
    if not node.level:
        return node.module or ""
    base = pkg.split(".")
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _package_of(name: str, is_package: bool) -> str:
    return name if is_package else name.rsplit(".", 1)[0]


def _is_pushsafe(module: str) -> bool:
    return module.split(".")[0] == "pushsafe"


def _imports(source: str):
    """``(ast.Import or ast.ImportFrom, enclosing function, TYPING or None)`` of ``source``.

    Every import counts: at module level, inside a function or method (the outermost
    function names it) and under ``if TYPE_CHECKING:`` (marked :data:`TYPING`).
    """

    def visit(nodes, fn):
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                yield from visit(node.body, TYPING)
                yield from visit(node.orelse, fn)
                continue
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield from visit(node.body, fn or node.name)
                continue
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                yield node, fn
                continue
            for key in ("body", "orelse", "finalbody"):
                if isinstance(getattr(node, key, None), list):
                    yield from visit(getattr(node, key), fn)
            for h in getattr(node, "handlers", []):
                yield from visit(h.body, fn)

    yield from visit(ast.parse(source).body, None)


def _edges(name: str, source: str, is_package: bool = False) -> list[Edge]:
    """``(module imported, enclosing function or None)`` for every pushsafe import of ``source``.

    Every import counts (:func:`_imports`); one under ``if TYPE_CHECKING:`` has
    :data:`TYPING` for its function. ``from . import x`` is an edge to the submodule
    ``x`` where there is one, else to the package: its ``__init__``, which must run
    before ``x`` exists.
    """
    pkg = _package_of(name, is_package)
    out: list[Edge] = []
    for node, fn in _imports(source):
        if isinstance(node, ast.ImportFrom):
            target = _target(pkg, node)
            if _is_pushsafe(target):
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    out.append((sub if sub in MODULES else target, fn))
        else:
            out.extend((a.name, fn) for a in node.names if _is_pushsafe(a.name))
    return [(m, fn) for m, fn in out if m in MODULES and m != name]


def _module_edges(name: str) -> list[Edge]:
    path = _module_file(name)
    return _edges(name, path.read_text(), path.name == "__init__.py")


def _is_view_import(target: str, fn: str | None) -> bool:
    """A result's ``.plot()`` or ``.write()`` importing its view: the one exception."""
    return fn in ("plot", "write") and target.startswith(VIEWS)


def _allowed_up(module: str, target: str, fn: str | None) -> bool:
    """An import up the graph that is named as allowed: a view, or one of :data:`BUILDERS`."""
    return _is_view_import(target, fn) or BUILDERS.get((module, fn)) == target


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle found by a depth-first walk.

    A package's ``__init__`` is a node like any module: an edge to it is an explicit
    import of a name it binds (importing one of its submodules is an edge to that
    submodule), so a cycle through it is a knot.
    """
    state: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def dfs(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                found.append(stack[stack.index(n) :] + [n])
            elif n not in state:
                dfs(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            dfs(m)
    return found


def _top(module: str) -> str:
    """``pushsafe.sim.render`` -> ``sim``; the root package -> ``""``."""
    return module.removeprefix("pushsafe").removeprefix(".").split(".")[0]


def _layer_breaks(edges: dict[str, list[Edge]]) -> list[str]:
    """Imports that break a layer rule, also inside functions and for types (module docstring)."""
    bad = []
    for m, es in edges.items():
        for n, fn in es:
            where = f"{m} imports {n}" + (f" (in {fn})" if fn else "")
            if m.startswith(("pushsafe.sim.", "pushsafe.logs.")) and _top(n) in ABOVE_SIM_AND_LOGS:
                bad.append(where)
            if m in MODEL and _top(n) in ABOVE_MODEL and not _is_view_import(n, fn):
                bad.append(where)
            if _top(n) == "viz" and _top(m) not in FIGURE_USERS and not _is_view_import(n, fn):
                bad.append(where + ": figures are imported by viz/, cli/ and report_html only")
            if n == "pushsafe":
                bad.append(where + ": the root package; take the name from its module")
    return bad


def _graph(edges, *, functions: bool) -> dict[str, set[str]]:
    """What imports what when it runs: at import time, or also inside functions (never
    the imports under ``if TYPE_CHECKING:``, nor those :func:`_allowed_up`)."""
    return {
        m: {
            n
            for n, fn in es
            if (fn is None or (functions and fn != TYPING)) and not _allowed_up(m, n, fn)
        }
        for m, es in edges.items()
    }


@pytest.fixture(scope="module")
def edges() -> dict[str, list[Edge]]:
    return {m: _module_edges(m) for m in MODULES}


def test_no_import_cycles_at_import_time(edges):
    found = _cycles(_graph(edges, functions=False))
    assert found == [], "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def test_no_import_cycles_also_through_function_level_imports(edges):
    """No two modules import each other (no cycle at all), counting imports inside
    functions; only a result's .plot()/.write() may import its view lazily, and
    ZoneSettings.zone_source the ModelZones it builds."""
    found = _cycles(_graph(edges, functions=True))
    assert found == [], "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def test_layers_hold_also_inside_functions(edges):
    """sim/ and logs/ import nothing from sweep, calibrate, design, rig or cli; the model
    layer nothing above it (but a result's view); figures only viz/, cli/ and
    report_html import; nothing the root package. Types under TYPE_CHECKING count."""
    assert _layer_breaks(edges) == []


def test_the_edges_cover_types_functions_and_the_own_package():
    """What the extractor sees: an import under TYPE_CHECKING (marked), in a method, and
    a module's own package and the one above it."""
    src = (
        "from typing import TYPE_CHECKING\n"
        "from . import estimate, INTERVAL\n"
        "from .. import design\n"
        "import pushsafe\n"
        "if TYPE_CHECKING:\n"
        "    from ..statics import Equilibrium\n"
        "class R:\n"
        "    def plot(self):\n"
        "        from ..viz.sweep import lambda_figure\n"
    )
    assert _edges("pushsafe.sweep.analysis", src) == [
        ("pushsafe.sweep.estimate", None),
        ("pushsafe.sweep", None),
        ("pushsafe.design", None),
        ("pushsafe", None),
        ("pushsafe.statics", TYPING),
        ("pushsafe.viz.sweep", "plot"),
    ]


#: Planted knots: (module, source added to its imports, the rule that must fail).
#: "layer": a layer rule; "cycle": a cycle through a function-level import (none at import
#: time); "import-cycle": a cycle at import time.
PLANTED = [
    # the simulator climbing into the sweep inside a function (what issue 14 found)
    ("pushsafe.sim.episode", "def f():\n    from ..sweep.spec import SweepSpec\n", "layer"),
    ("pushsafe.logs.sources", "def f():\n    import pushsafe.calibrate\n", "layer"),
    ("pushsafe.statics", "def g():\n    from .sim import rollout\n", "layer"),
    # a pair importing each other through a function-level import
    ("pushsafe.sim.result", "def f():\n    from .rollout import run_one\n", "cycle"),
    ("pushsafe.sampling", "def f():\n    from .sweep.estimate import INTERVAL\n", "cycle"),
    # issue 21: the knots the test did not see
    # the version taken from the root package, whose __init__ imports the model layer
    ("pushsafe.report_html", "from . import __version__\n", "layer"),
    ("pushsafe.optimize.search", "from .. import __version__\n", "layer"),
    # design naming the sweep's type under TYPE_CHECKING
    (
        "pushsafe.design",
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from .sweep.estimate import FailureEstimate\n",
        "layer",
    ),
    # the simulator's renderer reaching up into the figures
    ("pushsafe.sim.render", "def _render():\n    from ..viz._mpl import pyplot\n", "layer"),
    # a module taking a name from its own package's __init__, which imports it
    ("pushsafe.sweep.estimate", "from . import run_sweep\n", "import-cycle"),
    ("pushsafe.zones.intervals", "from . import ModelZones\n", "import-cycle"),
    ("pushsafe.sweep.runner", "def f():\n    from . import analyse\n", "cycle"),
    # the builder exception is one method: another one reaching up is a knot
    ("pushsafe.zones.pointwise", "def classify():\n    from .sources import ModelZones\n", "cycle"),
]


@pytest.mark.parametrize(("module", "source", "rule"), PLANTED)
def test_the_import_rules_catch_a_planted_break(edges, module, source, rule):
    """Each rule fails when a violation is added to a real module's imports."""
    planted = dict(edges)
    path = _module_file(module)
    planted[module] = edges[module] + _edges(module, source, path.name == "__init__.py")
    assert not _layer_breaks(edges) and not _cycles(_graph(edges, functions=True))
    if rule == "layer":
        assert _layer_breaks(planted)
    elif rule == "cycle":
        assert _cycles(_graph(planted, functions=True))
        assert not _cycles(_graph(planted, functions=False))  # invisible at import time
    else:
        assert _cycles(_graph(planted, functions=False))


def test_a_view_imported_by_plot_is_the_allowed_exception():
    src = "class R:\n    def plot(self):\n        from .viz.model import evaluation_figure\n"
    assert _edges("pushsafe.planning", src) == [("pushsafe.viz.model", "plot")]
    assert _is_view_import("pushsafe.viz.model", "plot")
    assert not _is_view_import("pushsafe.viz.model", "to_table")
    assert not _is_view_import("pushsafe.viz.model", TYPING)
    assert not _is_view_import("pushsafe.sweep.estimate", "plot")


def _defined(name: str) -> set[str]:
    """The names the module ``name`` binds itself at top level (not by importing them)."""
    out: set[str] = set()
    for node in ast.parse(_module_file(name).read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            out |= {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}
    return out


def _borrowed(name: str, source: str) -> list[str]:
    """Names ``source`` (of the module ``name``) imports from a module that does not define
    them, only imports them (a package's ``__init__``, its public face, excepted)."""
    pkg = _package_of(name, _module_file(name).name == "__init__.py")
    bad = []
    for node, _fn in _imports(source):
        if not isinstance(node, ast.ImportFrom):
            continue
        target = _target(pkg, node)
        if target not in MODULES or _module_file(target).name == "__init__.py":
            continue
        defined = _defined(target)
        for alias in node.names:
            if alias.name not in defined and f"{target}.{alias.name}" not in MODULES:
                bad.append(f"{name} takes {alias.name} from {target}, which only imports it")
    return bad


def test_views_take_results_from_where_they_are_defined():
    """A figure or the report imports each result from its own module (``Episode`` from
    ``sim.result``, not from ``sim.episode``, which imports it from there)."""
    views = [m for m in MODULES if m.startswith(VIEWS)]
    assert views and [b for m in views for b in _borrowed(m, _module_file(m).read_text())] == []


def test_a_view_taking_a_re_export_is_caught():
    src = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..sim.episode import Episode\n"
    assert _borrowed("pushsafe.viz.episode", src) == [
        "pushsafe.viz.episode takes Episode from pushsafe.sim.episode, which only imports it"
    ]
    assert _borrowed("pushsafe.viz.episode", "from ..sim.result import Episode\n") == []


def test_the_model_layer_does_not_import_figures():
    model = [m for m in MODULES if not m.startswith(("pushsafe.viz", "pushsafe.cli"))]
    code = (
        "import importlib, sys\n"
        f"for m in {model!r}:\n"
        "    importlib.import_module(m)\n"
        "bad = sorted(k for k in sys.modules if k.startswith(('pushsafe.viz', 'matplotlib')))\n"
        "print(','.join(bad))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == ""


def test_the_version_is_one_string_in_a_leaf_module(edges):
    """``pushsafe.__version__`` comes from ``_version.py``, which imports nothing of
    pushsafe (so any module may take it), and agrees with ``pyproject.toml``."""
    from pushsafe import _version

    pyproject = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    assert pushsafe.__version__ == _version.__version__ == pyproject["project"]["version"]
    assert edges["pushsafe._version"] == []
