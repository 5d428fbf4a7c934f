"""The paper check (derive/paper_check/): every verdict is re-computed here.

The verdicts come from exact rational evaluation of each printed equation on
the derived flow (see the module docstring); these tests re-run those
computations, assert the verdicts and the computed corrections, and show
that the check can fail: a deliberately corrupted transcription of an
equation that matches turns into DIFFERS, and its computed correction
recovers the printed equation.
"""

from __future__ import annotations

import json
import random
from fractions import Fraction

import pytest

sp = pytest.importorskip("sympy")

from sasaki.derive import paper_check as pc  # noqa: E402
from sasaki.derive.exact import ExactSO3  # noqa: E402
from sasaki.derive.paper_check import checks  # noqa: E402
from sasaki.derive.paper_check import transcriptions as tr  # noqa: E402
from sasaki.derive.paper_check import vocabulary as vo  # noqa: E402
from sasaki.derive.pipeline import derive  # noqa: E402
from sasaki.derive.so3 import cross as matrix_cross  # noqa: E402
from sasaki.derive.so3 import identity_inertia, rational_inertia  # noqa: E402

# shares the derivation caches with the other derive-heavy tests (conftest.py)
pytestmark = pytest.mark.xdist_group("derive")

EXPECTED = {
    "eq: sasaki_geodesic_TM": "MATCHES",
    "sasaki_TSO3": "MATCHES",
    "eq: cubic_tension": "MATCHES",
    "cubic_tension_SO3": "DIFFERS",
    "geodesic_T2M": "DIFFERS",
    "corollary_2jet": "DIFFERS",
    "geodesic_T2SO3": "DIFFERS",
    "eq: quintic_tension": "MATCHES",
    "eq: quintics_tension_biinvariant": "DIFFERS",
    "eq: quintics_in_tension_left-invariant": "MATCHES",
}


@pytest.fixture(scope="module")
def results() -> list[dict]:
    return pc.run()


@pytest.fixture(scope="module")
def by_label(results) -> dict[str, dict]:
    return {r["label"]: r for r in results}


def test_labels_in_table_order(results):
    assert [r["label"] for r in results] == list(EXPECTED)
    assert list(pc.LABELS) == list(EXPECTED)


def test_output_keys_and_json(results):
    for r in results:
        assert {"label", "verdict", "convention", "residual", "corrected_latex"} <= set(r)
        assert set(r) <= {
            "label",
            "verdict",
            "convention",
            "residual",
            "corrected_latex",
            "paper_latex",
            "detail",
        }
        Fraction(r["residual"])  # an exact rational, as a string
    json.dumps(results)  # JSON-friendly


@pytest.mark.parametrize("label", list(EXPECTED))
def test_verdict(by_label, label):
    r = by_label[label]
    assert r["verdict"] == EXPECTED[label]
    if r["verdict"] == "MATCHES":
        assert r["residual"] == "0" and r["corrected_latex"] == ""
    if r["verdict"] == "DIFFERS":
        assert r["residual"] != "0" and r["corrected_latex"]


def test_covariant_checks_use_general_inertia(by_label):
    """Covariant equations are checked with full non-diagonal J (nabla R != 0) and J = I."""
    for label in (
        "eq: sasaki_geodesic_TM",
        "eq: cubic_tension",
        "eq: quintic_tension",
        "eq: quintics_in_tension_left-invariant",
    ):
        used = by_label[label]["detail"]["readings"]["literal"]["inertias"]
        assert {"rational0", "rational1", "identity"} <= set(used)
    for label in ("geodesic_T2M", "corollary_2jet"):
        used = by_label[label]["detail"]["readings"]["literal"]["inertias"]
        assert any(k.startswith("rational") for k in used)


def test_general_inertia_has_nonzero_nabla_R():
    J = derive("cubic_tension", "rational0").space.inertia.J
    alg = ExactSO3([[Fraction(int(x.p), int(x.q)) for x in row] for row in J.tolist()])
    rng = random.Random(0)
    vec = lambda: tuple(Fraction(rng.randint(-5, 5), rng.randint(1, 4)) for _ in range(3))  # noqa: E731
    assert any(any(alg.nabla_curvature(vec(), vec(), vec(), vec())) for _ in range(3))


def test_cubic_so3_correction_and_readings(by_label):
    r = by_label["cubic_tension_SO3"]
    assert (
        r["corrected_latex"]
        == r"\dddot{\Omega} + \Omega \times \ddot{\Omega} = \varepsilon^{2} \dot{\Omega}"
    )
    rd = r["detail"]["readings"]
    # no convention alone repairs it; with the typo Omega x Omega -> Omega x ddot Omega,
    # eps -> eps^2 and the opposite sign of R the printed form is reproduced exactly
    assert all(v["differs"] for k, v in rd.items() if not k.startswith("diagnostic"))
    assert (
        rd["diagnostic: eps -> eps^2, Omega x Omega -> Omega x ddot Omega, sign of R flipped"][
            "differs"
        ]
        == []
    )


def test_quintic_biinvariant_correction(by_label):
    r = by_label["eq: quintics_tension_biinvariant"]
    assert r["detail"]["readings"]["literal (eta = Omega^(2), zeta = Omega^(3))"]["differs"] == [
        "zeta"
    ]
    assert r["corrected_latex"] == (
        r"\ddot{\zeta} + \Omega \times \dot{\zeta} + \frac{1}{2} \dot{\Omega} \times \zeta"
        r" - \frac{1}{4} (\dot{\Omega} \times \eta) \times \Omega = \varepsilon_2^{2} \zeta"
        r" - \frac{1}{4} \varepsilon_2^{2} \Omega \times (\Omega \times \dot{\Omega})"
        r" - \varepsilon_1^{2} \dot{\Omega}"
    )


def test_t2so3_follows_y_equals_R_zeta(by_label):
    r = by_label["geodesic_T2SO3"]
    holds = r["detail"]["equation_holds_under"]
    ours = "y = R zeta^ (sasaki.layouts), Upsilon = K_2(Gamma') trivialised"
    assert holds["zeta"] == [ours]
    assert set(holds["eta"]) >= {ours} and set(holds["Upsilon"]) >= {ours}
    assert holds["Omega"] == [] and holds["Lambda"] == []


def test_corollary_claim(by_label):
    d = by_label["corollary_2jet"]["detail"]
    assert d["lift_consistent"] is True
    assert d["claim"]["claim holds for the derived equations"] is True
    assert d["readings"]["literal"]["differs"] == ["first"]


# -- the check can fail ----------------------------------------------------------------
def _flip_first_curvature_sign(eqs):
    e = eqs[0]
    i = next(i for i, t in enumerate(e.lhs) if t.has(pc.Rc))
    lhs = list(e.lhs)
    lhs[i] = -lhs[i]
    return (pc.Printed(e.name, e.latex, tuple(lhs), e.rhs, e.top), *eqs[1:])


@pytest.mark.parametrize(
    "const, func, label",
    [
        ("SASAKI_TM", checks.check_sasaki_tm, "eq: sasaki_geodesic_TM"),
        ("CUBIC_TENSION", checks.check_cubic_tension, "eq: cubic_tension"),
        ("QUINTIC_TENSION", checks.check_quintic_tension, "eq: quintic_tension"),
    ],
)
def test_corrupted_transcription_differs(const, func, label):
    good = getattr(tr, const)
    r = func(1, keys=("rational0",), eqs=_flip_first_curvature_sign(good))
    assert r["label"] == label
    assert r["verdict"] == "DIFFERS" and r["residual"] != "0"
    # the computed correction is the original printed equation again
    assert r["corrected_latex"] == pc.equation_latex(good[0])


def test_corrupted_biinvariant_transcription_differs():
    good = tr.SASAKI_TSO3
    e = good[0]
    bad = pc.Printed(e.name, e.latex, e.lhs, tuple(-t for t in e.rhs), e.top)
    r = checks.check_sasaki_tso3(1, eqs=(bad, *good[1:]))
    assert r["verdict"] == "DIFFERS"
    assert r["corrected_latex"] == pc.equation_latex(e)


# -- the transcription itself -----------------------------------------------------------
def test_transcription_is_sympy_and_evaluates_consistently():
    """The exact evaluator and the sympy backend agree (cubic SO(3) form, J = I)."""
    eq = tr.CUBIC_TENSION_SO3[0]
    leaves = sorted(pc.leaves(eq.expr), key=vo.sort_key)
    mats = {lf: sp.Matrix(sp.symbols(f"L{i}_0:3")) for i, lf in enumerate(leaves)}
    M = pc.as_matrix(eq.expr, identity_inertia(), mats)
    # printed: Omega''' + Omega x Omega + 1/2 Omega x (Omega x Omega') - eps Omega'
    W, W1, W3 = mats[vo.Omega], mats[vo.d(vo.Omega)], mats[vo.dot(vo.Omega, 3)]
    X = matrix_cross
    hand = W3 + X(W, W) + X(W, X(W, W1)) / 2 - vo.eps * W1
    assert (M - hand).applyfunc(sp.expand) == sp.zeros(3, 1)
    # exact evaluation at a point equals the sympy expression there
    rng = random.Random(3)
    vals = {s: Fraction(rng.randint(-9, 9), rng.randint(1, 5)) for m in mats.values() for s in m}
    vals[vo.eps] = Fraction(3, 2)
    lv = {lf: tuple(vals[s] for s in mats[lf]) for lf in leaves}
    alg = ExactSO3([[Fraction(int(i == j)) for j in range(3)] for i in range(3)])
    ex = pc.evaluate(eq.expr, alg, lv, {vo.eps: vals[vo.eps]})
    sub = {s: sp.Rational(v.numerator, v.denominator) for s, v in vals.items()}
    assert tuple(Fraction(int(c.p), int(c.q)) for c in M.xreplace(sub)) == ex


def test_covariant_transcription_with_general_inertia():
    eq = tr.CUBIC_TENSION[0]
    inertia = rational_inertia(sp.Matrix([[3, 1, 0], [1, 2, 1], [0, 1, 4]]))
    leaves = sorted(pc.leaves(eq.expr), key=vo.sort_key)
    mats = {lf: sp.Matrix(sp.symbols(f"L{i}_0:3")) for i, lf in enumerate(leaves)}
    M = pc.as_matrix(eq.expr, inertia, mats)
    q, A1, A3 = mats[vo.qd], mats[vo.nab(vo.qd)], mats[vo.nab(vo.qd, 3)]
    hand = A3 + inertia.curvature(A1, q, q) - vo.eps**2 * A1
    assert (M - hand).applyfunc(sp.expand) == sp.zeros(3, 1)


def test_printed_hat_map():
    x = sp.Matrix(sp.symbols("x y z"))
    from sasaki.derive.so3 import hat

    assert pc.PRINTED_HAT == hat(x)


def test_canonical_and_latex():
    a, b = vo.Omega, vo.eta
    assert pc.canonical(pc.cross(a, a)) == 0
    assert pc.canonical(pc.cross(a, b) + pc.cross(b, a)) == 0
    assert pc.canonical(pc.Rc(a, b, a) + pc.Rc(b, a, a)) == 0
    eq = tr.CUBIC_TENSION[0]
    assert pc.equation_latex(eq) == (
        r"\nabla_{\dot{q}}^{3} \dot{q} + \mathcal{R}(\nabla_{\dot{q}} \dot{q}, \dot{q})\dot{q}"
        r" = \varepsilon^{2} \nabla_{\dot{q}} \dot{q}"
    )


def test_to_markdown(results):
    md = pc.to_markdown(results)
    lines = md.strip().splitlines()
    assert lines[0] == "| label | verdict | convention | corrected equation |"
    assert len(lines) == 2 + len(EXPECTED)
    assert all(f"`{lab}`" in md for lab in EXPECTED)


def test_run_is_deterministic():
    a = checks.check_cubic_so3(7)
    b = checks.check_cubic_so3(7)
    assert a == b


def test_every_transcription_quotes_the_paper():
    """Each record carries the paper's source lines; a line shared by several equations
    (e.g. two ODEs printed side by side) is quoted by each of them."""
    names = set()
    for sys_name, eqs in tr.SYSTEMS.items():
        for e in eqs:
            assert e.source and all(line.strip() == line and line for line in e.source), e.name
            names.add((sys_name, e.name))
    assert len(names) == sum(len(eqs) for eqs in tr.SYSTEMS.values())  # names unique per system


def test_transcription_sources_are_verbatim():
    """With SASAKI_PAPER_TEX pointing at the paper's LaTeX source, every quoted line is in it."""
    import os
    from pathlib import Path

    path = os.environ.get("SASAKI_PAPER_TEX")
    if not path:
        pytest.skip("set SASAKI_PAPER_TEX to the paper's LaTeX source")
    paper = {line.strip() for line in Path(path).read_text().splitlines()}
    missing = [
        (e.name, line)
        for eqs in tr.SYSTEMS.values()
        for e in eqs
        for line in e.source
        if line not in paper
    ]
    assert missing == []
