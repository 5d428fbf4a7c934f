"""Toy first-order systems for the code-generation tests (tests only, never derive/).

They are assembled with :func:`sasaki.derive.first_order.build_system` and
:mod:`sasaki.derive.so3` directly from the left-trivialised equations (jets
``W_{k+1} = W_k' + nabla_{W0} W_k`` of :mod:`sasaki.layouts`), so the code
generators and backends are tested on small systems that do not need the
variational engine (``sasaki.derive.pipeline``).  Names and layouts are those of
:data:`sasaki.layouts.LAYOUTS`.

* ``cubic_tension``:  W0' = W1 - nabla(W0,W0), W1' = W2 - nabla(W0,W1),
  W2' = -nabla(W0,W2) - R(W1,W0)W0 + eps^2 W1
* ``cubic``: the same with eps = 0
* ``quintic_tension``: Wk' = W(k+1) - nabla(W0,Wk) for k < 4,
  W4' = -nabla(W0,W4) - R(W1,W2)W0 - R(W3,W0)W0 + eps2^2 W3
  + eps2^2 R(W1,W0)W0 - eps1^2 W1
"""
from __future__ import annotations

import functools

from sasaki.backends import generated_dir  # noqa: F401  (re-exported for tests)
from sasaki.derive.first_order import build_system, param_symbols, state_symbols
from sasaki.derive.so3 import identity_inertia, symbolic_inertia
from sasaki.layouts import LAYOUTS

TOY_NAMES = ("cubic", "cubic_tension", "quintic_tension")


def _chain(inertia, f, top):
    """W_k' = W_{k+1} - nabla(W0, W_k) for the lower jets, ``top`` for the last one."""
    W = [f[name] for name, size in LAYOUTS_VEC(f)]
    out = {}
    for k in range(len(W) - 1):
        out[f"W{k}"] = W[k + 1] - inertia.nabla(W[0], W[k])
    out[f"W{len(W) - 1}"] = top
    return out


def LAYOUTS_VEC(f):
    return [(k, 3) for k in sorted(k for k in f if k.startswith("W"))]


def make_system(name: str, identity: bool = False):
    """Build the toy ``name`` (one of :data:`TOY_NAMES`), general symmetric J or J = I."""
    inertia = identity_inertia() if identity else symbolic_inertia()
    f = state_symbols(tuple(LAYOUTS[name]))
    n, Rm = inertia.nabla, inertia.curvature
    W = [f[k] for k, _ in LAYOUTS_VEC(f)]
    params = {p.name: p for p in param_symbols(name, inertia)}
    if name in ("cubic", "cubic_tension"):
        top = -n(W[0], W[2]) - Rm(W[1], W[0], W[0])
        if name == "cubic_tension":
            eps = params["eps"].symbols[0]
            top = top + eps**2 * W[1]
        doc = "toy Riemannian cubic" + (" in tension" if name == "cubic_tension" else "")
    elif name == "quintic_tension":
        e1 = params["eps1"].symbols[0]
        e2 = params["eps2"].symbols[0]
        top = (
            -n(W[0], W[4])
            - Rm(W[1], W[2], W[0])
            - Rm(W[3], W[0], W[0])
            + e2**2 * W[3]
            + e2**2 * Rm(W[1], W[0], W[0])
            - e1**2 * W[1]
        )
        doc = "toy Riemannian quintic in tension"
    else:
        raise ValueError(name)
    vec = _chain(inertia, f, top)
    return build_system(
        name, inertia, vec, f, label="toy", doc=doc, extra={"source": "tests._toy_systems"}
    )


@functools.cache
def toy_system(name: str, identity: bool = False):
    return make_system(name, identity)


# ---------------------------------------------------------------------------
# Where the tests get generated code from
# ---------------------------------------------------------------------------
import atexit  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

_TMP: dict = {}


def generated_available(name: str) -> bool:
    """True if ``make derive`` has written ``generated/numpy_<name>.py``."""

    return (generated_dir() / f"numpy_{name}.py").exists()


@functools.cache
def real_system(name: str):
    """The derived FirstOrderSystem of ``name`` from ``sasaki.derive.pipeline``."""
    from sasaki.derive.pipeline import all_systems

    for s in all_systems():
        if s.name == name:
            return s
    raise KeyError(name)


def _tmpdir() -> Path:
    if "dir" not in _TMP:
        d = Path(tempfile.mkdtemp(prefix="sasaki-toy-gen-"))
        atexit.register(shutil.rmtree, d, True)
        _TMP["dir"] = d
    return _TMP["dir"]


@functools.cache
def toy_directory(name: str, identity: bool = False) -> Path:
    """Render the toy ``name`` into a (process-wide) temporary directory."""
    from sasaki.derive.codegen import render

    d = _tmpdir() / (f"{name}_identity" if identity else name)
    d.mkdir(exist_ok=True)
    for fname, text in render(toy_system(name, identity)).items():
        (d / fname).write_text(text)
    return d


def source_for(name: str):
    """``(directory, FirstOrderSystem)`` to test ``name`` against, or None.

    The real generated code (``directory=None``, i.e. ``sasaki.generated``)
    when ``generated/numpy_<name>.py`` exists; otherwise the toy rendered into
    a temporary directory if there is one; otherwise None (the test skips).
    """
    if generated_available(name):
        return None, real_system(name)
    if name in TOY_NAMES:
        return toy_directory(name), toy_system(name)
    return None


SKIP_REASON = (
    "generated/numpy_{name}.py is absent and there is no toy for it "
    "(run `make derive` to test the real generated code)"
)
