"""Boundary-value benchmarks: sasaki.solve_bvp against the user's baselines, one run.

Case A: natural quintic in tension, paper J, eps1 = 0.01, eps2 = 0.5, T = 3.
Baselines: CasADi cvodes single shooting with rootfinder 'newton' (the
optional ``bench`` extra), scipy.optimize.root(hybr) shooting over solve_ivp
DOP853 (rtol 1e-12) with the generated C rhs (ctypes) and with the numpy
rhs.  Paper nominal trajectories (T = 2, natural quintic in tension and
cubic): scipy.integrate.solve_bvp at tol 1e-3 with a numpy rhs in the
logarithmic chart R = R0 exp(hat(x)) (``benchmarks/logchart_bvp.py``, the
paper scripts' approach), and the published-style script of
``benchmarks/paper_baseline.py`` (hand-written numpy rhs, 151-node mesh).
Paper rows are timed interleaved with their baseline (:func:`paired`).  Then
the battery's throughput.  Prints seconds
and ratios baseline / sasaki, all measured in this run.  Without ``generated/`` (before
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
from sasaki.dynamics import load_system  # noqa: E402
from sasaki.scenario import PAPER as PAPER_SCENARIO  # noqa: E402

sys.path.insert(0, str(REPO / "benchmarks"))
from logchart_bvp import log_chart_bvp  # noqa: E402

J = PAPER_SCENARIO.J
EPS = {"eps1": PAPER_SCENARIO.eps1, "eps2": PAPER_SCENARIO.eps2}
#: case A: the paper's vehicle and tensions, other boundary data
CASE_A = dict(T=3.0, R0=np.eye(3), RT=so3.exp([0.9, 0.6, -0.7]), Omega0=np.array([1.0, -0.5, 0.3]),
              OmegaT=np.array([-0.4, 0.8, 0.2]), J=J, **EPS)
PAPER = PAPER_SCENARIO.bvp_data()


def _system(name, backend):
    from sasaki.backends import generated_dir

    if (generated_dir() / f"numpy_{name}.py").exists():
        return load_system(name, backend=backend), "generated"
    sys.path.insert(0, str(REPO / "tests"))
    import _toy_systems as toys

    return load_system(name, backend=backend, directory=toys.toy_directory(name)), "TOY"


def best_of(f, repeat=5):
    """Best wall time of ``repeat`` calls after one warm-up (``repeat = 0``: the single call)."""
    t0 = time.perf_counter()
    f()
    out = [time.perf_counter() - t0] if repeat == 0 else []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return min(out)


def paired(f_ours, f_base, rounds=4, inner=25):
    """Best wall times ``(ours, baseline)``, interleaved: ``rounds`` x (``inner`` calls of
    ``f_ours``, one of ``f_base``), after a warm-up of each.

    On a shared machine the load changes within seconds; alternating the two
    keeps both minima from the same conditions, so their ratio is stable.
    """
    f_ours()
    f_base()
    bo = bb = float("inf")
    for _ in range(rounds):
        for _ in range(inner):
            t0 = time.perf_counter()
            f_ours()
            bo = min(bo, time.perf_counter() - t0)
        t0 = time.perf_counter()
        f_base()
        bb = min(bb, time.perf_counter() - t0)
    return bo, bb


def flat_guess(sysm, d, params):
    """sasaki's initial guess of the unknown jets (W1, W3, W4 at t = 0) of the natural quintic.

    The flat (Euclidean, per-axis linear) problem in the log chart,
    :func:`sasaki.bvp.flat.euclidean_guess`; the baselines start from it too,
    so the ratios compare the solvers, not the starting points.
    """
    from sasaki.bvp import instance
    from sasaki.bvp.problems import get_problem

    spec = get_problem("natural_quintic_tension")
    inst = instance.Instance(spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], None, None)
    return instance.flat_guess(spec, params, inst, 1)[0].u0.copy()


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
        r = [so3.log(d["RT"].T @ so3.project_to_so3(yT[:9].reshape(3, 3))), yT[9:12] - d["OmegaT"]]
        if natural:
            r.append(yT[15:18])
        return np.concatenate(r)

    sol = root(res, flat_guess(sysm, d, params), method="hybr", options={"xtol": 1e-13})
    return float(np.abs(res(sol.x)).max())


def scipy_log_chart(sysm_np, d, params, order):
    """``scipy.integrate.solve_bvp`` at tol 1e-3 in the log chart (``logchart_bvp.py``)."""
    return log_chart_bvp(sysm_np, d, params, order).status


def casadi_shooting(sysm, d, params):
    """CasADi: cvodes at rtol = atol = 1e-12, single shooting, rootfinder 'newton'.

    The RHS is the generated numpy core (``_rhs_core``) evaluated on CasADi
    SX symbols, so both solvers integrate the same equations; the Newton
    Jacobian comes from CasADi's forward sensitivities of cvodes (exact).
    The rotation residual is ``vee(Q - Q^T) / 2`` with ``Q = R1^T R(T)``
    (``log`` has a removable 0/0 at ``Q = I`` that SX cannot differentiate
    there; both vanish exactly at the same ``Q`` and share the Jacobian
    there).  Returns ``(solve, residual)``: ``solve()`` runs the rootfinder
    from sasaki's own initial guess (:func:`flat_guess`; from zero unknowns
    the undamped Newton diverges on case A), the construction is not timed;
    ``residual(z)`` is the inf-norm residual with the group ``log``.
    """
    import casadi as ca

    n = sysm.n
    J = np.asarray(params["J"], float)
    y = ca.SX.sym("y", n)
    core = sysm.module._rhs_core
    f = ca.vertcat(*core([y[i] for i in range(n)], J.tolist(), np.linalg.inv(J).tolist(),
                         params["eps1"], params["eps2"]))
    F = ca.integrator("F", "cvodes", {"x": y, "ode": f}, 0.0, float(d["T"]),
                      {"abstol": 1e-12, "reltol": 1e-12})
    z = ca.MX.sym("z", 9)
    y0 = ca.vertcat(ca.DM(d["R0"].ravel()), ca.DM(d["Omega0"]), z[0:3], ca.DM.zeros(3), z[3:9])
    yT = F(x0=y0)["xf"]
    RT = ca.reshape(yT[0:9], 3, 3).T  # the state stores R row-major
    Q = ca.mtimes(ca.DM(d["RT"].T), RT)
    r = ca.vertcat(0.5 * (Q[2, 1] - Q[1, 2]), 0.5 * (Q[0, 2] - Q[2, 0]),
                   0.5 * (Q[1, 0] - Q[0, 1]), yT[9:12] - ca.DM(d["OmegaT"]), yT[15:18])
    G = ca.Function("G", [z], [r])
    rf = ca.rootfinder("rf", "newton", G, {"abstol": 1e-10, "abstolStep": 1e-12,
                                           "max_iter": 50})
    yTf = ca.Function("yT", [z], [yT])

    z0 = flat_guess(sysm, d, params)

    def solve():
        return np.array(rf(z0)).ravel()

    def residual(zv):
        yt = np.array(yTf(zv)).ravel()
        Rt = so3.project_to_so3(yt[:9].reshape(3, 3))
        res = np.concatenate([so3.log(d["RT"].T @ Rt), yt[9:12] - d["OmegaT"], yt[15:18]])
        return float(np.abs(res).max())

    return solve, residual


def battery_throughput(sq, sc, sct, count=10, seed=7):
    """Problems per second of the robustness battery's generator (tests/_bvp_helpers.py).

    ``count`` seeded data sets, each solved as all four problems (the
    battery's parameters).  Returns ``(problems/s, converged, total)``.
    """
    sys.path.insert(0, str(REPO / "tests"))
    import _bvp_helpers as H

    from sasaki.errors import BVPConvergenceError

    systems = {"cubic": sc, "cubic_tension": sct, "quintic_tension": sq,
               "natural_quintic_tension": sq}
    eps = {"cubic": {}, "cubic_tension": {"eps": 0.5}, "quintic_tension": EPS,
           "natural_quintic_tension": EPS}
    rng = np.random.default_rng(seed)
    ok = total = 0
    t0 = time.perf_counter()
    for _ in range(count):
        d = H.random_problem(rng)
        for p, s in systems.items():
            kw = dict(eps[p])
            if p == "quintic_tension":
                kw.update(W1_0=rng.uniform(-1, 1, 3), W1_T=rng.uniform(-1, 1, 3))
            total += 1
            try:
                solve_bvp(p, **d, **kw, system=s)
                ok += 1
            except BVPConvergenceError:
                pass
    return total / (time.perf_counter() - t0), ok, total


def main(quiet=False):
    rows = []
    sq, src = _system("quintic_tension", "auto")
    sc, _ = _system("cubic", "auto")
    sct, _ = _system("cubic_tension", "auto")
    sq_np, _ = _system("quintic_tension", "numpy")
    sc_np, _ = _system("cubic", "numpy")
    print(f"systems: {src} ({sq.backend})")
    pa = {k: v for k, v in CASE_A.items() if k in ("J", "eps1", "eps2")}
    dA = {k: v for k, v in CASE_A.items() if k not in pa}
    t_ours = best_of(lambda: solve_bvp("natural_quintic_tension", **CASE_A, system=sq))
    sol = solve_bvp("natural_quintic_tension", **CASE_A, system=sq)
    rows.append(("A: sasaki.solve_bvp natural quintic", t_ours, sol.residual_history[-1], 1.0))
    try:
        import casadi  # noqa: F401

        solve_c, res_c = casadi_shooting(sq, dA, pa)
        t_ca = best_of(solve_c, repeat=2)
        rows.append(("A: CasADi cvodes 1e-12 + rootfinder newton", t_ca, res_c(solve_c()),
                     t_ca / t_ours))
    except ImportError:
        rows.append(("A: CasADi (not installed: pip install -e '.[bench]')", float("nan"),
                     float("nan"), float("nan")))
    t_c = best_of(lambda: scipy_shooting(sq, dA, pa), repeat=2)
    rows.append(("A: scipy root(hybr)+DOP853 1e-12, C rhs", t_c, scipy_shooting(sq, dA, pa),
                 t_c / t_ours))
    t_n = best_of(lambda: scipy_shooting(sq_np, dA, pa), repeat=0)
    rows.append(("A: scipy root(hybr)+DOP853 1e-12, numpy rhs", t_n, float("nan"), t_n / t_ours))
    import paper_baseline

    for name, sysm, snp, order, extra in (
        ("natural_quintic_tension", sq, sq_np, 4, EPS),
        ("cubic", sc, sc_np, 2, {}),
    ):
        s = solve_bvp(name, **PAPER, **extra, system=sysm)
        prm = {"J": J, **extra}
        d = {k: v for k, v in PAPER.items() if k != "J"}
        t_o, t_s = paired(lambda n=name, e=extra, s=sysm: solve_bvp(n, **PAPER, **e, system=s),
                          lambda a=(snp, d, prm, order): scipy_log_chart(*a))
        t_o2, t_p = paired(lambda n=name, e=extra, s=sysm: solve_bvp(n, **PAPER, **e, system=s),
                           lambda n=name: paper_baseline.solve_nominal(n), rounds=2)
        rows.append((f"paper {name}: sasaki.solve_bvp", min(t_o, t_o2), s.residual_history[-1],
                     1.0))
        rows.append((f"paper {name}: scipy solve_bvp tol 1e-3, log chart", t_s, float("nan"),
                     t_s / t_o))
        rows.append((f"paper {name}: published-style script (paper_baseline.py)", t_p,
                     float("nan"), t_p / t_o2))
    # the target: the minimum-command solve costs <= 3x the natural quintic's on
    # the paper's data (the ratio column here is min_command / natural quintic)
    from sasaki.scenario import PAPER as SCN

    smc, _ = _system("min_command", "auto")
    t_mc, t_nq = paired(
        lambda: solve_bvp("min_command", **PAPER, C=SCN.C, K=SCN.K, system=smc),
        lambda: solve_bvp("natural_quintic_tension", **PAPER, **EPS, system=sq), inner=10)
    rows.append(("paper min_command / natural quintic (target <= 3)", t_mc, float("nan"),
                 t_mc / t_nq))
    rate, ok, total = battery_throughput(sq, sc, sct)
    rows.append((f"battery generator: {ok}/{total} converged, problems/s", rate, float("nan"),
                 float("nan")))
    if not quiet:
        print(f"{'case (ratio = baseline / sasaki)':62s} {'seconds':>10s} {'residual':>10s} "
              f"{'ratio':>8s}")
        for r in rows:
            print(f"{r[0]:62s} {r[1]:10.4f} {r[2]:10.1e} {r[3]:8.1f}")
    return rows


def run():
    """Rows for benchmarks/run.py: (name, value, unit, note with the ratio)."""
    out = []
    for name, val, res, ratio in main(quiet=True):
        if name.startswith("paper min_command"):
            out.append((name, val, "s", f"min_command / natural quintic = {ratio:.2f}"))
        elif name.startswith("battery"):
            out.append((name, val, "1/s", "seeded problems solved per second, all four problems"))
        elif ratio == 1.0:
            out.append((name, val, "s", f"residual {res:.1e}"))
        else:
            out.append((name, val, "s", f"baseline/sasaki = {ratio:.1f}"
                        + (f"; residual {res:.1e}" if res == res else "")))
    return out


if __name__ == "__main__":
    main()
