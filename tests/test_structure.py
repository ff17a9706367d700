"""The package's shape: every module imports on its own, no import cycles, no private names
imported from another module."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import gcodetraj

PACKAGE = Path(gcodetraj.__file__).resolve().parent


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if name != "gcodetraj.__main__":
            out[name] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> list[tuple[str, list[str], int]]:
    """(imported module, names taken from it, line) for every gcodetraj import in a module."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names if a.name.startswith("gcodetraj")]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            if base.startswith("gcodetraj"):
                names = [a.name for a in node.names]
                submodules = [f"{base}.{n}" for n in names if f"{base}.{n}" in MODULES]
                out.append((base, [n for n in names if f"{base}.{n}" not in MODULES], node.lineno))
                out += [(m, [], node.lineno) for m in submodules]
    return out


@pytest.mark.parametrize("module", sorted(MODULES))
def test_every_module_imports_alone(module):
    proc = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]


def _graph(top_level_only: bool) -> dict[str, set[str]]:
    graph = {}
    for name, path in MODULES.items():
        deps = set()
        tree = ast.parse(path.read_text(encoding="utf-8"))
        lines = {n.lineno for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))}
        for target, _, line in _imports(name, path):
            if target in MODULES and target != name and (not top_level_only or line in lines):
                deps.add(target)
        graph[name] = deps
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if m.startswith(n + "."):  # a package importing its own submodules is not a cycle
                continue
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (found := visit(m)):
                return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (found := visit(n)):
            return found
    return None


def test_no_import_cycles():
    """No module imports (at any level, lazily or not) one that imports it back."""
    assert _cycle(_graph(top_level_only=False)) is None


def test_the_cycle_check_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_private_name_crosses_modules():
    crossing = [f"{path.relative_to(PACKAGE.parent)}:{line}: {n} from {target}"
                for name, path in MODULES.items()
                for target, names, line in _imports(name, path) if target != name
                for n in names if n.startswith("_") and not n.startswith("__")]
    assert crossing == []
