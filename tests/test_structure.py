"""The code's shape: no import cycle, nothing in ``hcs_gym`` imports ``agents``, no oversized module.

Every ``import`` statement in a module counts, inside functions too; only ``if TYPE_CHECKING:`` blocks are
exempt (they never run). An import of ``pkg.mod.name`` counts as a dependency on the deepest module of
the two packages that it names.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hcs_gym", "agents")
MAX_SOURCE_LINES = 600


def _modules() -> dict[str, Path]:
    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join(parts)] = path
    return modules


MODULES = _modules()


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    exempt: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                exempt.update(id(inner) for inner in ast.walk(node))
    return exempt


def _deepest_module(dotted: str) -> str | None:
    while dotted and dotted not in MODULES:
        dotted = dotted.rpartition(".")[0]
    return dotted or None


def _imported_names(module: str, node: ast.Import | ast.ImportFrom, is_package: bool) -> list[str]:
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        prefix = ".".join([*base, node.module] if node.module else base)
    else:
        prefix = node.module or ""
    return [prefix] + [f"{prefix}.{alias.name}" for alias in node.names]


def imports_of(module: str, source: str, is_package: bool = False) -> set[str]:
    """The project modules that ``source`` (module ``module``) imports, TYPE_CHECKING blocks aside."""
    tree = ast.parse(source)
    exempt = _type_checking_nodes(tree)
    targets: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in exempt or not isinstance(node, ast.Import | ast.ImportFrom):
            continue
        for name in _imported_names(module, node, is_package):
            target = _deepest_module(name)
            if target is not None and target != module:
                targets.add(target)
    return targets


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (every import statement but TYPE_CHECKING blocks)."""
    return {
        module: imports_of(module, path.read_text(encoding="utf-8"), path.name == "__init__.py")
        for module, path in MODULES.items()
    }


def strongly_connected_components(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative; components of more than one module (the import cycles)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    cycles.append(sorted(component))
    return cycles


def test_the_import_walk_counts_function_level_imports_and_skips_type_checking() -> None:
    source = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from hcs_gym import env\n"
        "def f():\n    from hcs_gym.similarity import measure\n    import agents.cli\n"
        "from . import representation\n"
    )
    # a module imported from a package imports the package too
    assert imports_of("hcs_gym.checks", source) == {
        "hcs_gym",
        "hcs_gym.similarity",
        "hcs_gym.similarity.measure",
        "agents.cli",
        "hcs_gym.representation",
    }
    cycle = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert strongly_connected_components(cycle) == [["a", "b", "c"]]


def test_no_import_cycle() -> None:
    assert strongly_connected_components(import_graph()) == []


def test_hcs_gym_never_imports_agents() -> None:
    reaching_up = {
        (module, target)
        for module, targets in import_graph().items()
        if module.startswith("hcs_gym")
        for target in targets
        if target.split(".")[0] == "agents"
    }
    assert reaching_up == set()


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_source_file_over_the_limit(module: str) -> None:
    n_lines = len(MODULES[module].read_text(encoding="utf-8").splitlines())
    assert n_lines <= MAX_SOURCE_LINES, f"{MODULES[module].relative_to(ROOT)} has {n_lines} lines"


def test_code_cites_only_the_project() -> None:
    """Docstrings and comments speak of the project, and cite no design notes outside the repository."""
    banned = ("DESIGN.md", "interfaces.md", "shared/paper", "issue ", "engineer's")
    offenders = []
    for folder in (*PACKAGES, "tests", "benchmarks", "experiments", "recordings"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path == Path(__file__).resolve():
                continue
            text = path.read_text(encoding="utf-8")
            offenders += [f"{path.relative_to(ROOT)}: {word}" for word in banned if word in text]
    assert offenders == []
