"""The direct rung on SE(2) (:mod:`sasaki.ocp.rigid` with its SE(2) node chart,
:func:`sasaki.bvp.direct.minimise`).

On a block-diagonal metric ``diag(j, m, m)`` the left-invariant metric of SE(2) is
the product metric of ``S^1 x R^2`` (``|pdot| = |v|``, the rotation keeps lengths),
which is flat: the cubic's rotation angle is the scalar cubic of its data and its
world position the Euclidean cubic of its data, closed forms independent of the
collocation (``test_the_block_diagonal_cubic_is_decoupled`` checks them against the
shooting solve).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sasaki.bvp import Stage, direct, solve_bvp
from sasaki.bvp.instance import Instance
from sasaki.bvp.problems import get_problem
from sasaki.connection import nabla_basis
from sasaki.errors import BVPConvergenceError
from sasaki.ocp import collocation as col
from sasaki.ocp import rigid

pytest.importorskip("casadi")

J_ROT, MASS, T = 1.3, 1.7, 2.0
TH0, TH1 = 0.2, 1.1
P0, P1 = np.array([0.1, 0.2]), np.array([1.0, -0.5])
W0_0, W0_T = np.array([0.3, 0.2, 0.1]), np.array([-0.4, 0.0, 0.3])
METRIC = np.diag([J_ROT, MASS, MASS])


def _rot(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def _pose(a, p):
    g = np.eye(3)
    g[:2, :2], g[:2, 2] = _rot(a), p
    return g


def _hermite(y0, y1, d0, d1, t):
    """The cubic with values ``y0, y1`` and derivatives ``d0, d1`` at ``0, T``: its value,
    first and second derivatives at ``t``, each (n, k)."""
    c2 = (3.0 * (y1 - y0) - T * (2.0 * d0 + d1)) / T**2
    c3 = (2.0 * (y0 - y1) + T * (d0 + d1)) / T**3
    t = np.asarray(t, float)[:, None]
    return (y0 + d0 * t + c2 * t**2 + c3 * t**3, d0 + 2.0 * c2 * t + 3.0 * c3 * t**2,
            2.0 * c2 + 6.0 * c3 * t)


def _exact(t):
    """The decoupled cubic at ``t``: the angle's and the world position's (value, rate,
    acceleration)."""
    angle = _hermite(np.array([TH0]), np.array([TH1]), W0_0[:1], W0_T[:1], t)
    # the world velocity of the body twist: pdot = R v
    pos = _hermite(P0, P1, _rot(TH0) @ W0_0[1:], _rot(TH1) @ W0_T[1:], t)
    return angle, pos


def _exact_cost():
    """``1/2 int j th''^2 + m |p''|^2``: 3-point Gauss, exact on the quadratic integrand."""
    x, w = np.polynomial.legendre.leggauss(3)
    (_, _, acc_a), (_, _, acc_p) = _exact(0.5 * T * (x + 1.0))
    return 0.25 * T * float(w @ (J_ROT * acc_a[:, 0] ** 2 + MASS * np.sum(acc_p**2, axis=1)))


def _setup():
    spec = get_problem("cubic", "SE2")
    params = {"I": METRIC, "Iinv": np.linalg.inv(METRIC)}
    inst = Instance(spec, T, _pose(TH0, P0), _pose(TH1, P1), W0_0, W0_T, None, None)
    return spec, params, inst


def _optimum(N, degree, flip=False):
    """IPOPT's optimum of the transcription on ``N`` intervals of ``degree`` (``flip``: the
    dynamics ``W0' = W1 + nabla_{W0} W0``, the connection's sign flipped)."""
    spec, params, inst = _setup()
    P = direct.rigid_transcription(spec, params, inst, N, degree=degree)
    assert P.chart is rigid.SE2_CHART
    if flip:
        Nb = nabla_basis(spec.G, METRIC)
        P = dataclasses.replace(
            P, rhs=lambda ca, v, u: u + direct._ca_nabla(ca, Nb, v[0:3], v[0:3]))
    x, cost, idx, stats = rigid.run_ipopt(col.casadi_module(), P,
                                          direct._rigid_start(spec, params, inst, None),
                                          {"tol": 1e-12, "print_level": 0, "sb": "yes"})
    assert stats["status"] == "Solve_Succeeded", stats
    return rigid.unpack(P, x, idx), cost


def _node_error(sol, N):
    """The largest error at the nodes: angle (rad), position (m), twist."""
    t = np.linspace(0.0, T, N + 1)
    (a, da, _), (p, dp, _) = _exact(t)
    g = sol.g_nodes
    angle = np.arctan2(g[:, 1, 0], g[:, 0, 0])
    v = np.einsum("nji,nj->ni", g[:, :2, :2], dp)  # the body velocity R^T p'
    return max(float(np.max(np.abs(angle - a[:, 0]))), float(np.max(np.abs(g[:, :2, 2] - p))),
               float(np.max(np.abs(sol.v[:, 0] - da[:, 0]))),
               float(np.max(np.abs(sol.v[:, 1:3] - v))))


def test_the_block_diagonal_cubic_is_decoupled():
    """The closed form the collocation is checked against is the SE(2) cubic: the
    shooting solve (RKMK, Newton to 1e-12) agrees with it along the curve, and its
    cost with the closed form's."""
    spec, params, inst = _setup()
    sol = solve_bvp("cubic", T, inst.R0, inst.R1, W0_0, W0_T, group="SE2", metric=METRIC,
                    tol=1e-12)
    t = np.linspace(0.0, T, 9)
    (a, _, _), (p, _, _) = _exact(t)
    g = sol.pose(t)
    assert np.max(np.abs(np.arctan2(g[:, 1, 0], g[:, 0, 0]) - a[:, 0])) <= 1e-11
    assert np.max(np.abs(g[:, :2, 2] - p)) <= 1e-11
    assert abs(sol.cost - _exact_cost()) <= 1e-10 * _exact_cost()


@pytest.mark.parametrize("degree", [2, 3])
def test_block_diagonal_optimum_is_the_decoupled_solution_with_order_2d(degree):
    """Gauss collocation of degree ``d`` on SE(2) converges to the decoupled cubic with
    order ``2 d`` at the nodes and in the cost; a wrong connection, chart or cost
    converges to another curve, a wrong collocation with a lower order."""
    cost, errs, costs = _exact_cost(), [], []
    for N in (4, 8):
        sol, c = _optimum(N, degree)
        errs.append(_node_error(sol, N))
        costs.append(abs(c - cost))
    order, cost_order = math.log2(errs[0] / errs[1]), math.log2(costs[0] / costs[1])
    # measured orders 4.0 (d = 2) and 6.0 (d = 3) at the nodes, 4.0 and 6.0 in the cost
    assert order >= 2 * degree - 0.5 and cost_order >= 2 * degree - 0.5, (errs, costs)
    # measured 6.0e-5 (d = 2) and 3.2e-7 (d = 3) on 8 intervals, the twist the worst
    assert errs[1] <= {2: 1.2e-4, 3: 7e-7}[degree], errs
    assert costs[1] <= {2: 2e-4, 3: 3e-6}[degree] * cost, (costs, cost)


def test_a_flipped_connection_misses_the_solution():
    """The check above sees the dynamics: with ``nabla`` of the wrong sign the optimum
    is another curve, as far from the cubic on 8 intervals as on 4 (measured 0.14)."""
    errs = [_node_error(_optimum(N, 3, flip=True)[0], N) for N in (4, 8)]
    assert min(errs) >= 1e-2, errs
    assert _node_error(_optimum(8, 3)[0], 8) <= 1e-6


@pytest.mark.parametrize("chart", [rigid.SE3_CHART, rigid.SE2_CHART])
def test_the_node_charts_casadi_and_numpy_pieces_agree(chart):
    """Each chart's CasADi spin, product and rotation against its numpy rotations (which
    unpack and evaluate use), at chart angles up to 3 rad; and the end equation
    ``vec(conj(s1) s_N)`` vanishes at ``R_N = R1`` only, not at the half turn."""
    ca = col.casadi_module()
    rng = np.random.default_rng(3)
    th = rng.uniform(-3.0, 3.0, size=(2, chart.rot))
    x = rng.normal(size=chart.pos)
    s0, s1 = (np.asarray(ca.evalf(chart.sx_exp(ca, ca.DM(a)))).ravel() for a in th)
    R0, R1 = chart.exp(th)
    assert np.allclose(chart.spin_of(R0[None])[0] * np.sign(s0[0]), s0, atol=1e-14)
    rotated = np.asarray(ca.evalf(chart.sx_rotate(ca, ca.DM(s0), ca.DM(x)))).ravel()
    assert np.allclose(rotated, R0 @ x, atol=1e-14)
    prod = np.asarray(ca.evalf(chart.sx_mul(ca, ca.DM(s0), ca.DM(s1)))).ravel()
    assert np.allclose(prod, chart.spin_mul(s0, s1), atol=1e-15)
    assert np.allclose(chart.exp(chart.log((R0 @ R1)[None]))[0], R0 @ R1, atol=1e-14)
    end = chart.spin_mul(chart.conj(s0), s0)[1:]
    assert np.abs(end).max() <= 1e-15
    half = chart.exp(np.pi * np.eye(chart.rot)[:1])[0]  # R_N = R1 turned by pi
    sN = chart.spin_mul(s0, chart.spin_of(half[None])[0])
    assert np.abs(chart.spin_mul(chart.conj(s0), sN)[1:]).max() >= 1 - 1e-12


#: ``(problem, generator seed)``: coupled SE(2) problems where Newton from the flat
#: guess fails (measured 0.1 to 0.7 s CPU through the rung, 24 to 64 intervals; on the
#: metric rate's coarse steps Newton alone solves quintic_tension 8, so 0 here)
HARD = [("cubic", 0), ("cubic_tension", 1), ("quintic_tension", 0),
        ("natural_quintic_tension", 1)]


def _hard_problem(problem, seed):
    """A coupled SE(2) problem: a full SPD metric (condition number 7 to 13), T = 5 to
    15 s, end angles up to 3 rad apart and twists of a few rad/s and m/s; the
    tensions 1."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(3, 3))
    metric = A @ A.T + 0.3 * np.eye(3)
    T_hard = float(rng.uniform(5.0, 15.0))
    g0 = _pose(rng.uniform(-3.0, 3.0), rng.normal(size=2))
    g1 = _pose(rng.uniform(-3.0, 3.0), 3.0 * rng.normal(size=2))
    kw = {"cubic": {}, "cubic_tension": {"eps": 1.0}}.get(problem, {"eps1": 1.0, "eps2": 1.0})
    return (T_hard, g0, g1, 2.0 * rng.normal(size=3), 2.0 * rng.normal(size=3),
            {"group": "SE2", "metric": metric, **kw})


@pytest.mark.parametrize(("problem", "seed"), HARD)
def test_the_ladder_solves_coupled_se2_problems_through_the_direct_rung(problem, seed):
    """The whole ladder (no time limit: the order, not the machine, decides): Newton
    from the flat guess fails, the direct rung's optimum starts the Newton that solves
    to 1e-10; the solution meets the data, and the rung's record gives the optimum's
    cost, the solution's to the collocation's accuracy."""
    T_hard, g0, g1, W0, WT, kw = _hard_problem(problem, seed)
    with pytest.raises(BVPConvergenceError):  # Newton alone
        solve_bvp(problem, T_hard, g0, g1, W0, WT, continuation=False, **kw)
    sol = solve_bvp(problem, T_hard, g0, g1, W0, WT, tol=1e-10, time_limit=None, **kw)
    assert [r.stage for r in sol.stages] == [Stage.NEWTON, Stage.DIRECT], sol.stages
    assert not sol.stages[0].ok and sol.stages[1].ok
    assert sol.residual <= 1e-10
    gap = np.linalg.inv(sol.pose(T_hard)) @ g1
    assert np.abs(gap - np.eye(3)).max() <= 1e-9, gap
    assert np.abs(sol.twist(0.0) - W0).max() <= 1e-12
    assert np.abs(sol.twist(T_hard) - WT).max() <= 1e-9
    note = sol.stages[1].note
    assert note.startswith("optimum cost "), note
    optimum = float(note.split()[2])
    assert abs(optimum - sol.cost) <= 1e-6 * sol.cost, (optimum, sol.cost)
