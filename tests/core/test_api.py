"""The declared API: every module says what it exports, documents it, and the layers hold.

- Every module with definitions has ``__all__``; every name in it exists; every public
  function and class defined in a module is exported and has a docstring.
- The model layer never imports figures (``pushsafe.viz``, matplotlib) at import time.
- The layers hold, also for imports inside functions (parsed with ``ast``; only those
  under ``if TYPE_CHECKING:`` are skipped, as they never run): ``sim/`` and ``logs/``
  import nothing from ``sweep/``, ``calibrate``, ``design``, ``rig``, ``cli``; the model
  layer imports nothing above it. No import cycle, at import time or through
  function-level imports (so no two modules import each other); the one exception is a
  result's ``.plot()``/``.write()`` importing its view in ``viz/`` or ``report_html.py``.
  Planted breaks show each rule fails when broken.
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
MODULES = sorted(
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


def _edges(name: str, source: str, is_package: bool = False) -> list[tuple[str, str | None]]:
    """``(module imported, enclosing function or None)`` for every pushsafe import of ``source``.

    Every import counts, at module level or inside a function or method, except
    those under ``if TYPE_CHECKING:`` (never executed).
    """
    tree = ast.parse(source)
    pkg = name if is_package else name.rsplit(".", 1)[0]
    out: list[tuple[str, str | None]] = []

    def target_of(node: ast.ImportFrom) -> str:
        if not node.level:
            return node.module or ""
        base = pkg.split(".")
        base = base[: len(base) - node.level + 1]
        return ".".join(base + ([node.module] if node.module else []))

    def visit(nodes, fn):
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                continue
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(node.body, fn or node.name)
                continue
            if isinstance(node, ast.ImportFrom):
                target = target_of(node)
                if target.startswith("pushsafe"):
                    for alias in node.names:
                        sub = f"{target}.{alias.name}"
                        out.append((sub if sub in MODULES else target, fn))
                continue
            if isinstance(node, ast.Import):
                out.extend((a.name, fn) for a in node.names if a.name.startswith("pushsafe"))
                continue
            for key in ("body", "orelse", "finalbody"):
                if isinstance(getattr(node, key, None), list):
                    visit(getattr(node, key), fn)
            for h in getattr(node, "handlers", []):
                visit(h.body, fn)

    visit(tree.body, None)
    return [(m, fn) for m, fn in out if m in MODULES and m != name]


def _module_edges(name: str) -> list[tuple[str, str | None]]:
    path = _module_file(name)
    return _edges(name, path.read_text(), path.name == "__init__.py")


def _is_view_import(target: str, fn: str | None) -> bool:
    """A result's ``.plot()`` or ``.write()`` importing its view: the one exception."""
    return fn in ("plot", "write") and target.startswith(VIEWS)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle found by a depth-first walk (a package's own submodules excepted)."""
    state: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def dfs(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            # importing a submodule runs its package's __init__ first; that edge is not a cycle
            if m.startswith(n + "."):
                continue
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


def _layer_breaks(edges: dict[str, list[tuple[str, str | None]]]) -> list[str]:
    """Imports that break a layer rule, also inside functions (module docstring)."""
    bad = []
    for m, es in edges.items():
        for n, fn in es:
            where = f"{m} imports {n}" + (f" (in {fn})" if fn else "")
            if (
                m.startswith(("pushsafe.sim.", "pushsafe.logs."))
                and n.removeprefix("pushsafe.").split(".")[0] in ABOVE_SIM_AND_LOGS
            ):
                bad.append(where)
            if (
                m in MODEL
                and n.removeprefix("pushsafe.").split(".")[0] in ABOVE_MODEL
                and not _is_view_import(n, fn)
            ):
                bad.append(where)
    return bad


def _graph(edges, *, functions: bool) -> dict[str, set[str]]:
    return {
        m: {n for n, fn in es if (functions or fn is None) and not _is_view_import(n, fn)}
        for m, es in edges.items()
    }


@pytest.fixture(scope="module")
def edges() -> dict[str, list[tuple[str, str | None]]]:
    return {m: _module_edges(m) for m in MODULES}


def test_no_import_cycles_at_import_time(edges):
    assert _cycles(_graph(edges, functions=False)) == []


def test_no_import_cycles_also_through_function_level_imports(edges):
    """No two modules import each other (no cycle at all), counting imports inside
    functions; only a result's .plot()/.write() may import its view lazily."""
    found = _cycles(_graph(edges, functions=True))
    assert found == [], "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def test_layers_hold_also_inside_functions(edges):
    """sim/ and logs/ import nothing from sweep, calibrate, design, rig or cli; the model
    layer nothing above it (but a result's view)."""
    assert _layer_breaks(edges) == []


@pytest.mark.parametrize(
    ("module", "source", "rule"),
    [
        # the simulator climbing into the sweep inside a function (what issue 14 found)
        ("pushsafe.sim.episode", "def f():\n    from ..sweep.spec import SweepSpec\n", "layer"),
        ("pushsafe.logs.sources", "def f():\n    import pushsafe.calibrate\n", "layer"),
        ("pushsafe.statics", "def g():\n    from .sim import rollout\n", "layer"),
        # a pair importing each other through a function-level import
        ("pushsafe.sim.result", "def f():\n    from .rollout import run_one\n", "cycle"),
        ("pushsafe.sampling", "def f():\n    from .sweep.estimate import INTERVAL\n", "cycle"),
    ],
)
def test_the_import_rules_catch_a_planted_break(edges, module, source, rule):
    """Each rule fails when a violation is added to a real module's imports."""
    planted = dict(edges)
    planted[module] = edges[module] + _edges(module, source)
    if rule == "layer":
        assert _layer_breaks(planted) and not _layer_breaks(edges)
    else:
        assert _cycles(_graph(planted, functions=True))
        assert not _cycles(_graph(planted, functions=False))  # invisible at import time


def test_a_view_imported_by_plot_is_the_allowed_exception():
    src = "class R:\n    def plot(self):\n        from .viz.model import evaluation_figure\n"
    assert _edges("pushsafe.planning", src) == [("pushsafe.viz.model", "plot")]
    assert _is_view_import("pushsafe.viz.model", "plot")
    assert not _is_view_import("pushsafe.viz.model", "to_table")
    assert not _is_view_import("pushsafe.sweep.estimate", "plot")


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
