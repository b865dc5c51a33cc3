"""The project's import graph: no cycles, counting imports made inside functions.

Every ``import reboundfit...`` and ``from reboundfit... import ...`` of every module under core/ and
cli/ is an edge, wherever it sits (module top, function body, ``try``), except those under
``if TYPE_CHECKING:``, which never run.  ``from package import name`` is an edge to
``package.name`` when that is a module, else to the package.  The implicit import of a parent
package when a submodule loads is not an edge (the package ``__init__`` files import nothing).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"reboundfit": ROOT / "core", "reboundfit.cli": ROOT / "cli"}


def modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for prefix, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([prefix, *parts])] = path
    return out


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                lines.update(range(sub.lineno, (sub.end_lineno or sub.lineno) + 1))
    return lines


def imports_of(name: str, path: Path, known: set[str], type_checking: bool = False) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = set() if type_checking else _type_checking_lines(tree)
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join([*base, *([node.module] if node.module else [])])
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names]
        else:
            continue
        out.update(t for t in targets if t in known and t != name)
    return out


def graph(type_checking: bool = False) -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {name: imports_of(name, path, known, type_checking) for name, path in mods.items()}


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(g.get(n, ())):
            if state.get(m) == 1:
                return [*stack[stack.index(m) :], m]
            if m not in state and (c := visit(m)):
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(g):
        if n not in state and (c := visit(n)):
            return c
    return None


def test_the_graph_sees_function_level_imports():
    g = graph()
    assert len(g) > 40
    # reboundfit/__init__ reaches the notebook API only through __getattr__ (a function-level import).
    assert "reboundfit.api" in g["reboundfit"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_the_import_graph_is_acyclic():
    cycle = find_cycle(graph())
    assert cycle is None, " -> ".join(cycle or [])


def test_no_cycle_even_through_type_checking_imports():
    # An annotation-only import still ties two modules together: FitResult lives below report for this.
    cycle = find_cycle(graph(type_checking=True))
    assert cycle is None, " -> ".join(cycle or [])


def test_no_two_subpackages_import_each_other():
    def package(module: str) -> str | None:
        parts = module.split(".")
        if len(parts) == 1:
            return None
        if parts[1] == "cli":
            return "cli"
        return parts[1] if len(parts) > 2 or modules()[module].name == "__init__.py" else None

    edges = {
        (package(a), package(b))
        for a, targets in graph(type_checking=True).items()
        for b in targets
        if package(a) and package(b) and package(a) != package(b)
    }
    mutual = sorted({tuple(sorted(e)) for e in edges if (e[1], e[0]) in edges})
    assert not mutual, mutual


def test_architecture_names_every_module_and_the_house_stays_small():
    text = (ROOT / "ARCHITECTURE.md").read_text(encoding="utf-8")
    mods = modules()
    assert len(mods) <= 80, f"{len(mods)} modules in core/ and cli/"
    missing = sorted(str(p.relative_to(ROOT)) for p in mods.values() if f"`{p.stem}`" not in text)
    assert not missing, missing


#: Functions still longer than 100 lines (with their docstrings and decorators): a debt, listed so that
#: no new one appears and so that a fixed one leaves the list (the test fails until it is removed).
LONG_FUNCTIONS: set[str] = set()


def long_functions(limit: int = 100) -> set[str]:
    out = set()
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                if (node.end_lineno or node.lineno) - start + 1 > limit:
                    out.add(f"{name}.{node.name}")
    return out


def test_functions_fit_in_100_lines_but_the_listed_debts():
    found = long_functions()
    assert found - LONG_FUNCTIONS == set(), f"new functions over 100 lines: {sorted(found - LONG_FUNCTIONS)}"
    assert LONG_FUNCTIONS - found == set(), f"no longer over 100 lines, remove from the list: {LONG_FUNCTIONS - found}"
