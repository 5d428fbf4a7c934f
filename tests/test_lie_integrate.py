"""The integrators on SE(3) and SE(2): the C kernels ``cf4.h`` and ``rkmk.h`` stepping
a group field through ``group_se3.h`` / ``group_se2.h`` (and ``lie_series.h``), and
their numpy references :mod:`sasaki.backends.cf4` and :mod:`sasaki.backends.rkmk`.

The system is the geodesic flow of a coupled left-invariant metric ``I`` (a random
SPD matrix with off-diagonal rotation-translation blocks), ``g' = g hat(W)``,
``I W' = ad_W^T I W``: written by hand in C (``tests/c/lie_harness.c``) and,
independently, in numpy here (the stand-in for a generated module).  Checked:

* C against numpy on the same states (states and tangents);
* CF4 of order 4 and RKMK8 of order 8, the orders fitted from errors against a
  fine RKMK8 solution (the RKMK8 fit also proves that the truncated dexp^{-1}
  series keeps the order);
* the sensitivities against central finite differences of the C runs;
* the spatial momentum ``Ad_{g^-1}^T I W`` conserved to integration accuracy, and
  the end pose against :func:`sasaki.lie_flow.integrate_geodesic`'s reference flow.
"""
from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np
import pytest

from sasaki.backends import build
from sasaki.backends import cf4 as np_cf4
from sasaki.backends import rkmk as np_rkmk
from sasaki.group import SE2, SE3
from sasaki.lie_flow import integrate_geodesic
from sasaki.tableaux import DOP853

REPO = Path(__file__).resolve().parents[1]
KERNEL_DIR = REPO / "templates" / "c" / "kernels"
HARNESS = REPO / "tests" / "c" / "lie_harness.c"
HAVE_CC = build.have_compiler() and os.environ.get("SASAKI_BACKEND", "auto") != "numpy"
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler (or SASAKI_BACKEND=numpy)")

GROUPS = {"SE3": (SE3(), "se3_geodesic", ("so3.h", "group_se3.h")),
          "SE2": (SE2(), "se2_geodesic", ("group_se2.h",))}
#: the start twist's scale of the order fits: errors well above rounding, and RKMK8
#: still in its asymptotic range, at the steps fitted
SPEED = {"SE3": 1.0, "SE2": 3.0}


def _metric(G, seed=3):
    """A coupled SPD metric: eigenvalue ratio ~10, rotation and translation mixed."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(G.dim, G.dim))
    M = A @ A.T + 0.5 * np.eye(G.dim)
    return M, np.linalg.inv(M)


class GeodesicModule:
    """The numpy stand-in of a generated ``numpy_<g>_geodesic`` module: the layout
    constants and the stage map ``[W, Iinv ad_W^T I W]`` with its Jacobian."""

    def __init__(self, G, name):
        self.G, self.NAME = G, name
        d, nm = G.dim, G.n_mat
        self.N, self.N_TRIV, self.N_STAGE = nm + d, 2 * d, 2 * d
        self.ROT_OFFSETS, self.ROT_TRIV_OFFSETS = (0,), (0,)
        self.VEC_INDICES = tuple(range(nm, nm + d))
        self.VEC_TRIV_INDICES = tuple(range(d, 2 * d))

    def stage(self, y, I, Iinv):  # noqa: E741
        W = np.asarray(y)[..., self.G.n_mat:]
        f = np.einsum("...ji,jk,...k->...i", self.G.ad(W), I, W)
        return np.concatenate([W, np.einsum("ij,...j->...i", Iinv, f)], axis=-1)

    def stage_jacobian(self, y, I, Iinv):  # noqa: E741
        d = self.G.dim
        W = np.asarray(y)[self.G.n_mat:]
        m = I @ W
        # d/dW ad_W^T m(W): (ad_delta^T m)_i = m . [delta, e_i] = -(ad_{e_i}^T m) . delta
        M = np.array([-(self.G.ad(e).T @ m) for e in np.eye(d)]) + self.G.ad(W).T @ I
        out = np.zeros((2 * d, 2 * d))
        out[:d, d:] = np.eye(d)
        out[d:, d:] = Iinv @ M
        return out


class LieHarness:
    """The C kernels on the harness's geodesic system of one group."""

    def __init__(self, group):
        from sasaki.derive.codegen import kernel_constants

        G, name, headers = GROUPS[group]
        t = DOP853
        rows = ",\n".join("{" + ", ".join(repr(float(x)) for x in r) + "}" for r in t.a)
        tab = (f"#define RK_S {t.stages}\nstatic const double RK_A[RK_S][RK_S] = {{\n{rows}}};\n"
               "static const double RK_B[RK_S] = {"
               + ", ".join(repr(float(x)) for x in t.b) + "};\n")
        source = f"#define GROUP_{group} 1\n" + HARNESS.read_text()
        source = source.replace("/* TABLEAU: #define RK_S and static const double RK_A[RK_S]"
                                "[RK_S], RK_B[RK_S] */", tab)
        source = source.replace('#include "kernel_constants.h"', kernel_constants.render())
        for h in ("so3.h", "group_se3.h", "group_se2.h", "lie_series.h", "cf4.h", "rkmk.h"):
            keep = h in headers or h in ("lie_series.h", "cf4.h", "rkmk.h")
            source = source.replace(f'#include "{h}"', (KERNEL_DIR / h).read_text() if keep else "")
        self.lib = ctypes.CDLL(str(build.build_shared(source, f"lie_harness_{group.lower()}")))
        dbl = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        ints = np.ctypeslib.ndpointer(np.int32, flags="C_CONTIGUOUS")
        self.lib.lie_cf4.argtypes = [dbl, ctypes.c_double, ctypes.c_long, dbl, dbl,
                                     ctypes.c_void_p]
        self.lib.lie_rk.argtypes = [dbl, ctypes.c_double, ctypes.c_long, dbl, ctypes.c_int,
                                    ints, dbl, ctypes.c_void_p]
        self.lib.lie_stage.argtypes = [dbl, dbl, dbl]
        self.lib.lie_stage_jac.argtypes = [dbl, dbl, dbl]
        self.G, self.mod, self.speed = G, GeodesicModule(G, name), SPEED[group]

    def P(self, I, Iinv):  # noqa: E741
        return np.ascontiguousarray(np.concatenate([I.ravel(), Iinv.ravel()]))

    def run(self, method, y0, h, n, P, sens=False):
        """``states`` (and with ``sens`` the full trivialised STM) of a C run."""
        states = np.empty((n + 1, self.mod.N))
        nt = self.mod.N_TRIV
        stm = np.empty((nt, nt)) if sens else None
        ptr = stm.ctypes.data if sens else None
        if method == "cf4":
            rc = self.lib.lie_cf4(np.ascontiguousarray(y0), h, n, P, states, ptr)
        else:
            cols = np.arange(nt if sens else 0, dtype=np.int32)
            rc = self.lib.lie_rk(np.ascontiguousarray(y0), h, n, P, cols.size,
                                 np.ascontiguousarray(cols), states, ptr)
        assert rc == 0
        return (states, stm) if sens else states


@pytest.fixture(scope="module", params=list(GROUPS))
def lie(request):
    if not HAVE_CC:
        pytest.skip("no C compiler (or SASAKI_BACKEND=numpy)")
    return LieHarness(request.param)


def _start(G, seed=5, speed=1.0):
    rng = np.random.default_rng(seed)
    g0 = G.exp(rng.normal(size=G.dim))
    W0 = speed * rng.normal(size=G.dim)
    return np.concatenate([g0.ravel(), W0])


def _distance(G, ya, yb):
    """``|log(g_a^{-1} g_b)|`` plus ``|W_a - W_b|``, the error of one state."""
    nm = G.n_mat
    ga, gb = ya[:nm].reshape(G.matrix_shape), yb[:nm].reshape(G.matrix_shape)
    return (np.abs(G.log(G.between(ga, gb))).max() + np.abs(ya[nm:] - yb[nm:]).max())


def test_the_harness_stage_map_is_the_numpy_one(lie):
    I, Iinv = _metric(lie.G)  # noqa: E741
    P = lie.P(I, Iinv)
    for seed in range(5):
        y = _start(lie.G, seed)
        out = np.empty(lie.mod.N_STAGE)
        lie.lib.lie_stage(y, P, out)
        assert np.abs(out - lie.mod.stage(y, I, Iinv)).max() <= 1e-13
        SJ = np.empty((lie.mod.N_STAGE, lie.mod.N_TRIV))
        lie.lib.lie_stage_jac(y, P, SJ)
        assert np.abs(SJ - lie.mod.stage_jacobian(y, I, Iinv)).max() <= 1e-13


def test_c_kernels_match_the_numpy_references(lie):
    """The same scheme in C and numpy: states to rounding, tangents to rounding."""
    I, Iinv = _metric(lie.G)  # noqa: E741
    P, y0, params = lie.P(I, Iinv), _start(lie.G), {"I": I, "Iinv": Iinv}
    h, n = 0.05, 20
    states, stm = lie.run("cf4", y0, h, n, P, sens=True)
    ref, refstm = np_cf4.cf4_integrate(lie.mod, y0, h, n, params, sens=True)
    assert np.abs(states - ref).max() <= 1e-12
    assert np.abs(stm - refstm[-1]).max() <= 1e-11
    states, stm = lie.run("rk8", y0, 4 * h, n // 4, P, sens=True)
    cols = np.arange(lie.mod.N_TRIV)
    ref, S = np_rkmk.rkmk_integrate(lie.mod, y0, 4 * h, n // 4, params, cols=cols)
    assert np.abs(states - ref).max() <= 1e-12
    assert np.abs(stm - S).max() <= 1e-11
    # the vectorised partial steps of sasaki.integration agree with one step of each
    Y = np.stack([y0, states[1]])
    stage = lambda Z: lie.mod.stage(Z, I, Iinv)  # noqa: E731
    rot, vec = lie.mod.ROT_OFFSETS, np.array(lie.mod.VEC_INDICES)
    one = np_rkmk.rkmk_step(stage, Y, 4 * h, rot, vec, group=lie.G)
    assert np.abs(one[0] - states[1]).max() <= 1e-12
    one = np_cf4.cf4_step(stage, Y[:1], h, rot, vec, group=lie.G)
    assert np.abs(one[0] - lie.run("cf4", y0, h, 1, P)[1]).max() <= 1e-13


def _fitted_order(errs, ns):
    slope = np.polyfit(np.log(ns), np.log(errs), 1)[0]
    return -slope


def test_cf4_is_order_4_and_rkmk8_order_8(lie):
    """Errors at T = 2 against RKMK8 with 256 steps (error ~1e-15), fitted orders."""
    I, Iinv = _metric(lie.G)  # noqa: E741
    P, y0, T = lie.P(I, Iinv), _start(lie.G, speed=lie.speed), 2.0
    ref = lie.run("rk8", y0, T / 256, 256, P)[-1]
    ns4 = np.array([16, 32, 64, 128])
    e4 = [_distance(lie.G, lie.run("cf4", y0, T / n, n, P)[-1], ref) for n in ns4]
    ns8 = np.array([6, 8, 12, 16])
    e8 = [_distance(lie.G, lie.run("rk8", y0, T / n, n, P)[-1], ref) for n in ns8]
    p4, p8 = _fitted_order(e4, ns4), _fitted_order(e8, ns8)
    assert 3.7 <= p4 <= 4.4, (p4, e4)
    assert 7.3 <= p8 <= 9.0, (p8, e8)
    assert max(e8) <= 1e-4 and min(e8) >= 1e-12, e8  # above rounding: the fit measures


@pytest.mark.parametrize("method", ["cf4", "rk8"])
def test_sensitivities_against_finite_differences(lie, method):
    """Column k of the STM: d/ds of the final state, trivialised, for the start
    ``(g0 exp(s e_k), W0)`` (k < dim) or ``(g0, W0 + s e_{k - dim})``."""
    G = lie.G
    I, Iinv = _metric(G)  # noqa: E741
    P, y0 = lie.P(I, Iinv), _start(G)
    h, n = (0.05, 20) if method == "cf4" else (0.25, 4)
    states, stm = lie.run(method, y0, h, n, P, sens=True)
    fd = _fd_stm(G, lambda y: lie.run(method, y, h, n, P)[-1], y0, states[-1], stm.shape[1])
    for k in range(stm.shape[1]):
        assert np.abs(fd[:, k] - stm[:, k]).max() <= 1e-7 * max(1.0, np.abs(stm[:, k]).max()), k


def _fd_stm(G, end, y0, yT, nt, s=1e-6):
    """Central differences of the trivialised final state ``end(y)`` (its group field
    against ``yT``'s, ``log(g_T^{-1} g)``; the rest as it is) along the trivialised
    directions of the start: ``g0 exp(s e_k)`` for ``k < dim``, then the vector entries."""
    d, nm = G.dim, G.n_mat
    g0, gT = y0[:nm].reshape(G.matrix_shape), yT[:nm].reshape(G.matrix_shape)
    out = np.empty((nt, nt))
    for k in range(nt):
        ends = []
        for sign in (1.0, -1.0):
            y = y0.copy()
            if k < d:
                y[:nm] = (g0 @ G.exp(sign * s * np.eye(d)[k])).ravel()
            else:
                y[nm + k - d] += sign * s
            ends.append(end(y))
        theta = [G.log(G.between(gT, e[:nm].reshape(G.matrix_shape))) for e in ends]
        out[:, k] = np.concatenate([(theta[0] - theta[1]) / (2 * s),
                                    (ends[0][nm:] - ends[1][nm:]) / (2 * s)])
    return out


def test_spatial_momentum_is_conserved_and_the_flow_matches_lie_flow(lie):
    """``Ad_{g^-1}^T I W`` along RKMK8: constant to integration accuracy (its drift
    falls by >= 2^7 when h halves, until rounding); the end pose that of
    :func:`sasaki.lie_flow.integrate_geodesic` (RKMK4, fine steps) to its accuracy."""
    G = lie.G
    I, Iinv = _metric(G)  # noqa: E741
    P, y0, T = lie.P(I, Iinv), _start(G), 3.0
    nm = G.n_mat

    def drift(n):
        states = lie.run("rk8", y0, T / n, n, P)
        g = states[:, :nm].reshape((-1,) + G.matrix_shape)
        mu = np.einsum("kji,jl,kl->ki", G.adjoint(G.inverse(g)), I, states[:, nm:])
        return np.abs(mu - mu[0]).max(), states

    d1, _ = drift(12)
    d2, states = drift(24)
    assert d2 <= 1e-7 and (d2 <= d1 / 128 or d2 <= 1e-12), (d1, d2)
    fine = lie.run("rk8", y0, T / 48, 48, P)[-1]
    flow = integrate_geodesic(G, I, y0[:nm].reshape(G.matrix_shape), y0[nm:], T, 2000)
    # RKMK4 at h = 1.5e-3: ~1e-11 (1e-10 at half the steps)
    assert np.abs(flow.g[-1].ravel() - fine[:nm]).max() <= 1e-10
    assert np.abs(flow.xi[-1] - fine[nm:]).max() <= 1e-10


def test_metric_parameters_of_a_group_system_are_validated():
    """``I`` symmetric positive definite ``d x d`` (a one-line error naming it),
    ``Iinv`` computed, or checked when given."""
    from sasaki.dynamics import check_params
    from sasaki.errors import InputError

    G = SE3()
    I, Iinv = _metric(G)  # noqa: E741
    out = check_params("se3_cubic", {"I": I})
    assert np.abs(out["I"] @ out["Iinv"] - np.eye(6)).max() <= 1e-12
    assert np.array_equal(check_params("se3_cubic", {"I": I, "Iinv": Iinv})["Iinv"], Iinv)
    bad = I.copy()
    bad[0, 1] += 1.0
    for value, match in ((bad, "I must be symmetric"), (np.eye(3), r"shape \(6, 6\)"),
                         (-np.eye(6), "I must be positive definite")):
        with pytest.raises(InputError, match=match) as e:
            check_params("se3_cubic", {"I": value})
        assert "\n" not in str(e.value)
    with pytest.raises(InputError, match="Iinv must be the inverse of I"):
        check_params("se3_cubic", {"I": I, "Iinv": 2 * Iinv})
    with pytest.raises(TypeError, match="missing parameter 'I'"):
        check_params("se2_cubic", {})
    eps = check_params("se2_cubic_tension", {"I": _metric(SE2())[0], "eps": 0.5})["eps"]
    assert eps == 0.5


# ---------------------------------------------------------------------------
# The generated group systems (helper liesys's se3_* / se2_*), through load_system
# ---------------------------------------------------------------------------
def _generated(name, backend="auto"):
    import _toy_systems as toys

    from sasaki.dynamics import load_system

    if not toys.generated_available(name):
        pytest.skip(f"generated/numpy_{name}.py not present (make derive)")
    return load_system(name, backend=backend)


def _group_state(system, rng, scale=0.5):
    G, y = system.group, []
    for field, size in system.layout:
        if field in system.rotations:
            y.append(G.exp(rng.normal(size=G.dim)).ravel())
        else:
            y.append(scale * rng.normal(size=size))
    return np.concatenate(y)


def _group_params(system, seed=3):
    p = {"I": _metric(system.group, seed)[0]}
    p.update({k: 0.5 for k, sh in system.params if sh == ()})
    return p


@pytest.mark.parametrize("name", ["se3_geodesic", "se3_cubic", "se3_cubic_tension",
                                  "se3_quintic", "se3_quintic_tension", "se2_geodesic",
                                  "se2_cubic", "se2_cubic_tension", "se2_quintic",
                                  "se2_quintic_tension"])
def test_generated_group_system_c_matches_numpy(name):
    """Every backend on the same random states: the stage map and its Jacobian, CF4
    and RKMK8 runs and their sensitivities."""
    c = _generated(name)
    if c.clib is None:
        pytest.skip("no C backend")
    n = _generated(name, "numpy")
    rng = np.random.default_rng(11)
    p = _group_params(c)
    bc, bn = c.bind(**p), n.bind(**p)
    for _ in range(5):
        y = _group_state(c, rng)
        for f in ("rhs", "stage", "stage_jacobian"):
            a, b = getattr(bc, f)(y), getattr(bn, f)(y)
            assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max()), f
    y0 = _group_state(c, rng)
    for method, h, steps in (("cf4", 0.02, 10), ("rk8", 0.1, 3)):
        cols = np.arange(c.n_triv)
        sc, Sc = bc.integrate_sens_cols(y0, 0.0, h, steps, cols, method=method)
        sn, Sn = bn.integrate_sens_cols(y0, 0.0, h, steps, cols, method=method)
        assert np.abs(sc - sn).max() <= 1e-11 * max(1.0, np.abs(sn).max()), method
        assert np.abs(Sc - Sn).max() <= 1e-9 * max(1.0, np.abs(Sn).max()), method


@pytest.mark.parametrize("name, scale, ns8", [("se3_cubic", 0.3, (6, 8, 12)),
                                             ("se2_quintic_tension", 0.5, (4, 6, 8))])
def test_generated_cf4_order_4_and_rkmk8_order_8(name, scale, ns8):
    """Errors at T = 1 against RKMK8 with 256 steps; ``scale`` the jets' size, so that
    RKMK8's errors at ``ns8`` steps lie between its asymptotic range and rounding
    (measured: se3_cubic 3.94 and 7.97, se2_quintic_tension 4.00 and 7.83)."""
    s = _generated(name)
    b = s.bind(**_group_params(s))
    G, nm = s.group, s.group.n_mat
    y0 = _group_state(s, np.random.default_rng(12), scale)
    T = 1.0
    ref = b.integrate_fixed(y0, 0.0, T / 256, 256, method="rk8")[-1]

    def err(method, n):
        y = b.integrate_fixed(y0, 0.0, T / n, n, method=method)[-1]
        return _distance(G, y, ref) if nm else 0.0

    ns4, ns8 = np.array([16, 32, 64]), np.array(ns8)
    e4, e8 = [err("cf4", k) for k in ns4], [err("rk8", k) for k in ns8]
    assert 3.7 <= _fitted_order(e4, ns4) <= 4.3, e4
    assert 7.4 <= _fitted_order(e8, ns8) <= 8.6, e8
    assert min(e8) >= 1e-12, e8


@pytest.mark.parametrize("name", ["se3_cubic_tension", "se2_cubic"])
def test_generated_sensitivities_against_finite_differences(name):
    s = _generated(name)
    b = s.bind(**_group_params(s))
    G = s.group
    y0 = _group_state(s, np.random.default_rng(13))
    for method, h, n in (("cf4", 0.05, 8), ("rk8", 0.2, 2)):
        states, S = b.integrate_sens_cols(y0, 0.0, h, n, np.arange(s.n_triv), method=method)
        def end(y, h=h, n=n, m=method):
            return b.integrate_fixed(y, 0.0, h, n, method=m)[-1]

        fd = _fd_stm(G, end, y0, states[-1], s.n_triv)
        for k in range(s.n_triv):
            assert np.abs(fd[:, k] - S[:, k]).max() <= 1e-6 * max(1.0, np.abs(S[:, k]).max()), (
                method, k)


@pytest.mark.parametrize("name", ["se3_geodesic", "se2_geodesic"])
def test_generated_geodesic_conserves_spatial_momentum(name):
    """A coupled metric: ``Ad_{g^-1}^T I W0`` constant along RKMK8 and along the adaptive
    RKMK DOPRI5 (to its tolerance), the poses those of :mod:`sasaki.lie_flow`."""
    import sasaki

    s = _generated(name)
    G, nm = s.group, s.group.n_mat
    p = _group_params(s)
    y0 = _group_state(s, np.random.default_rng(14), 1.0)
    T = 2.0
    # |W0| ~ 3 and a coupled metric: at h = T/40 RKMK8's truncation error moves mu by
    # ~1e-8 on SE(2); at h = T/80 (the error divided by ~2^8) by ~1e-11
    tr = sasaki.integrate(s, y0, T, n_steps=80, method="rk8", **p)
    adapt = sasaki.integrate(s, y0, T, rtol=1e-10, **p)
    for traj, tol in ((tr, 1e-9), (adapt, 1e-7)):
        g = traj.states[:, :nm].reshape((-1,) + G.matrix_shape)
        W = traj.states[:, nm:nm + G.dim]
        mu = np.einsum("kji,jl,kl->ki", G.adjoint(G.inverse(g)), p["I"], W)
        assert np.abs(mu - mu[0]).max() <= tol * max(1.0, np.abs(mu[0]).max())
    flow = integrate_geodesic(G, p["I"], y0[:nm].reshape(G.matrix_shape), y0[nm:nm + G.dim],
                              T, 2000)
    assert np.abs(tr.pose(T) - flow.g[-1]).max() <= 1e-9
    assert tr.pose(np.array([0.0, T])).shape == (2,) + G.matrix_shape
    assert np.abs(adapt.pose(T) - flow.g[-1]).max() <= 1e-6
