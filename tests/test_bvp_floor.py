"""The rounding floor of a shooting residual (sasaki/bvp/floor.py).

The floor ``phi`` is measured from residuals at perturbed unknowns; its second
route is the Jacobian's linearisation, ``|J delta|``, of the same perturbations.
An iterate at the floor is accepted, one a little off the solution is not.
"""
from __future__ import annotations

import numpy as np
from test_bvp_core import _context

from sasaki.bvp import floor
from sasaki.bvp.level import solve_level
from sasaki.bvp.rung import Rung


def _solved():
    ctx = _context()
    rung = Rung.at(ctx, 2)
    res = solve_level(ctx, ctx.full, rung.guess, rung.M, rung.n, final=True)
    assert res.ok
    sh = res.shooter.with_steps(res.steps)
    return ctx, res, sh, ctx.shooter(ctx.full, rung.M, res.steps // 2)


def test_the_floor_is_the_linearised_residual_of_a_rounding_perturbation():
    ctx, res, sh, _ = _solved()
    F, J, _ = sh.residual(res.iterate, jac=True)
    phi, diffs = floor.rounding_floor(sh, res.iterate, F)
    rng = np.random.default_rng(0)  # the draws of rounding_floor's seed 0, again
    lin = [sh.norm(J @ floor._perturbation(sh, res.iterate, rng), res.iterate)
           for _ in diffs]
    assert 0.0 < phi <= 1e-13
    # the residual's own rounding adds to the linear part, at most its size again
    assert max(lin) / 4 <= phi <= 4 * max(lin) + 4 * np.spacing(np.abs(F).max() + 1.0)


def test_an_iterate_at_its_floor_is_accepted_and_one_off_it_is_not():
    ctx, res, sh, half = _solved()
    o = ctx.opts
    at = floor.accept_at_floor(sh, half, res.iterate, o.tol, o.int_tol, o.rich)
    assert at is not None
    fl = at[0]
    assert fl.residual <= 10 * fl.noise and fl.step <= 10 * fl.noise_step
    assert fl.accepted
    # off the solution along a unit vector of the unknowns by 1e-9: |F| ~ 1e-9, far
    # above the floor, below FLOOR_CAP tol, so only the floor's tests decide
    dz = np.zeros(sh.n_unknowns)
    dz[0] = 1e-9
    off = sh.apply(res.iterate, dz)
    out = floor.accept_at_floor(sh, half, off, o.tol, o.int_tol, o.rich)
    assert out is not None and not out[0].accepted
    assert out[0].residual > 10 * out[0].noise
