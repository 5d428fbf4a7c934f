"""The group systems on SE(3) and SE(2): verified normal forms, the built
first-order systems and their generated numpy code.

The references are independent of the code under test: the jet engine's own
derivation on the group (:mod:`sasaki.derive.engine` through
``LieJetGeometry``, a metric the derivation's verification never saw), exact
rational arithmetic, and ``sympy.lambdify`` of the built system for the
generated numpy.
"""

from __future__ import annotations

import importlib
import random
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from sasaki.derive.first_order import numeric
from sasaki.derive.lie import systems
from sasaki.layouts import GROUP_FAMILIES, GROUP_SIZES, GROUP_SYSTEMS, LAYOUTS, PARAMS

FAMILIES = tuple(GROUP_FAMILIES)


# se3_quintic (25 s) is se3_quintic_tension's system at eps1 = eps2 = 0: slow
@pytest.mark.parametrize("system", [pytest.param(s, marks=pytest.mark.slow) if s == "se3_quintic"
                                    else s for s in GROUP_SYSTEMS])
def test_built_system_is_the_engines_derivation_on_an_unseen_metric(system: str) -> None:
    """The structured system (intermediates, symbolic I) with a rational metric
    substituted equals, exactly, the engine's derivation for that metric
    (``spd2`` is not among :data:`systems.VERIFY_METRICS`)."""
    group, _ = systems.split(system)
    assert "spd2" not in systems.VERIFY_METRICS[group]
    metric = systems.rational_metric(group, "spd2")
    assert systems.check_system(system, metric, points=2) == 2


@pytest.mark.parametrize("group", ["SE3", "SE2"])
def test_the_metrics_are_full_and_coupled(group: str) -> None:
    """Every verification metric couples rotation and translation: no zero entry
    (a full SPD), or the Kirchhoff metric with full anisotropic added mass."""
    d = GROUP_SIZES[group][0]
    for which in systems.VERIFY_METRICS[group]:
        m = systems.rational_metric(group, which)
        assert m.I.shape == (d, d)
        assert m.I * m.Iinv == sp.eye(d)
        if which == "kirchhoff":
            block = m.I[3:, 3:]
            assert all(x != 0 for x in block) and len(set(block.diagonal())) == 3
        else:
            assert all(x != 0 for x in m.I)


@pytest.mark.parametrize("group", ["SE2", "SE3"])
def test_a_sign_flipped_term_is_refused(group: str) -> None:
    """The cubic-in-tension normal form with the sign of its tension term
    flipped does not verify on the group."""
    terms = systems.family_normal_form("cubic_tension")
    assert any(kind == "atom" for _, kind, _, _ in terms)
    bad = [(-c, kind, atoms, eps) if kind == "atom" else (c, kind, atoms, eps)
           for c, kind, atoms, eps in terms]
    with pytest.raises(ValueError, match="differs from the engine"):
        systems.verify(group, "cubic_tension", bad, metrics=("spd",), points=2)


def test_the_geodesic_is_euler_poincare() -> None:
    """``D_t W0 = 0``: the built rhs of W0 is ``-nabla_{W0} W0``, i.e.
    ``I W0' = ad_{W0}^T I W0``, checked at a rational point with a rational metric."""
    metric = systems.rational_metric("SE3", "kirchhoff")
    built = systems.group_system("se3_geodesic", metric=metric)
    alg = systems.ALGEBRAS["SE3"]()
    rng = random.Random(3)
    W0 = sp.Matrix([sp.Rational(rng.randint(-9, 9), rng.randint(1, 5)) for _ in range(6)])
    pt = dict(zip(built.field_symbols("W0"), W0))
    pt.update({s: sp.Rational(rng.randint(-9, 9), 7) for s in built.field_symbols("g")})
    env = dict(pt)
    for s, e in built.intermediates:
        env[s] = sp.sympify(e).xreplace(env)
    W0dot = sp.Matrix([sp.sympify(e).xreplace(env) for e in built.rhs[16:]])
    assert metric.I * W0dot == alg.ad(W0).T * (metric.I * W0)


def _random_float_spd(rng: np.random.Generator, d: int) -> np.ndarray:
    A = rng.standard_normal((d, d))
    return A @ A.T + d * np.eye(d)


# se3_quintic's terms are a subset of se3_quintic_tension's (and its lambdify the
# slowest of the file): the two share every template and builder line
@pytest.mark.parametrize("system", [s for s in GROUP_SYSTEMS if s != "se3_quintic"])
def test_generated_numpy_rhs_is_the_built_system(system: str) -> None:
    """``generated/numpy_<system>.py`` rhs equals ``first_order.numeric`` of the
    built system (lambdify, intermediates one at a time) at random states for a
    random float SPD metric, to 1e-12."""
    mod = importlib.import_module(f"sasaki.generated.numpy_{system}")
    assert mod.LAYOUT == LAYOUTS[system] and mod.PARAMS == PARAMS[system]
    built = systems.group_system(system)
    reference = numeric(built, built.rhs)
    group, _ = systems.split(system)
    d = GROUP_SIZES[group][0]
    rng = np.random.default_rng(abs(hash(system)) % 2**32)
    I = _random_float_spd(rng, d)  # noqa: E741
    params = {"I": I, "Iinv": np.linalg.inv(I)}
    params.update({name: float(rng.uniform(0.5, 2.0)) for name, shape in PARAMS[system]
                   if shape == ()})
    args = [params[name] for name, _ in PARAMS[system]]
    for _ in range(3):
        y = rng.standard_normal(mod.N)
        got = mod.rhs(y, *args)
        want = np.array(reference(y, params))
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12), np.max(np.abs(got - want))
    batch = rng.standard_normal((4, mod.N))
    rows = np.array([reference(y, params) for y in batch])
    assert np.allclose(mod.rhs(batch, *args), rows, rtol=1e-12, atol=1e-12)


def test_generated_numpy_stage_jacobian_by_finite_differences() -> None:
    """The trivialised stage Jacobian of a group system: its W columns match a
    central difference of ``stage``; its g columns are zero (left invariance:
    the stage map reads no entry of g)."""
    mod = importlib.import_module("sasaki.generated.numpy_se2_cubic_tension")
    rng = np.random.default_rng(5)
    I = _random_float_spd(rng, 3)  # noqa: E741
    args = (I, np.linalg.inv(I), 0.7)
    y = rng.standard_normal(mod.N)
    J = mod.stage_jacobian(y, *args)
    assert J.shape == (mod.N_STAGE, mod.N_TRIV) == (12, 12)
    assert np.all(J[:, :3] == 0)
    h = 1e-6
    for jt, j in zip(mod.VEC_TRIV_INDICES, mod.VEC_INDICES):
        e = np.zeros(mod.N)
        e[j] = h
        fd = (mod.stage(y + e, *args) - mod.stage(y - e, *args)) / (2 * h)
        assert np.allclose(J[:, jt], fd, rtol=1e-6, atol=1e-6)


def test_generated_group_files_are_the_current_render() -> None:
    """``generated/{numpy,c}_<system>`` of two SE(2) systems are what the derivation
    renders today (``python -m sasaki.derive --check`` compares every file)."""
    from sasaki.derive import codegen, driver

    for system in ("se2_geodesic", "se2_cubic_tension"):
        built = systems.group_system(system)
        out = codegen.render(built)
        assert set(out) == {f"numpy_{system}.py", f"c_{system}.c", f"c_{system}.h"}
        for fname, text in out.items():
            assert (driver.GENERATED / fname).read_text() == text, fname


def test_family_normal_forms_are_the_so3_ones() -> None:
    """cubic is cubic_tension without its eps term, quintic is quintic_tension
    without its eps1, eps2 terms; the geodesic has none (``D_t W0 = 0``)."""
    ct = systems.family_normal_form("cubic_tension")
    assert systems.family_normal_form("cubic") == [t for t in ct if not t[3]]
    assert (Fraction(1), "R", ("W0", "W1", "W0"), ()) in ct
    qt = systems.family_normal_form("quintic_tension")
    assert systems.family_normal_form("quintic") == [t for t in qt if not t[3]]
    assert systems.family_normal_form("geodesic") == []
    assert FAMILIES == ("geodesic", "cubic", "cubic_tension", "quintic", "quintic_tension")


def test_spline_knot_conditions_on_the_groups_are_those_of_so3() -> None:
    """``generated/knot_conditions_groups.json``: read off the boundary terms of each
    spline functional on SE(3) and SE(2) (two metrics each), the knot and natural-end
    conditions are those of SO(3) (``knot_conditions.json``): the boundary terms are
    covariant, ``b_j = c_j I W_m + ...``, on every group."""
    import json

    from sasaki.derive import driver

    so3 = json.loads((driver.GENERATED / "knot_conditions.json").read_text())["functionals"]
    data = json.loads((driver.GENERATED / "knot_conditions_groups.json").read_text())
    assert set(data["groups"]) == {"SE3", "SE2"}
    for group, found in data["groups"].items():
        assert len(data["metrics"][group]) == 2
        assert found == so3, group
    # the quintic's free end: W3 = eps2^2 W1 (velocity free), W2 = 0
    assert data["groups"]["SE3"]["quintic_tension"]["natural_end"]["velocity_free"] == {
        "W2": {}, "W3": {"W1": "eps2**2"}}
