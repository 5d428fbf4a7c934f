"""The hand-written structured SE(3) cubic (``benchmarks/handwritten/se3_cubic.c``)
against the generated code.

The hand-written rhs is the baseline ``benchmarks/bench_handwritten.py`` times
the generated C against, so it must compute the same function: it is written
from the equations (``generated/equations_se3.md``), not from the generated
code, and compared with the generated C (through ``load_system(..., "c")``,
the runtime's path) and the generated numpy at random poses, twists and random
SPD metrics.  The same comparison rejects the hand-written source with any one
of its terms dropped, so it can fail.
"""

from __future__ import annotations

import ctypes
import importlib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sasaki.backends.build import build_shared
from sasaki.dynamics import load_system

SOURCE = Path(__file__).resolve().parents[1] / "benchmarks" / "handwritten" / "se3_cubic.c"
NAME = "se3_cubic"
N = 34
RTOL = 1e-13

#: what is dropped -> (the exact text of the hand-written source, what replaces it)
MUTATIONS = {
    "nabla([W0, W1], W0) of the curvature": (" - u.v[q] - n02", " - n02"),
    "nabla(W0, W2) of the top row": (" - n02.v[q];", ";"),
    "the doubled ad^T term of nabla(x, x)": ("s[q] += s[q];", ";"),
    "ad_a^T I b of nabla(a, b)": (
        "    hs_adT(a->v, b->Iv, s);\n    if",
        "    s[0] = s[1] = s[2] = s[3] = s[4] = s[5] = 0.0;\n    if"),
    "ad_b^T I a of the pair nabla(a, b), nabla(b, a)": (
        "    hs_adT_add(b->v, a->Iv, s);\n    hs_bracket(a->v, b->v, br);\n    hs_symmv(",
        "    hs_bracket(a->v, b->v, br);\n    hs_symmv("),
    "the translation column of g hat(W0)": ("r[0] * w[3] + ", ""),
}


def _handwritten(source: str):
    lib = ctypes.CDLL(str(build_shared(source, "handwritten_se3_cubic")))
    fn = lib.handwritten_se3_cubic_rhs
    fn.argtypes = [ctypes.c_void_p] * 3
    fn.restype = None

    def rhs(y: np.ndarray, P: np.ndarray) -> np.ndarray:
        y, P = np.ascontiguousarray(y, float), np.ascontiguousarray(P, float)
        out = np.empty(N)
        fn(y.ctypes.data, P.ctypes.data, out.ctypes.data)
        return out

    return rhs


def _cases(count: int, seed: int = 27):
    """``count`` (state, I) pairs: a pose, three random twists, a random SPD metric."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        g = np.eye(4)
        g[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        g[:3, 3] = rng.normal(size=3)
        A = rng.standard_normal((6, 6))
        I = A @ A.T + 0.5 * np.eye(6)  # noqa: E741
        y = np.concatenate([g.ravel(), rng.normal(scale=2.0, size=18)])
        yield y, I


def _worst(rhs, reference) -> float:
    """Largest ``|rhs - ref|_inf / |ref|_inf`` over the cases; ``reference(y, I, Iinv)``."""
    worst = 0.0
    for y, I in _cases(50):  # noqa: E741
        Iinv = np.linalg.inv(I)
        want = reference(y, I, Iinv)
        got = rhs(y, np.concatenate([I.ravel(), Iinv.ravel()]))
        worst = max(worst, float(np.max(np.abs(got - want)) / np.max(np.abs(want))))
    return worst


def _generated_c(y, I, Iinv):  # noqa: E741
    return load_system(NAME, "c").bind(I=I, Iinv=Iinv).rhs(y)


def _generated_numpy(y, I, Iinv):  # noqa: E741
    return importlib.import_module(f"sasaki.generated.numpy_{NAME}").rhs(y, I, Iinv)


@pytest.mark.parametrize("reference", [_generated_c, _generated_numpy], ids=["c", "numpy"])
def test_handwritten_se3_cubic_rhs_is_the_generated_one(reference) -> None:
    """At 50 random poses, twists and SPD metrics the hand-written rhs equals the
    generated one (C and numpy) to 1e-13 relative (in the max norm)."""
    assert _worst(_handwritten(SOURCE.read_text()), reference) <= RTOL


@pytest.mark.parametrize("dropped", list(MUTATIONS))
def test_the_comparison_rejects_a_dropped_term(dropped: str) -> None:
    """The hand-written source with one term removed is far from the generated rhs."""
    text = SOURCE.read_text()
    cut, replacement = MUTATIONS[dropped]
    assert text.count(cut) == 1, cut
    mutated = text.replace(cut, replacement)
    assert _worst(_handwritten(mutated), _generated_c) > 1e-3
