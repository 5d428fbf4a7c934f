"""The content-keyed cache of ``python -m sasaki.derive``: what each output depends on.

A cached value is stored under the sha256 of everything that can change it
(:func:`unit_key`):

* the source files its code can run: the transitive closure of the imports
  of its entry modules inside this repository (:func:`import_closure`), read
  from the syntax tree, so imports inside functions count too;
* for a derivation of one functional, instead of all of ``functionals.py``,
  the fingerprint of that functional (:func:`functional_fingerprints`): its
  ``Functional(...)`` entry, the module-level helpers only it uses, and the
  rest of the module;
* the versions of Python and of the libraries that shape the output;
* the keys of the values it is built from (a render keys on the normal forms
  it prints) and any data files (the templates).

A stale hit would be a wrong generated file, a spurious miss only costs time,
so every approximation here errs towards including more: any name a helper
mentions counts as a use, and any module-level code that is not a helper
owned by other functionals belongs to every fingerprint.  The one thing the
fingerprint cannot see is a helper reached by a computed name (``globals()``)
rather than by its name.

Entries are pickles in :data:`CACHE_DIR` (``$SASAKI_DERIVE_CACHE``, default
``.cache/derive`` in the repository), one file per key, written atomically;
an unreadable entry is a miss.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.metadata
import json
import os
import pickle
import platform
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from sasaki.fileio import write_bytes

REPO = Path(__file__).resolve().parent.parent
CACHE_DIR = Path(os.environ.get("SASAKI_DERIVE_CACHE", REPO / ".cache" / "derive"))
FUNCTIONALS_FILE = REPO / "derive" / "functionals.py"
#: Bumped when the layout of an entry changes.
FORMAT = 1
#: Distributions whose version can change a generated file.
TOOLS = ("sympy", "mpmath", "jinja2", "MarkupSafe")
#: Entries unused for this long are deleted by :func:`prune`.
MAX_AGE_DAYS = 14

# Where the installed package ``sasaki.<sub>`` lives (pyproject's package-dir).
_ROOTS = {"derive": "derive", "generated": "generated", "templates": "templates"}


def available() -> bool:
    """Whether this is the source tree the keys read (not an installed copy)."""
    marks = (REPO / "derive" / "cache.py", REPO / "sasaki" / "layouts.py")
    return all(p.is_file() for p in marks)


def sha_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def module_file(module: str) -> Path | None:
    """The repository file of the dotted module ``module``, or None outside the repo."""
    parts = module.split(".")
    if parts[0] != "sasaki":
        return None
    if len(parts) > 1 and parts[1] in _ROOTS:
        base, rest = REPO / _ROOTS[parts[1]], parts[2:]
    else:
        base, rest = REPO / "sasaki", parts[1:]
    path = base.joinpath(*rest)
    if (path / "__init__.py").is_file():
        return path / "__init__.py"
    if path.with_suffix(".py").is_file():
        return path.with_suffix(".py")
    return None


def _module_name(path: Path) -> str:
    rel = path.relative_to(REPO).with_suffix("").parts
    top = {v: k for k, v in _ROOTS.items()}.get(rel[0])
    parts = ["sasaki", top, *rel[1:]] if top else list(rel)
    return ".".join(p for p in parts if p != "__init__")


def imported(path: Path) -> frozenset[str]:
    """Every module an import statement anywhere in ``path`` may load."""
    return _imports_in(_module_name(path), path.name == "__init__.py", path.read_text())


@functools.cache
def _imports_in(name: str, is_package: bool, text: str) -> frozenset[str]:
    package = name if is_package else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return frozenset(out)


def import_closure(modules: Iterable[str]) -> list[Path]:
    """Repository files that importing ``modules`` can execute, sorted.

    Follows every import statement (also inside functions) and adds each
    module's parent packages, whose ``__init__`` runs first.
    """
    todo = list(modules)
    seen: set[Path] = set()
    while todo:
        mod = todo.pop()
        parts = mod.split(".")
        for k in range(1, len(parts) + 1):
            path = module_file(".".join(parts[:k]))
            if path is not None and path not in seen:
                seen.add(path)
                todo.extend(imported(path))
    return sorted(seen)


def _owned_helpers(tree: ast.Module, blocks: dict[str, ast.AST]) -> dict[str, set[str]]:
    """Module-level functions used by one ``Functional`` entry and no shared code."""
    defs = {
        n.name: n
        for n in tree.body
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and not n.decorator_list
    }
    block_ids = {id(b) for b in blocks.values()}

    def names(node: ast.AST) -> set[str]:
        found, stack = set(), [node]
        while stack:
            n = stack.pop()
            if id(n) in block_ids and n is not node:
                continue
            if isinstance(n, ast.Name):
                found.add(n.id)
            stack.extend(ast.iter_child_nodes(n))
        return found

    def reach(roots: set[str]) -> set[str]:
        out, todo = set(), [r for r in roots if r in defs]
        while todo:
            d = todo.pop()
            if d not in out:
                out.add(d)
                todo.extend(r for r in names(defs[d]) if r in defs)
        return out

    shared_roots = set().union(*(names(n) for n in tree.body if n not in defs.values()))
    shared = reach(shared_roots)
    return {f: reach(names(b)) - shared for f, b in blocks.items()}


def _functional_blocks(tree: ast.Module) -> dict[str, ast.Call]:
    blocks = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Functional":
            for kw in node.keywords:
                if kw.arg == "name" and isinstance(kw.value, ast.Constant):
                    blocks[kw.value.value] = node
    return blocks


def functional_fingerprints(path: Path = FUNCTIONALS_FILE) -> dict[str, str]:
    """sha256 per functional of the part of ``functionals.py`` its derivation reads.

    That is its own ``Functional(...)`` entry, the module-level functions
    only it refers to (transitively), and everything else in the module
    except the other entries and the functions only they refer to.
    """
    return _fingerprints_of(path.read_text())


@functools.cache
def _fingerprints_of(src: str) -> dict[str, str]:
    tree = ast.parse(src)
    blocks = _functional_blocks(tree)
    owned = _owned_helpers(tree, blocks)
    all_owned = set().union(*owned.values()) if owned else set()
    spans = [(b.lineno, b.col_offset, b.end_lineno, b.end_col_offset) for b in blocks.values()]
    spans += [
        (n.lineno, 0, n.end_lineno + 1, 0)  # whole lines
        for n in tree.body
        if getattr(n, "name", None) in all_owned
    ]
    shared = _cut(src, spans)
    out = {}
    for name, block in blocks.items():
        helpers = [
            ast.get_source_segment(src, n)
            for n in tree.body
            if getattr(n, "name", None) in owned[name]
        ]
        text = json.dumps([shared, ast.get_source_segment(src, block), helpers])
        out[name] = sha_bytes(text.encode())
    return out


def _cut(src: str, spans: list[tuple[int, int, int, int]]) -> str:
    """``src`` with each (line, byte column, end line, end byte column) span removed.

    Each removed span leaves one NUL, so that text moved across a span
    still changes the result.  Positions are those of :mod:`ast` (lines from
    1, columns in UTF-8 bytes); spans must not overlap.
    """
    data = src.encode()
    starts = [0]
    for line in src.splitlines(keepends=True):
        starts.append(starts[-1] + len(line.encode()))
    pieces, pos = [], 0
    for l0, c0, l1, c1 in sorted(spans):
        a, b = starts[l0 - 1] + c0, starts[min(l1, len(starts)) - 1] + c1
        pieces.append(data[pos:a])
        pos = b
    pieces.append(data[pos:])
    return b"\0".join(pieces).decode()


def tool_versions() -> dict[str, str]:
    """Python and the versions of :data:`TOOLS` (read without importing them)."""
    out = {"python": f"{platform.python_implementation()} {sys.version} {platform.machine()}"}
    for dist in TOOLS:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "absent"
    return out


def file_digests(paths: Iterable[Path]) -> dict[str, str]:
    return {str(p.relative_to(REPO)): sha_bytes(p.read_bytes()) for p in sorted(set(paths))}


def unit_key(
    unit: str,
    modules: Iterable[str],
    functional: str | None = None,
    after: Iterable[str] = (),
    data: Iterable[Path] = (),
) -> str:
    """The cache key of ``unit``: sha256 of every input listed in the module docstring.

    ``modules`` are the entry modules whose import closure the unit runs;
    with ``functional`` set, ``functionals.py`` counts only through that
    functional's fingerprint; ``after`` are the keys of the units it is
    built from; ``data`` are further files it reads.
    """
    files = file_digests(import_closure(modules))
    fingerprint = functional_fingerprints().get(functional) if functional else None
    path = str(FUNCTIONALS_FILE.relative_to(REPO))
    if fingerprint is not None and path in files:
        # an entry the fingerprint cannot find keeps the digest of the whole file
        files[path] = "functional " + fingerprint
    record = {
        "format": FORMAT,
        "unit": unit,
        "files": files,
        "data": file_digests(data),
        "after": sorted(after),
        "tools": tool_versions(),
    }
    return sha_bytes(json.dumps(record, sort_keys=True).encode())


class Store:
    """Pickled values by key in ``folder``; every failure to read is a miss."""

    def __init__(self, folder: Path = CACHE_DIR):
        self.folder = Path(folder)

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def get(self, key: str) -> tuple[bool, object]:
        path = self._path(key)
        try:
            unit_key_, value = pickle.loads(path.read_bytes())
        except Exception:  # missing, truncated or from an incompatible version
            return False, None
        if unit_key_ != key:
            return False, None
        os.utime(path)  # recently used: kept by prune()
        return True, value

    def put(self, key: str, value: object) -> None:
        # atomic and durable; a failed write leaves the old entry and no temporary
        write_bytes(self._path(key), pickle.dumps((key, value), protocol=pickle.HIGHEST_PROTOCOL))

    def clear(self) -> None:
        """Delete every entry (``*.pkl``) and stray temporary (of a killed writer, as
        :mod:`sasaki.fileio` and earlier versions name them); nothing else in the folder."""
        if not self.folder.is_dir():
            return
        for path in [*self.folder.glob("*.pkl"), *self.folder.glob(".*.pkl.*.tmp")]:
            path.unlink(missing_ok=True)

    def prune(self, max_age_days: float = MAX_AGE_DAYS) -> None:
        """Delete entries not used for ``max_age_days``."""
        if not self.folder.is_dir():
            return
        limit = time.time() - max_age_days * 86400
        for path in self.folder.glob("*.pkl"):
            if path.stat().st_mtime < limit:
                path.unlink(missing_ok=True)
