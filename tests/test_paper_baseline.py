"""Independent checks of benchmarks/paper_baseline.py (the scripts-style baseline).

The baseline is not part of the package, so it is loaded by file path.  These
tests validate it on its own terms (geometry identities, boundary conditions,
stationarity of the cost, the paper's actuator-error claim, the hand-derived
dtau_d), never against ``sasaki``.
"""
from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import simpson, solve_ivp

PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "paper_baseline.py"


def _load():
    spec = importlib.util.spec_from_file_location("paper_baseline", PATH)
    mod = importlib.util.module_from_spec(spec)
    # dataclasses look the module up in sys.modules while the class is built.
    sys.modules["paper_baseline"] = mod
    spec.loader.exec_module(mod)
    return mod


pb = _load()
J_PAPER = pb.PAPER["J"]


def _random_spd(rng):
    A = rng.normal(size=(3, 3))
    return A @ A.T + 0.3 * np.eye(3)


def _ip(a, b, J):
    return float(a @ J @ b)


@pytest.fixture(scope="module")
def nominals():
    return {kind: pb.solve_nominal(kind) for kind in pb.KINDS}


@pytest.fixture(scope="module")
def cubic_sim(nominals):
    """The paper's closed loop on the cubic at a coarse dt (keeps the suite fast)."""
    return pb.simulate_tracking(nominals["cubic"], dt=0.01)


# ---------------------------------------------------------------- geometry
@pytest.mark.parametrize("which", ["paper", "random"])
def test_connection_is_metric_and_torsion_free(rng, which):
    J = J_PAPER if which == "paper" else _random_spd(rng)
    Jinv = np.linalg.inv(J)
    for _ in range(20):
        x, y, z = rng.normal(size=(3, 3))
        # Left-invariant fields have constant inner products, so metric
        # compatibility reads <nabla_x y, z> + <y, nabla_x z> = 0.
        lhs = _ip(pb.nabla(x, y, J, Jinv), z, J) + _ip(y, pb.nabla(x, z, J, Jinv), J)
        assert abs(lhs) < 1e-12 * (1 + np.linalg.norm(J))
        np.testing.assert_allclose(pb.nabla(x, y, J, Jinv) - pb.nabla(y, x, J, Jinv),
                                   np.cross(x, y), atol=1e-12)


def test_connection_bi_invariant_limit(rng):
    x, y = rng.normal(size=(2, 3))
    np.testing.assert_allclose(pb.nabla(x, y, np.eye(3), np.eye(3)), 0.5 * np.cross(x, y),
                               atol=1e-14)


@pytest.mark.parametrize("which", ["paper", "random"])
def test_curvature_symmetries(rng, which):
    J = J_PAPER if which == "paper" else _random_spd(rng)
    Jinv = np.linalg.inv(J)

    def R(a, b, c):
        return pb.curvature(a, b, c, J, Jinv)

    for _ in range(20):
        x, y, z, w = rng.normal(size=(4, 3))
        scale = 1 + np.linalg.norm(R(x, y, z))
        np.testing.assert_allclose(R(x, y, z), -R(y, x, z), atol=1e-11 * scale)
        # First Bianchi identity.
        np.testing.assert_allclose(R(x, y, z) + R(y, z, x) + R(z, x, y), 0, atol=1e-11 * scale)
        # <R(x,y)z, w> is skew in (z, w) and symmetric under pair exchange.
        a = _ip(R(x, y, z), w, J)
        assert abs(a + _ip(R(x, y, w), z, J)) < 1e-11 * scale
        assert abs(a - _ip(R(z, w, x), y, J)) < 1e-11 * scale


def test_curvature_bi_invariant(rng):
    x, y, z = rng.normal(size=(3, 3))
    I3 = np.eye(3)
    np.testing.assert_allclose(pb.curvature(x, y, z, I3, I3), -0.25 * np.cross(np.cross(x, y), z),
                               atol=1e-13)
    # Sectional curvature of the round SO(3) (unit-speed orthonormal pair): 1/4.
    e1, e2 = I3[0], I3[1]
    assert abs(pb.curvature(e1, e2, e2, I3, I3) @ e1 - 0.25) < 1e-15


def test_vectorised_geometry_matches_pointwise(rng):
    X, Y, Z = rng.normal(size=(3, 3, 7))
    Jinv = np.linalg.inv(J_PAPER)
    V = pb.curvature(X, Y, Z, J_PAPER, Jinv)
    for k in range(7):
        np.testing.assert_allclose(V[:, k], pb.curvature(X[:, k], Y[:, k], Z[:, k], J_PAPER, Jinv),
                                   atol=1e-13)


def test_right_jacobian_inverse(rng):
    # d/dh exp(xi + h Jr^{-1} w) at h = 0 equals exp(xi) hat(w).
    for th in (0.0, 1e-6, 0.7, 2.5, 3.1):
        xi = rng.normal(size=3)
        xi *= th / np.linalg.norm(xi)
        w = rng.normal(size=3)
        v = pb.right_jac_inv_apply(xi, w)
        h = 1e-6
        dR = (pb.exp_so3(xi + h * v) - pb.exp_so3(xi - h * v)) / (2 * h)
        np.testing.assert_allclose(pb.exp_so3(xi).T @ dR, pb.hat(w), atol=1e-8)


def test_cg4_coefficients():
    A, b, c = pb.CG4_A, pb.CG4_B, pb.CG4_C
    # Classical order-4 conditions (necessary for the CG order-4 conditions).
    assert abs(b.sum() - 1) < 1e-14
    assert abs(b @ c - 1 / 2) < 1e-14
    assert abs(b @ c**2 - 1 / 3) < 1e-14
    assert abs(b @ A @ c - 1 / 6) < 1e-14
    assert abs(b @ c**3 - 1 / 4) < 1e-14
    assert abs(b @ (c * (A @ c)) - 1 / 8) < 1e-14
    assert abs(b @ A @ c**2 - 1 / 12) < 1e-14
    assert abs(b @ A @ A @ c - 1 / 24) < 1e-14


# ---------------------------------------------------------------- nominals
def test_nominal_boundary_conditions(nominals):
    p = pb.PAPER
    RT = pb.exp_so3(p["r_T"])
    for kind, nom in nominals.items():
        s = nom.sol
        assert s.status == 0 and s.rms_residuals.max() <= 1e-3
        ya, yb = s.sol(0.0), s.sol(nom.T)
        # Rotation residuals measured on the group.
        assert np.linalg.norm(pb.log_so3(pb.exp_so3(ya[:3]))) < 1e-10
        assert np.linalg.norm(pb.log_so3(RT.T @ pb.exp_so3(yb[:3]))) < 1e-10
        np.testing.assert_allclose(ya[3:6], p["Omega_0"], atol=1e-10)
        np.testing.assert_allclose(yb[3:6], p["Omega_T"], atol=1e-10)
        if kind == "natural_quintic_tension":
            np.testing.assert_allclose(ya[9:12], 0, atol=1e-10)
            np.testing.assert_allclose(yb[9:12], 0, atol=1e-10)


def test_nominal_solves_its_ode(nominals):
    """Integrating the ODE from the BVP's initial state reaches its end state."""
    Jinv = np.linalg.inv(J_PAPER)
    for kind, nom in nominals.items():
        if kind == "cubic":
            def f(t, y):
                return pb.rhs_cubic(y[:, None], J_PAPER, Jinv)[:, 0]
        else:
            def f(t, y):
                return pb.rhs_quintic_tension(y[:, None], J_PAPER, Jinv, pb.PAPER["eps1"],
                                              pb.PAPER["eps2"])[:, 0]
        y0 = nom.sol.sol(0.0)
        r = solve_ivp(f, (0, nom.T), y0, method="DOP853", rtol=1e-8, atol=1e-10)
        yT = r.y[:, -1]
        RT = pb.exp_so3(nom.sol.sol(nom.T)[:3])
        assert np.linalg.norm(pb.log_so3(RT.T @ pb.exp_so3(yT[:3]))) < 5e-3
        np.testing.assert_allclose(yT[3:6], pb.PAPER["Omega_T"], atol=2e-2)


def _cost_along_variation(nom, s, v, n=2001):
    """Cost of R_s(t) = R(t) exp(s phi(t) hat(v)), phi = sin^2(pi t / T).

    phi and dphi vanish at both ends (position and velocity fixed); ddphi does
    not, so the natural boundary condition W2 = 0 is exercised too.  Body
    velocity and its derivatives of the varied curve are exact in terms of the
    nominal's jets: with E = exp(s phi hat(v)),
    Om_s = E^T Om + s dphi v, and dE^T = -s dphi hat(v) E^T.
    """
    J, Jinv = nom.J, np.linalg.inv(nom.J)
    T = nom.T
    t = np.linspace(0, T, n)
    w = math.pi / T
    phi, dphi = np.sin(w * t) ** 2, w * np.sin(2 * w * t)
    ddphi, dddphi = 2 * w**2 * np.cos(2 * w * t), -4 * w**3 * np.sin(2 * w * t)
    _, O0, O1, O2 = nom.jets(t)
    # Nominal Om, dOm, ddOm from the jets (the recursion, as in SplineDesired).
    dO = O1 - pb.nabla(O0, O0, J, Jinv)
    ddO = O2 - pb.nabla(O0, O1, J, Jinv) - pb.nabla(dO, O0, J, Jinv) - pb.nabla(O0, dO, J, Jinv)
    # Vectorised over time: E^T = I - sin(a) V + (1 - cos a) V^2, a = s phi,
    # for a unit axis v (V = hat(v)); E^T is a polynomial in V so it commutes
    # with V.
    V = pb.hat(v)
    a = s * phi
    I3 = np.eye(3)
    Et = I3 - np.sin(a)[:, None, None] * V + (1 - np.cos(a))[:, None, None] * (V @ V)
    dEt = -(s * dphi)[:, None, None] * (V @ Et)
    ddEt = -(s * ddphi)[:, None, None] * (V @ Et) - (s * dphi)[:, None, None] * (V @ dEt)

    def ap(A, x):
        return np.einsum("kij,jk->ik", A, x)

    vv = v[:, None]
    om = ap(Et, O0) + s * dphi * vv
    dom = ap(dEt, O0) + ap(Et, dO) + s * ddphi * vv
    ddom = ap(ddEt, O0) + 2 * ap(dEt, dO) + ap(Et, ddO) + s * dddphi * vv
    W0 = om
    W1 = dom + pb.nabla(om, om, J, Jinv)
    # d/dt nabla_om om = nabla_dom om + nabla_om dom (constant coefficients).
    dW1 = ddom + pb.nabla(dom, om, J, Jinv) + pb.nabla(om, dom, J, Jinv)
    W2 = dW1 + pb.nabla(om, W1, J, Jinv)

    def sq(W):
        return np.einsum("ik,ij,jk->k", W, J, W)

    if nom.kind == "cubic":
        integrand = sq(W1)
    else:
        e1, e2 = nom.params["eps1"], nom.params["eps2"]
        integrand = e1**2 * sq(W0) + e2**2 * sq(W1) + sq(W2)
    return 0.5 * simpson(integrand, x=t)


@pytest.mark.parametrize("kind", pb.KINDS)
def test_nominal_is_stationary(nominals, kind):
    """First variation of the cost vanishes at the solution (to the BVP's tol).

    This checks the hand-written top equations, including the sign and
    arguments of the curvature terms, independently of their derivation.
    """
    nom = nominals[kind]
    h = 1e-3
    for v in np.eye(3):
        d0 = (_cost_along_variation(nom, h, v) - _cost_along_variation(nom, -h, v)) / (2 * h)
        s0 = 0.2
        d1 = (_cost_along_variation(nom, s0 + h, v)
              - _cost_along_variation(nom, s0 - h, v)) / (2 * h)
        # Observed ratio ~1e-6; flipping the sign of the cubic's curvature
        # term gives ~2e-2, so 1e-4 separates right from wrong equations.
        assert abs(d0) <= 1e-4 * abs(d1), (kind, v, d0, d1)


# ---------------------------------------------------------------- tracking
def _analytic_desired(w1=(0.4, -0.3, 0.5), w2=(0.2, 0.9, -0.4)):
    """R_d = exp(t hat(w1)) exp(sin(t) hat(w2)) with exact Om_d and derivatives.

    With B = exp(s hat(w2)), s = sin t: Om_d = B^T w1 + ds w2,
    dOm_d = -ds w2 x (B^T w1) + dds w2,
    ddOm_d = -dds w2 x (B^T w1) + ds^2 w2 x (w2 x B^T w1) + ddds w2.
    """
    w1, w2 = np.asarray(w1), np.asarray(w2)

    def desired(t):
        s, ds, dds, ddds = math.sin(t), math.cos(t), -math.sin(t), -math.cos(t)
        B = pb.exp_so3(s * w2)
        a = B.T @ w1
        Rd = pb.exp_so3(t * w1) @ B
        Od = a + ds * w2
        dOd = -ds * np.cross(w2, a) + dds * w2
        ddOd = -dds * np.cross(w2, a) + ds**2 * np.cross(w2, np.cross(w2, a)) + ddds * w2
        return Rd, Od, dOd, ddOd

    return desired


def _analytic_nominal(T):
    return SimpleNamespace(T=T, J=J_PAPER, params=dict(pb.PAPER), kind="analytic", R0=np.eye(3))


def test_analytic_desired_is_consistent():
    d = _analytic_desired()
    t, h = 0.7, 1e-5
    Rd, Od, dOd, ddOd = d(t)
    dRd = (d(t + h)[0] - d(t - h)[0]) / (2 * h)
    np.testing.assert_allclose(pb.vee(Rd.T @ dRd), Od, atol=1e-8)
    np.testing.assert_allclose((d(t + h)[1] - d(t - h)[1]) / (2 * h), dOd, atol=1e-8)
    np.testing.assert_allclose((d(t + h)[2] - d(t - h)[2]) / (2 * h), ddOd, atol=1e-8)


def _fd4(y, dt):
    """Fourth-order central difference of samples y (N, 3), interior points."""
    return (y[:-4] - 8 * y[1:-3] + 8 * y[3:-1] - y[4:]) / (12 * dt)


@pytest.mark.parametrize("M_max", [None, 4.0])
def test_dtau_d_matches_finite_difference_exact_desired(M_max):
    dt = 0.004
    sim = pb.simulate_tracking(_analytic_nominal(0.6), dt=dt, desired=_analytic_desired(),
                               params={"M_max": M_max})
    fd = _fd4(sim["tau_d"], dt)
    err = np.abs(fd - sim["dtau_d"][2:-2]).max(axis=1)
    # Where the saturation switches on or off, dtau (hence d2tau_d/dt2) has a
    # kink and the 5-point stencil is only first order: skip those stencils.
    sat = np.linalg.norm(sim["M"], axis=1) >= (M_max or np.inf) * (1 - 1e-12)
    switch = np.flatnonzero(np.diff(sat.astype(int)))
    keep = np.ones(err.size, bool)
    for k in switch:
        keep[max(k - 3, 0):k + 3] = False
    assert keep.sum() > 0.8 * keep.size
    if M_max is not None:
        assert sat[:-4][keep].sum() >= 10  # the saturated branch is exercised
    # The 5-point stencil's error is O(dt^4) (~3e-6 relative at dt = 0.004,
    # 16x smaller at 0.002); a wrong dtau_d term shows up at O(1).
    assert err[keep].max() <= 1e-5 * np.abs(sim["dtau_d"]).max()


def test_dtau_d_matches_finite_difference_spline_desired(cubic_sim):
    # With the spline of the tol-1e-3 BVP solution, R_d, Om_d and dOm_d are
    # consistent only to the BVP's accuracy, so the match is at that level.
    sim = cubic_sim
    fd = _fd4(sim["tau_d"], 0.01)
    err = np.abs(fd - sim["dtau_d"][2:-2]).max()
    assert err <= 2e-2 * np.abs(sim["dtau_d"]).max()


def test_etau_decays_exponentially_without_saturation():
    """The paper's claim de_tau/dt = -k_tau e_tau, to integration accuracy."""
    sim = pb.simulate_tracking(_analytic_nominal(1.5), dt=0.01, desired=_analytic_desired(),
                               params={"M_max": None})
    kt = pb.PAPER["k_tau"]
    pred = sim["etau"][0] * np.exp(-kt * sim["t"])[:, None]
    # CG4 at dt = 0.01: global error ~4e-9 relative.
    assert np.abs(sim["etau"] - pred).max() <= 3e-8 * np.abs(sim["etau"][0]).max()


def test_etau_decay_with_spline_nominal(nominals):
    sim = pb.simulate_tracking(nominals["natural_quintic_tension"], dt=0.02,
                               params={"M_max": None})
    kt = pb.PAPER["k_tau"]
    pred = sim["etau"][0] * np.exp(-kt * sim["t"])[:, None]
    # Limited by the BVP's tol-1e-3 consistency between R_d, Om_d and the jets.
    assert np.abs(sim["etau"] - pred).max() <= 1e-2 * np.abs(sim["etau"][0]).max()


def test_saturation_bounds_M(cubic_sim):
    sim = cubic_sim
    nM = np.linalg.norm(sim["M"], axis=1)
    M_max = pb.PAPER["M_max"]
    assert nM.max() <= M_max * (1 + 1e-12)
    assert (nM > M_max - 1e-9).any()  # the paper's offset does saturate at first


def test_cg4_is_fourth_order():
    nom = _analytic_nominal(0.5)
    d = _analytic_desired()
    par = {"M_max": None}
    ref = pb.simulate_tracking(nom, dt=0.5 / 200, desired=d, params=par)

    def err(dt):
        s = pb.simulate_tracking(nom, dt=dt, desired=d, params=par)
        eR = np.linalg.norm(pb.log_so3(ref["R"][-1].T @ s["R"][-1]))
        return (eR + np.linalg.norm(s["Omega"][-1] - ref["Omega"][-1])
                + np.linalg.norm(s["tau"][-1] - ref["tau"][-1]))

    # Observed ratios 22, 19.5, 17.8 for N = 10/20, 20/40, 40/80 (reference
    # N = 320): order 4, approached from above.
    e1, e2 = err(0.5 / 20), err(0.5 / 40)
    assert 13 < e1 / e2 < 24, (e1, e2)


def test_zero_offset_tracks_exactly():
    d = _analytic_desired()
    nom = _analytic_nominal(1.0)
    Rd0, Od0, _, _ = d(0.0)
    # tau(0) = tau_d(0) with zero attitude and rate error.
    J = J_PAPER
    dOd0 = d(0.0)[2]
    tau0 = np.cross(Od0, J @ Od0) - J @ (np.cross(Od0, Od0) - dOd0)
    sim = pb.simulate_tracking(nom, dt=0.01, desired=d, x0=(Rd0, Od0, tau0),
                               params={"M_max": None})
    s = pb.summary(sim)
    # Integration-error level at dt = 0.01 (observed ~1e-8).
    assert max(s["max_eR_J"], s["max_eOmega_J"], s["max_etau_J"]) < 1e-7


def test_summary_keys_and_values(cubic_sim):
    s = pb.summary(cubic_sim)
    assert set(s) == {"u_L2_J", "M_L2_J", "max_eR_J", "max_eOmega_J", "max_etau_J",
                      "final_eR_J", "final_eOmega_J", "final_etau_J"}
    assert all(np.isfinite(v) and v >= 0 for v in s.values())
    # Max at t = 0 for the attitude error: the offset angle a about body y
    # gives ||e_R|| = sin(a) about y, so ||e_R||_J = sqrt(J_yy) sin(a).
    assert np.array_equal(pb.PAPER["offset_axis"], [0.0, 1.0, 0.0])
    a = math.radians(pb.PAPER["offset_deg"])
    assert abs(s["max_eR_J"] - math.sqrt(J_PAPER[1, 1]) * math.sin(a)) < 1e-9
