"""Ideas of the numerical kernels that have one home, and the copies that read it.

* the C kernels' return statuses: :class:`sasaki.status.Status`, rendered into
  every generated source by ``make derive``;
* CF4's coefficients: :data:`sasaki.tableaux.CF4`, rendered for ``kernels/cf4.h``;
* the Newton--Schulz re-orthonormalisation of the numpy integrators:
  :mod:`sasaki.newton_schulz`.
"""
from __future__ import annotations

import ctypes
import os
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sasaki.backends import build
from sasaki.status import Status, c_defines
from sasaki.tableaux import CF4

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


#: the kernel's coefficient arrays, as Celledoni, Marthinsen and Owren (2003) give them
#: (products on the right: sasaki.tableaux.CF4's docstring), evaluated by the C compiler
_CF4_PAPER = {
    "CF4_S2": "0.5, 0.0, 0.0, 0.0",
    "CF4_S3": "0.0, 0.5, 0.0, 0.0",
    "CF4_S4R": "-0.5, 0.0, 1.0, 0.0",
    "CF4_S4V": "0.0, 0.0, 1.0, 0.0",
    "CF4_O1": "3.0 / 12.0, 2.0 / 12.0, 2.0 / 12.0, -1.0 / 12.0",
    "CF4_O2": "-1.0 / 12.0, 2.0 / 12.0, 2.0 / 12.0, 3.0 / 12.0",
    "CF4_OV": "1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0",
}


@needs_cc
def test_rendered_cf4_coefficients_are_the_tableaus_doubles():
    """The doubles the C compiler reads from the rendered literals are the tableau's, and
    the quotients of the method's rationals, bit for bit."""
    names = list(_CF4_PAPER)
    body = "".join(
        f"static const double PAPER_{n}[4] = {{{v}}};\n" for n, v in _CF4_PAPER.items())
    copy = "".join(f"    memcpy(out + {4 * i}, {n}, sizeof {n});\n"
                   f"    memcpy(paper + {4 * i}, PAPER_{n}, sizeof {n});\n"
                   for i, n in enumerate(names))
    source = ("#include <string.h>\n" + _rendered_block() + body
              + "void cf4_values(double* out, double* paper)\n{\n" + copy + "}\n")
    lib = _compile("one_home_cf4", source)
    out = (ctypes.c_double * (4 * len(names)))()
    paper = (ctypes.c_double * (4 * len(names)))()
    lib.cf4_values(out, paper)
    got = {n: list(out[4 * i : 4 * i + 4]) for i, n in enumerate(names)}
    assert got == {n: list(paper[4 * i : 4 * i + 4]) for i, n in enumerate(names)}
    a, (s2, s3, s4) = CF4.rk.a, [alpha for _, alpha in CF4.stages]
    want = {"CF4_S2": s2, "CF4_S3": s3, "CF4_S4R": s4, "CF4_S4V": a[3],
            "CF4_O1": CF4.output[0], "CF4_O2": CF4.output[1], "CF4_OV": CF4.rk.b}
    assert got == {n: [float(x) for x in v] for n, v in want.items()}
    assert got["CF4_S2"] == list(a[1]) and got["CF4_S3"] == list(a[2])


def test_cf4_kernel_defines_no_coefficients_of_its_own():
    text = (REPO / "templates" / "c" / "kernels" / "cf4.h").read_text()
    assert not re.search(r"static const double CF4_", text)
    assert "CF4_O1" in text  # it reads the rendered ones


def _sources(folder: str = "sasaki") -> dict[str, str]:
    return {str(p.relative_to(REPO)): p.read_text() for p in sorted((REPO / folder).rglob("*.py"))}


def test_newton_schulz_step_has_one_home():
    step = re.compile(r"1\.5 \* (?:np\.eye\(3\)|_I3)")
    assert [f for f, text in _sources().items() if step.search(text)] == [
        "sasaki/newton_schulz.py"]


def test_reorthonormalise_halves_the_digits_of_the_drift():
    """One step squares the distance from SO(3) (up to a constant): 1e-6 -> ~1e-11."""
    from sasaki.newton_schulz import reorthonormalise

    rng = np.random.default_rng(3)
    R = Rotation.random(6, random_state=4).as_matrix() + 1e-6 * rng.normal(size=(6, 3, 3))
    Y = np.concatenate([rng.normal(size=(6, 2)), R.reshape(6, 9), rng.normal(size=(6, 3))], 1)
    before = Y.copy()
    assert np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max() >= 1e-6
    reorthonormalise(Y, [2])
    R1 = Y[:, 2:11].reshape(6, 3, 3)
    drift = np.abs(np.swapaxes(R1, -1, -2) @ R1 - np.eye(3)).max()
    assert drift <= 1e-10
    assert np.array_equal(Y[:, :2], before[:, :2]) and np.array_equal(Y[:, 11:], before[:, 11:])
    y = before[0].copy()  # one state, (n,)
    reorthonormalise(y, [2])
    assert np.abs(y - Y[0]).max() <= 1e-15


def test_cf4_step_has_one_home():
    """The step's structure (stages, output factors) is written once, in backends/cf4.py;
    integration's partial steps and the reference integrator both go through it."""
    scheme = re.compile(r"for \w+ in CF4\.output")
    assert [f for f, text in _sources().items() for _ in scheme.finditer(text)] == [
        "sasaki/backends/cf4.py"]


def test_partial_cf4_steps_are_the_reference_integrators_steps():
    """A full-length partial step of a trajectory is the step the numpy integrator took,
    to rounding (the vectorised and the single-state exponentials of so3)."""
    from sasaki.backends.cf4 import cf4_integrate
    from sasaki.dynamics import load_system
    from sasaki.integration import cf4_step

    sysm = load_system("cubic", backend="numpy")
    J = np.diag([1.0, 2.0, 3.0])
    b = sysm.bind(J=J)
    rng = np.random.default_rng(5)
    y0 = np.concatenate([Rotation.from_rotvec(rng.normal(size=3)).as_matrix().ravel(),
                         rng.normal(size=9)])
    states = cf4_integrate(sysm.module, y0, 0.05, 4, b._kw)
    steps = cf4_step(b, states[:-1], 0.05)
    assert np.abs(steps - states[1:]).max() <= 1e-14


def test_gauss_legendre_nodes_have_one_home():
    assert [f for f, text in _sources().items() if "leggauss" in text] == ["sasaki/tableaux.py"]


@pytest.mark.parametrize("d", [1, 2, 3, 5])
def test_collocation_and_quadrature_share_the_gauss_rule(d):
    """The collocation grid of sasaki.ocp is the rule of Trajectory.quad, bit for bit, and
    the rule integrates polynomials of degree 2 d - 1 exactly."""
    from sasaki.ocp.collocation import Gauss
    from sasaki.tableaux import gauss_legendre

    x, w = gauss_legendre(d)
    g = Gauss.of_degree(d)
    assert np.array_equal(g.c, np.concatenate(([0.0], x))) and np.array_equal(g.w, w)
    for k in range(2 * d):
        assert abs(w @ x**k - 1.0 / (k + 1)) <= 1e-15
