"""RKMK8 (Runge-Kutta-Munthe-Kaas on DOP853): the C kernel checked by independent routes.

* the C entry points ``rk8_p`` / ``rk8_sens_cols_p`` against the numpy
  reference :func:`sasaki.backends.rkmk.rkmk_integrate` (states and every STM
  column), on a left-invariant jet system and on a closed loop with two
  rotations whose stage map reads R (the kernel's full stage path);
* the STM against central finite differences of the discrete flow on the
  group (``R0 -> R0 exp(hat(e))``, ``vee log(R_ref^T R)``), including the
  closed-form theta columns of :class:`sasaki.bvp.kernel.SensKernel`;
* :func:`jrinv_derivative` against differences of ``so3.right_jacobian_inv``
  and a complex step of an independent closed form of ``J_r(u)^{-1}``;
* the order: end-state errors against a closed-form solution (``J = I``,
  motion about one fixed axis) and against a fine reference on a generic
  problem;
* ``Trajectory(method="rk8")``: node states, exact partial steps, and the
  accuracy between nodes; and R stays a rotation over many steps.
"""
from __future__ import annotations

import _bvp_helpers as H
import numpy as np
import pytest

from sasaki import so3
from sasaki.backends.rkmk import jrinv_derivative, rkmk_integrate, rkmk_step
from sasaki.bvp.kernel import SensKernel
from sasaki.integration import integrate_fixed
from sasaki.layouts import LAYOUTS, PARAMS, slices
from sasaki.scenario import PAPER

#: tracking parameters (the paper's actuator and gains), without saturation
TRACKING = {k: getattr(PAPER, k) for k in ("C", "K", "k_R", "k_Omega", "k_tau")} | {"M_max": 1e300}
SCALARS = {
    "cubic": {},
    "quintic_tension": {"eps1": 0.3, "eps2": 0.8},
    "tracking_cubic": TRACKING,
}


def _spd_j():
    """A non-diagonal SPD inertia (eigenvalues ~0.026, 0.067, 0.21: anisotropic)."""
    A = np.random.default_rng(1).normal(size=(3, 3))
    J = A @ A.T + 0.5 * np.eye(3)
    return J / (np.trace(J) / 0.3)


J_FULL = _spd_j()


def _bound(name):
    s = H.system(name)
    p = SCALARS[name]
    assert {k for k, _ in PARAMS[name]} == {"J", "Jinv", *p}  # every scalar parameter given
    return s, s.bind(J=J_FULL, **p)


def _state(name, rng, scale=0.6):
    y = np.zeros(sum(n for _, n in LAYOUTS[name]))
    for f, sl in slices(name).items():
        if sl.stop - sl.start == 9:
            y[sl] = so3.exp(rng.normal(size=3)).ravel()
        elif f == "L2":
            y[sl] = rng.uniform(0, 1, size=2)
        else:
            y[sl] = scale * rng.normal(size=sl.stop - sl.start)
    return y


def _perturb(mod, y, d):
    """``y`` moved by the trivialised ``d``: ``R exp(hat(d_R))`` per rotation, vectors + d."""
    z = y.copy()
    for o, to in zip(mod.ROT_OFFSETS, mod.ROT_TRIV_OFFSETS):
        z[o : o + 9] = (y[o : o + 9].reshape(3, 3) @ so3.exp(d[to : to + 3])).ravel()
    z[list(mod.VEC_INDICES)] += d[list(mod.VEC_TRIV_INDICES)]
    return z


def _difference(mod, y, yref):
    """Trivialised ``y - yref``: ``vee log(Rref^T R)`` per rotation, vector differences."""
    d = np.empty(mod.N_TRIV)
    for o, to in zip(mod.ROT_OFFSETS, mod.ROT_TRIV_OFFSETS):
        d[to : to + 3] = so3.log(yref[o : o + 9].reshape(3, 3).T @ y[o : o + 9].reshape(3, 3))
    vi = list(mod.VEC_INDICES)
    d[list(mod.VEC_TRIV_INDICES)] = y[vi] - yref[vi]
    return d


# ---------------------------------------------------------------------------
# C kernel vs the numpy reference
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["cubic", "quintic_tension", "tracking_cubic"])
def test_c_kernel_matches_numpy_reference(name, rng):
    s, b = _bound(name)
    if s.backend != "c":
        pytest.skip("C backend only (the numpy backend *is* the reference)")
    assert s.clib.rk8_p is not None and s.clib.rk8_sens_cols_p is not None
    y0 = _state(name, rng)
    h, n = 0.05, 12
    cols = np.arange(s.n_triv)
    st_ref, S_ref = rkmk_integrate(s.module, y0, h, n, b._kw, cols=cols)
    st = b.integrate_fixed(y0, 0.0, h, n, method="rk8")
    st_s, S = b.integrate_sens_cols(y0, 0.0, h, n, cols, method="rk8")
    ys, ss = np.abs(st_ref).max(), np.abs(S_ref).max()
    # the same arithmetic in another order: measured <= 1.8e-14 (states) and
    # 2.9e-14 (STM, |S| ~ 350 for the closed loop; 9e-16 for the jet systems)
    # relative to the maxima
    assert np.abs(st - st_ref).max() <= 1e-13 * ys
    assert np.abs(st_s - st_ref).max() <= 1e-13 * ys
    assert np.abs(S - S_ref).max() <= 1e-13 * ss
    # a permuted subset of the columns: the same columns of the full tangent
    sub = np.array([2, s.n_triv - 1, 0, 5, 4])
    st_c, Sc = b.integrate_sens_cols(y0, 0.0, h, n, sub, method="rk8")
    assert np.abs(Sc - S[:, sub]).max() <= 1e-14 * ss
    assert np.abs(st_c - st_s).max() <= 1e-14 * ys


def _long_step_cubic(rng):
    """The cubic (paper J) with |W0| = 3 and small W1, W2, for steps h = 0.5: every
    step turns R by 1.5..1.7 rad, so the stages reach |u|^2 > 1."""
    s = H.system("cubic")
    b = s.bind(J=H.PAPER_J)
    y0 = np.concatenate([so3.exp(rng.normal(size=3)).ravel(), [1.8, -1.44, 1.92],
                         0.3 * rng.normal(size=6)])
    return s, b, y0


def _step_angles(st):
    R = st[:, :9].reshape(-1, 3, 3)
    return np.linalg.norm(so3.log(np.swapaxes(R[:-1], -1, -2) @ R[1:]), axis=-1)


def test_c_kernel_matches_numpy_reference_on_long_steps(rng):
    """Stage increments with |u| > 1: the closed-form branch of d(s) and d'(s)."""
    s, b, y0 = _long_step_cubic(rng)
    if s.backend != "c":
        pytest.skip("C backend only")
    h, n = 0.5, 4
    cols = np.arange(s.n_triv)
    st_ref, S_ref = rkmk_integrate(s.module, y0, h, n, b._kw, cols=cols)
    st, S = b.integrate_sens_cols(y0, 0.0, h, n, cols, method="rk8")
    assert _step_angles(st).min() > 1.0  # every step's increment is in that regime
    assert np.abs(st - st_ref).max() <= 1e-13 * np.abs(st_ref).max()
    assert np.abs(S - S_ref).max() <= 1e-13 * np.abs(S_ref).max()


# ---------------------------------------------------------------------------
# STM vs finite differences on the group
# ---------------------------------------------------------------------------
def _fd_stm(b, mod, y0, h, n, yref, e=1e-6):
    fd = np.empty((mod.N_TRIV, mod.N_TRIV))
    for k in range(mod.N_TRIV):
        d = np.zeros(mod.N_TRIV)
        d[k] = e
        yp = b.integrate_fixed(_perturb(mod, y0, d), 0.0, h, n, method="rk8")[-1]
        ym = b.integrate_fixed(_perturb(mod, y0, -d), 0.0, h, n, method="rk8")[-1]
        fd[:, k] = (_difference(mod, yp, yref) - _difference(mod, ym, yref)) / (2 * e)
    return fd


@pytest.mark.parametrize(
    "name, h, n",
    [
        ("cubic", 0.05, 30),
        ("cubic-long", 0.5, 4),  # |u| > 1 in the stages: d'(s) in closed form
        ("quintic_tension", 0.05, 30),
        ("tracking_cubic", 0.05, 30),
    ],
)
def test_stm_matches_finite_differences_on_the_group(name, h, n, rng):
    if name == "cubic-long":
        s, b, y0 = _long_step_cubic(rng)
        name = "cubic"
    else:
        s, b = _bound(name)
        y0 = _state(name, rng)
    mod = s.module
    cols = np.arange(s.n_triv)
    st, S = b.integrate_sens_cols(y0, 0.0, h, n, cols, method="rk8")
    assert h < 0.5 or _step_angles(st).min() > 1.0
    fd = _fd_stm(b, mod, y0, h, n, st[-1])
    # central differences with e = 1e-6: truncation ~e^2 |y'''| ~ 1e-12, rounding
    # ~1e-16 |y| / e ~ 1e-10 amplified by the flow; measured 6.4e-10 (cubic), 2.0e-9
    # (long steps), 9.8e-10 (quintic), 6.3e-9 (closed loop, |S| ~ 340) relative to
    # max |S|.  A wrong term of the tangent (a missing D(u, w) du, a transposed E)
    # is O(h) relative.
    scale = np.abs(S).max()
    assert np.abs(fd - S).max() <= 1e-7 * scale
    k = SensKernel.of(b)
    # the jet systems are left-invariant: SensKernel's theta columns are the closed
    # form [Rend^T R0; 0]; the closed loop's stage map reads R and Rd
    assert k.left_invariant == (name != "tracking_cubic")
    st_k, S_k = k.run(y0, 0.0, h, n, cols, method="rk8")
    assert np.array_equal(st_k, st)
    assert np.abs(S_k - fd).max() <= 1e-7 * scale
    # against the propagated tangent: measured <= 1.1e-16 relative
    assert np.abs(S_k[:, :3] - S[:, :3]).max() <= 1e-14 * scale
    if k.left_invariant:
        Q = st[-1, :9].reshape(3, 3).T @ y0[:9].reshape(3, 3)
        assert np.array_equal(S_k[:3, :3], Q) and not S_k[3:, :3].any()


# ---------------------------------------------------------------------------
# d/du [J_r(u)^{-1} w]
# ---------------------------------------------------------------------------
def _jrinv_complex(u):
    """``I + hat(u)/2 + (1/t^2 - (1 + cos t)/(2 t sin t)) hat(u)^2``, t = sqrt(u.u): analytic."""
    t = np.sqrt(u @ u)
    d = 1.0 / t**2 - (1.0 + np.cos(t)) / (2.0 * t * np.sin(t))
    U = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + 0.5 * U + d * (U @ U)


@pytest.mark.parametrize("norm", [1e-3, 0.3, 0.99, 1.01, 2.0, 3.0])
def test_jrinv_derivative(norm, rng):
    """Both branches (series for |u|^2 < 1, closed form beyond) and across the switch."""
    for _ in range(3):
        a = rng.normal(size=3)
        u = norm * a / np.linalg.norm(a)
        w = rng.normal(size=3)
        D = jrinv_derivative(u, w)
        # 4th-order central differences of the library's J_r^{-1}: truncation
        # d^4 |f^(5)| / 30 ~ 3e-14, rounding ~1e-16 / d ~ 1e-13; measured <= 7.3e-13
        d = 1e-3
        fd = np.empty((3, 3))
        for k in range(3):
            e = d * np.eye(3)[k]
            fp, fm, fp2, fm2 = (so3.right_jacobian_inv(u + x) @ w for x in (e, -e, 2 * e, -2 * e))
            fd[:, k] = (8 * (fp - fm) - (fp2 - fm2)) / (12 * d)
        sc = max(1.0, np.abs(D).max())
        assert np.abs(D - fd).max() <= 1e-9 * sc, (norm, np.abs(D - fd).max())
        # complex step of an independent closed form: no difference error, only the
        # closed form's cancellation at small |u|; measured 3e-15 (1.8e-13 at |u| = 1e-3)
        cs = np.empty((3, 3))
        for k in range(3):
            cs[:, k] = (_jrinv_complex(u + 1e-30j * np.eye(3)[k]) @ w).imag / 1e-30
        assert np.abs(D - cs).max() <= 1e-11 * sc, (norm, np.abs(D - cs).max())


# ---------------------------------------------------------------------------
# Order 8
# ---------------------------------------------------------------------------
def _orders(errors):
    return [np.log2(a / b) for a, b in zip(errors, errors[1:])]


def test_order_eight_against_closed_form():
    """cubic in tension, J = I, jets along one axis ``a``: nabla and the curvature term
    vanish, so W0' = W1, W1' = W2, W2' = eps^2 W1 and R(t) = R0 exp(theta(t) hat(a)),
    with hyperbolic W's and theta (the plain cubic's polynomials are integrated exactly)."""
    s = H.system("cubic_tension")
    eps = 3.0
    b = s.bind(J=np.eye(3), eps=eps)
    a = np.array([1.0, 2.0, -2.0]) / 3.0
    R0 = so3.exp([0.3, -0.5, 0.8])
    w0, w1, w2 = 0.7, -0.4, 0.9
    y0 = np.concatenate([R0.ravel(), w0 * a, w1 * a, w2 * a])
    f = b.rhs(y0)  # the reduction above, at t = 0
    assert np.allclose(f[9:], np.concatenate([w1 * a, w2 * a, eps**2 * w1 * a]), rtol=0,
                       atol=1e-15)
    T = 2.0
    c, sh = np.cosh(eps * T), np.sinh(eps * T)
    W0 = w0 + w1 * sh / eps + w2 * (c - 1) / eps**2
    W1 = w1 * c + w2 * sh / eps
    W2 = w1 * eps * sh + w2 * c
    theta = w0 * T + w1 * (c - 1) / eps**2 + w2 * (sh - eps * T) / eps**3
    exact = np.concatenate([(R0 @ so3.exp(theta * a)).ravel(), W0 * a, W1 * a, W2 * a])
    errs = [np.abs(b.integrate_fixed(y0, 0.0, T / n, n, method="rk8")[-1] - exact).max()
            for n in (8, 16, 32)]
    # measured 1.2e-6, 5.3e-9, 2.2e-11 (|y| ~ 40; 64 steps reach rounding, 7.8e-14):
    # orders 7.8, 7.9
    assert errs[-1] > 100 * np.finfo(float).eps * np.abs(exact).max()
    for p in _orders(errs):
        assert 7.3 <= p <= 8.8, (errs, _orders(errs))


def test_order_eight_on_a_generic_problem(rng):
    """quintic in tension, the paper's J, a random state (a non-commuting flow)."""
    s = H.system("quintic_tension")
    b = s.bind(J=H.PAPER_J, eps1=0.3, eps2=0.8)
    y0 = _state("quintic_tension", rng)
    T = 2.0
    # 1024 steps: error ~ e(16) / 64^8, i.e. at rounding (1e-14 against 2048 steps)
    ref = b.integrate_fixed(y0, 0.0, T / 1024, 1024, method="rk8")[-1]
    errs = [np.abs(b.integrate_fixed(y0, 0.0, T / n, n, method="rk8")[-1] - ref).max()
            for n in (4, 8, 16)]
    # measured 6.9e-7, 3.3e-9, 1.4e-11: orders 7.7, 7.9
    assert errs[-1] > 1e-13
    for p in _orders(errs):
        assert 7.3 <= p <= 8.8, (errs, _orders(errs))


# ---------------------------------------------------------------------------
# Trajectories and the group
# ---------------------------------------------------------------------------
def test_trajectory_rk8(rng):
    s = H.system("quintic_tension")
    P = {"J": H.PAPER_J, "eps1": 0.3, "eps2": 0.8}
    b = s.bind(**P)
    y0 = _state("quintic_tension", rng, scale=0.5)
    T, n = 2.0, 10
    tr = integrate_fixed(s, y0, T, n, method="rk8", **P)
    assert tr.method == "rk8"
    assert np.array_equal(tr.states, b.integrate_fixed(y0, 0.0, T / n, n, method="rk8"))
    # at the nodes: the stored states, exactly
    assert np.array_equal(tr(tr.t), tr.states)
    for k in (0, 7, n):
        assert np.array_equal(tr(tr.t[k]), tr.states[k])
    # between nodes: one RKMK8 step of the partial length from the node below (the C
    # kernel here, the vectorised numpy rkmk_step in the trajectory)
    ts = np.sort(rng.uniform(0.0, T, size=25))
    ks = np.searchsorted(tr.t, ts, side="right") - 1
    got = tr(ts)
    for t, k, y in zip(ts, ks, got):
        ref = b.integrate_fixed(tr.states[k], 0.0, t - tr.t[k], 1, method="rk8")[1]
        assert np.abs(y - ref).max() <= 1e-14 * max(1.0, np.abs(ref).max())
    rot, vec = tuple(s.module.ROT_OFFSETS), np.array(s.module.VEC_INDICES)
    Y = rkmk_step(b.stage, tr.states[:5], T / n, rot, vec)
    assert np.abs(Y - tr.states[1:6]).max() <= 1e-14 * np.abs(tr.states).max()
    # accuracy between the nodes, against a 64x finer integration (its own error
    # ~4e-15): partial steps are shorter steps of the same method, so no worse than
    # the error at the nodes (measured 1.3e-10 at the nodes, 6.5e-11 between)
    fine = integrate_fixed(s, y0, T, 64 * n, method="rk8", **P)
    err = np.abs(tr(ts) - fine(ts)).max()
    err_nodes = np.abs(tr.states - fine(tr.t)).max()
    assert err <= 1e-9, (err, err_nodes)
    assert err <= 2 * err_nodes, (err, err_nodes)


def test_rotation_stays_on_the_group(rng):
    """2000 steps of a cubic (paper J) over T = 10: R turns through ~110 rad in all."""
    s = H.system("cubic")
    b = s.bind(J=H.PAPER_J)
    y0 = _state("cubic", rng, scale=0.5)
    st = b.integrate_fixed(y0, 0.0, 0.005, 2000, method="rk8")
    assert np.isfinite(st).all()
    R = st[:, :9].reshape(-1, 3, 3)
    dev = np.abs(np.einsum("mji,mjk->mik", R, R) - np.eye(3)).max()
    assert dev <= 1e-13, dev  # measured 6.7e-16
    assert np.all(np.linalg.det(R) > 0)
    assert _step_angles(st).sum() > 20.0  # it moved
