"""The declared API: every module says what it exports, documents it, and the layers hold.

- Every module with definitions has ``__all__``; every name in it exists; every public
  function and class defined in a module is exported and has a docstring.
- The model layer never imports figures (``pushsafe.viz``, matplotlib) at import time,
  and there is no import cycle between modules at import time.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import subprocess
import sys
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


def _import_time_imports(name: str) -> set[str]:
    """pushsafe modules that ``name`` imports at module level (not under TYPE_CHECKING)."""
    path = _module_file(name)
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out: set[str] = set()

    def visit(nodes):
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                continue
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                if isinstance(node, ast.ClassDef):
                    visit(node.body)
                continue
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")
                    base = base[: len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.startswith("pushsafe"):
                    for alias in node.names:
                        sub = f"{target}.{alias.name}"
                        out.add(sub if sub in MODULES else target)
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names if a.name.startswith("pushsafe"))
            elif hasattr(node, "body") and isinstance(node.body, list):
                visit(node.body)
                visit(getattr(node, "orelse", []))
                for h in getattr(node, "handlers", []):
                    visit(h.body)

    visit(tree.body)
    return {m for m in out if m in MODULES and m != name}


def test_no_import_cycles_at_import_time():
    graph = {m: _import_time_imports(m) for m in MODULES}
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            # importing a submodule runs its package's __init__ first; that edge is not a cycle
            if m.startswith(n + "."):
                continue
            if state.get(n) == 1:
                pytest.fail("import cycle: " + " -> ".join(stack[stack.index(n) :] + [n]))
            if n not in state:
                dfs(n)
        stack.pop()
        state[m] = 2

    for m in MODULES:
        if m not in state:
            dfs(m)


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
