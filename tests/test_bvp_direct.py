"""The direct rung of the ladder (:mod:`sasaki.bvp.direct`): the collocation optimum of
each functional against the shooting solution of the same data, and the rung's place.

The shooting solution (RKMK8 multiple shooting to ``|F| <= 1e-10``, its cost by
Gauss-Legendre on every step) is independent of the collocation: agreement of the
two discretisations bounds both errors.
"""
from __future__ import annotations

import logging

import battery
import numpy as np
import pytest

from sasaki import so3
from sasaki.bvp import Stage, direct, solve_bvp
from sasaki.bvp.instance import Instance
from sasaki.scenario import PAPER as PAPER_SCENARIO

pytest.importorskip("casadi")

PAPER = PAPER_SCENARIO.bvp_data()
PAPER_CASES = {
    "cubic": {},
    "cubic_tension": {"eps": 0.8},
    "quintic_tension": {"eps1": PAPER_SCENARIO.eps1, "eps2": PAPER_SCENARIO.eps2,
                        "W1_0": [0.3, -0.2, 0.1], "W1_T": [-0.1, 0.4, 0.2]},
    "natural_quintic_tension": {"eps1": PAPER_SCENARIO.eps1, "eps2": PAPER_SCENARIO.eps2},
}
# battery problems the ladder solves at its first step (T 2.2 to 9.4 s, both inertias)
BATTERY = [(2024, 1, "quintic_tension"), (2024, 2, "cubic"), (7, 3, "natural_quintic_tension"),
           (90210, 4, "cubic_tension")]


def _optimum(sol, tol=1e-10):
    """The direct optimum of ``sol``'s problem and data, on ``sol``'s segments."""
    d = sol.data
    inst = Instance(sol.spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"],
                    d.get("W1_0"), d.get("W1_T"))
    return direct.minimise(sol.spec, sol.params, inst, sol.info["segments"], 60.0, tol=tol)


def _compare(sol):
    opt = _optimum(sol)
    assert opt is not None and opt.stats["status"] == "Solve_Succeeded", opt
    # the cost: Gauss order 10 on >= 8 intervals per 2 s segment (h <= 0.25 s) and
    # IPOPT's KKT tolerance 1e-10; measured <= 2.5e-11 relative on these eight
    assert abs(opt.cost - sol.cost) <= 1e-9 * sol.cost, (opt.cost, sol.cost)
    t = np.linspace(0.0, sol.T, 37)
    Ys, Yd = sol(t), opt.curve(t)
    assert float(np.max(so3.distance(Ys[:, :9].reshape(-1, 3, 3),
                                     Yd[:, :9].reshape(-1, 3, 3)))) <= 1e-5
    # the collocation state W0 .. W_{p-1} and control W_p (p = order / 2), between the
    # nodes too: polynomials of degree 5 and 4 (order 6 and 5 there, not 10); measured
    # <= 1.1e-6 and <= 1.3e-5 of the largest jet (the paper's quintic)
    p = sol.spec.order // 2
    for k in range(p + 1):
        W, Wd = Ys[:, 9 + 3 * k: 12 + 3 * k], Yd[:, 9 + 3 * k: 12 + 3 * k]
        tol = 1e-5 if k < p else 5e-5
        assert np.abs(W - Wd).max() <= tol * max(1.0, np.abs(W).max()), k


@pytest.mark.parametrize("problem", list(PAPER_CASES))
def test_optimum_is_the_shooting_solution_on_the_paper_data(problem):
    _compare(solve_bvp(problem, **PAPER, **PAPER_CASES[problem]))


@pytest.mark.parametrize("seed, index, problem", BATTERY)
def test_optimum_is_the_shooting_solution_on_battery_problems(seed, index, problem):
    d, kw = battery.problem(seed, index, problem)
    sol = solve_bvp(problem, **d, **kw)
    assert sol.stages[-1].stage is Stage.NEWTON  # not a solution from the direct rung
    _compare(sol)


def test_natural_quintic_optimum_meets_its_natural_condition():
    """The natural quintic leaves W1 free at both ends; the optimum's W2 = u must vanish
    there (J W2 = 0, the natural condition), to the discretisation error."""
    sol = solve_bvp("natural_quintic_tension", **PAPER, **PAPER_CASES["natural_quintic_tension"])
    opt = _optimum(sol)
    Y = opt.curve(np.array([0.0, sol.T]))
    scale = np.abs(sol(np.linspace(0.0, sol.T, 21))[:, 15:18]).max()
    assert np.abs(Y[:, 15:18]).max() <= 1e-5 * scale and scale > 0.1


def test_direct_rung_rescues_a_battery_failure():
    """Seed 7 #122 cubic (T = 9.7 s, J ratio 1.9): every continuation path stopped at
    s = 0.95-0.99, and the ladder failed after 44 steps; Newton from the optimum solves it."""
    d, kw = battery.problem(7, 122, "cubic")
    sol = solve_bvp("cubic", **d, **kw, time_limit=None)
    assert sol.stages[-1].stage is Stage.DIRECT and sol.stages[-1].ok, sol.stages
    assert not any(s.ok for s in sol.stages[:-1])
    battery.check(sol, d)


def test_hard_data_take_the_rung_early():
    """Long, fast, anisotropic data (seed 2024 #33: T = 11.8 s, |Omega| = 2.9, J ratio
    19.9) look hard, and the paper's do not."""
    d, _ = battery.problem(2024, 33, "cubic")
    sol = solve_bvp("cubic", **PAPER)
    inst = Instance(sol.spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], None, None)
    assert direct.looks_hard(sol.spec, {"J": d["J"]}, inst, 6)
    assert not direct.looks_hard(sol.spec, sol.params, _instance(sol), 1)


def _instance(sol):
    d = sol.data
    return Instance(sol.spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], None, None)


def test_without_casadi_the_rung_is_skipped_with_one_info_line(monkeypatch, caplog):
    sol = solve_bvp("cubic", **PAPER)
    monkeypatch.setattr(direct, "available", lambda: False)
    with caplog.at_level(logging.INFO, logger="sasaki.bvp"):
        assert direct.minimise(sol.spec, sol.params, _instance(sol), 1, 10.0) is None
    lines = [r for r in caplog.records if "direct" in r.getMessage()]
    assert len(lines) == 1 and "CasADi is not importable" in lines[0].getMessage()


def _long_lag():
    """SE(3) battery problem 12 of seed 2024 with C = 0.267 s (T / C = 36)."""
    from sasaki.bvp.problems import get_problem

    d, _ = battery.problem_se3(2024, 12, "cubic")
    spec = get_problem("min_command", "SE3")
    C = 0.2671278206010675
    inst = Instance(spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], None, None)
    return d, spec, {"I": d["metric"], "C": C}, inst


def test_a_long_lag_horizon_on_se3_gives_a_least_squares_flat_guess(monkeypatch):
    """The flat minimum-command guess's linear system meets an exact zero pivot in
    floats there (its modes e^(t / C) swamp the others): the guess is then the
    least-squares one, finite, with the start's conditions x(0) = 0 and x'(0) = Omega0,
    and the rung's interval count still comes from the actuator's rate 1 / C."""
    from sasaki.bvp import flat

    d, spec, params, inst = _long_lag()
    calls = []
    monkeypatch.setattr(flat, "_least_squares",
                        lambda A, B, f=flat._least_squares: calls.append(1) or f(A, B))
    x, jets = flat.euclidean_guess(spec, params, inst.T, inst.X, inst.Om0, inst.Om1,
                                   *inst.guess_jets(), [inst.T * i / 4 for i in range(5)])
    assert calls, "the elimination met no zero pivot: these data no longer test the fallback"
    assert np.isfinite(x).all() and np.isfinite(jets).all()
    assert np.abs(x[0]).max() <= 1e-9
    assert np.abs(jets[0, 0] - inst.Om0).max() <= 1e-9 * max(1.0, np.abs(inst.Om0).max())
    N = direct.intervals(spec, params, inst, 4)
    # at least the rung's rate per radian of T / C on 4 segments, a multiple of 4
    assert N % 4 == 0 and N >= direct._PER_RADIAN_RIGID * d["T"] / params["C"] / 4


def test_a_long_lag_minimum_command_ends_in_a_convergence_error_or_a_solution():
    """``solve_bvp`` from the flat guess of those data (numpy, a short budget): a
    solution or one ``BVPConvergenceError``, never a ``LinAlgError`` of the guess."""
    from sasaki.errors import BVPConvergenceError

    d, _, params, _ = _long_lag()
    try:
        solve_bvp("min_command", **d, C=params["C"], K=1.0, backend="numpy", time_limit=5.0)
    except BVPConvergenceError as e:
        assert "time limit" in str(e) or "no convergence" in str(e), e
