"""The continuation families and followers of the rescue ladder (sasaki/bvp/paths.py,
natural.py, arclength.py).

Independent references: the free motion is checked against scipy's adaptive
integration of Euler's equations and of the kinematics (not the generated
system); the followers are judged by the residual of the problem they return
and by the data of the continuous curve (battery.check).
"""
from __future__ import annotations

import battery
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sasaki import so3
from sasaki.bvp import Stage, direct, solve_bvp
from sasaki.bvp import solve as S
from sasaki.bvp.arclength import Arclength
from sasaki.bvp.budget import TimeBudget
from sasaki.bvp.level import Context
from sasaki.bvp.natural import follow
from sasaki.bvp.paths import PATHS, FreeMotionPath
from sasaki.bvp.problems import STATE, get_problem
from sasaki.bvp.rung import Rung
from sasaki.dynamics import load_system

PROBLEMS = battery.PROBLEMS


def _context(name, seed=2024, index=12):
    """The solver's context of a battery problem, as :func:`solve_bvp` builds it."""
    d, kw = battery.problem(seed, index, name)
    spec = get_problem(name)
    data = S._data(spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"],
                   kw.get("W1_0"), kw.get("W1_T"))
    params = S._params(spec, d["J"], kw.get("eps"), kw.get("eps1"), kw.get("eps2"), data[0])
    system = load_system(spec.system)
    opts = S._options("rk8", 1e-10, 1e-12, 40, 1e-3, None, None, None)
    ctx = Context(spec, params, system, system.bind(**params), data, opts, TimeBudget(np.inf))
    return ctx, d


def _euler_reference(J, R0, Om0, T):
    """R(T), Omega(T) of the free rigid body by scipy (J Omega' = J Omega x Omega,
    R' = R hat(Omega)), at tight tolerances."""
    Jinv = np.linalg.inv(J)

    def f(_t, y):
        R, w = y[:9].reshape(3, 3), y[9:]
        return np.concatenate([(R @ so3.hat(w)).ravel(), Jinv @ np.cross(J @ w, w)])

    sol = solve_ivp(f, (0.0, T), np.concatenate([R0.ravel(), Om0]), method="DOP853",
                    rtol=1e-12, atol=1e-12)
    y = sol.y[:, -1]
    return y[:9].reshape(3, 3), y[9:]


@pytest.mark.parametrize("name", PROBLEMS)
def test_free_motion_is_the_free_rigid_body_and_solves_its_own_ends(name):
    ctx, d = _context(name)
    M = 6
    rung = Rung.at(ctx, M)
    fam = FreeMotionPath().begin(ctx, Rung(M, rung.guess, 64))
    # the iterate's higher jets are exactly zero: a geodesic of the metric
    assert not fam.start.u0.any()
    for y in fam.start.nodes:
        assert not y[STATE["W1"].start:].any()
    # its end is Euler's free rigid body, integrated independently
    inst0 = fam.instance(0.0)
    R_ref, Om_ref = _euler_reference(d["J"], d["R0"], d["Omega0"], d["T"])
    assert so3.distance(inst0.R1, R_ref) <= 1e-8
    assert np.abs(inst0.Om1 - Om_ref).max() <= 1e-8
    # and the free motion solves the s = 0 instance: the shooting residual vanishes
    F, _, _ = ctx.shooter(inst0, M, 64).residual(fam.start)
    assert np.abs(F).max() <= 1e-13
    # at s = 1 the family is the data itself
    assert fam.instance(1.0) is ctx.full


def test_toward_interpolates_the_end_data():
    ctx, _ = _context("quintic_tension")
    R_f, Om_f = so3.exp(np.array([0.3, -0.2, 0.1])), np.array([1.0, 2.0, 3.0])
    full = ctx.full
    half = full.toward(R_f, Om_f, 0.5)
    X = so3.log(R_f.T @ full.R1)
    assert so3.distance(half.R1, R_f @ so3.exp(0.5 * X)) <= 1e-15
    assert np.allclose(half.Om1, 0.5 * (Om_f + full.Om1), rtol=0, atol=1e-15)
    assert np.allclose(half.jets0["W1"], 0.5 * full.jets0["W1"], rtol=0, atol=0)
    # the start is untouched: the free motion starts from the data's R0, Omega0
    assert half.R0 is full.R0 and half.Om0 is full.Om0


def test_natural_continuation_stops_where_pseudo_arclength_goes_on(monkeypatch):
    """Battery problem 12 of seed 2024 (cubic, T = 11.1 s): from the free motion the
    solution moves fast with s; natural continuation stops short of s = 1, the
    pseudo-arclength branch reaches it, and the curve it returns meets the data."""
    ctx, d = _context("cubic")
    rung = Rung.at(ctx, int(np.ceil(d["T"] / 2)))  # the default segments
    res, s = follow(ctx, PATHS[Stage.CONTINUATION_FREE_MOTION].begin(ctx, rung), rung.M,
                    rung.n, final=True)
    assert res is None and s < 1.0
    out = Arclength(Stage.ARCLENGTH_FREE_MOTION).run(ctx, rung)
    assert out.solution is not None and out.s_reached == 1.0
    assert ctx.history[-1] <= 1e-10
    # the same problem through solve_bvp: that step is the one that solves it (without
    # the direct rung, as without CasADi: it solves this one before, at its own place)
    monkeypatch.setattr(direct, "available", lambda: False)
    sol = solve_bvp("cubic", **d, time_limit=None)
    assert sol.stages[-1].stage is Stage.ARCLENGTH_FREE_MOTION
    battery.check(sol, d)


def test_continuation_residuals_never_count_as_the_best_iterate():
    """A continuation instance's residual is not the problem's: the best iterate that
    an error reports comes from the data's own instance only."""
    ctx, d = _context("cubic")
    rung = Rung.at(ctx, 6)
    follow(ctx, PATHS[Stage.CONTINUATION_FREE_MOTION].begin(ctx, rung), 6, rung.n, final=True)
    # the s = 0 and small-s instances were solved to the coarse tolerance, the data's
    # own instance never: the best iterate is not one of theirs
    assert min(ctx.history) <= ctx.opts.coarse_tol
    assert ctx.best.fn > ctx.opts.coarse_tol


def test_difference_inverts_apply(rng):
    """The secant predictor's ``difference``: ``apply(a, difference(a, b)) == b``, node
    rotations included (checked on a random step from a free-motion iterate)."""
    ctx, _ = _context("quintic_tension")
    rung = Rung.at(ctx, 6)
    a = FreeMotionPath().begin(ctx, rung).start
    sh = ctx.shooter(ctx.full, 6, rung.n)
    dz = rng.normal(scale=0.3, size=sh.n_unknowns)
    b = sh.apply(a, dz)
    assert np.abs(sh.difference(a, b) - dz).max() <= 1e-12
    back = sh.apply(a, sh.difference(a, b))
    assert np.abs(back.vector() - b.vector()).max() <= 1e-12
