"""The import graph of ``sasaki`` (runtime) and ``sasaki.derive`` (derivation) has no cycles.

Every ``import`` statement counts, including those inside functions: a
function-local import is how a cycle is usually hidden (``experiment`` and
``plot`` imported each other that way), and it still couples the two modules,
so a change to one can break the other at call time.

An edge goes to the most specific module a statement names (``from .bvp
import solve`` -> ``sasaki.bvp.solve`` if that is a module, else
``sasaki.bvp``), not to the parent packages the interpreter also initialises:
a package's ``__init__`` re-exporting its submodules is not a cycle.  For
the same reason an import of a module's own ancestor package (``import
sasaki`` for ``sasaki.__version__`` in ``sasaki.bvp.solution``) is no edge:
the interpreter has initialised that package before the module itself.
"""
from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
#: source folder -> installed package name (pyproject's package-dir)
PACKAGES = {"sasaki": "sasaki", "derive": "sasaki.derive"}

#: cycles (as sorted module tuples) that exist today and are being removed elsewhere
def _modules() -> dict[str, Path]:
    mods = {}
    for folder, package in PACKAGES.items():
        for path in sorted((REPO / folder).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(REPO / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            mods[".".join([package, *parts])] = path
    return mods


def _base(module: str, path: Path, level: int, name: str | None) -> str:
    """The absolute module of ``from <level dots><name> import ...`` in ``module``."""
    if level == 0:
        return name or ""
    pkg = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    pkg = pkg[: len(pkg) - (level - 1)]
    return ".".join(pkg + ([name] if name else []))


def _imports(module: str, path: Path, known: set[str]) -> set[str]:
    """Modules of ``known`` that ``module`` imports anywhere in its file."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _base(module, path, node.level, node.module)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                       for a in node.names]
        else:
            continue
        out.update(t for t in targets if t in known and not _is_ancestor(t, module))
    return out


def _is_ancestor(package: str, module: str) -> bool:
    """``module`` is ``package`` or inside it: the import adds no new dependency."""
    return module == package or module.startswith(package + ".")


def import_graph() -> dict[str, set[str]]:
    """``module -> modules it imports``, over ``sasaki`` and ``sasaki.derive``."""
    mods = _modules()
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def cycles(graph: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The strongly connected components with more than one module (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[tuple[str, ...]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(tuple(sorted(comp)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def test_graph_sees_the_modules_and_their_imports():
    g = import_graph()
    assert {"sasaki.fileio", "sasaki.experiment", "sasaki.derive.codegen"} <= set(g)
    assert "sasaki.fileio" in g["sasaki.experiment"]  # from .fileio import ...
    assert "sasaki.fileio" in g["sasaki.plot"]
    assert "sasaki.fileio" in g["sasaki.derive.__main__"]  # function-local
    assert "sasaki.layouts" in g["sasaki.derive.driver"]


def test_cycle_finder_finds_a_planted_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e"}}
    assert cycles(g) == [("a", "b", "c")]


def test_no_import_cycles():
    found = cycles(import_graph())
    assert not found, f"import cycles: {found}"
