"""The generated C shooting kernel (``templates/c/kernels/shoot.h``) against the
pure-Python reference of :mod:`sasaki.bvp.shooting` (``Shooter(..., use_c=False)``).

* residual, exact Jacobian and segment states at the same iterate;
* damped Newton and chord iterations: the same iteration counts, histories and
  iterates (the same algorithm; only the rounding of the linear algebra differs);
* ``solve_bvp`` through the one-call C level solve against the Python path;
* the entry points reject a malformed problem description.
"""
from __future__ import annotations

import _bvp_helpers as H
import numpy as np
import pytest

from sasaki import so3
from sasaki.bvp import shooting, solve_bvp
from sasaki.bvp.instance import Instance, flat_guess
from sasaki.bvp.kernel import SensKernel
from sasaki.bvp.level import PYTHON_HELPS
from sasaki.bvp.problems import get_problem
from sasaki.bvp.shooting import Shooter
from sasaki.bvp.solve import _params

PROBLEMS = ("cubic", "natural_quintic_tension", "quintic_tension")
DATA = dict(
    T=4.0, R0=so3.exp([0.2, 0.1, -0.3]), RT=so3.exp([1.2, -0.7, 0.9]),
    Omega0=np.array([0.6, -0.4, 0.3]), OmegaT=np.array([-0.5, 0.7, -0.2]),
)
EPS = {
    "cubic": {},
    "natural_quintic_tension": {"eps1": 0.3, "eps2": 0.5},
    "quintic_tension": {"eps1": 0.3, "eps2": 0.8},
}
# nonzero W1 boundary data of quintic_tension
W1 = {"quintic_tension": (np.array([0.3, -0.2, 0.1]), np.array([-0.1, 0.25, 0.2]))}
STEPS = {"rk8": 4, "cf4": 16}  # coarse levels of both integrators


def _system(problem):
    s = H.system(H.SYSTEM_OF[problem])
    if s.clib is None or s.clib.shoot_newton_p is None:
        pytest.skip("the C shooting kernel needs the C backend")
    return s


def _make(problem, M, n, method, use_c):
    """A shooter and the solver's own initial iterate, as ``solve_bvp`` builds them."""
    spec = get_problem(problem)
    eps = EPS[problem]
    params = _params(spec, H.PAPER_J, None, eps.get("eps1"), eps.get("eps2"))
    w10, w1T = W1.get(problem, (None, None))
    inst = Instance(spec, DATA["T"], DATA["R0"], DATA["RT"], DATA["Omega0"], DATA["OmegaT"],
                    w10, w1T)
    b = _system(problem).bind(**params)
    sh = Shooter.of(inst, M, n, bound=b, kernel=SensKernel.of(b), method=method, use_c=use_c)
    assert (sh.c_kernel is not None) == use_c
    it, _ = flat_guess(spec, params, inst, M)
    return sh, it


CASES = [(p, m, M) for p in PROBLEMS for m in ("rk8", "cf4") for M in (1, 3)]
# on 8 segments the band of the C kernel's LU (sh_band of kernels/shoot.h) is narrower
# than the matrix, so its indexing is exercised (on 1 or 3 it spans every column)
BANDED = [(p, "rk8", 8) for p in PROBLEMS]


@pytest.mark.parametrize("problem, method, M", CASES)
def test_residual_and_jacobian_match_python(problem, method, M):
    n = STEPS[method]
    shc, it = _make(problem, M, n, method, True)
    shp, _ = _make(problem, M, n, method, False)
    # off the flat guess (its nodes lie on one curve), every unknown perturbed
    dz = 0.05 * np.random.default_rng(M).normal(size=shc.n_unknowns)
    it = shc.apply(it, dz)
    for jac in (True, False):
        Fc, Jc, oc = shc.residual(it, jac=jac)
        Fp, Jp, op = shp.residual(it, jac=jac)
        assert Fc.shape == Fp.shape == (shc.n_unknowns,)
        # measured <= 2.2e-16 (F) and 3.3e-16 (Jm) relative: the same integrations, the
        # log / J_r^{-1} / theta block formed in C instead of numpy
        assert np.abs(Fc - Fp).max() <= 1e-13 * np.abs(Fp).max()
        assert len(oc) == len(op) == M
        for (sc, _), (sp, _) in zip(oc, op):
            assert sc.shape == sp.shape == (n + 1, shc.spec.n)
            # the same kernel calls with the same columns: measured bitwise equal
            assert np.abs(sc - sp).max() <= 1e-15 * max(1.0, np.abs(sp).max())
        if jac:
            assert Jc.shape == Jp.shape == (shc.n_unknowns,) * 2
            assert np.abs(Jc - Jp).max() <= 1e-13 * np.abs(Jp).max()
            assert shc.last_jac is Jc
        else:
            assert Jc is None and Jp is None


def _assert_same_history(hc, hp, scale):
    """Histories of the same iteration: relative 1e-8, and the rounding of the problem
    (cond(Jm) <= 400 here, times |F| of the guess) for entries near convergence, where
    F_{k+1} = O(|F_k|^2) amplifies the rounding of the previous step (measured: 5.6e-14
    on 1.6e-6, quintic_tension rk8 M=1)."""
    hc, hp = np.asarray(hc), np.asarray(hp)
    assert hc.shape == hp.shape, (hc, hp)
    np.testing.assert_allclose(hc, hp, rtol=1e-8, atol=1e-12 * scale)


def _band(sh):
    """(kl, ku) of the shooting Jacobian as templates/c/kernels/shoot.h's sh_band_of
    states them, from the block sizes: NT per node, k0 unknown initial jets."""
    nt, k0 = sh.nt, sh.n_unknowns - (sh.M - 1) * sh.nt
    return max(nt - 1, 2 * nt - k0 - 1), k0 + nt - 1


@pytest.mark.parametrize("problem", PROBLEMS)
def test_the_jacobian_lies_in_the_band_the_c_lu_factors(problem):
    sh, it = _make(problem, 8, STEPS["rk8"], "rk8", True)
    it = sh.apply(it, 0.05 * np.random.default_rng(8).normal(size=sh.n_unknowns))
    _, Jm, _ = sh.residual(it, jac=True)
    kl, ku = _band(sh)
    rows, cols = np.nonzero(Jm)
    assert kl + ku + 1 < Jm.shape[0]  # narrower than the matrix
    assert (rows - cols).max() <= kl and (cols - rows).max() <= ku


@pytest.mark.parametrize("problem, method, M", CASES + BANDED)
def test_newton_and_chord_match_python(problem, method, M):
    n = STEPS[method]
    runs = []
    for use_c in (True, False):
        sh, it = _make(problem, M, n, method, use_c)
        hn, hc = [], []
        r1 = sh.newton(it, tol=1e-4, step_tol=np.inf, max_iter=40, history=hn,
                       final_step=False)
        ok, it1, k = r1.ok, r1.iterate, r1.iterations
        Jm = sh.last_jac
        # the chord of solve_level: a finer step count with the coarse Jacobian
        fine = sh.with_steps(2 * n)
        r2 = fine.chord(it1, Jm, tol=1e-10, step_tol=1e-12, history=hc)
        ok2, it2, k2, outs2, F2 = r2.ok, r2.iterate, r2.iterations, r2.outs, r2.F
        runs.append(dict(ok=ok, k=k, hn=hn, z1=it1.vector(), J=Jm, ok2=ok2, k2=k2, hc=hc,
                         z2=it2.vector(), F2=F2, st=outs2[-1][0]))
    c, p = runs
    assert c["ok"] and p["ok"] and c["ok2"] and p["ok2"]
    assert c["k"] == p["k"] >= 1 and c["k2"] == p["k2"] >= 1
    scale = p["hn"][0]  # |F| at the guess
    _assert_same_history(c["hn"], p["hn"], scale)
    _assert_same_history(c["hc"], p["hc"], scale)
    assert c["hn"][-1] <= 1e-4 and c["hc"][-1] <= 1e-10
    # the iterates and the last Jacobian: measured <= 3e-15 and 3e-14 relative
    assert np.abs(c["z1"] - p["z1"]).max() <= 1e-12 * np.abs(p["z1"]).max()
    assert np.abs(c["J"] - p["J"]).max() <= 1e-11 * np.abs(p["J"]).max()
    assert np.abs(c["z2"] - p["z2"]).max() <= 1e-12 * np.abs(p["z2"]).max()
    # the converged chord returns F and the states at its iterate
    assert np.abs(c["F2"]).max() <= 1e-10
    assert np.abs(c["st"] - p["st"]).max() <= 1e-12 * np.abs(p["st"]).max()


@pytest.mark.parametrize("method", ["rk8", "cf4"])
@pytest.mark.parametrize("problem", PROBLEMS)
def test_solve_bvp_c_level_matches_python_path(problem, method, monkeypatch):
    s = _system(problem)
    kw = dict(DATA, J=H.PAPER_J, **EPS[problem], method=method, system=s)
    if problem in W1:
        kw.update(W1_0=W1[problem][0], W1_T=W1[problem][1])
    calls = []
    level = shooting._CShooter.solve_level

    def spy(self, *a, **k):
        out = level(self, *a, **k)
        calls.append(out.status)
        return out

    monkeypatch.setattr(shooting._CShooter, "solve_level", spy)
    sol_c = solve_bvp(problem, **kw)
    assert calls and calls[-1] == 0  # the C level solve converged and was used
    # and no C level solve handed over to the Python path
    assert not any(c in PYTHON_HELPS for st in sol_c.stages for c in st.c_status)
    monkeypatch.setattr(shooting._CShooter, "of", classmethod(lambda cls, sh: None))
    calls.clear()
    sol_p = solve_bvp(problem, **kw)
    assert not calls
    # measured: y0 equal to 1e-15, residuals ~1e-15, the same step counts
    assert np.abs(sol_c.y0 - sol_p.y0).max() <= 1e-9
    assert sol_c.residual <= 1e-10 and sol_p.residual <= 1e-10
    assert sol_c.info["steps_per_segment"] == sol_p.info["steps_per_segment"]
    assert sol_c.info["segments"] == sol_p.info["segments"]
    assert sol_c.iterations == sol_p.iterations
    t = np.linspace(0.0, DATA["T"], 17)
    assert np.abs(sol_c(t) - sol_p(t)).max() <= 1e-9


def _raw(problem="cubic", M=3, n=4, method="rk8"):
    sh, it = _make(problem, M, n, method, True)
    c = sh.c_kernel
    z = np.array(it.vector(), dtype=float)
    nu, N = sh.n_unknowns, sh.spec.n
    buf = dict(z=z, F=np.empty(nu), J=np.empty((nu, nu)), st=np.empty((M, 4 * n + 1, N)),
               hist=np.empty(256), info=np.zeros(5, dtype=np.intc), zb=np.empty(z.size),
               fb=np.array([np.inf]), err=np.empty(1), big=np.empty(M * (4 * n + 1) * N))
    return sh, c, buf


def _bad_descriptions(sh, c):
    """(label, ip, dp) with one defect each (ip layout: the template's header)."""
    ip, k0, nm, nus, nms = c.ip, sh.k0, int(c.ip[3]), int(c.ip[4]), int(c.ip[5])
    assert ip.size == 6 + 2 * nus + 2 * nms + 1
    N, NT = sh.spec.n, sh.nt
    out = []

    def bad(label, pos, val):
        b = ip.copy()
        b[pos] = val
        out.append((label, b))

    bad("method", 0, 2)
    bad("M = 0", 1, 0)
    bad("k0 != 3 + n_match", 2, k0 - 1)
    bad("n_match", 3, nm + 1)
    bad("n_us = 0", 4, 0)
    bad("n_us > NT - 3", 5 - 1, NT - 2)
    bad("n_ms > NT - 3", 5, NT - 2)
    bad("u_state < 9", 6, 3)
    bad("u_state >= N", 6, N)
    bad("u_triv < 3", 6 + nus, 0)
    bad("u_triv >= NT", 6 + nus, NT)
    bad("m_state >= N", 6 + 2 * nus, N)
    bad("m_triv >= NT", 6 + 2 * nus + nms, NT)
    bad("rel not 0 or 1", 6 + 2 * nus + 2 * nms, 2)
    return out


def test_entry_points_reject_malformed_problems():
    _system("cubic")
    sh, c, b = _raw()
    clib = sh.bound.system.clib
    n = sh.steps

    def residual(ip, steps=n):
        return clib.shoot_residual_p(c.P, ip.ctypes.data, c.dp.ctypes.data, steps,
                                     b["z"].ctypes.data, b["F"].ctypes.data, b["J"].ctypes.data,
                                     b["st"].ctypes.data)

    def newton(ip, steps=n, mode=0, max_iter=5):
        z = b["z"].copy()
        return clib.shoot_newton_p(c.P, ip.ctypes.data, c.dp.ctypes.data, steps, mode, 1e-4,
                                   np.inf, max_iter, 0, z.ctypes.data, b["J"].ctypes.data,
                                   b["F"].ctypes.data, b["st"].ctypes.data,
                                   b["hist"].ctypes.data, b["hist"].size, b["info"].ctypes.data,
                                   b["zb"].ctypes.data, b["fb"].ctypes.data)

    def solve(ip, n_c=n, n_cap=4 * n, order=8, max_iter=5):
        z = b["z"].copy()
        return clib.shoot_solve_p(c.P, ip.ctypes.data, c.dp.ctypes.data, n_c, 0, n_cap, order,
                                  1e-3, 1e-8, 1e-12, 1e-8, max_iter, z.ctypes.data,
                                  b["F"].ctypes.data, b["big"].ctypes.data,
                                  b["hist"].ctypes.data, b["hist"].size, b["info"].ctypes.data,
                                  b["err"].ctypes.data, b["zb"].ctypes.data, b["fb"].ctypes.data)

    # the well-formed description is accepted (so every -1 below is the defect)
    assert residual(c.ip) == 0
    assert newton(c.ip) >= 0
    assert solve(c.ip) >= 0
    for label, ip in _bad_descriptions(sh, c):
        assert residual(ip) == -1, label
        assert newton(ip) == -1, label
        assert solve(ip) == -1, label
    # bad arguments besides the description
    assert residual(c.ip, steps=0) == -1
    assert newton(c.ip, mode=2) == -1 and newton(c.ip, max_iter=-1) == -1
    assert solve(c.ip, n_cap=2 * n - 1) == -1  # the states buffer cannot hold 2 n_c
    assert solve(c.ip, order=0) == -1 and solve(c.ip, max_iter=0) == -1


@pytest.mark.parametrize("use_c", [True, False])
def test_failed_chord_returns_the_states_of_its_iterate(use_c):
    # a Jacobian 3x too large makes the chord stall at once: the iterate it returns is
    # the last accepted one, and the segment states must be that iterate's, not the
    # rejected trial's (the C kernel evaluates every trial into the same buffer)
    if use_c and _system("cubic").backend != "c":
        pytest.skip("C backend only")
    sh, it = _make("cubic", 3, 4, "rk8", use_c)
    _, Jm, _ = sh.residual(it, jac=True)
    r = sh.chord(it, 3.0 * Jm, tol=1e-10)
    ok, it2, outs, F = r.ok, r.iterate, r.outs, r.F
    assert not ok
    F_ref, _, outs_ref = sh.residual(it2)
    assert np.array_equal(F, F_ref)
    for (a, _), (b, _) in zip(outs, outs_ref):
        assert np.array_equal(a, b)


def _norm_by_rows(sh, it, F):
    """The minimum command's residual norm written out row by row: each jet row of a
    node's continuity block over max(1, |that jet at the node|_inf), the rest as is."""
    out, nt = 0.0, sh.nt
    for i, node in enumerate(it.nodes):
        block = F[i * nt : (i + 1) * nt]
        out = max(out, *np.abs(block[:3]))
        for f in range((nt - 3) // 3):
            size = max(1.0, *np.abs(node[9 + 3 * f : 12 + 3 * f]))
            out = max(out, *(np.abs(block[3 + 3 * f : 6 + 3 * f]) / size))
    return max(out, *np.abs(F[len(it.nodes) * nt :]))


@pytest.mark.parametrize("method", ["rk8", "cf4"])
def test_minimum_command_residual_is_relative_to_the_jets(method):
    """The minimum command's jets W3, W4 reach 1e3 on anisotropic bodies, and an
    absolute 1e-10 on their continuity rows sits below their rounding floor: its test
    scales those rows by the node's jets, in C as in Python."""
    spec = get_problem("min_command")
    assert spec.relative_residual and not get_problem("cubic").relative_residual
    s = _system("min_command")
    params = {"J": H.PAPER_J, "C": 0.75}
    inst = Instance(spec, DATA["T"], DATA["R0"], DATA["RT"], DATA["Omega0"], DATA["OmegaT"],
                    None, None)
    b = s.bind(**params)
    shooters = [Shooter.of(inst, 3, STEPS[method], bound=b, kernel=SensKernel.of(b),
                           method=method, use_c=c) for c in (True, False)]
    it, _ = flat_guess(spec, params, inst, 3)
    it = shooters[0].apply(it, 0.05 * np.random.default_rng(5).normal(size=shooters[0].n_unknowns))
    for node in it.nodes:  # W3, W4 of the size they reach on the battery
        node[18:] *= 400.0
    F, _, _ = shooters[1].residual(it)
    expected = _norm_by_rows(shooters[1], it, F)
    assert expected < 0.5 * np.abs(F).max()  # the scaling matters at this iterate
    for sh in shooters:
        assert sh.norm(F, it) == pytest.approx(expected, rel=1e-15)
    hist = []  # the C Newton's first record is its sh_norm at the iterate
    shooters[0].c_kernel.solve(it, 0, 1e-10, 1e-10, 0, False, None, hist, None)
    assert hist[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("use_c", [True, False])
def test_the_final_step_never_leaves_the_tolerance(use_c):
    """A converged run applies its last step only when the stepped iterate still meets
    ``tol``: at a rounding floor the noise of that step can raise |F| above it.  Here
    the chord's Jacobian is -2 times the true one, so its step points away from the
    solution, and tol is set between the two residuals: the stepped iterate misses it,
    and the iterate that met it is returned."""
    sh, it = _make("cubic", 3, STEPS["rk8"], "rk8", use_c)
    F0, J0, _ = sh.residual(it, jac=True)
    bad = -2.0 * J0  # the step -bad^-1 F reverses Newton's and doubles the residual
    f0 = sh.norm(F0, it)
    trial = sh.apply(it, -np.linalg.solve(bad, F0))
    f1 = sh.norm(sh.residual(trial)[0], trial)
    assert f1 > 1.2 * f0  # the premise: the step makes |F| worse
    tol = 0.5 * (f0 + f1)
    hist = []
    res = sh.chord(it, bad, tol=tol, step_tol=np.inf, history=hist)
    assert res.ok
    assert np.array_equal(res.iterate.vector(), it.vector())  # the iterate stayed
    assert np.abs(res.F - F0).max() <= 1e-14 * np.abs(F0).max()  # F is its own
    assert hist[-1] == pytest.approx(f0, rel=1e-14) and hist[-2] == pytest.approx(f1, rel=1e-9)
