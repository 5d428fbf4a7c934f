"""``python -m sasaki.derive``: regenerate ``generated/`` (``make derive``).

Writes, deterministically (no timestamps, sorted, hash-seed independent):

* per system: the numpy module and the C source/header (:mod:`.codegen`);
* ``equations.md`` and ``equations.tex``: every derived system;
* ``paper_check.json`` and ``paper_check.md``: the verdicts;
* ``theory_check.json`` and ``theory_check.md``: the general-manifold verdicts
  (:mod:`sasaki.derive.theory`);
* ``manifest.json``: sha256 of every output and input, and tool versions.

What is computed where, and the cache that lets an unchanged unit be reused,
are in :mod:`sasaki.derive.driver` and :mod:`sasaki.derive.cache`.

``--check`` re-derives everything without the cache, renders into a
temporary folder and compares it with ``generated/`` file by file, exiting 1
on any difference (``make check-generated``).  ``--out DIR`` writes
elsewhere; ``--no-cache`` neither reads nor writes the cache.
"""

from __future__ import annotations

import argparse
import difflib
import os
import sys
import tempfile
import time
from pathlib import Path

from . import timings
from .cache import Store
from .cache import available as cache_available
from .driver import GENERATED, render_all, unbounded_sympy_cache

KEEP = {"__init__.py"}  # hand-written package marker, not generated


def write(out: dict[str, str], folder: Path) -> None:
    """Make ``folder`` hold exactly ``out`` (plus :data:`KEEP`), touching only changed files."""
    from sasaki.fileio import write_text

    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.iterdir():
        if old.is_file() and old.name not in KEEP and old.name not in out:
            old.unlink()
    for name, text in sorted(out.items()):
        path = folder / name
        if path.exists() and path.read_text() == text:
            continue
        write_text(path, text)


def check(out: dict[str, str], folder: Path) -> list[str]:
    """Differences between ``out`` and ``folder`` as readable lines."""
    problems: list[str] = []
    present = {p.name for p in folder.iterdir() if p.is_file() and p.name not in KEEP}
    for name in sorted(present - set(out)):
        problems.append(f"stale file not generated any more: generated/{name}")
    for name, text in sorted(out.items()):
        path = folder / name
        if not path.exists():
            problems.append(f"missing: generated/{name}")
            continue
        old = path.read_text()
        if old != text:
            diff = difflib.unified_diff(
                old.splitlines(),
                text.splitlines(),
                f"generated/{name}",
                "regenerated",
                lineterm="",
                n=1,
            )
            problems.append("\n".join(list(diff)[:40]))
    return problems


def check_folder(out: dict[str, str], folder: Path) -> list[str]:
    """:func:`check` of ``out`` as written to disk (so newline handling is that of write)."""
    with tempfile.TemporaryDirectory() as tmp:
        write(out, Path(tmp))
        regenerated = {n: (Path(tmp) / n).read_text() for n in out}
    return check(regenerated, folder)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sasaki.derive", description=__doc__.split("\n")[0])
    p.add_argument(
        "--check",
        action="store_true",
        help="re-derive without the cache into a temp dir and diff against generated/",
    )
    p.add_argument(
        "--out", type=Path, default=GENERATED, help="output folder (default: generated/)"
    )
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        help="with --check: save the units it derives into DIR, emptied first "
        "(a cache the slow warm-cache test reuses)",
    )
    p.add_argument("--workers", type=int, default=None, help="processes (default: up to 2)")
    p.add_argument("--quiet", action="store_true")
    p.add_argument(
        "--timings",
        action="store_true",
        help="print on stdout the CPU seconds of every unit computed, by phase (a Markdown table)",
    )
    a = p.parse_args(argv)
    log = (lambda *x: None) if a.quiet else (lambda *x: print(*x, file=sys.stderr, flush=True))
    t0, c0, k0 = time.perf_counter(), time.process_time(), timings.children_cpu()
    head = timings.machine()  # the load before the run adds to it
    spent: dict[str, timings.Timing] | None = {} if a.timings else None
    code = _run(a, p, log, spent)
    if spent is not None:
        timings.account(spent, time.process_time() - c0, timings.children_cpu() - k0,
                        time.perf_counter() - t0)
        workers = a.workers or min(2, os.cpu_count() or 1)
        print(timings.table(spent, f"{head}; {workers} worker(s)"), end="")
    return code


def _run(a: argparse.Namespace, p: argparse.ArgumentParser, log, spent) -> int:
    """Derive, then write or check; the exit code."""
    t0 = time.perf_counter()
    unbounded_sympy_cache()
    # an installed copy has no source tree to key on: derive everything
    store = None if a.check or a.no_cache or not cache_available() else Store()
    if a.record is not None:
        if not a.check:
            p.error("--record goes with --check")
        # an empty store: the check still reads nothing it did not derive itself.
        # Only the store's own entries go (DIR is a user's path: never rmtree it)
        store = Store(a.record)
        store.clear()
    out = render_all(log, a.workers, store, spent)
    if a.check:
        problems = check_folder(out, a.out)
        if problems:
            print("generated/ is not current; run `make derive`:", file=sys.stderr)
            print("\n".join(problems), file=sys.stderr)
            return 1
        log(f"generated/ is current ({len(out)} files, {time.perf_counter() - t0:.1f} s)")
        return 0
    write(out, a.out)
    log(f"wrote {len(out)} files to {a.out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
