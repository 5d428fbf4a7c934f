"""Boundary-value solvers: closed forms, exact Jacobians, stationarity, minimality, API.

Independent references: the closed forms solve the scalar linear ODEs by
their characteristic roots (not the solver's matrix-exponential guess); the
functionals are re-discretised from R(t) and Omega(t) alone by spectral
differentiation (tests/_bvp_helpers.py), with the paper's connection formula.
"""
from __future__ import annotations

import math

import _bvp_helpers as H
import battery
import numpy as np
import pytest

import sasaki
from sasaki import so3
from sasaki.bvp import Stage, direct, load_solution, solve_bvp
from sasaki.bvp.instance import Instance, flat_guess
from sasaki.bvp.problems import STATE, get_problem
from sasaki.bvp.shooting import Shooter
from sasaki.errors import BVPConvergenceError
from sasaki.scenario import PAPER as PAPER_SCENARIO

PROBLEMS = ("cubic", "cubic_tension", "quintic_tension", "natural_quintic_tension")
EPS = {
    "cubic": {},
    "cubic_tension": {"eps": 0.7},
    "quintic_tension": {"eps1": 0.3, "eps2": 0.8},
    "natural_quintic_tension": {"eps1": 0.3, "eps2": 0.5},  # complex characteristic roots
}


def solve(problem, **kw):
    kw.setdefault("system", H.system(H.SYSTEM_OF[problem]))
    return solve_bvp(problem, **kw)


# ---------------------------------------------------------------------------
# Closed form: J = I, motion about one fixed axis
# ---------------------------------------------------------------------------
def _char_poly(problem, p):
    if problem == "cubic":
        return [1, 0, 0, 0, 0]
    if problem == "cubic_tension":
        return [1, 0, -p["eps"] ** 2, 0, 0]
    return [1, 0, -p["eps2"] ** 2, 0, p["eps1"] ** 2, 0, 0]


def _basis(roots):
    """(root, power) pairs: t^j e^{r t} for a root of multiplicity > j."""
    out, seen = [], []
    for r in roots:
        j = sum(1 for q in seen if abs(q - r) < 1e-9)
        seen.append(r)
        out.append((r, j))
    return out


def _dk(r, j, k, t):
    """d^k/dt^k of t^j e^{r t}."""
    t = np.asarray(t, dtype=complex)
    acc = 0.0
    for i in range(0, min(j, k) + 1):
        acc = acc + math.comb(k, i) * math.perm(j, i) * t ** (j - i) * r ** (k - i)
    return acc * np.exp(r * t)


def closed_form(problem, p, T, Theta, a, b, extra0=None, extraT=None):
    """theta(t) solving the scalar linear BVP; returns f(k, t) = theta^(k)(t)."""
    roots = np.roots(_char_poly(problem, p))
    roots = np.where(np.abs(roots) < 1e-7, 0.0, roots)  # the double root at 0
    basis = _basis(roots)
    conds = [(0, 0.0, 0.0), (1, 0.0, a), (0, T, Theta), (1, T, b)]
    if problem == "quintic_tension":
        conds += [(2, 0.0, extra0), (2, T, extraT)]
    if problem == "natural_quintic_tension":
        conds += [(3, 0.0, 0.0), (3, T, 0.0)]
    A = np.array([[_dk(r, j, k, t) for r, j in basis] for k, t, _ in conds])
    c = np.linalg.solve(A, np.array([v for *_, v in conds], dtype=complex))

    def f(k, t):
        return np.real(sum(ci * _dk(r, j, k, t) for ci, (r, j) in zip(c, basis)))

    return f


@pytest.mark.parametrize("problem", PROBLEMS)
def test_closed_form_single_axis(problem, rng):
    p = EPS[problem]
    T, Theta, a, b = 2.5, 2.2, 0.9, -0.6
    w0, wT = 0.4, -0.3
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    R0 = so3.exp(rng.normal(size=3))
    kw = {}
    if problem == "quintic_tension":
        kw = {"W1_0": w0 * n, "W1_T": wT * n}
    sol = solve(
        problem, T=T, R0=R0, RT=R0 @ so3.exp(Theta * n), Omega0=a * n, OmegaT=b * n,
        J=np.eye(3), **p, **kw,
    )
    th = closed_form(problem, p, T, Theta, a, b, w0, wT)
    t = np.linspace(0, T, 41)
    Y = sol(t)
    R_ref = R0 @ so3.exp(th(0, t)[:, None] * n)
    rel = np.einsum("mji,mjk->mik", R_ref, Y[:, :9].reshape(-1, 3, 3))
    assert np.abs(so3.log(rel)).max() < 1e-9
    order = get_problem(problem).order
    for k in range(order + 1):
        err = np.abs(Y[:, STATE[f"W{k}"]] - th(k + 1, t)[:, None] * n).max()
        scale = max(1.0, np.abs(th(k + 1, t)).max())
        assert err < 1e-9 * scale, (k, err)
    # the cost against an independent quadrature of the closed form
    from scipy.integrate import quad

    wts = get_problem(problem).cost_weights({**p})
    cost = 0.5 * sum(
        wk * quad(lambda s, k=k: th(k + 1, s) ** 2, 0, T, epsabs=1e-14, epsrel=1e-13)[0]
        for k, wk in enumerate(wts) if wk
    )
    assert abs(sol.cost - cost) < 1e-9 * max(1.0, cost)


def test_expm_small_matches_mpmath():
    """The flat guess's matrix exponential (not scipy's: its BLAS threads cost ~10 ms a
    call on a loaded machine) against mpmath at 40 digits, on companion matrices of
    the flat problems with random coefficients and horizons, up to norms of ~1e3.

    The bound 1e-12 relative to max|exp(A)| is a few hundred roundings: the
    squaring phase of any scaling-and-squaring method loses about |A| ulps on
    these non-normal matrices (scipy's own expm reaches ~1e-12 here too).
    """
    mpmath = pytest.importorskip("mpmath")
    from sasaki.bvp.flat import expm_small

    mpmath.mp.dps = 40
    rng = np.random.default_rng(11)
    for _ in range(40):
        d = int(rng.choice([4, 6]))
        A = np.zeros((d, d))
        A[np.arange(d - 1), np.arange(1, d)] = 1.0
        A[-1] = rng.normal(size=d) * rng.choice([0.1, 1.0, 10.0])
        A *= rng.uniform(0.01, 12.0)
        exact = np.array(mpmath.expm(mpmath.matrix(A.tolist())).tolist(), dtype=float)
        if not np.abs(exact).max() < 1e12:
            continue
        err = np.abs(expm_small(A) - exact).max() / np.abs(exact).max()
        assert err <= 1e-12, (A, err)
    # the nilpotent case is exact: exp of the shift is the Taylor matrix t^k / k!
    N = np.diag(np.ones(5), 1) * 2.0
    want = np.array([[2.0 ** (k - i) / math.factorial(k - i) if k >= i else 0.0
                      for k in range(6)] for i in range(6)])
    assert np.allclose(expm_small(N), want, rtol=4e-16, atol=0.0)



# ---------------------------------------------------------------------------
# The Jacobian is the exact derivative of the discrete residual
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("problem", PROBLEMS)
def test_jacobian_matches_finite_differences(problem, rng):
    spec = get_problem(problem)
    sysm = H.system(spec.system)
    prm = {"J": H.PAPER_J, **EPS[problem]}
    bound = sysm.bind(**prm)
    d = H.random_problem(rng, J=H.PAPER_J)
    T = 3.0
    inst = Instance(spec, T, d["R0"], d["RT"], d["Omega0"], d["OmegaT"], 0.2 * np.ones(3),
                    -0.1 * np.ones(3))
    sh = Shooter(spec, bound, T, inst.R0, inst.R1, inst.y0_known(), inst.targets(), 3, 60)
    it, _ = flat_guess(spec, prm, inst, 3)
    F, Jm, _ = sh.residual(it, jac=True)
    h = 1e-6
    for j in range(sh.n_unknowns):
        e = np.zeros(sh.n_unknowns)
        e[j] = h
        Fp = sh.residual(sh.apply(it, e), False)[0]
        Fm = sh.residual(sh.apply(it, -e), False)[0]
        fd = (Fp - Fm) / (2 * h)
        assert np.abs(fd - Jm[:, j]).max() < 1e-6 * max(1.0, np.abs(Jm[:, j]).max()), j


# ---------------------------------------------------------------------------
# Paper data: stationarity, minimality, step halving
# ---------------------------------------------------------------------------
PAPER = PAPER_SCENARIO.bvp_data()
CASES = {
    "cubic": {},
    "cubic_tension": {"eps": 0.8},
    "quintic_tension": {**H.PAPER_EPS, "W1_0": [0.3, -0.2, 0.1], "W1_T": [-0.1, 0.4, 0.2]},
    "natural_quintic_tension": H.PAPER_EPS,
}


@pytest.fixture(scope="module")
def paper_solutions():
    return {p: solve(p, **PAPER, **CASES[p]) for p in PROBLEMS}


def _weights(problem):
    c = {k: v for k, v in CASES[problem].items() if k.startswith("eps")}
    return get_problem(problem).cost_weights(c)


def _dG(sol, weights, eta, base=None):
    f = H.sol_eval(sol) if base is None else base
    h = 1e-3

    def G(s):
        return H.functional_along(f, sol.T, H.PAPER_J, weights, eta, s)

    return (8 * (G(h) - G(-h)) - (G(2 * h) - G(-2 * h))) / (12 * h)


@pytest.mark.parametrize("problem", PROBLEMS)
def test_cost_matches_independent_functional(problem, paper_solutions):
    sol = paper_solutions[problem]
    indep = H.functional_along(H.sol_eval(sol), sol.T, H.PAPER_J, _weights(problem))
    assert abs(sol.cost - indep) < 1e-9 * max(1.0, indep)


@pytest.mark.parametrize("problem", PROBLEMS)
def test_stationarity(problem, paper_solutions):
    sol = paper_solutions[problem]
    T = sol.T
    # variations vanishing with eta' at the ends (and eta'' for the quintic with W1 data);
    # for the natural quintic eta'' != 0 at the ends: that checks W2(0) = W2(T) = 0.
    power = 3 if problem == "quintic_tension" else 2
    pert = H.bump(T, [0.3, -0.5, 0.4], 3)

    def perturbed(t):
        R, Om = H.sol_eval(sol)(t)
        e, de = pert(t)
        E = so3.exp(e)
        Om = np.einsum("mji,mj->mi", E, Om) + np.einsum("mij,mj->mi", so3.right_jacobian(e), de)
        return R @ E, Om

    for c in ([1.0, 0.0, 0.0], [0.2, 0.7, -0.4], [-0.5, 0.1, 0.9]):
        eta = H.bump(T, c, power)
        d_sol = _dG(sol, _weights(problem), eta)
        d_ref = _dG(sol, _weights(problem), eta, base=perturbed)
        assert abs(d_sol) <= 1e-6 * abs(d_ref), (c, d_sol, d_ref)


@pytest.mark.parametrize("problem", PROBLEMS)
def test_minimality_against_perturbations(problem, paper_solutions):
    sol = paper_solutions[problem]
    power = 3 if problem == "quintic_tension" else 2
    f = H.sol_eval(sol)
    base = H.functional_along(f, sol.T, H.PAPER_J, _weights(problem))
    for c in ([1.0, 0.0, 0.0], [0.0, -0.6, 0.8]):
        for s in (-0.05, 0.05):
            other = H.functional_along(
                f, sol.T, H.PAPER_J, _weights(problem), H.bump(sol.T, c, power), s
            )
            assert other > base


def test_minimality_across_problems(paper_solutions):
    nat, cub = paper_solutions["natural_quintic_tension"], paper_solutions["cubic"]
    wq, wc = _weights("natural_quintic_tension"), _weights("cubic")
    # both curves share R and Omega at the ends, so each is admissible for the other's problem
    T = PAPER["T"]
    assert nat.cost < H.functional_along(H.sol_eval(cub), T, H.PAPER_J, wq)
    assert cub.cost < H.functional_along(H.sol_eval(nat), T, H.PAPER_J, wc)
    # the natural quintic minimises over free end accelerations
    q = paper_solutions["quintic_tension"]
    assert nat.cost < H.functional_along(H.sol_eval(q), T, H.PAPER_J, wq)


@pytest.mark.parametrize("problem", ["cubic", "natural_quintic_tension"])
def test_step_count_resolves_integration_error(problem, paper_solutions):
    sol = paper_solutions[problem]
    n = sol.info["steps_per_segment"]
    fine = solve(problem, **PAPER, **CASES[problem], steps=2 * n, segments=sol.info["segments"])
    t = np.linspace(0, PAPER["T"], 33)
    d = np.abs(fine(t) - sol(t)).max()
    assert d < 1e-9, d
    assert sol.residual_history[-1] <= 1e-10


# ---------------------------------------------------------------------------
# Long horizon (multiple shooting) and API
# ---------------------------------------------------------------------------
def test_long_horizon_multiple_shooting():
    sol = solve("natural_quintic_tension", T=8.0, R0=np.eye(3), RT=so3.exp([2.5, -1.0, 0.8]),
                Omega0=[1.5, -1.0, 0.5], OmegaT=[-1.2, 0.4, 1.0], J=H.PAPER_J, **H.PAPER_EPS)
    assert sol.info["segments"] >= 4
    R = sol.R(8.0)
    assert so3.distance(R, so3.exp([2.5, -1.0, 0.8])) < 1e-10
    assert np.abs(sol(8.0)[STATE["W2"]]).max() < 1e-10


def test_save_load_roundtrip(tmp_path, paper_solutions):
    sol = paper_solutions["natural_quintic_tension"]
    path = sol.save(tmp_path / "nat")
    assert path.name == "nat.npz" and not list(tmp_path.glob("*.tmp"))
    back = load_solution(path, system=H.system("quintic_tension"))
    t = np.linspace(0, PAPER["T"], 17)
    assert np.array_equal(back(t), sol(t))
    assert back.problem == sol.problem and back.iterations == sol.iterations
    assert back.params["eps2"] == PAPER_SCENARIO.eps2
    assert np.array_equal(back.params["J"], H.PAPER_J)
    assert abs(back.cost - sol.cost) == 0.0
    assert back.info["versions_saved"]["sasaki"] == sasaki.__version__
    # the ladder's record survives the file, exactly (JSON floats round-trip)
    assert sol.stages and back.stages == sol.stages
    assert isinstance(back.stages[0].stage, Stage) and back.stages[-1].ok


def test_load_file_without_stage_records(tmp_path, paper_solutions):
    """Files written before the ladder's steps were recorded (their ``info`` held
    free-form stage strings) load, with no stage records."""
    import json

    sol = paper_solutions["cubic"]
    path = sol.save(tmp_path / "old")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("meta")))
    del meta["stages"]
    meta["info"]["stages"] = ["newton(M=1, n_coarse=2)"]
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    back = load_solution(path, system=H.system("cubic"))
    assert back.stages == () and back.info["stages"] == ["newton(M=1, n_coarse=2)"]
    assert np.array_equal(back(np.linspace(0, 2, 5)), sol(np.linspace(0, 2, 5)))


def test_api_shapes(paper_solutions):
    sol = paper_solutions["cubic"]
    assert sol(0.3).shape == (18,) and sol(np.zeros((2, 5))).shape == (2, 5, 18)
    assert np.allclose(sol.y0[:9], np.eye(3).ravel()) and np.allclose(sol.y0[9:12], PAPER["Omega0"])
    assert sol.iterations >= 1 and sol.residual_history[-1] <= 1e-10
    assert sasaki.solve_bvp is solve_bvp


@pytest.mark.parametrize(
    "change, match",
    [
        ({"T": -1.0}, "T must be"),
        ({"R0": np.diag([1.0, 1.0, -1.0])}, "R0"),
        ({"RT": np.ones((3, 3))}, "RT"),
        ({"J": np.diag([1.0, -1.0, 1.0])}, "positive definite"),
        ({"J": np.array([[1.0, 0.2, 0], [0, 1, 0], [0, 0, 1]])}, "symmetric"),
        ({"Omega0": [1.0, 2.0]}, "Omega0"),
        ({"eps": -0.1}, "eps must be"),
        ({"eps1": 0.1}, "eps1 is not a parameter"),
    ],
)
def test_input_validation(change, match):
    kw = {**PAPER, "eps": 0.3, **change}
    with pytest.raises(ValueError, match=match):
        solve("cubic_tension", **kw)


def test_unknown_problem():
    with pytest.raises(ValueError, match="unknown problem"):
        solve_bvp("septic", **PAPER)


def test_failure_is_clean_error():
    with pytest.raises(BVPConvergenceError) as ei:
        solve("cubic", **PAPER, max_iter=1, continuation=False)
    e = ei.value
    assert e.residual_history and e.hint and e.best_iterate.shape == (18,)


# ---------------------------------------------------------------------------
# Robustness battery (tests/battery.py: the distribution, the runner)
# ---------------------------------------------------------------------------
def test_battery_subset():
    """6 data sets of the battery's distribution x 4 problems = 24 solves in ~10 s, each
    checked against the continuous data (battery.check).  No time limit: the ladder's
    path must not depend on the load of the machine (the full battery measures the
    rate under the limit); seed 12 takes Newton, natural and pseudo-arclength
    continuation."""
    res = battery.run(12, 6, time_limit=None)
    assert all(r.ok for r in res), battery.report(res)


# the battery's seeds: two it was developed on, and one it never saw before its
# figures were recorded.  With the direct rung (sasaki.bvp.direct) all 2,400 solve,
# the slowest in 10.1 s of the 20 s limit (docs/benchmarks.md).  The floor: every
# solve on the two development seeds, and 99.5 % (796 of 800) on the untuned one.
BATTERY_SEEDS = (2024, 7, 90210)
BATTERY_FLOOR = {2024: 800, 7: 800, 90210: 796}  # of 800
BATTERY_PROBLEM_FLOOR = {2024: 200, 7: 200, 90210: 196}  # of 200 per problem


@pytest.mark.slow
@pytest.mark.battery
@pytest.mark.parametrize("seed", BATTERY_SEEDS)
def test_battery_full(seed):
    res = battery.run(seed, 200, jobs=2)
    print(battery.report(res))
    assert sum(r.ok for r in res) >= BATTERY_FLOOR[seed], battery.report(res)
    for p in PROBLEMS:
        ok = sum(r.ok for r in res if r.problem == p)
        assert ok >= BATTERY_PROBLEM_FLOOR[seed], (p, battery.report(res))
    # the default time limit holds for every solve and every failure (a solve ends a
    # little after the limit: the budget is checked between residuals)
    assert max(r.seconds for r in res) <= 20.0 + 1.0, battery.report(res)


@pytest.mark.parametrize(
    "seed, index, problem, stage",
    [
        # T = 8.6, |Omega| 2.3 and 1.6 rad/s: the flat guess is far off, the free motion
        # (Euler's equations from R0, Omega0) is near the solution
        (2024, 111, "cubic", Stage.CONTINUATION_FREE_MOTION),
        (2024, 68, "cubic_tension", Stage.CONTINUATION_INERTIA),
        (2024, 44, "cubic_tension", Stage.LIFT),
        (2024, 155, "cubic", Stage.MORE_STEPS),
        (2024, 51, "cubic_tension", Stage.CONTINUATION_DATA),
        # every natural-parameter path stops at a fold or crawls; pseudo-arclength
        # from the free motion follows the branch to s = 1
        (2024, 12, "cubic", Stage.ARCLENGTH_FREE_MOTION),
    ],
)
def test_hard_battery_problems_take_their_rescue_path(seed, index, problem, stage, monkeypatch):
    # without the direct rung (as without CasADi), which solves some of these before
    # their path (tests/test_bvp_direct.py): every path must still work
    monkeypatch.setattr(direct, "available", lambda: False)
    d, kw = battery.problem(seed, index, problem)
    sol = solve(problem, **d, **kw, time_limit=None)
    stages = sol.stages
    # that rescue is the step that solved it, and the last one that ran
    assert stages[-1].stage is stage and stages[-1].ok, stages
    assert not any(s.ok for s in stages[:-1]), stages
    battery.check(sol, d)


def test_stage_records_of_a_plain_solve(paper_solutions):
    """The paper's problems converge at the first step; its record agrees with the
    solution's own fields."""
    for p, sol in paper_solutions.items():
        (rec,) = sol.stages
        assert rec.stage is Stage.NEWTON and rec.ok, (p, rec)
        assert rec.residual == sol.residual_history[-1] and rec.iterations == sol.iterations
        assert rec.segments == sol.info["segments"] and 0.0 < rec.seconds < 60.0


def test_ladder_asks_the_deadline_between_steps(monkeypatch):
    """A deadline that expires after the first step stops the ladder there: the
    problem that needs pseudo-arclength (the eleventh step) then fails."""
    import sasaki.bvp.solve as S

    asked = []

    class AfterOneStep:
        def expired(self):
            asked.append(1)
            return len(asked) > 1

    walk = S.walk
    monkeypatch.setattr(S, "walk", lambda *a: walk(*a, deadline=AfterOneStep()))
    d, kw = battery.problem(2024, 12, "cubic")
    with pytest.raises(BVPConvergenceError, match=r"\(hint: ") as ei:
        solve("cubic", **d, **kw)
    (rec,) = ei.value.stages
    assert (rec.stage, rec.segments, rec.ok) == (Stage.NEWTON, math.ceil(d["T"] / 2), False)
    assert len(asked) == 2 and ei.value.residual_history
