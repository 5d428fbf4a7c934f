"""The direct (CasADi + IPOPT) route to the minimum-command problem, sasaki.ocp.

Independent checks: Pontryagin's natural condition M(0) = M(T) = 0 for free
torque ends; the single-axis reduction (J = I, rest to rest about a fixed
axis) to a scalar linear-quadratic problem solved in closed form with the
Van Loan exponential (scipy); the observed order 2d of the cost under
refinement; the saturation constraint.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

casadi = pytest.importorskip("casadi")

from sasaki import so3  # noqa: E402
from sasaki.errors import BVPConvergenceError  # noqa: E402
from sasaki.ocp import OCPConvergenceError, collocation, solve_min_command  # noqa: E402
from sasaki.scenario import PAPER  # noqa: E402

PAPER_DATA = dict(T=PAPER.T, R0=PAPER.R0, RT=PAPER.RT, Omega0=PAPER.Omega0,
                  OmegaT=PAPER.OmegaT, J=PAPER.J, C=PAPER.C, K=PAPER.K)


@pytest.fixture(scope="module")
def paper_free():
    return solve_min_command(**PAPER_DATA, ends="free")


# ---------------------------------------------------------------------------
# the CasADi SO(3) formulas against sasaki.so3 (series switch points included)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-3, 0.5, 0.999999, 1.0, 1.000001, 1.5,
                                   1.999999, 2.0, 2.000001, 2.5, 3.1])
def test_casadi_exp_and_jacobian_inverse_match_so3(angle):
    axis = np.array([0.36, -0.48, 0.8])
    th = angle * axis
    om = np.array([0.3, -1.1, 0.7])
    x = casadi.SX.sym("x", 3)
    E = casadi.Function("E", [x], [collocation.sx_quat_exp(casadi, x)])
    Ji = casadi.Function("Ji", [x], [collocation.sx_jr_inv_apply(casadi, x, casadi.DM(om))])
    # both formulas are a few flops from exact: 4 ulp of their O(1) size
    q = np.array(E(th)).ravel()
    np.testing.assert_allclose(so3.quaternion_matrix(q), so3.exp(th), rtol=0, atol=2e-15)
    assert abs(q @ q - 1.0) <= 4e-16 and q[0] >= 0.0
    np.testing.assert_allclose(np.array(Ji(th)).ravel(), so3.right_jacobian_inv(th) @ om,
                               rtol=0, atol=4 * 2.2e-16 * np.linalg.norm(om) * (1 + angle) ** 2)


# ---------------------------------------------------------------------------
# Pontryagin: free torque ends -> M(0) = M(T) = 0
# ---------------------------------------------------------------------------
def test_free_ends_command_vanishes_at_both_ends(paper_free):
    sol = paper_free
    scale = np.abs(sol.M).max()
    # M at the ends is the degree-(d-1) polynomial extrapolated: its error is
    # O(h^d) ~ 1e-9 relative at the defaults (5.9e-10 measured)
    assert np.linalg.norm(sol.M[0]) < 1e-8 * scale
    assert np.linalg.norm(sol.M[-1]) < 1e-8 * scale
    assert scale > 1.0  # the command is not trivially zero


def test_mixed_ends_command_vanishes_only_at_the_free_end():
    sol = solve_min_command(**PAPER_DATA, ends="mixed", tau0=np.zeros(3))
    scale = np.abs(sol.M).max()
    assert np.linalg.norm(sol.M[-1]) < 1e-8 * scale
    assert np.linalg.norm(sol.M[0]) > 0.1 * scale  # tau(0) given: no natural condition there
    np.testing.assert_array_equal(sol.tau[0], np.zeros(3))


# ---------------------------------------------------------------------------
# J = I, rest to rest about a fixed axis: the scalar LQ problem
#   thetadot = w, wdot = tau, C taudot + tau = K m,  min 1/2 int m^2
# ---------------------------------------------------------------------------
def _scalar_lq(T, C, K, phi, ends, t):
    """Closed-form optimum of the scalar problem: (cost, m(t)).

    Minimum energy with linear end constraints: m(s) = B^T e^{A^T (T-s)} P^T nu,
    P W P^T nu = y - P e^{AT} x0, W the reachability Gramian (Van Loan); a free
    tau(0) is optimised over in closed form (the cost is quadratic in it).
    """
    A = np.array([[0.0, 1, 0], [0, 0, 1], [0, 0, -1 / C]])
    B = np.array([[0.0], [0], [K / C]])
    big = np.zeros((6, 6))
    big[:3, :3], big[:3, 3:], big[3:, 3:] = -A, B @ B.T, A.T
    E = expm(big * T)
    eAT = E[3:, 3:].T
    W = eAT @ E[:3, 3:]  # int_0^T e^{As} B B^T e^{A^T s} ds
    P = np.eye(3) if ends == "clamped" else np.eye(3)[:2]
    y = np.array([phi, 0.0, 0.0])[: P.shape[0]]
    G = P @ W @ P.T
    a = P @ eAT[:, 2]
    tau0 = (a @ np.linalg.solve(G, y)) / (a @ np.linalg.solve(G, a)) if ends == "free" else 0.0
    r = y - a * tau0
    nu = np.linalg.solve(G, r)
    m = np.array([(B.T @ expm(A.T * (T - s)) @ P.T @ nu)[0] for s in t])
    return 0.5 * r @ nu, m


@pytest.mark.parametrize("ends", ["free", "clamped", "mixed"])
def test_single_axis_rest_to_rest_is_the_scalar_lq_optimum(ends):
    T, C, K, phi = 2.0, 0.75, 0.15, 1.2
    e = np.array([1.0, 2.0, -2.0]) / 3.0
    sol = solve_min_command(T, np.eye(3), so3.exp(phi * e), np.zeros(3), np.zeros(3),
                            np.eye(3), C, K, ends=ends)
    t = np.linspace(0.0, T, 41)
    cost, m = _scalar_lq(T, C, K, phi, ends, t)
    R, _, _, M = sol.evaluate(t)
    # discretisation error at the defaults: ~1e-11 in the cost, ~1e-9 dense
    assert sol.cost == pytest.approx(cost, rel=1e-9)
    np.testing.assert_allclose(M @ e, m, rtol=0, atol=1e-7 * np.abs(m).max())
    np.testing.assert_allclose(M - np.outer(M @ e, e), 0.0, atol=1e-7 * np.abs(m).max())
    # the attitude stays on the axis: R(t) = exp(theta(t) e)
    r = so3.log(R)
    np.testing.assert_allclose(r - np.outer(r @ e, e), 0.0, atol=1e-9)


# ---------------------------------------------------------------------------
# refinement: the cost converges with order 2d (Gauss collocation)
# ---------------------------------------------------------------------------
def test_cost_converges_with_order_2d(paper_free):
    ref = paper_free.cost  # N = 40, d = 5: ~1e-11 from the finest solves
    errs = [abs(solve_min_command(**PAPER_DATA, intervals=n, degree=3).cost - ref)
            for n in (5, 10, 20)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 5.5) & (orders < 6.5)), orders  # 2d = 6 (5.93, 5.96 measured)
    assert errs[-1] < 1e-8 * ref


def test_solution_arrays_are_consistent(paper_free):
    sol = paper_free
    n = 40 * 6 + 1
    assert sol.t.shape == (n,) and sol.R.shape == (n, 3, 3)
    assert sol.Omega.shape == sol.tau.shape == sol.M.shape == (n, 3)
    np.testing.assert_allclose(sol.t[sol.node_index], np.linspace(0, PAPER.T, 41), atol=1e-15)
    np.testing.assert_allclose(sol.R[0], PAPER.R0, atol=1e-15)
    assert so3.distance(sol.R[-1], PAPER.RT) < 1e-11
    np.testing.assert_allclose(sol.Omega[[0, -1]], [PAPER.Omega0, PAPER.OmegaT], atol=1e-15)
    RtR = np.einsum("nji,njk->nik", sol.R, sol.R)
    assert np.abs(RtR - np.eye(3)).max() < 1e-13
    # the dense output reproduces the Gauss-point values
    R, Om, tau, M = sol.evaluate(sol.t[1:-1])
    np.testing.assert_allclose(Om, sol.Omega[1:-1], atol=1e-12)
    np.testing.assert_allclose(M, sol.M[1:-1], atol=1e-11)
    # the plant holds along the dense output (finite differences, O(1e-6))
    t = np.linspace(0.3, 1.7, 8)
    dt = 1e-4
    _, Om_p, tau_p, _ = sol.evaluate(t + dt)
    _, Om_m, tau_m, _ = sol.evaluate(t - dt)
    _, Om0, tau0, M0 = sol.evaluate(t)
    J = PAPER.J
    lhs = (Om_p - Om_m) / (2 * dt) @ J.T
    np.testing.assert_allclose(lhs, np.cross(Om0 @ J.T, Om0) + tau0, atol=1e-6)
    np.testing.assert_allclose(PAPER.C * (tau_p - tau_m) / (2 * dt) + tau0, PAPER.K * M0,
                               atol=1e-6)
    assert sol.stats["status"] == "Solve_Succeeded"


def test_cost_is_the_quadrature_of_the_dense_command(paper_free):
    t, w = np.polynomial.legendre.leggauss(400)
    t = 0.5 * PAPER.T * (t + 1)
    M = paper_free.evaluate(t)[3]
    cost = 0.25 * PAPER.T * np.sum(w * np.einsum("ni,ij,nj->n", M, PAPER.J, M))
    # 400 Gauss points integrate the piecewise polynomial to ~1e-7 (its kinks)
    assert paper_free.cost == pytest.approx(cost, rel=1e-6)


# ---------------------------------------------------------------------------
# saturation |M| <= M_max
# ---------------------------------------------------------------------------
def test_saturation_is_active_satisfied_and_costs_more(paper_free):
    unconstrained = np.linalg.norm(paper_free.M, axis=1).max()  # 3.43 measured
    M_max = 0.85 * unconstrained
    sol = solve_min_command(**PAPER_DATA, ends="free", M_max=M_max, guess=paper_free)
    d = sol.stats["degree"]
    gauss = np.setdiff1d(np.arange(len(sol.t)), sol.node_index)  # where it is imposed
    norms = np.linalg.norm(sol.M[gauss], axis=1)
    assert norms.max() <= M_max * (1 + 1e-8)
    assert norms.max() >= M_max * (1 - 1e-8)  # active
    assert np.count_nonzero(norms > M_max * (1 - 1e-6)) >= d  # on an arc, not one point
    assert sol.cost > paper_free.cost * (1 + 1e-3)


# ---------------------------------------------------------------------------
# inputs, failures, the optional dependency
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("change, match", [
    (dict(T=0.0), "T must be"),
    (dict(C=-1.0), "C must be"),
    (dict(K=float("nan")), "K must be"),
    (dict(J=np.diag([1.0, -1.0, 1.0])), "J must be positive definite"),
    (dict(RT=2 * np.eye(3)), "RT is not a rotation"),
    (dict(Omega0=[1.0, 2.0]), "Omega0 must be"),
    (dict(M_max=0.0), "M_max must be"),
    (dict(intervals=0), "intervals must be an integer >= 1"),
    (dict(degree=2.5), "degree must be an integer >= 1"),
    (dict(ends="both"), "ends must be one of"),
    (dict(tau0=[0.0, 0.0, 0.0]), "tau0 is given"),
    (dict(ends="mixed", tauT=[0.0, 0.0, 0.0]), "tauT is given"),
    (dict(ends="clamped", tau0=[0.0, np.inf, 0.0]), "tau0 must be"),
    (dict(guess=3.0), "guess must be"),
])
def test_invalid_inputs_are_named(change, match):
    with pytest.raises(ValueError, match=match):
        solve_min_command(**{**PAPER_DATA, **change})


def test_ipopt_failure_raises_with_status_and_infeasibility():
    with pytest.raises(OCPConvergenceError) as info:
        solve_min_command(**PAPER_DATA, max_iter=1)
    err = info.value
    assert isinstance(err, BVPConvergenceError)
    assert err.status == "Maximum_Iterations_Exceeded"
    assert err.iterations == 1 and err.infeasibility > 1e-6
    assert "Maximum_Iterations_Exceeded" in str(err)


def test_import_is_lazy_and_a_missing_casadi_says_how_to_install_it():
    code = (
        "import sys; sys.modules['casadi'] = None\n"
        "import sasaki, sasaki.ocp\n"
        "from sasaki.scenario import PAPER as S\n"
        "try:\n"
        "    sasaki.ocp.solve_min_command(S.T, S.R0, S.RT, S.Omega0, S.OmegaT, S.J, S.C, S.K)\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert "pip install 'casadi>=3.6'" in out.stdout
