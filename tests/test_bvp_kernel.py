"""The shooting Jacobian's kernel and the two-level Newton of sasaki.bvp.

* ``SensKernel``: the column-selective C entry point and the closed-form
  theta columns of a left-invariant flow reproduce the kernel's full CF4 STM
  (``integrate_fixed_sens``), column by column (the RKMK8 columns are checked
  in tests/test_rkmk.py).
* the two-level solve (coarse Newton, chord iterations at the final step
  count): the returned iterate passes the convergence test with the *exact*
  Jacobian of the final discretisation, i.e. it is what Newton with exact
  sensitivities at that step count would accept.
"""
from __future__ import annotations

import _bvp_helpers as H
import numpy as np
import pytest

from sasaki import so3
from sasaki.bvp import solve_bvp
from sasaki.bvp.instance import Instance
from sasaki.bvp.kernel import SensKernel
from sasaki.bvp.problems import get_problem
from sasaki.bvp.shooting import Iterate, Shooter

PARAMS = {
    "cubic": {},
    "cubic_tension": {"eps": 0.5},
    "quintic_tension": H.PAPER_EPS,
}


def _state(rng, n):
    return np.concatenate([so3.exp(rng.normal(size=3)).ravel(), 0.6 * rng.normal(size=n - 9)])


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_columns_match_full_stm(name, rng):
    s = H.system(name)
    b = s.bind(J=H.PAPER_J + 0.01 * np.ones((3, 3)), **PARAMS[name])
    k = SensKernel.of(b)
    assert k.left_invariant  # the jet systems' stage map does not read R
    if s.backend == "c":
        assert b.system.clib.cf4_sens_cols_p is not None
        assert b.system.clib.rk8_sens_cols_p is not None
    y0 = _state(rng, s.n)
    states, full = b.integrate_fixed_sens(y0, 0.0, 0.02, 150)
    scale = np.abs(full).max()
    for cols in (np.arange(s.n_triv), np.array([0, 2, 7]), np.arange(3, s.n_triv),
                 get_problem("natural_quintic_tension" if s.n == 24 else name).unknown_cols()):
        st, S = k.run(y0, 0.0, 0.02, 150, cols, method="cf4")
        assert S.shape == (s.n_triv, cols.size)
        assert np.array_equal(st, states)
        # the same derivative; summation order differs from the full kernel
        assert np.abs(S - full[:, cols]).max() <= 1e-13 * scale, cols


@pytest.mark.parametrize("entry", ["cf4_sens_cols_p", "rk8_sens_cols_p"])
def test_column_entry_point_rejects_bad_columns(entry):
    s = H.system("cubic")
    if s.backend != "c":
        pytest.skip("C backend only")
    b = s.bind(J=H.PAPER_J)
    fn = getattr(s.clib, entry)
    assert fn is not None
    y0 = _state(np.random.default_rng(0), s.n)
    out, stm = np.empty((3, s.n)), np.empty((s.n_triv, 1))

    def call(cols, nc):
        c = np.array(cols, dtype=np.intc)
        return fn(y0.ctypes.data, 0.0, 0.1, 2, b._Pp, nc, c.ctypes.data, out.ctypes.data,
                  stm.ctypes.data)

    # the same call with a valid column succeeds (so -1 below is the column check)
    assert call([0], 1) == 0
    for cols in ([s.n_triv], [-1]):
        assert call(cols, 1) == -1
    assert call([0], 0) == -1


def _iterate_of(sol, spec, sh):
    """The shooting unknowns of a solution: unknown jets at 0 and the node states."""
    u0 = np.concatenate([sol.y0[9 + 3 * int(f[1:]) : 12 + 3 * int(f[1:])] for f in spec.unknown])
    return Iterate(u0, [sol(t) for t in sh.t_nodes[1:-1]])


@pytest.mark.parametrize("problem", ["cubic", "natural_quintic_tension"])
def test_two_level_result_passes_exact_newton_test(problem):
    spec = get_problem(problem)
    d = dict(T=4.0, R0=np.eye(3), RT=so3.exp([1.2, -0.7, 0.9]), Omega0=np.array([0.6, -0.4, 0.3]),
             OmegaT=np.array([-0.5, 0.7, -0.2]), J=H.PAPER_J)
    eps = H.PAPER_EPS if problem != "cubic" else {}
    sysm = H.system(spec.system)
    sol = solve_bvp(problem, **d, **eps, system=sysm)
    M, n = sol.info["segments"], sol.info["steps_per_segment"]
    assert M >= 2  # the interior nodes (all columns, theta ones in closed form) are exercised
    inst = Instance(spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], None, None)
    bound = sysm.bind(J=H.PAPER_J, **eps)
    sh = Shooter(spec, bound, d["T"], inst.R0, inst.R1, inst.y0_known(), inst.targets(), M, n)
    it = _iterate_of(sol, spec, sh)
    F, Jm, _ = sh.residual(it, jac=True)
    assert np.abs(F).max() <= 1e-10
    dz = np.linalg.solve(Jm, F)
    assert np.abs(dz).max() <= 1e-12 * sh.scale(it)
    # and the integration error estimate of the residual is below the tolerance
    assert sol.info["integration_error_estimate"] <= 1e-10
