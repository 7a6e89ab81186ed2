"""The architecture holds: no import circles, sitl never imports bridge, small modules.

Read from the sources (ast), every import counted: module level, inside functions
and under ``TYPE_CHECKING`` alike, since a circle of type-only imports is a circle
for a reader too.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sitl", "bridge")
# A module over this many lines says why at its top (issue 12: "about 600").
MAX_MODULE_LINES = 600
# A folder holds at most about this many modules directly.
MAX_MODULES_PER_FOLDER = 13


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {
        _module_name(path): path
        for package in PACKAGES
        for path in sorted((ROOT / package).rglob("*.py"))
        if "_aot" not in path.parts
    }


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The project modules ``name`` imports (a package import counts as its __init__)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            targets = [f"{base}.{alias.name}" for alias in node.names] + [base]
        else:
            continue
        for target in targets:
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _is_package_of(package: str, module: str) -> bool:
    return module.startswith(package + ".")


def test_no_import_circles():
    # Tarjan's strongly connected components; a package importing its own
    # submodules (to re-export them) is not a circle of the design.
    edges = {
        name: {t for t in targets if not _is_package_of(name, t)} for name, targets in GRAPH.items()
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in edges[node]:
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for name in edges:
        if name not in index:
            visit(name)
    assert circles == []


def test_sitl_never_imports_bridge():
    upward = {
        name: sorted(t for t in targets if t.startswith("bridge"))
        for name, targets in GRAPH.items()
        if name.startswith("sitl")
    }
    assert {name: targets for name, targets in upward.items() if targets} == {}


@pytest.mark.parametrize("name", sorted(MODULES))
def test_a_long_module_says_why_at_its_top(name):
    text = MODULES[name].read_text()
    lines = text.count("\n")
    if lines > MAX_MODULE_LINES:
        docstring = ast.get_docstring(ast.parse(text)) or ""
        assert "Why one module" in docstring, f"{name}: {lines} lines and no reason at its top"


def test_no_folder_holds_many_modules():
    counts: dict[Path, int] = {}
    for path in MODULES.values():
        if path.name != "__init__.py":
            counts[path.parent] = counts.get(path.parent, 0) + 1
    crowded = {str(f.relative_to(ROOT)): n for f, n in counts.items() if n > MAX_MODULES_PER_FOLDER}
    assert crowded == {}
