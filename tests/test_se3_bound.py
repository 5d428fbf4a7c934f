"""The minimum command is a lower bound on SE(3): at or below every nominal's feed-forward cost.

Every curve with a problem's poses and twists is flown exactly by its feed-forward
command ``M = I (C (W2 - nabla_W0 W1) + W1) / K`` (``tests/test_command_groups.py``
checks that identity by finite differences), so the least ``1/2 int |M|_I^2`` over
those curves, the ``min_command`` solution, costs no more than any nominal's
feed-forward command.  The second route to each cost is Simpson's rule on the
command evaluated from the solution's samples, not the solver's own quadrature.

The solves run in C (the SE(3) systems' C takes minutes to compile on a fresh
machine): the built-in scenarios in ``make test-slow``, the battery problems in
``make test-battery-se3``.
"""
from __future__ import annotations

import battery
import numpy as np
import pytest
import scipy.integrate

from sasaki.bvp import solve_bvp
from sasaki.errors import BVPConvergenceError
from sasaki.scenario import builtin

#: the nominals of an SE(3) scenario, with the battery's tensions
NOMINALS = {"cubic": {}, "natural_quintic_tension": battery.TENSIONS["natural_quintic_tension"]}


def _quadrature(sol, C: float, K: float, metric: np.ndarray, n: int = 4001) -> float:
    """``1/2 int M^T I M`` of ``sol``'s feed-forward command for the actuator ``(C, K)``
    by Simpson's rule on ``n`` samples."""
    t = np.linspace(0.0, sol.T, n)
    Y = sol(t)
    spec = sol.spec
    params = {"I": metric, "Iinv": np.linalg.inv(metric), "C": C}
    M = spec.command(params, K, *(Y[:, spec.state[f"W{k}"]] for k in range(3)))
    return 0.5 * scipy.integrate.simpson(np.einsum("mi,ij,mj->m", M, metric, M), x=t)


def _bound_and_nominals(data: dict, C: float, K: float, time_limit):
    """The nominals' solutions and the minimum command's, solved from the natural
    quintic's curve (the homotopy class the scenarios plan in)."""
    sols = {n: solve_bvp(n, **data, **kw, backend="c", time_limit=time_limit)
            for n, kw in NOMINALS.items()}
    mc = solve_bvp("min_command", **data, C=C, K=K, initial=sols["natural_quintic_tension"],
                   backend="c", time_limit=time_limit)
    return sols, mc


def _check_bound(sols: dict, mc, C: float, K: float, metric: np.ndarray) -> dict:
    """Assert the bound against each nominal in both routes; return the cost ratios."""
    assert mc.cost == pytest.approx(_quadrature(mc, C, K, metric), rel=1e-6)
    ratios = {}
    for n, sol in sols.items():
        ff = sol.feedforward_cost(C, K)
        assert ff == pytest.approx(_quadrature(sol, C, K, metric), rel=1e-6), n
        assert mc.cost <= ff, f"{n}: feed-forward {ff:.6g} below the bound {mc.cost:.6g}"
        ratios[n] = ff / mc.cost
    return ratios


@pytest.mark.slow
@pytest.mark.parametrize("name", ["se3-docking", "se3-auv"])
def test_the_bound_holds_on_the_built_in_scenarios(name):
    s = builtin(name)
    data = {k: v for k, v in s.bvp_data().items()}
    sols, mc = _bound_and_nominals(data, s.C, s.K, None)
    ratios = _check_bound(sols, mc, s.C, s.K, data["metric"])
    assert min(ratios.values()) > 1.0  # a nominal is not the optimum on these data


@pytest.mark.slow
def test_a_minimum_command_at_its_rounding_floor_on_se3_is_accepted():
    """Battery seed 2024 #15 (T = 5.6 s, C = 1.6 s): from the direct optimum Newton
    reaches |F| 3e-11 in one step, and every later step is rounding noise of ~5e-7 of
    the unknowns (the SE(3) minimum command's Jacobian is ill-conditioned): with
    SO(3)'s step test the solve spent its whole budget there and failed."""
    data, _ = battery.problem_se3(BOUND_SEED, 15, "cubic")
    C = _actuator_lag(15)
    sols, mc = _bound_and_nominals(data, C, 1.0, 60.0)
    assert mc.residual_history[-1] <= 1e-10
    ratios = _check_bound(sols, mc, C, 1.0, data["metric"])
    assert min(ratios.values()) > 1.0


@pytest.mark.slow
def test_a_minimum_command_whose_rounding_floor_is_above_tol_is_accepted_there():
    """Battery seed 2024 #14 (T = 3.3 s, C = 1.4 s): the shooting Jacobian's condition
    number is 2e13 on 128 segments, and from the direct optimum refined on 512
    intervals Newton reaches |F| 7e-10 in two steps, then wanders between 7e-10 and
    6e-9, never meeting tol = 1e-10 (without the floor's acceptance, and from the
    optimum on 128 intervals, the solve failed at |F| 2e-5)."""
    data, _ = battery.problem_se3(BOUND_SEED, 14, "cubic")
    C = _actuator_lag(14)
    sols, mc = _bound_and_nominals(data, C, 1.0, 120.0)
    chosen = [r for r in mc.stages if r.chosen]
    assert chosen and "at its rounding floor" in chosen[0].note, mc.stages
    assert mc.residual_history[-1] <= 1e-7
    ratios = _check_bound(sols, mc, C, 1.0, data["metric"])
    assert min(ratios.values()) > 1.0


#: the first battery problems of one seed, with an actuator lag drawn per problem
BOUND_SEED, BOUND_COUNT = 2024, 20
#: of the first 20, on 2026-12-25 (2-core EPYC, load 2-4), 19 minimum-command solves
#: converged within 120 s (#14 at its measured rounding floor, sasaki.bvp.floor), the
#: whole test in 557 s: on #2 Newton from the optimum crawls, |F| 3e-4 to 1e-6 on 88
#: segments in 4 iterations of 10 s each, then stops at the time limit.  Its Jacobian
#: is the residual's derivative (columns to 5e-6 of central differences), but its
#: condition number is 6e14 after equilibration, and along the Newton step (2.4 in
#: jets W4 of 4e4) the residual's curvature is 1.7 against |F|_2 2.3e-3: the full step
#: raises |F|_2 to 0.8, the line search takes 1 % of it.  From optima on 704 or 960
#: intervals it reached 3e-8 to 5e-8 in 8 iterations; its rounding floor on 88 segments,
#: J times one-ulp perturbations of the unknowns, is 4e-11 to 9e-11.
#: The floor guards that share, the bound is asserted on every one that converged
#: (there the cubic and the quintic cost 2.4 to 19000 times the bound)
BOUND_FLOOR = 19
BOUND_TIME_LIMIT = 120.0


def _actuator_lag(index: int) -> float:
    rng = np.random.default_rng([BOUND_SEED, index, 5])
    return float(np.exp(rng.uniform(np.log(0.1), np.log(2.0))))


@pytest.mark.battery_se3
def test_the_bound_holds_on_battery_problems():
    solved, report = 0, []
    for i in range(BOUND_COUNT):
        data, _ = battery.problem_se3(BOUND_SEED, i, "cubic")
        C, K = _actuator_lag(i), 1.0
        try:
            sols, mc = _bound_and_nominals(data, C, K, BOUND_TIME_LIMIT)
        except BVPConvergenceError as e:
            report.append(f"{i}: {str(e).splitlines()[0][:90]}")
            continue
        ratios = _check_bound(sols, mc, C, K, data["metric"])
        solved += 1
        report.append(f"{i}: " + ", ".join(f"{n} {r:.3g}" for n, r in ratios.items()))
    print("\n".join(report))
    assert solved >= BOUND_FLOOR, "\n".join(report)
