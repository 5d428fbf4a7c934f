"""The solver core's components: the immutable problem and the solve state
(sasaki/bvp/level.py), the typed results of the shooting Newton
(sasaki/bvp/newton.py, shooting.py) and Levenberg-Marquardt on its two schedules.

The references are independent of the code under test: a residual evaluated
afresh at the returned iterate, the data the problem was built from, and the
acceptance rules written out by hand.
"""
from __future__ import annotations

import dataclasses
import math

import battery
import numpy as np
import pytest

from sasaki.bvp import solve as S
from sasaki.bvp.budget import TimeBudget
from sasaki.bvp.instance import flat_guess
from sasaki.bvp.level import Context, LevelResult, Problem, SolveState, solve_level
from sasaki.bvp.newton import LM_DESCENT, LM_SOLVE, NewtonResult
from sasaki.bvp.problems import get_problem
from sasaki.bvp.rung import Rung
from sasaki.dynamics import load_system


def _context(name="cubic", seed=2024, index=3):
    """The solver's context of a battery problem, as :func:`solve_bvp` builds it."""
    d, kw = battery.problem(seed, index, name)
    spec = get_problem(name)
    data = S._data(spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"],
                   kw.get("W1_0"), kw.get("W1_T"))
    params = S._params(spec, d["J"], kw.get("eps"), kw.get("eps1"), kw.get("eps2"), data[0])
    system = load_system(spec.system)
    opts = S._options("rk8", 1e-10, 1e-12, 40, 1e-3, None, None, None)
    return Context(spec, params, system, system.bind(**params), data, opts, TimeBudget(np.inf))


def test_the_problem_is_frozen_and_the_state_starts_empty():
    ctx = _context()
    assert isinstance(ctx.problem, Problem) and isinstance(ctx.state, SolveState)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ctx.problem.opts = None
    with pytest.raises(AttributeError):
        ctx.spec = None  # the context reads the problem through, never writes it
    st = ctx.state
    assert st.history == [] and st.iterations == 0 and st.shooters == {}
    assert math.isinf(st.best.fn) and st.ceiling == (math.inf, "")
    # the instance of the data is the data
    assert ctx.full.T == ctx.problem.data[0]
    np.testing.assert_array_equal(ctx.full.R1, ctx.problem.data[2])


def test_shooters_are_packed_once_per_value_of_the_instance():
    ctx = _context()
    a, b = ctx.instance(1.0, 1.0, 1.0), ctx.instance(1.0, 1.0, 1.0)
    assert a is not b  # two objects, one value
    sa = ctx.shooter(a, 2, 8)
    sb = ctx.shooter(b, 2, 16)
    assert len(ctx.state.shooters) == 1
    assert sb.steps == 16 and sa.steps == 8
    np.testing.assert_array_equal(sa.y0_known, sb.y0_known)
    # another value (the rotation scaled) is another shooter
    ctx.shooter(ctx.instance(0.5, 1.0, 1.0), 2, 8)
    assert len(ctx.state.shooters) == 2
    # and so is another number of segments
    ctx.shooter(a, 3, 8)
    assert len(ctx.state.shooters) == 3
    # used once: not kept
    ctx.shooter(ctx.instance(0.25, 1.0, 1.0), 2, 8, keep=False)
    assert len(ctx.state.shooters) == 3


def test_a_level_result_is_frozen_and_its_iterate_solves_the_problem():
    ctx = _context()
    rung = Rung.at(ctx, 2)
    res = solve_level(ctx, ctx.full, rung.guess, rung.M, rung.n, final=True)
    assert isinstance(res, LevelResult) and res.ok
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.ok = False
    F, _, _ = res.shooter.with_steps(res.steps).residual(res.iterate)
    assert np.abs(F).max() <= 1e-10
    assert res.err is not None and res.err <= ctx.opts.int_tol
    assert ctx.state.iterations >= 1 and ctx.state.history[-1] <= 1e-10


@pytest.mark.parametrize("use_c", [True, False])
def test_levenberg_marquardt_returns_a_newton_result_that_meets_its_tolerance(use_c):
    ctx = _context()
    spec, inst = ctx.spec, ctx.full
    it, _ = flat_guess(spec, ctx.params, inst, 2)
    sh = ctx.shooter(inst, 2, 8)
    if not use_c:
        from sasaki.bvp.shooting import Shooter

        sh = Shooter.of(inst, 2, 8, use_c=False)
    hist = []
    r = sh.levenberg_marquardt(it, 1e-6, max_iter=200, history=hist)
    assert isinstance(r, NewtonResult) and r.ok
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.ok = False
    F, _, _ = sh.residual(r.iterate)
    assert np.abs(F).max() <= 1e-6
    np.testing.assert_array_equal(F, r.F)
    assert hist[-1] <= 1e-6 and r.iterations == len(hist) - 1


def test_the_two_schedules_accept_as_documented():
    # the whole solve: any decrease of |F|_2
    assert LM_SOLVE.accepts(0.999999, 1.0) and not LM_SOLVE.accepts(1.0, 1.0)
    assert LM_SOLVE.mu0 == 1e-3 and LM_SOLVE.grow == 4.0 and LM_SOLVE.jacobian
    # Newton's descent step: a sufficient decrease, |F_t|^2 <= (1 - 1e-4) |F|^2
    assert LM_DESCENT.accepts(0.9999, 1.0) and not LM_DESCENT.accepts(0.99995, 1.0)
    assert LM_DESCENT.mu0 == 1e-6 and LM_DESCENT.grow == 10.0 and LM_DESCENT.tries == 12
    assert not LM_DESCENT.jacobian
    assert not LM_SOLVE.accepts(math.inf, 1.0) and not LM_DESCENT.accepts(math.inf, 1.0)


def test_the_descent_step_decreases_the_residual_sufficiently():
    ctx = _context()
    it, _ = flat_guess(ctx.spec, ctx.params, ctx.full, 2)
    sh = ctx.shooter(ctx.full, 2, 8)
    F, J, _ = sh.residual(it, jac=True)
    step = sh._lm_step(it, F, J, LM_DESCENT.mu0, LM_DESCENT)
    assert step is not None and step.J is None  # this schedule skips the trial's Jacobian
    Ft, _, _ = sh.residual(step.iterate)
    assert float(Ft @ Ft) <= (1.0 - 1e-4) * float(F @ F)
    np.testing.assert_array_equal(Ft, step.F)
    # a non-finite residual: no step
    assert sh._lm_step(it, np.full_like(F, np.nan), J, 1e-6, LM_DESCENT) is None
