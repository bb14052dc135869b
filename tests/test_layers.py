"""The import layers of DESIGN.md: workflows -> observers -> models | analysis -> framework.

Every import of every module of the five packages is read from its source (the
AST: also imports inside functions and under ``if TYPE_CHECKING``) and checked
against the layer order: the engine (framework) imports nothing above it, models
and analysis only the engine, observers the three below them, and the application
(workflows) anything. Within the packages no two modules import each other, even
indirectly or at type level. And no module is longer than ``MAX_MODULE_LINES``
(800) lines, numba kernel files (``*_kernels.py``) aside: a module holds one job
that a newcomer can read whole (issue 28).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What each package may import (besides itself and outside libraries).
ALLOWED = {
    "framework": set(),
    "models": {"framework"},
    "analysis": {"framework"},
    "observers": {"models", "analysis", "framework"},
    "workflows": {"observers", "models", "analysis", "framework"},
}
PACKAGES = tuple(ALLOWED)
#: Longest module allowed [lines], kernel files (``*_kernels.py``) aside.
MAX_MODULE_LINES = 800


def module_name(path: Path) -> str:
    """``framework/neighbours.py`` -> ``framework.neighbours`` (a package is its folder)."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_statements(source: str, module: str) -> list[tuple[ast.stmt, list[str]]]:
    """Every import statement of ``source`` (of ``module``), nested ones too, with what it imports.

    ``from a.b import c`` imports ``a.b`` and ``a.b.c`` (c may be a module); relative
    imports are resolved against ``module``.
    """
    found: list[tuple[ast.stmt, list[str]]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.append((node, [alias.name for alias in node.names]))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the module's package upwards
                package = module.split(".")[: -node.level]
                base = ".".join(package + ([base] if base else []))
            found.append((node, [base] + [f"{base}.{alias.name}" for alias in node.names]))
    return found


def layer_violations(module: str, source: str) -> list[str]:
    """The imports of ``module`` that go against the layer order, one message per statement."""
    package = module.split(".")[0]
    allowed = ", ".join(sorted(ALLOWED[package])) or "nothing above itself"
    problems = []
    for statement, names in import_statements(source, module):
        above = sorted({n.split(".")[0] for n in names} - ALLOWED[package] - {package})
        if any(target in ALLOWED for target in above):
            problems.append(
                f"{module} (line {statement.lineno}) imports {names[0]}: "
                f"`{ast.unparse(statement)}`; {package} may import {allowed} "
                "(layers: workflows -> observers -> models | analysis -> framework)"
            )
    return problems


def sources() -> dict[str, str]:
    """Module name -> source of every module of the five packages."""
    return {
        module_name(path): path.read_text()
        for package in PACKAGES
        for path in sorted((ROOT / package).rglob("*.py"))
    }


def oversized_modules(modules: dict[str, str]) -> list[str]:
    """The modules over ``MAX_MODULE_LINES`` lines (kernel modules aside), one message each."""
    return [
        f"{module}: {len(source.splitlines())} lines (at most {MAX_MODULE_LINES}): split it "
        "into modules with one job each"
        for module, source in modules.items()
        if not module.endswith("_kernels") and len(source.splitlines()) > MAX_MODULE_LINES
    ]


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return groups


def module_graph(modules: dict[str, str]) -> dict[str, set[str]]:
    """Module -> the modules of the packages it imports."""
    return {
        module: {
            name
            for _, names in import_statements(source, module)
            for name in names
            if name in modules and name != module
        }
        for module, source in modules.items()
    }


def test_every_import_follows_the_layer_order():
    problems = [p for module, source in sources().items() for p in layer_violations(module, source)]
    assert not problems, "imports against the layer order:\n" + "\n".join(problems)


def test_no_two_modules_import_each_other():
    cycles = import_cycles(module_graph(sources()))
    assert not cycles, "import cycles (break them with a Protocol or by moving code):\n" + (
        "\n".join(" <-> ".join(group) for group in cycles)
    )


def test_no_module_is_over_the_size_limit():
    problems = oversized_modules(sources())
    assert not problems, "modules too long:\n" + "\n".join(problems)


def test_the_size_check_counts_lines_and_spares_kernels():
    long_source = "x = 1\n" * (MAX_MODULE_LINES + 1)
    modules = {
        "framework.long": long_source,
        "models.long_kernels": long_source,
        "analysis.at_limit": "x = 1\n" * MAX_MODULE_LINES,
    }
    assert oversized_modules(modules) == [
        f"framework.long: {MAX_MODULE_LINES + 1} lines (at most {MAX_MODULE_LINES}): split it "
        "into modules with one job each"
    ]


def test_every_package_is_checked():
    modules = sources()
    assert {m.split(".")[0] for m in modules} == set(PACKAGES)
    # the engine's core and the application's entry point are among them
    assert {"framework.simulation", "workflows.cli", "observers.loops"} <= set(modules)


@pytest.mark.parametrize(
    ("module", "source", "expected"),
    [
        ("framework.box", "import observers.loops\n", "framework.box (line 1) imports observers."),
        (
            "framework.simulation",
            "def f():\n    from workflows.runner import run_scene\n",
            "framework.simulation (line 2) imports workflows.runner: `from workflows.runner",
        ),
        (
            "models.contact",
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from analysis import loops\n",
            "models.contact (line 3) imports analysis",
        ),
        ("analysis.loops", "from observers.log_records import loop_record\n", "imports observers"),
        ("observers.mcap_log", "from workflows import cli\n", "observers.mcap_log (line 1)"),
        ("framework.sub.deep", "from ...observers import loops\n", "imports observers"),
    ],
)
def test_the_check_names_the_module_and_the_import(module, source, expected):
    problems = layer_violations(module, source)
    assert problems and expected in problems[0]


@pytest.mark.parametrize(
    ("module", "source"),
    [
        ("workflows.cli", "import framework.config, models.contact, analysis.loops, observers\n"),
        ("observers.loops", "from analysis.loops import decompose\nimport models.friction\n"),
        ("models.contact", "from framework.forces import Motion\nimport numpy as np\n"),
        ("framework.simulation", "from framework.observer import Observer\nimport scipy\n"),
    ],
)
def test_allowed_imports_pass(module, source):
    assert layer_violations(module, source) == []


def test_cycles_are_found_however_long():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert import_cycles(graph) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []
