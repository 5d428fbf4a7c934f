"""Boundary-value benchmarks (issue 4): sasaki.solve_bvp against the user's baselines, one run.

Case A: natural quintic in tension, paper J, eps1 = 0.01, eps2 = 0.5, T = 3.
Baselines: scipy.optimize.root(hybr) shooting over solve_ivp DOP853 (rtol
1e-12) with the generated C rhs and with the numpy rhs; CasADi if installed
(optional, never required).  Paper nominal trajectories (T = 2, natural
quintic in tension and cubic): scipy.integrate.solve_bvp at tol 1e-3 with a
numpy rhs in the logarithmic chart R = R0 exp(hat(x)) (the paper scripts'
approach).  Prints seconds and ratios.  Without ``generated/`` (before
``make derive``) it falls back to the test toys and says so.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sasaki import so3  # noqa: E402
from sasaki.bvp import solve_bvp  # noqa: E402
from sasaki.systems import load_system  # noqa: E402

J = np.diag([0.082, 0.0845, 0.1377])
CASE_A = dict(T=3.0, R0=np.eye(3), R1=so3.exp([0.9, 0.6, -0.7]), Omega0=np.array([1.0, -0.5, 0.3]),
              Omega1=np.array([-0.4, 0.8, 0.2]), J=J, eps1=0.01, eps2=0.5)
PAPER = dict(T=2.0, R0=np.eye(3),
             R1=so3.exp([1.7138793021181438, -0.8569396510590719, 1.371103441694515]),
             Omega0=np.array([0.8, -0.6, 0.4]), Omega1=np.array([-0.7, 1.1, -0.6]), J=J)


def _system(name, backend):
    from sasaki.backends import generated_dir

    if (generated_dir() / f"numpy_{name}.py").exists():
        return load_system(name, backend=backend), "generated"
    sys.path.insert(0, str(REPO / "tests"))
    import _toy_systems as toys

    return load_system(name, backend=backend, directory=toys.toy_directory(name)), "TOY"


def best_of(f, repeat=5):
    f()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return min(out)


def scipy_shooting(sysm, d, params, natural=True):
    """root(hybr) on the unknown jets, DOP853 at rtol 1e-12 over the flat state."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import root

    b = sysm.bind(**params)
    n = sysm.n
    ybuf, out = np.zeros(n), np.zeros(n)
    call = b.rhs_caller(ybuf, out)

    def f(t, y):
        ybuf[:] = y
        call()
        return out.copy()

    if natural:
        unk = [slice(12, 15), slice(18, 21), slice(21, 24)]
    else:
        unk = [slice(12, 15), slice(15, 18)]

    def res(z):
        y0 = np.zeros(n)
        y0[:9] = d["R0"].ravel()
        y0[9:12] = d["Omega0"]
        for k, s in enumerate(unk):
            y0[s] = z[3 * k : 3 * k + 3]
        yT = solve_ivp(f, (0, d["T"]), y0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        r = [so3.log(d["R1"].T @ so3.project_to_so3(yT[:9].reshape(3, 3))), yT[9:12] - d["Omega1"]]
        if natural:
            r.append(yT[15:18])
        return np.concatenate(r)

    sol = root(res, np.zeros(3 * len(unk)), method="hybr", options={"xtol": 1e-13})
    return float(np.abs(res(sol.x)).max())


def scipy_log_chart(sysm_np, d, params, order):
    """scipy.integrate.solve_bvp at tol 1e-3 in x = log(R0^T R)."""
    from scipy.integrate import solve_bvp as sp_bvp

    b = sysm_np.bind(**params)
    nj = order + 1
    X = so3.log(d["R0"].T @ d["R1"])

    def f(t, Y):
        x = Y[:3].T
        m = x.shape[0]
        full = np.zeros((m, sysm_np.n))
        full[:, :9] = (d["R0"] @ so3.exp(x)).reshape(m, 9)
        full[:, 9:] = Y[3:].T
        dv = b.rhs(full)[:, 9:]
        dx = np.einsum("mij,mj->mi", so3.right_jacobian_inv(x), Y[3:6].T)
        return np.vstack([dx.T, dv.T])

    def bc(ya, yb):
        r = [ya[:3], ya[3:6] - d["Omega0"], yb[:3] - X, yb[3:6] - d["Omega1"]]
        if order == 4:
            r += [ya[9:12], yb[9:12]]
        return np.concatenate(r)

    t = np.linspace(0, d["T"], 50)
    Y = np.zeros((3 + 3 * nj, t.size))
    Y[:3] = np.outer(X, t / d["T"])
    s = sp_bvp(f, bc, t, Y, tol=1e-3)
    return s.status


def main(quiet=False):
    rows = []
    sq, src = _system("quintic_tension", "auto")
    sc, _ = _system("cubic", "auto")
    sq_np, _ = _system("quintic_tension", "numpy")
    sc_np, _ = _system("cubic", "numpy")
    print(f"systems: {src} ({sq.backend})")
    pa = {k: v for k, v in CASE_A.items() if k in ("J", "eps1", "eps2")}
    dA = {k: v for k, v in CASE_A.items() if k not in pa}
    t_ours = best_of(lambda: solve_bvp("natural_quintic_tension", **CASE_A, system=sq))
    sol = solve_bvp("natural_quintic_tension", **CASE_A, system=sq)
    rows.append(("A: sasaki.solve_bvp natural quintic", t_ours, sol.residual_history[-1], 1.0))
    t_c = best_of(lambda: scipy_shooting(sq, dA, pa), repeat=2)
    rows.append(("A: scipy root+DOP853, C rhs", t_c, scipy_shooting(sq, dA, pa), t_c / t_ours))
    t_n = best_of(lambda: scipy_shooting(sq_np, dA, pa), repeat=1)
    rows.append(("A: scipy root+DOP853, numpy rhs", t_n, float("nan"), t_n / t_ours))
    try:
        import casadi  # noqa: F401

        label = "A: CasADi (installed; baseline not implemented)"
    except ImportError:
        label = "A: CasADi (not installed; optional)"
    rows.append((label, float("nan"), float("nan"), float("nan")))
    for name, sysm, snp, order, extra in (
        ("natural_quintic_tension", sq, sq_np, 4, {"eps1": 0.01, "eps2": 0.5}),
        ("cubic", sc, sc_np, 2, {}),
    ):
        t_o = best_of(lambda n=name, e=extra, s=sysm: solve_bvp(n, **PAPER, **e, system=s))
        s = solve_bvp(name, **PAPER, **extra, system=sysm)
        prm = {"J": J, **extra}
        d = {k: v for k, v in PAPER.items() if k != "J"}
        t_s = best_of(lambda a=(snp, d, prm, order): scipy_log_chart(*a), repeat=1)
        rows.append((f"paper {name}: sasaki", t_o, s.residual_history[-1], 1.0))
        rows.append((f"paper {name}: scipy solve_bvp tol 1e-3", t_s, float("nan"), t_s / t_o))
    if not quiet:
        print(f"{'case':56s} {'seconds':>10s} {'residual':>10s} {'ratio':>8s}")
        for r in rows:
            print(f"{r[0]:56s} {r[1]:10.4f} {r[2]:10.1e} {r[3]:8.1f}")
    return rows


def run():
    """Rows for benchmarks/run.py: (name, seconds, unit, note with the ratio)."""
    return [
        (name, sec, "s", f"baseline/sasaki = {ratio:.2f}; residual {res:.1e}")
        for name, sec, res, ratio in main(quiet=True)
    ]


if __name__ == "__main__":
    main()
