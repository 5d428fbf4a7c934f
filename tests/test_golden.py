"""Golden files of the code generator: a toy rendered file by file against tests/golden/.

The toy is the Riemannian cubic of :mod:`_toy_systems` with J = I (small
expressions, so it renders in about a second), through the real
:func:`sasaki.derive.codegen.render`: its numpy module, C source and C header
are compared byte for byte with ``tests/golden/cubic_identity/``.  A change to
the templates, the kernels of ``templates/c/kernels/``, the printers or the CSE
shows up here first, as a unified diff, long before the full re-derivation
check (``make check-generated``).  After an intended change, refresh with
``make update-golden`` (``pytest tests/test_golden.py --update-golden``) and
review the diff of tests/golden/ like code.
"""
from __future__ import annotations

import difflib
from pathlib import Path

import _toy_systems as toys
import pytest

from sasaki.derive import codegen

GOLDEN = Path(__file__).resolve().parent / "golden" / "cubic_identity"
_MAX_DIFF_LINES = 400


def _diff(name: str, expected: str, actual: str) -> list[str]:
    lines = list(difflib.unified_diff(
        expected.splitlines(keepends=True), actual.splitlines(keepends=True),
        fromfile=f"tests/golden/cubic_identity/{name}", tofile=f"rendered {name}",
    ))
    if len(lines) > _MAX_DIFF_LINES:
        lines = lines[:_MAX_DIFF_LINES] + [f"... ({len(lines) - _MAX_DIFF_LINES} more lines)\n"]
    return lines


def _update(files: dict[str, str]) -> None:
    GOLDEN.mkdir(parents=True, exist_ok=True)
    for old in GOLDEN.iterdir():
        if old.name not in files:
            old.unlink()
    for name, text in files.items():
        (GOLDEN / name).write_text(text)


def test_rendered_toy_matches_golden_files(request):
    files = codegen.render(toys.make_system("cubic", identity=True))
    assert set(files) == {"numpy_cubic.py", "c_cubic.c", "c_cubic.h"}
    if request.config.getoption("--update-golden"):
        _update(files)
    present = {p.name for p in GOLDEN.iterdir()} if GOLDEN.is_dir() else set()
    problems: list[str] = []
    for name in sorted(present - set(files)):
        problems.append(f"stale golden file, not rendered any more: {name}\n")
    for name, text in sorted(files.items()):
        if name not in present:
            problems.append(f"missing golden file: tests/golden/cubic_identity/{name}\n")
        else:
            problems += _diff(name, (GOLDEN / name).read_text(), text)
    if problems:
        pytest.fail(
            "the rendered toy differs from tests/golden/cubic_identity/ (if intended, run "
            "`make update-golden` and review the diff):\n" + "".join(problems),
            pytrace=False,
        )
