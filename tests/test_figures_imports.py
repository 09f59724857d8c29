"""taichipile.figures has no import cycle: every import between its modules, at the top
of a module or inside a function, and the registry's imports of the quantity modules by
name, form a graph without a cycle (the report pipeline is one direction: scales and rows
at the bottom, the quantities above them, the registry and the report on top)."""

from __future__ import annotations

import ast
from pathlib import Path

import taichipile.figures as tf
from taichipile.figures import scales

PACKAGE = "taichipile.figures"
ROOT = Path(tf.__file__).parent


def modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join((PACKAGE, *parts))
        out[name.removesuffix(".__init__")] = path
    return out


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The package's modules that ``name`` imports (a name imported from a package counts
    as that submodule where it is one, else as the package)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            subs = {f"{target}.{a.name}" for a in node.names} & set(known)
            out |= subs
            if len(subs) < len(node.names) and target in known:
                out.add(target)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
    out.discard(name)
    return out


def graph() -> dict[str, set[str]]:
    known = modules()
    g = {name: imports(name, path, known) for name, path in known.items()}
    # the registry imports the quantity modules by name (importlib)
    g[f"{PACKAGE}.registry"] |= {
        f"{PACKAGE}.quantities.{q}" for qs in scales.QUANTITIES.values() for q in qs
    }
    return g


def cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``g`` (its modules in order), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(v: str) -> list[str] | None:
        state[v] = 1
        stack.append(v)
        for w in sorted(g.get(v, ())):
            if state.get(w) == 1:
                return stack[stack.index(w) :] + [w]
            if w not in state and (found := visit(w)):
                return found
        stack.pop()
        state[v] = 2
        return None

    for v in sorted(g):
        if v not in state and (found := visit(v)):
            return found
    return None


def test_the_cycle_finder_finds_a_cycle():
    assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_graph_sees_function_level_and_registry_imports():
    g = graph()
    assert f"{PACKAGE}.registry" in g[f"{PACKAGE}.report"]  # inside a function
    assert f"{PACKAGE}.quantities.dip" in g[f"{PACKAGE}.registry"]
    assert f"{PACKAGE}.rows" in g[f"{PACKAGE}.quantities.dip"]


def test_figures_has_no_import_cycle():
    found = cycle(graph())
    assert found is None, " -> ".join(m.removeprefix(PACKAGE + ".") for m in found)


def test_no_pipeline_of_its_own_remains():
    """The paper and stress scales run the same report code: no paper_report,
    paper_plots, paper_roughness or stress_scale module."""
    left = {p.stem for p in ROOT.glob("*.py")} & {
        "paper_report",
        "paper_plots",
        "paper_roughness",
        "stress_scale",
    }
    assert not left
