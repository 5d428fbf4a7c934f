"""The shape of the code: no import cycle, small functions and modules, and a runtime
that never imports the derivation.

The import graph of ``sasaki`` (runtime) and ``sasaki.derive`` (derivation) has no cycles.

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

import pytest

REPO = Path(__file__).resolve().parent.parent
#: source folder -> installed package name (pyproject's package-dir)
PACKAGES = {"sasaki": "sasaki", "derive": "sasaki.derive"}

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


# ---------------------------------------------------------------------------
# sizes: functions under 80 lines, modules under 800, in the runtime
# ---------------------------------------------------------------------------
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 800
#: functions allowed over the limit: none
LONG_FUNCTIONS_ELSEWHERE: dict[str, set[str]] = {}


def _runtime_files() -> list[Path]:
    return [p for p in sorted((REPO / "sasaki").rglob("*.py")) if "__pycache__" not in p.parts]


def long_functions(path: Path, limit: int = MAX_FUNCTION_LINES) -> dict[str, int]:
    """``qualified name -> lines`` of the functions in ``path`` longer than ``limit``
    (from ``def`` to the last line of the body, without the docstring: a public
    function's numpydoc of every parameter is documentation, not logic)."""
    out: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    lines = child.end_lineno - child.lineno + 1
                    doc = child.body[0] if child.body else None
                    if (isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant)
                            and isinstance(doc.value.value, str)):
                        lines -= doc.end_lineno - doc.lineno + 1
                    if lines > limit:
                        out[name] = lines
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(path.read_text(), str(path)), "")
    return out


def test_long_function_finder_counts_a_planted_function(tmp_path):
    body = "".join(f"        x{i} = {i}\n" for i in range(80))
    f = tmp_path / "m.py"
    f.write_text("class A:\n    def short(self):\n        return 1\n\n"
                 "    def long(self):\n" + body + "        return 0\n")
    assert long_functions(f) == {"A.long": 82}
    assert long_functions(f, limit=82) == {}


def test_no_function_is_over_80_lines():
    found = {}
    for path in _runtime_files():
        rel = path.relative_to(REPO).as_posix()
        over = {n: k for n, k in long_functions(path).items()
                if n not in LONG_FUNCTIONS_ELSEWHERE.get(rel, set())}
        if over:
            found[rel] = over
    assert not found, f"functions over {MAX_FUNCTION_LINES} lines: {found}"


def test_no_module_is_over_800_lines():
    found = {p.relative_to(REPO).as_posix(): n for p in _runtime_files()
             if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not found, f"modules over {MAX_MODULE_LINES} lines: {found}"


# ---------------------------------------------------------------------------
# the runtime never imports the derivation
# ---------------------------------------------------------------------------
_IMPORT_ALL = r"""
import importlib, json, sys
loaded, missing = [], {}
for name in json.loads(sys.argv[1]):
    try:
        importlib.import_module(name)
        loaded.append(name)
    except ImportError as e:  # an optional dependency not installed: named, not hidden
        if (e.name or "").split(".")[0] == "sasaki":
            raise
        missing[name] = e.name
print(json.dumps({"loaded": loaded, "missing": missing,
                  "modules": sorted(m for m in sys.modules if m.split(".")[0] in
                                    ("sasaki", "sympy", "jinja2"))}))
"""


def _imported(names: list[str], env: dict) -> dict:
    """What importing ``names`` in a fresh interpreter loads (see :data:`_IMPORT_ALL`)."""
    import json
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _IMPORT_ALL, json.dumps(names)],
                       capture_output=True, text=True, cwd=REPO, timeout=300,
                       env={**env, "PYTHONPATH": str(REPO)})
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout)


def test_the_import_check_sees_a_planted_import(clean_env):
    import importlib.util

    if importlib.util.find_spec("sympy") is None:
        pytest.skip("sympy is not installed")
    assert "sympy" in _imported(["sasaki.layouts", "sympy"], clean_env)["modules"]


def test_the_runtime_never_imports_the_derivation(clean_env):
    """Import every module of ``sasaki/`` in a fresh interpreter: neither
    ``sasaki.derive`` nor sympy or jinja2 (the derivation's dependencies) is loaded."""
    runtime = sorted(m for m in _modules() if not m.startswith("sasaki.derive"))
    assert "sasaki.cli" in runtime and "sasaki.sweep.run" in runtime
    seen = _imported(runtime, clean_env)
    assert set(seen["loaded"]) | set(seen["missing"]) == set(runtime)
    assert len(seen["loaded"]) > 0.9 * len(runtime), seen["missing"]
    bad = [m for m in seen["modules"] if m.startswith(("sasaki.derive", "sympy", "jinja2"))]
    assert not bad, f"the runtime imported {bad[:10]}"


def test_long_function_finder_leaves_out_the_docstring(tmp_path):
    body = "".join(f"    x{i} = {i}\n" for i in range(70))
    doc = '    """' + "\n".join(f"    line {i}" for i in range(40)) + '\n    """\n'
    f = tmp_path / "m.py"
    f.write_text("def documented():\n" + doc + body + "    return 0\n")
    assert long_functions(f) == {}  # 72 lines of code under 41 of docstring
    assert long_functions(f, limit=71) == {"documented": 72}
