"""sasaki.integrate: exact partial steps, order 4, adaptive RKMK, dense output, quadrature."""
from __future__ import annotations

import _bvp_helpers as H
import numpy as np
import pytest

import sasaki
from sasaki import so3
from sasaki.integration import cf4_step, integrate

P = {"J": H.PAPER_J, **H.PAPER_EPS}


@pytest.fixture(scope="module")
def setup():
    s = H.system("quintic_tension")
    rng = np.random.default_rng(3)
    y0 = np.concatenate([so3.exp(rng.normal(size=3)).ravel(), 0.5 * rng.normal(size=15)])
    return s, y0


def test_partial_step_is_the_kernel(setup):
    s, y0 = setup
    tr = integrate(s, y0, 2.0, n_steps=200, **P)
    b = s.bind(**P)
    for t in (0.0123, 0.7345, 1.999):
        k = int(t / 0.01)
        ref = b.integrate_fixed(tr.states[k], 0.0, t - tr.t[k], 1)[1]
        assert np.abs(tr(t) - ref).max() < 1e-14
    Y = cf4_step(b, tr.states[:5], 0.01)
    assert np.abs(Y - tr.states[1:6]).max() < 1e-14
    assert np.array_equal(tr(tr.t[7]), tr.states[7])


def test_fixed_step_order_four(setup):
    s, y0 = setup
    ref = integrate(s, y0, 2.0, n_steps=3200, **P)
    t = np.linspace(0, 2, 23)
    e1 = np.abs(integrate(s, y0, 2.0, n_steps=100, **P)(t) - ref(t)).max()
    e2 = np.abs(integrate(s, y0, 2.0, n_steps=200, **P)(t) - ref(t)).max()
    assert 12 < e1 / e2 < 20  # 2^4 = 16, also between the nodes


def test_adaptive_matches_fixed_and_dense_output(setup):
    s, y0 = setup
    ref = integrate(s, y0, 2.0, n_steps=3200, **P)
    ad = integrate(s, y0, 2.0, rtol=1e-11, **P)
    assert ad.method == "dopri5"
    t = np.linspace(0, 2, 57)  # mostly between adaptive nodes
    assert np.abs(ad(t) - ref(t)).max() < 1e-9
    R = ad.R(t)
    assert np.abs(np.einsum("mji,mjk->mik", R, R) - np.eye(3)).max() < 1e-13


def test_range_shapes_and_quadrature(setup):
    s, y0 = setup
    tr = integrate(s, y0, 2.0, n_steps=400, **P)
    assert tr(np.zeros((2, 3))).shape == (2, 3, 24) and tr.field("R", 0.5).shape == (3, 3)
    with pytest.raises(ValueError, match="outside"):
        tr(2.5)
    assert abs(tr.quad(lambda Y: np.ones(len(Y))) - 2.0) < 1e-13  # 1600 terms summed
    fine = integrate(s, y0, 2.0, n_steps=1600, **P)

    def f(Y):
        return np.sum(Y[:, 15:18] ** 2, axis=1)

    assert abs(tr.quad(f) - fine.quad(f)) < 1e-8 * abs(fine.quad(f))
    assert np.array_equal(sasaki.integrate(s, y0, 2.0, n_steps=400, **P)(1.3), tr(1.3))


def test_rk8_partial_steps_in_c_match_the_python_steps():
    """Trajectory quadrature takes its RKMK8 partial steps in one C call
    (``integrate_segments``); the Python stepper of sasaki.backends.rkmk is the reference."""
    from sasaki import solve_bvp
    from sasaki.backends import rkmk
    from sasaki.integration import _geometry
    from sasaki.scenario import PAPER

    tr = solve_bvp("natural_quintic_tension", **PAPER.bvp_data("quintic_tension")).trajectory
    assert tr.method == "rk8" and tr.system.clib is not None
    ks = np.repeat(np.arange(len(tr.t) - 1), 3)
    dts = np.tile([0.1, 0.5, 0.9], len(tr.t) - 1) * np.diff(tr.t)[ks]
    rot, vec = _geometry(tr.system)
    ref = rkmk.rkmk_step(tr.bound.stage, tr.states[ks], dts, rot, vec)
    assert np.abs(tr._partial(ks, dts) - ref).max() < 1e-14
