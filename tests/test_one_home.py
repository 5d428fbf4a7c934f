"""Ideas of the numerical kernels that have one home, and the copies that read it.

* the C kernels' return statuses: :class:`sasaki.status.Status`, rendered into
  every generated source by ``make derive``.
"""
from __future__ import annotations

import ctypes
import os
import re
from pathlib import Path

import pytest

from sasaki.backends import build
from sasaki.status import Status, c_defines

REPO = Path(__file__).resolve().parents[1]
KERNELS = sorted((REPO / "templates" / "c" / "kernels").glob("*.h"))
SYSTEM_C = REPO / "templates" / "c" / "system.c.jinja"
GENERATED_C = sorted((REPO / "generated").glob("c_*.c"))
HAVE_CC = build.have_compiler() and os.environ.get("SASAKI_BACKEND", "auto") != "numpy"
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler (or SASAKI_BACKEND=numpy)")

_DEFINE = re.compile(r"^#define (STATUS_\w+) \(?(-?\d+)\)?$", re.M)


def _rendered_block() -> str:
    from sasaki.derive.codegen import kernel_constants

    return kernel_constants.render()


def _compile(name: str, source: str) -> ctypes.CDLL:
    return ctypes.CDLL(str(build.build_shared(source, name)))


@needs_cc
def test_rendered_statuses_compile_to_the_enum_values():
    """What the C compiler reads from the rendered block is what Python compares with."""
    names = [cname for cname, _ in c_defines()]
    source = (_rendered_block() + "\nint status_value(int i)\n{\n    static const int v[] = {"
              + ", ".join(names) + "};\n    return v[i];\n}\n")
    lib = _compile("one_home_status", source)
    got = {cname: lib.status_value(i) for i, cname in enumerate(names)}
    assert got == {f"STATUS_{name}": int(m) for name, m in Status.__members__.items()}
    assert got["STATUS_LIMIT_SPENT"] == -3 and got["STATUS_OK"] == 0  # what the kernels return


@pytest.mark.skipif(not GENERATED_C, reason="generated/ not present")
def test_every_generated_source_holds_the_enum():
    want = [(f"STATUS_{name}", int(m)) for name, m in Status.__members__.items()]
    for path in GENERATED_C:
        found = [(n, int(v)) for n, v in _DEFINE.findall(path.read_text())]
        assert found == want, path.name


def test_kernels_return_no_bare_status_numbers():
    """Every status the C returns is a STATUS_ name (the flags 0 / 1 of helpers aside)."""
    bare = re.compile(r"\breturn\s+-\d+\s*;|\bstatus\s*=\s*-?\d+\s*[;,]|\(-\d+\)")
    for path in [*KERNELS, SYSTEM_C]:
        text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)  # comments aside
        hits = [m.group(0) for m in bare.finditer(text)]
        assert not hits, f"{path.name}: {hits}"


@pytest.mark.parametrize("module", ["sasaki/bvp/shooting.py", "sasaki/dynamics.py"])
def test_python_reads_statuses_by_name(module):
    """The Python that reads a kernel's status compares it with ``Status``, not numbers."""
    text = (REPO / module).read_text()
    bare = re.compile(r"\b(?:rc|status)\s*(?:==|!=)\s*-?\d"
                      r"|\b(?:rc|status)\s+(?:not\s+)?in\s+\(-?\d")
    assert not bare.findall(text)
    assert "Status." in text
