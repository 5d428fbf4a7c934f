"""The spline knot conditions derived from the boundary terms (sasaki.derive.knots)."""
from __future__ import annotations

import json

import pytest

sp = pytest.importorskip("sympy")

from sasaki.derive import knots  # noqa: E402
from sasaki.derive.pipeline import derive  # noqa: E402

pytestmark = pytest.mark.xdist_group("derive")


def test_generated_file_is_the_derivation():
    from importlib import resources

    text = resources.files("sasaki.generated").joinpath("knot_conditions.json").read_text()
    assert text == knots.knot_conditions_json()["knot_conditions.json"]
    data = json.loads(text)["functionals"]
    # what the derivation must give (README): the cubic is C^2, the quintic C^4
    assert data["cubic_tension"]["attitude_knot"]["jumps"] == ["W2"]
    assert data["quintic_tension"]["attitude_knot"]["jumps"] == ["W4"]


@pytest.mark.parametrize("name", sorted(knots.SPLINE_FUNCTIONALS))
def test_structure_check_rejects_other_forms(name):
    """b_j with a term in a jet above its top one, or with a non-invertible top
    coefficient, is refused: the continuity argument would not hold."""
    d = derive(name, knots.KEYS[0])
    b = d.variational.boundary_coefficients("xi")
    k = len(b)
    W = knots._jets(d.space, k)
    knots._structure(b, W, k)  # the engine's own: accepted
    worse = list(b)
    worse[1] = b[1] + sp.Matrix(W[2 * k - 2]) * W[0][0]  # a top-state-jet term
    with pytest.raises(AssertionError, match="depends on a jet above"):
        knots._structure(worse, W, k)
    flat = list(b)
    top = 2 * k - 3
    flat[1] = b[1] - b[1].jacobian(sp.Matrix(W[top])) * sp.Matrix(W[top]) + sp.Matrix(
        [W[top][0], W[top][0], W[top][0]])
    with pytest.raises(AssertionError, match="invertible"):
        knots._structure(flat, W, k)
