"""The package's structure (docs/architecture.md), checked on the source.

* No module uses a private (``_x``) name of another awevsm module, by ``from … import _x``
  or by ``module._x``: what another module needs has a documented name. The private
  top-level helper modules (``awevsm._compile``, ``_math``, …) may be imported whole.
* The module-level imports between awevsm modules form no cycle.
* The subpackages keep the one-way flow: ``vsm`` imports no other subpackage; ``analyses``
  and ``flight`` import neither ``cli`` nor ``validation``; only ``cli`` imports ``cli``.
* No library module is much over 500 lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "awevsm"
MAX_LINES = 520


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module if _is_package(module) else module.rpartition(".")[0]
    for _ in range(node.level - 1):
        base = base.rpartition(".")[0]
    return f"{base}.{node.module}" if node.module else base


def _imports(module: str, top_level_only: bool):
    """(imported awevsm module, names taken from it, node) of each import statement."""
    tree = ast.parse(MODULES[module].read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    if top_level_only:  # module-level, including inside `if`/`try` at the top
        flat = []
        for n in nodes:
            if isinstance(n, ast.If) and ast.unparse(n.test).endswith("TYPE_CHECKING"):
                continue  # annotations only: no import at run time
            flat.extend(ast.walk(n) if isinstance(n, (ast.If, ast.Try)) else [n])
        nodes = flat
    for n in nodes:
        if isinstance(n, ast.Import):
            for a in n.names:
                if a.name.startswith("awevsm"):
                    yield a.name, (), n
        elif isinstance(n, ast.ImportFrom):
            target = _resolve(module, n)
            if target.startswith("awevsm"):
                yield target, tuple(a.name for a in n.names), n


def _private_uses(path: Path, module: str | None):
    """Private names of other awevsm modules that the file at ``path`` uses."""
    tree = ast.parse(path.read_text())
    aliases: dict[str, str] = {}  # local name → awevsm module it is bound to
    bad = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            for a in n.names:
                if a.name.startswith("awevsm"):
                    aliases[(a.asname or a.name).split(".")[0] if not a.asname else a.asname] = (
                        a.name if a.asname else "awevsm"
                    )
        elif isinstance(n, ast.ImportFrom):
            target = _resolve(module, n) if module and n.level else (n.module or "")
            if not target.startswith("awevsm"):
                continue
            for a in n.names:
                full = f"{target}.{a.name}"
                if full in MODULES:  # a module: private top-level helper modules are allowed
                    aliases[a.asname or a.name] = full
                elif a.name.startswith("_") and not a.name.startswith("__") and target != module:
                    bad.append(f"line {n.lineno}: from {target} import {a.name}")
    for n in ast.walk(tree):
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.attr.startswith("_"):
            target = aliases.get(n.value.id)
            if target and target != module and not n.attr.startswith("__"):
                bad.append(f"line {n.lineno}: {n.value.id}.{n.attr} ({target})")
    return bad


@pytest.mark.parametrize(
    "path",
    [p for p in sorted(PKG.rglob("*.py"))]
    + sorted((ROOT / "tests").glob("*.py"))
    + sorted((ROOT / "benchmarks").glob("*.py")),
    ids=lambda p: str(p.relative_to(ROOT)),
)
def test_no_private_names_across_modules(path):
    module = _module_name(path) if path.is_relative_to(PKG) else None
    assert _private_uses(path, module) == []


def test_module_imports_form_no_cycle():
    graph = {}
    for m in MODULES:
        deps = set()
        for target, names, _ in _imports(m, top_level_only=True):
            for cand in [f"{target}.{x}" for x in names] + [target]:
                if cand in MODULES and cand != m:
                    deps.add(cand)
                    break
        graph[m] = deps
    # A package's __init__ importing its own submodules is not a cycle of concern when the
    # submodule imports a sibling, not the package: drop edges into a package from inside it.
    for m, deps in graph.items():
        graph[m] = {d for d in deps if not (_is_package(d) and m.startswith(d + "."))}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                cycle = stack[stack.index(d):] + [d]
                pytest.fail("import cycle: " + " → ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


ALLOWED = {
    "awevsm.vsm": {"awevsm.vsm"},
    "awevsm.analyses": {"awevsm.vsm", "awevsm.analyses", "awevsm.io"},
    "awevsm.flight": {"awevsm.vsm", "awevsm.analyses", "awevsm.flight", "awevsm.io"},
    "awevsm.io": {"awevsm.vsm", "awevsm.io"},
}


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_subpackages_keep_the_flow(package):
    bad = []
    for m in MODULES:
        if not (m == package or m.startswith(package + ".")):
            continue
        for target, _, n in _imports(m, top_level_only=False):
            sub = ".".join(target.split(".")[:2])
            if sub in {"awevsm.vsm", "awevsm.analyses", "awevsm.flight", "awevsm.io", "awevsm.cli",
                       "awevsm.validation"} and sub not in ALLOWED[package]:
                bad.append(f"{m} line {n.lineno} imports {target}")
    assert bad == []


def test_library_modules_stay_small():
    big = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert big == {}
