"""The coarse steps of a rung that starts from a given curve off SO(3)
(:meth:`sasaki.bvp.level.Context.start_steps`): the fewest where the start meets
``coarse_tol`` already, else the metric rate's."""
from __future__ import annotations

import numpy as np
import pytest

import sasaki
from sasaki import scenario, se3, so3
from sasaki.bvp import level
from sasaki.defaults import COARSE_TOL

J = np.diag([3.6, 4.3, 5.1])
T = 2.0


def _data():
    g0 = se3.exp([0.3, -0.8, 0.5, 0.2, -0.4, 0.1])
    rel = np.eye(4)
    rel[:3, :3] = so3.exp(np.deg2rad(110.0) * np.array([0.48, 0.6, -0.64]))
    rel[:3, 3] = [1.1, -0.7, 0.4]
    xi0 = np.array([0.3, -0.2, 0.4, 0.2, 0.1, -0.3])
    xi1 = np.array([-0.1, 0.5, 0.2, 0.0, -0.2, 0.25])
    return g0, g0 @ rel, xi0, xi1


def _solve(metric, rule=True, monkeypatch=None):
    if not rule:
        monkeypatch.setattr(level.Context, "start_steps", lambda self, it, M, n: n)
    g0, g1, xi0, xi1 = _data()
    return sasaki.solve_bvp("cubic", T, g0, g1, xi0, xi1, group="SE3", metric=metric)


def test_the_product_guess_of_a_metric_without_coupling_starts_on_the_fewest_steps(
        monkeypatch):
    """Without coupling the product guess is the SE(3) cubic itself (the decoupling
    law): its residual on 2 RKMK8 steps is their integration error, under
    ``coarse_tol``, so the first rung starts there.  Solved from the metric rate's
    coarse steps instead, the solution is the same to the tolerance."""
    metric = np.diag(np.concatenate([np.diag(J), [200.0] * 3]))
    fast = _solve(metric)
    assert fast.stages[0].coarse_steps == level.MIN_STEPS["rk8"]
    slow = _solve(metric, rule=False, monkeypatch=monkeypatch)
    assert slow.stages[0].coarse_steps > fast.stages[0].coarse_steps
    t = np.linspace(0.0, T, 7)
    assert np.abs(fast.twist(t) - slow.twist(t)).max() < 1e-8
    assert np.abs(np.asarray(fast.pose(t)) - np.asarray(slow.pose(t))).max() < 1e-8


def test_a_coupled_metric_keeps_the_metric_rates_coarse_steps(monkeypatch):
    """With an added mass's Munk coupling and a turn of 110 deg in 2 s the product guess
    misses ``coarse_tol`` on 2 and 4 steps, and its residual on 2 steps is not resolved:
    the rung keeps the metric rate's steps, as without the rule."""
    metric = np.diag(np.concatenate([np.diag(J), [220.0, 360.0, 480.0]]))
    metric[0, 4] = metric[4, 0] = 9.0
    got = _solve(metric)
    want = _solve(metric, rule=False, monkeypatch=monkeypatch)
    assert got.stages[0].coarse_steps == want.stages[0].coarse_steps > 4


@pytest.mark.parametrize("nominal", ["natural_quintic_tension", "cubic"])
def test_a_resolved_start_takes_the_fewest_steps_though_it_misses_coarse_tol(
        monkeypatch, nominal):
    """``se3-auv`` (added mass and an offset centre of gravity: a coupled metric): its
    product guess misses ``coarse_tol`` by far (``|F|`` about 0.6), but its residual
    on 2 RKMK8 steps is resolved (the same on 4 to 2e-6), so the coarse Newton runs on
    2 steps.  Its solution is the one solved from the metric rate's coarse steps, to
    the tolerance."""
    data = scenario.builtin("se3-auv").bvp_data(nominal)
    problem = scenario.NOMINALS[nominal][0]
    fast = sasaki.solve_bvp(problem, **data)
    monkeypatch.setattr(level.Context, "start_steps", lambda self, it, M, n: n)
    slow = sasaki.solve_bvp(problem, **data)
    assert slow.residual_history[0] > 100 * COARSE_TOL  # far from meeting coarse_tol
    assert fast.stages[0].coarse_steps == level.MIN_STEPS["rk8"]
    assert slow.stages[0].coarse_steps > fast.stages[0].coarse_steps
    t = np.linspace(0.0, data["T"], 11)
    assert np.abs(fast.twist(t) - slow.twist(t)).max() < 1e-8
    assert np.abs(np.asarray(fast.pose(t)) - np.asarray(slow.pose(t))).max() < 1e-8


def test_so3_keeps_its_coarse_steps(monkeypatch):
    """On SO(3), from a given curve too, the rung's steps are the ratio rate's (its
    results stay bit for bit those of the rule's absence)."""
    R1 = so3.exp([0.4, -0.3, 1.1])
    first = sasaki.solve_bvp("cubic", 3.0, np.eye(3), R1, [0.2, 0.0, -0.1], [0.0, 0.3, 0.1],
                             J=J)
    got = sasaki.solve_bvp("cubic", 3.0, np.eye(3), R1, [0.2, 0.0, -0.1], [0.0, 0.3, 0.1],
                           J=J, initial=first)
    monkeypatch.setattr(level.Context, "start_steps", lambda self, it, M, n: n)
    want = sasaki.solve_bvp("cubic", 3.0, np.eye(3), R1, [0.2, 0.0, -0.1], [0.0, 0.3, 0.1],
                            J=J, initial=first)
    assert got.stages[0].coarse_steps == want.stages[0].coarse_steps
    t = np.linspace(0.0, 3.0, 5)
    assert np.array_equal(got.angular_velocity(t), want.angular_velocity(t))


def test_each_instance_gets_the_shooter_of_its_own_data():
    """The shooters of a solve are kept by their instance's data: the same instance
    (asked again, at another step count) shares its shooter's packing, a copy moved
    toward another end gets its own, and an equal instance made anew the kept one."""
    from sasaki.bvp.instance import Instance
    from sasaki.bvp.level import BVPData, Context
    from sasaki.bvp.solve import _default_options
    from sasaki.dynamics import load_system

    g0, g1, xi0, xi1 = _data()
    metric = np.diag(np.concatenate([np.diag(J), [200.0] * 3]))
    system = load_system("se3_cubic")
    params = {"I": metric}
    data: BVPData = (T, g0, g1, xi0, xi1, None, None)
    opts = _default_options(1e-12)
    ctx = Context(sasaki.bvp.get_problem("cubic", "SE3"), params, system,
                  system.bind(**params), data, opts)
    a = ctx.shooter(ctx.full, 1, 4)
    b = ctx.shooter(ctx.full, 1, 8)
    assert (a.steps, b.steps) == (4, 8)
    assert b.c_kernel is None or b.c_kernel.dp is a.c_kernel.dp
    moved = ctx.full.toward(g0, xi0, 0.5)
    c = ctx.shooter(moved, 1, 4)
    assert np.array_equal(c.R1, moved.R1) and not np.array_equal(c.R1, a.R1)
    again = Instance(ctx.spec, *data, bound=ctx.bound)
    assert ctx.shooter(again, 1, 4).y0_known is a.y0_known
