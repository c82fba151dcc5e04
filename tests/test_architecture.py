"""The package's layering: no import cycle, and no low layer importing a high one.

Imports are read from the source (top-level and function-level ``import`` statements alike,
``if TYPE_CHECKING:`` blocks excepted), so a lazy import cannot hide a wrong dependency.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "planar_biped"

# layer of each subpackage / top-level module: a module imports only its own layer or lower
# (docs/architecture.md draws the same picture)
LAYERS = {
    "errors": 0, "files": 0, "progress": 0, "defaults": 0, "paper": 0, "metrics": 0,
    "model": 1,
    "hzd": 2, "gait": 2, "sequence": 2,
    "nlp": 3,
    "gaits": 4, "collocation": 4, "sim": 4, "viz": 4,
    "validate": 5, "study": 5,
    "cli": 6, "__init__": 6,
}  # fmt: skip
TOP_LEVEL_MODULES = 8  # at most, besides __init__ (issue 37: only what every layer uses)
MODULE_LINES = 400
FUNCTION_LINES = 80


def _unit(module: str) -> str:
    """``planar_biped.model.robot`` -> ``model``; ``planar_biped.gait`` -> ``gait``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> set[str]:
    """planar_biped modules imported by a source file: top level, in functions and under
    ``if TYPE_CHECKING:`` alike (a type-only import is a dependency too, and hides cycles)."""
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.ImportFrom)
            and node.module
            and node.module.startswith("planar_biped")
        ):
            names = [f"{node.module}.{a.name}" for a in node.names]
            modules = {
                n for n in names if (PACKAGE.parent / (n.replace(".", "/") + ".py")).is_file()
            }
            out |= modules or {node.module}  # ``from pkg import module`` depends on the module
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("planar_biped")}
    return out


def _modules() -> dict[str, set[str]]:
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        graph[name.removesuffix(".__init__")] = _imports(path)
    return graph


def test_every_module_has_a_layer() -> None:
    """A new subpackage or top-level module must be placed in LAYERS."""
    assert {_unit(m) for m in _modules()} <= set(LAYERS)


def test_no_low_layer_imports_a_high_one() -> None:
    """model < hzd, gait < gaits, simulate, plots, viz < study < cli (see docs/architecture.md)."""
    wrong = [
        f"{m} imports {i}"
        for m, imports in _modules().items()
        for i in imports
        if i != "planar_biped" and LAYERS[_unit(i)] > LAYERS[_unit(m)]
    ]
    assert not wrong, wrong


def test_no_import_cycle() -> None:
    """Depth-first search of the module import graph finds no cycle."""
    graph = _modules()
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for i in sorted(graph.get(m, ())):
            if i == "planar_biped" or i not in graph:
                continue
            if state.get(i) == 1:
                pytest.fail("import cycle: " + " -> ".join([*path, m, i]))
            if i not in state:
                visit(i, [*path, m])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])


def test_the_cycle_test_can_fail(tmp_path: Path) -> None:
    """The parser sees imports inside functions (the lazy ones) and TYPE_CHECKING ones."""
    source = tmp_path / "m.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "def f():\n    from planar_biped.study import sweep\n"
        "if TYPE_CHECKING:\n    from planar_biped.cli import main\n"
    )
    assert _imports(source) == {
        "planar_biped.study.sweep",
        "planar_biped.cli",
    }


@pytest.mark.parametrize("module", ["planar_biped.sim.closed_loop", "planar_biped.sim.controller"])
def test_the_full_order_simulation_does_not_load_casadi(module: str) -> None:
    """The independent closed loop runs on Pinocchio alone (no CasADi, no optimizer)."""
    code = f"import sys, {module}; print('casadi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_top_level_holds_only_what_every_layer_uses() -> None:
    """At most eight modules beside the subpackages: a reader finds the rest by its folder."""
    flat = [p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"]
    assert len(flat) <= TOP_LEVEL_MODULES, sorted(flat)


def test_no_module_or_function_is_too_long() -> None:
    """Modules of at most 400 lines and functions of at most 80: one job each."""
    long = []
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.read_text()
        name = path.relative_to(PACKAGE)
        if source.count("\n") > MODULE_LINES:
            long.append(f"{name}: {source.count(chr(10))} lines")
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > FUNCTION_LINES:
                    long.append(f"{name}::{node.name}: {lines} lines")
    assert not long, long


def test_importing_the_package_changes_no_environment_variable() -> None:
    """No side effect on import: a notebook's NumPy keeps the threads the user gave it."""
    code = (
        "import os; before = dict(os.environ); import planar_biped, planar_biped.cli; "
        "print(sorted(set(os.environ.items()) ^ set(before.items())))"
    )
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.strip() == "[]"
