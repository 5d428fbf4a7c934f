"""The theory check (derive/theory/): the paper's general-manifold claims, re-judged here.

The verdicts come from exact evaluation at random rational points on four
manifolds with no symmetry in common with SO(3) (see the package
docstring).  These tests

* re-run every claim and compare with the committed ``generated/theory_check.json``
  (the 2-dimensional manifolds in full, the 3-manifold at one point; all of it
  under ``slow``);
* check the geometry against values known independently (curvature of S2, H2,
  of a graph surface from its classical formula; flat space);
* show that each verdict can flip: one coefficient of a transcription (or one
  factor of a construction) changed turns HOLDS into FAILS;
* require the verdicts to agree with the SO(3) paper check where both judge
  the same statement (``generated/paper_check.json``).
"""

from __future__ import annotations

import json
import random
import re
from fractions import Fraction

import pytest

sp = pytest.importorskip("sympy")

from sasaki.derive import theory  # noqa: E402
from sasaki.derive.theory import bundle, catalog, report  # noqa: E402
from sasaki.derive.theory import claims as C  # noqa: E402
from sasaki.derive.theory import transcriptions as tr  # noqa: E402
from sasaki.derive.theory.geometry import Local  # noqa: E402
from sasaki.derive.theory.manifolds import MANIFOLDS, Manifold  # noqa: E402
from sasaki.derive.theory.series import Ring  # noqa: E402

# one worker keeps the per-process cache of the points' geometry (claims.local)
pytestmark = pytest.mark.xdist_group("theory")

CURVED_NABLA_R = ("graph", "M3", "SE2")  # nabla R != 0: the nabla R terms are visible
#: The verdicts the analysis predicts (README, "Theory check"): claim -> manifolds where it FAILS.
FAILS = {
    "K_formula_weighted": {"S2", "H2", "graph", "M3", "SE2"},
    "geodesic_T2M": {"S2", "H2", "graph", "M3", "SE2"},
    "corollary_proof": {"graph", "M3", "SE2"},
    "weighted_isometry": {"S2", "H2", "graph", "M3", "SE2"},
}


@pytest.fixture(scope="module")
def committed(repo_root) -> dict[tuple[str, str], dict]:
    doc = json.loads((repo_root / "generated" / "theory_check.json").read_text())
    assert "DO NOT EDIT" in doc["note"]
    return {(r["claim"], r["manifold"]): r for r in doc["rows"]}


@pytest.fixture(scope="module")
def so3(repo_root) -> dict[str, dict]:
    rows = json.loads((repo_root / "generated" / "paper_check.json").read_text())
    return {r["label"]: r for r in rows}


def residuals(label: str, manifold: str, i: int = 0) -> dict[str, Fraction]:
    """The claim's residuals (largest component) at the report's ``i``-th point."""
    claim = catalog.BY_LABEL[label]
    res = claim.fn(C.local(manifold, i), random.Random(f"theory {label} {manifold} {i}"))
    return {k: max((abs(x) for x in v), default=Fraction(0)) for k, v in res.items()}


def printed_fails(res: dict[str, Fraction]) -> set[str]:
    return {k.split(":", 1)[1] for k, v in res.items() if k.startswith("printed:") and v}


# --- the committed report ----------------------------------------------------------


def test_every_claim_is_judged_on_every_manifold(committed):
    assert set(committed) == {(c, m) for c in theory.LABELS for m in MANIFOLDS}
    for (claim, m), r in committed.items():
        expected = "FAILS" if m in FAILS.get(claim, ()) else "HOLDS"
        assert r["verdict"] == expected, (claim, m)
        Fraction(r["residual"])  # exact
        assert (Fraction(r["residual"]) == 0) == (expected == "HOLDS")
        if expected == "FAILS":
            assert r["corrected"] and r["corrected_residual"] == "0", (claim, m)
        assert all(v == "0" for v in r["detail"]["supporting"].values()), (claim, m)
        assert all(v == "0" for v in r["detail"]["corrected"].values()), (claim, m)


@pytest.mark.parametrize("label", theory.LABELS)
def test_rows_recomputed_on_the_surfaces(label, committed):
    for m in ("S2", "H2", "graph"):
        assert report.row(catalog.BY_LABEL[label], m) == committed[(label, m)], (label, m)


@pytest.mark.parametrize("manifold", ["M3", "SE2"])
@pytest.mark.parametrize("label", theory.LABELS)
def test_three_manifold_verdicts_recomputed_at_one_point(label, manifold, committed):
    res = residuals(label, manifold)
    assert printed_fails(res) == set(committed[(label, manifold)]["differs"])
    assert all(v == 0 for k, v in res.items() if not k.startswith("printed:"))


@pytest.mark.slow
def test_the_whole_report_is_recomputed(repo_root):
    rows = theory.run()
    assert theory.to_json(rows) == (repo_root / "generated" / "theory_check.json").read_text()
    assert theory.to_markdown(rows) == (repo_root / "generated" / "theory_check.md").read_text()


# --- the geometry against known values ---------------------------------------------


def _sectional(L: Local, a, b) -> Fraction:
    return L.inner(L.curv(a, b, b), a) / (L.inner(a, a) * L.inner(b, b) - L.inner(a, b) ** 2)


@pytest.mark.parametrize(("name", "K"), [("S2", 1), ("H2", -1)])
def test_constant_curvature_and_nabla_R_zero(name, K):
    a, b = [Fraction(1), Fraction(2)], [Fraction(-3), Fraction(1, 2)]
    for i in range(2):
        L = C.local(name, i)
        assert _sectional(L, a, b) == K
        assert L.dcurv(a, b, a, b) == [0, 0] and L.dcurv(b, a, b, b) == [0, 0]


def test_graph_curvature_is_the_classical_formula():
    """K = (f11 f22 - f12^2) / (1 + |grad f|^2)^2 for the graph of f (Gauss)."""
    x1, x2 = MANIFOLDS["graph"].coords
    f = x1**2 * x2 / 2 + x2**3 / 6 + x1 * x2
    K = (sp.diff(f, x1, 2) * sp.diff(f, x2, 2) - sp.diff(f, x1, x2) ** 2) / (
        1 + sp.diff(f, x1) ** 2 + sp.diff(f, x2) ** 2
    ) ** 2
    a, b = [Fraction(1), Fraction(0)], [Fraction(1, 3), Fraction(2)]
    for i in range(3):
        L = C.local("graph", i)
        at = dict(zip((x1, x2), map(sp.Rational, L.x0)))
        assert _sectional(L, a, b) == Fraction(str(K.subs(at)))


@pytest.mark.parametrize("name", CURVED_NABLA_R)
def test_nabla_R_is_nonzero_where_the_claims_need_it(name):
    L = C.local(name, 0)
    n = L.n
    rng = random.Random(3)
    vs = [C.rv(rng, n) for _ in range(4)]
    assert any(L.dcurv(*vs))


def _se2_algebra_curvature(L: Local, a, b, c) -> list[Fraction]:
    """``R(a, b)c`` of SE(2)'s left-invariant metric from its Lie algebra
    (:mod:`sasaki.derive.lie`): the coordinate vectors pushed to body twists by
    ``A(theta)`` and back."""
    from sasaki.derive.lie import LeftInvariant, se2, spd
    from sasaki.derive.theory.manifolds import SE2_METRIC, exact

    theta = exact(L.x0[2])
    cs, sn = sp.expand_trig(sp.cos(theta)), sp.expand_trig(sp.sin(theta))
    A = sp.Matrix([[0, 0, 1], [cs, sn, 0], [-sn, cs, 0]])
    left = LeftInvariant(se2(), spd(SE2_METRIC))
    body = [A * sp.Matrix([sp.Rational(x.numerator, x.denominator) for x in v]) for v in (a, b, c)]
    out = A.inv() * left.curvature(*body)
    return [Fraction(int(x.p), int(x.q)) for x in out]


def test_se2_curvature_is_the_left_invariant_metrics():
    """The coordinate curvature of SE2 (Christoffel symbols of ``A^T I A``) equals the Lie
    algebra's ``R(X, Y)Z`` of ``nabla_xi eta = 1/2([xi, eta] - I^-1(ad_xi^T I eta + ad_eta^T I
    xi))``, at every sampled point; it is not flat, and ``nabla R != 0``."""
    rng = random.Random("se2 curvature")
    for i in range(3):
        L = C.local("SE2", i)
        a, b, c = (C.rv(rng, 3) for _ in range(3))
        assert L.curv(a, b, c) == _se2_algebra_curvature(L, a, b, c)
        assert any(L.curv(a, b, c))


def test_se2_points_have_rational_metrics():
    L = C.local("SE2", 1)
    theta = L.x0[2]
    assert not isinstance(theta, Fraction) and "atan" in str(theta)
    assert all(isinstance(x, Fraction) for row in L.g0 for x in row)
    # the metric is left-invariant: independent of the position
    M = MANIFOLDS["SE2"]
    assert not (M.metric.free_symbols & set(M.coords[:2]))


def _flat() -> Local:
    x = sp.symbols("x1 x2", real=True)
    flat = Manifold("R2", "plane", x, sp.eye(2), lambda rng: [Fraction(1), Fraction(2)], True)
    return Local(flat, [Fraction(1), Fraction(2)], Ring(2))


def test_flat_space_sasaki_metric_is_euclidean():
    """On R^2 with g = I: K1 = da, K2 = db/2, so G = diag(I, I, I/4) and geodesics are lines."""
    L = _flat()
    pj = bundle.point_jet(L, ([Fraction(3), Fraction(-1)], [Fraction(1, 2), Fraction(5)]), C.ONE)
    diag = [1, 1, 1, 1, Fraction(1, 4), Fraction(1, 4)]
    assert pj.G0 == [[diag[i] if i == j else 0 for j in range(6)] for i in range(6)]
    assert all(v == 0 for D in pj.dG for row in D for v in row)
    assert pj.acc([Fraction(k, 3) for k in range(1, 7)]) == [0] * 6


@pytest.mark.parametrize("label", ["weighted_isometry", "K_formula_weighted", "geodesic_T2M"])
def test_what_fails_on_curved_manifolds_holds_on_the_flat_plane(label):
    """The failures are curvature's: with R = 0 every printed form holds."""
    res = catalog.BY_LABEL[label].fn(_flat(), random.Random(1))
    assert all(x == 0 for v in res.values() for x in v)


# --- each verdict can flip -----------------------------------------------------------


def _corrupt(monkeypatch, key: str, name: str, index: int, table=tr.PRINTED, factor=2):
    eqs = tuple(tr.corrupt(e, index, Fraction(factor)) if e.name == name else e for e in table[key])
    monkeypatch.setitem(table, key, eqs)


@pytest.mark.parametrize(
    ("label", "key", "eq", "index", "manifold"),
    [
        ("sasaki_geodesic_TM", "SASAKI_TM", "q", 1, "S2"),
        ("cubic_tension", "CUBIC_TENSION", "q", 1, "H2"),
        ("cubic_tension", "CUBIC_TENSION", "q", 2, "S2"),
        ("K_formula", "K_T2", "K2", 2, "graph"),
        ("K_formula", "K_TM", "K", 1, "S2"),
        ("weighted_sasaki_TM", "WEIGHTED_SASAKI_TM", "metric", 2, "H2"),
        ("geodesic_T2M", "GEODESIC_T2M", "first", 1, "S2"),  # holds on S2 as printed
        ("corollary_proof", "COROLLARY_2JET", "second", 1, "S2"),
        ("corollary_proof", "COROLLARY_2JET", "third", 0, "H2"),
        ("jet_energy_T2", "JET_ENERGY_T2", "energy", 3, "graph"),
        ("sasaki_geodesic_TM", "SASAKI_TM", "q", 1, "SE2"),
        ("cubic_tension", "CUBIC_TENSION", "q", 1, "SE2"),
        ("cubic_tension", "CUBIC_TENSION", "q", 2, "SE2"),
    ],
)
def test_a_corrupted_printed_equation_fails(monkeypatch, label, key, eq, index, manifold):
    """One coefficient doubled.  (Judged on geodesics, a one-term equation such as
    the theorem's nabla Y = 0 is blind to scaling; the square system is not.)"""
    reported = f"{eq} (TM)" if key == "K_TM" else eq
    assert reported not in printed_fails(residuals(label, manifold))
    _corrupt(monkeypatch, key, eq, index)
    assert reported in printed_fails(residuals(label, manifold))


@pytest.mark.parametrize(
    ("label", "key", "eq", "index"),
    [
        ("geodesic_T2M", "GEODESIC_T2M", "first", 3),  # the corrected (nabla_v R)(v, Y)q'
        ("geodesic_T2M", "GEODESIC_T2M", "second", 1),  # the corrected R(v, Y)q'
        ("corollary_proof", "COROLLARY_2JET", "first", 4),  # 1/4 -> 1/2: the printed form
        ("K_formula_weighted", "K_T2", "K2", 2),  # eps1^2/2 -> eps1^2
    ],
)
def test_a_corrupted_correction_fails(monkeypatch, label, key, eq, index):
    name = f"corrected:{eq}"
    assert residuals(label, "graph")[name] == 0
    _corrupt(monkeypatch, key, eq, index, tr.CORRECTED)
    assert residuals(label, "graph")[name] != 0


def test_the_nabla_R_errors_are_invisible_on_constant_curvature():
    """Printed first equations differ from the corrected ones only in nabla R terms."""
    assert printed_fails(residuals("geodesic_T2M", "S2")) == {"second"}
    assert printed_fails(residuals("geodesic_T2M", "graph")) == {"first", "second"}
    assert printed_fails(residuals("corollary_proof", "H2")) == set()
    assert printed_fails(residuals("corollary_proof", "graph")) == {"first"}


def test_a_wrong_almost_tangent_structure_fails(monkeypatch):
    """J with xddot-component da instead of 2 da breaks K2 o J = K1."""

    def J_wrong(L, gamma):
        JX, beta = bundle.J(L, gamma)
        return [JX[0], JX[1], [p * L.R.const(Fraction(1, 2)) for p in JX[2]]], beta

    assert printed_fails(residuals("connection_map", "S2")) == set()
    monkeypatch.setattr(C, "J", J_wrong)
    assert printed_fails(residuals("connection_map", "S2")) == {"K2 o J = K1"}


def test_a_non_horizontal_velocity_breaks_the_remark(monkeypatch):
    """Without the horizontality solve the projection is no geodesic: the hypothesis matters."""
    orig = C._horizontal

    def not_horizontal(L, rng, levels):
        a0, b0, X, pj = orig(L, rng, levels)
        return a0, b0, [x + 1 for x in X], pj

    monkeypatch.setattr(C, "_horizontal", not_horizontal)
    assert printed_fails(residuals("remark_2horizontal", "graph"))
    assert printed_fails(residuals("remark_1horizontal", "graph"))


def test_a_wrong_rescaling_breaks_the_corrected_isometry(monkeypatch):
    assert residuals("weighted_isometry", "H2")["corrected:sigma maps geodesics"] == 0
    monkeypatch.setattr(C, "SIGMA_POWERS", (1, 1))
    res = residuals("weighted_isometry", "H2")
    assert res["corrected:sigma maps geodesics"] != 0
    assert res["corrected:sigma^* G_(1,eps2/eps1^2) = G_eps"] != 0


def test_the_lift_of_a_non_geodesic_is_no_geodesic():
    """The corollary's 'if' test can fail: a curve with nabla q' != 0 lifts to no geodesic."""
    L = C.local("graph", 0)
    rng = random.Random(9)
    jets = [C.rv(rng, 2) for _ in range(4)]
    E, A = C.lift_equations(L, jets)
    assert any(A[1]) and any(x for v in E.values() for x in v)


# --- agreement with the SO(3) paper check ------------------------------------------


def _norm(latex: str) -> str:
    """LaTeX up to spacing, braces and the side of ``= 0``."""
    s = re.sub(r"[\s{}]", "", latex)
    return s.removeprefix("0=").removesuffix("=0")


VERDICT = {"HOLDS": "MATCHES", "FAILS": "DIFFERS"}


@pytest.mark.parametrize(
    ("label", "so3_label"), [("sasaki_geodesic_TM", "eq: sasaki_geodesic_TM"),
                             ("cubic_tension", "eq: cubic_tension"),
                             ("geodesic_T2M", "geodesic_T2M"),
                             ("corollary_proof", "corollary_2jet")],
)  # fmt: skip
def test_verdicts_agree_with_the_so3_check(label, so3_label, committed, so3):
    """Where nabla R != 0 (as for a full inertia J), the same equations fail, with the same fix."""
    assert catalog.BY_LABEL[label].so3 == so3_label
    other = so3[so3_label]
    for m in CURVED_NABLA_R:
        row = committed[(label, m)]
        assert VERDICT[row["verdict"]] == other["verdict"], (label, m)
        assert row["differs"] == other["detail"]["readings"]["literal"]["differs"], (label, m)
    fixed = other["detail"].get("corrected_equations", {})
    ours = {
        e.name: _norm(tr.latex(e)) for e in tr.CORRECTED.get(catalog.BY_LABEL[label].corrected, ())
    }
    assert ours == {n: _norm(t) for n, t in fixed.items()}


def test_the_corollary_claim_agrees_with_the_so3_check(committed, so3):
    claim = so3["corollary_2jet"]["detail"]["claim"]
    assert claim["claim holds for the derived equations"]
    assert all(committed[("corollary_2jet", m)]["verdict"] == "HOLDS" for m in MANIFOLDS)


def test_the_k_formula_agrees_with_the_so3_check(committed, so3):
    """At eps = 1 the SO(3) check reads V = nabla v, Y = nabla y + R(v,q')v/2 as matching."""
    differs = so3["geodesic_T2M"]["detail"]["readings"]["literal"]["differs"]
    assert "Y (definition)" not in differs and "V (definition)" not in differs
    assert all(committed[("K_formula", m)]["verdict"] == "HOLDS" for m in MANIFOLDS)


def test_the_documented_table_is_the_committed_one(repo_root, committed):
    """docs/theory_check.md's verdict table: a row per claim in catalog order, verdicts as
    generated."""
    text = (repo_root / "docs" / "theory_check.md").read_text()
    section = text.split("| claim (paper) |", 1)[1].split("\n## ", 1)[0]
    rows = [ln for ln in section.splitlines() if ln.startswith("| ") and "---" not in ln]
    assert len(rows) == len(theory.LABELS)
    for label, line in zip(theory.LABELS, rows):
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        got = [c.split(" ")[0] for c in cells[1 : 1 + len(MANIFOLDS)]]
        assert got == [committed[(label, m)]["verdict"] for m in MANIFOLDS], label
