"""The flight-log package keeps its layer: every import, also inside a function, counts.

``pushsafe.logs`` imports nothing from the sweep, calibration, design, rig or CLI layers;
no logs module takes part in an import cycle, counting the imports inside functions;
the only imports inside functions are a result's ``.plot()`` / ``.write()`` importing
its figure in ``pushsafe.viz``. Imports under ``TYPE_CHECKING`` are annotations only.
"""

from __future__ import annotations

import ast
import pkgutil
from pathlib import Path

import pytest

import pushsafe

SRC = Path(pushsafe.__file__).parent
MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(pushsafe.__path__, "pushsafe.")
    if "__main__" not in m.name
)
LOGS = [m for m in MODULES if m == "pushsafe.logs" or m.startswith("pushsafe.logs.")]
FORBIDDEN = ("sweep", "calibrate", "design", "rig", "cli")


def _file(name: str) -> Path:
    rel = Path(*name.split(".")[1:])
    pkg = SRC / rel / "__init__.py"
    return pkg if pkg.is_file() else (SRC / rel).with_suffix(".py")


def imports(name: str) -> list[tuple[str, str | None]]:
    """``(module, enclosing function or None)`` for each pushsafe import of ``name``."""
    path = _file(name)
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out: list[tuple[str, str | None]] = []

    def visit(node: ast.AST, func: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                for other in child.orelse:
                    visit(other, func)
                continue
            inner = (
                child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func
            )
            if isinstance(child, ast.ImportFrom):
                if child.level:
                    base = pkg.split(".")[: len(pkg.split(".")) - child.level + 1]
                    target = ".".join(base + ([child.module] if child.module else []))
                else:
                    target = child.module or ""
                for alias in child.names:
                    sub = f"{target}.{alias.name}"
                    out.append((sub if sub in MODULES else target, func))
            elif isinstance(child, ast.Import):
                out.extend((a.name, func) for a in child.names)
            visit(child, inner)

    visit(ast.parse(path.read_text()), None)
    return [(m, f) for m, f in out if m.startswith("pushsafe")]


@pytest.mark.parametrize("name", LOGS)
def test_logs_imports_no_higher_layer(name):
    for module, func in imports(name):
        layer = module.split(".")[1] if "." in module else ""
        assert layer not in FORBIDDEN, f"{name} imports {module} (in {func or 'the module'})"


@pytest.mark.parametrize("name", LOGS)
def test_only_plot_and_write_import_inside_functions(name):
    for module, func in imports(name):
        if func is not None:
            assert func in ("plot", "write") and module.startswith("pushsafe.viz."), (
                f"{name}.{func} imports {module} inside the function"
            )


def test_no_logs_module_is_in_an_import_cycle():
    graph = {m: {i for i, _ in imports(m) if i in MODULES and i != m} for m in MODULES}

    def reaches(start: str, goal: str) -> list[str] | None:
        stack, seen = [(start, [start])], set()
        while stack:
            m, path = stack.pop()
            for n in sorted(graph[m]):
                if m.startswith(n + "."):  # a submodule runs its package's __init__: no cycle
                    continue
                if n == goal:
                    return path + [n]
                if n not in seen:
                    seen.add(n)
                    stack.append((n, path + [n]))
        return None

    for m in LOGS:
        cycle = reaches(m, m)
        assert cycle is None, "import cycle: " + " -> ".join(cycle)
