"""The direct rung on SE(3) (:mod:`sasaki.ocp.rigid`, :func:`sasaki.bvp.direct.minimise`).

On a block-diagonal metric ``diag(J, m 1)`` every family's functional on SE(3) splits
into SO(3)'s with ``J`` and ``m`` times the Euclidean one of the position
(:mod:`sasaki.bvp.product`): the cubic's exact solution is the SO(3) shooting
solution (RKMK8, ``|F| <= 1e-12``) for the rotation and the cubic Hermite polynomial
for the position, both independent of the collocation.
"""
from __future__ import annotations

import math

import battery
import numpy as np
import pytest

from sasaki import so3
from sasaki.bvp import Stage, direct, solve_bvp
from sasaki.bvp.instance import Instance
from sasaki.bvp.problems import get_problem
from sasaki.connection import nabla_basis
from sasaki.ocp import collocation as col
from sasaki.ocp import rigid

pytest.importorskip("casadi")

J = np.diag([1.0, 1.6, 2.3])
MASS = 1.7
T = 2.0
R0, R1 = so3.exp([0.1, 0.2, -0.3]), so3.exp([0.9, -0.4, 0.5])
P0, P1 = np.array([0.1, 0.0, 0.2]), np.array([1.0, -0.5, 0.7])
OM0, OM1 = np.array([0.3, -0.2, 0.5]), np.array([-0.1, 0.4, 0.2])
V0, V1 = np.array([0.2, 0.1, 0.0]), np.array([0.0, 0.3, -0.2])


def _pose(R, p):
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = R, p
    return g


def _hermite(t):
    """The Euclidean cubic ``p'''' = 0`` with ``p`` and ``p' = R v`` given at both ends:
    ``(p, p', p'')`` at ``t``, each (n, 3)."""
    a0, a1 = R0 @ V0, R1 @ V1
    # p(t) = P0 + a0 t + c2 t^2 + c3 t^3 from the two end conditions at T
    c2 = (3.0 * (P1 - P0) - T * (2.0 * a0 + a1)) / T**2
    c3 = (2.0 * (P0 - P1) + T * (a0 + a1)) / T**3
    t = np.asarray(t, float)[:, None]
    return (P0 + a0 * t + c2 * t**2 + c3 * t**3, a0 + 2.0 * c2 * t + 3.0 * c3 * t**2,
            2.0 * c2 + 6.0 * c3 * t)


@pytest.fixture(scope="module")
def decoupled():
    """The exact solution of the block-diagonal SE(3) cubic: the SO(3) solve and the
    Hermite cubic, and its cost ``1/2 int |W1|_I^2`` (SO(3)'s plus ``m/2 int |p''|^2``,
    the latter exact by 3-point Gauss on a quadratic integrand)."""
    rot = solve_bvp("cubic", T, R0, R1, OM0, OM1, J=J, tol=1e-12)
    x, w = np.polynomial.legendre.leggauss(3)
    acc = _hermite(0.5 * T * (x + 1.0))[2]
    cost = rot.cost + 0.5 * MASS * 0.5 * T * float(w @ np.sum(acc**2, axis=1))
    return rot, cost


def _optimum(N, degree):
    spec = get_problem("cubic", "SE3")
    I = np.zeros((6, 6))  # noqa: E741
    I[:3, :3], I[3:, 3:] = J, MASS * np.eye(3)
    params = {"I": I, "Iinv": np.linalg.inv(I)}
    inst = Instance(spec, T, _pose(R0, P0), _pose(R1, P1), np.r_[OM0, V0], np.r_[OM1, V1],
                    None, None)
    P = direct.rigid_transcription(spec, params, inst, N, degree=degree)
    x, cost, idx, stats = rigid.run_ipopt(col.casadi_module(), P,
                                          direct._rigid_start(spec, params, inst, None),
                                          {"tol": 1e-12, "print_level": 0, "sb": "yes"})
    assert stats["status"] == "Solve_Succeeded", stats
    return rigid.unpack(P, x, idx), cost


def _node_error(sol, rot, N):
    """The largest error at the nodes: rotation (rad), position, and twist."""
    t = np.linspace(0.0, T, N + 1)
    p, dp, _ = _hermite(t)
    g = sol.g_nodes
    eR = max(float(so3.distance(g[i, :3, :3], rot.R(t[i]))) for i in range(N + 1))
    W0 = np.array([rot(s)[9:12] for s in t])
    # the body velocity of the position: R^T p'
    v = np.einsum("nji,nj->ni", g[:, :3, :3], dp)
    return max(eR, float(np.max(np.abs(g[:, :3, 3] - p))),
               float(np.max(np.abs(sol.v[:, :3] - W0))), float(np.max(np.abs(sol.v[:, 3:6] - v))))


@pytest.mark.parametrize("degree", [2, 3])
def test_block_diagonal_optimum_is_the_decoupled_solution_with_order_2d(decoupled, degree):
    """Gauss collocation of degree ``d`` converges with order ``2 d`` at the nodes (the
    Gauss Runge-Kutta method, symplectic: its discrete optimality system is Gauss on
    the Euler-Lagrange equations); a wrong connection, chart or cost converges to
    another curve, a wrong collocation with a lower order."""
    rot, cost = decoupled
    errs, costs = [], []
    for N in (4, 8):
        sol, c = _optimum(N, degree)
        errs.append(_node_error(sol, rot, N))
        costs.append(abs(c - cost))
    order, cost_order = math.log2(errs[0] / errs[1]), math.log2(costs[0] / costs[1])
    # measured orders 3.9 (d = 2) and 5.9 (d = 3), both for the nodes and the cost
    assert order >= 2 * degree - 0.5 and cost_order >= 2 * degree - 0.5, (errs, costs)
    # measured 1.9e-5 (d = 2) and 9.2e-8 (d = 3) on 8 intervals, the cost 1.7e-5 and
    # 6.1e-8 relative
    assert errs[1] <= {2: 4e-5, 3: 2e-7}[degree], errs
    assert costs[1] <= {2: 4e-5, 3: 2e-7}[degree] * cost, (costs, cost)


# SE(3) battery problems (seed 2026) the ladder failed on within 20 s CPU before the
# direct rung ran on SE(3), and solves with it (at the direct rung, its third step, in
# 8.4, 9.2 and 6.8 s CPU): tests/battery.py --group SE3 --seed 2026 --count 10 --cpu
RESCUED = [(0, "cubic"), (3, "quintic_tension"), (4, "quintic_tension")]


@pytest.mark.parametrize(("index", "problem"), RESCUED)
def test_the_direct_rung_solves_se3_battery_failures(monkeypatch, index, problem):
    """Newton from the product first guess, then the direct rung (the ladder's steps
    without the continuations, so that no time limit decides): the rung's optimum
    starts the Newton that solves to 1e-10, the solution re-integrates to the data
    (``battery.check_se3``), and the rung's record gives the optimum's cost, the
    solution's to the collocation's accuracy."""
    import sasaki.bvp.solve as solve_module
    from sasaki.bvp.ladder import Direct, FromGuess

    steps = (FromGuess(Stage.NEWTON), Direct(early=True), Direct(early=False))
    monkeypatch.setattr(solve_module, "ladder", lambda continuation=True: steps)
    d, kw = battery.problem_se3(2026, index, problem)
    sol = solve_bvp(problem, **d, **kw, time_limit=None)
    battery.check_se3(sol, d)
    assert [r.stage for r in sol.stages] == [Stage.NEWTON, Stage.DIRECT], sol.stages
    assert not sol.stages[0].ok and sol.stages[1].ok
    note = sol.stages[1].note
    assert note.startswith("optimum cost "), note
    optimum = float(note.split()[2])
    assert abs(optimum - sol.cost) <= 1e-6 * sol.cost, (optimum, sol.cost)


def test_the_connection_basis_is_the_closed_form_connection():
    """``sasaki.connection.nabla_basis`` against two other implementations: SO(3)'s closed form
    (``so3.nabla_matrix``) with ``I = J``, and on SE(3) ``nabla_W W = -I^-1 ad_W^T I W``
    (Euler-Poincare's, ``sasaki.connection.self_nabla``)."""
    from sasaki.connection import self_nabla
    from sasaki.group import SE3, SO3

    Nso = nabla_basis(SO3(), J)
    assert np.allclose(Nso, [so3.nabla_matrix(J, e) for e in np.eye(3)], rtol=0, atol=1e-14)
    rng = np.random.default_rng(5)
    A = rng.normal(size=(6, 6))
    I = A @ A.T + np.eye(6)  # noqa: E741
    W = rng.normal(size=(4, 6))
    N = nabla_basis(SE3(), I)
    mine = np.einsum("mi,ijk,mk->mj", W, N, W)
    assert np.allclose(mine, self_nabla(SE3(), I, W), rtol=1e-12, atol=1e-12)


def test_the_basis_ads_are_kept_per_group_and_are_the_groups_ad():
    """``sasaki.connection.basis_ads``: ``ad_{e_i}`` of the group (``G.ad`` of each basis
    vector), kept read-only for a hashable group (the same array again, also for an equal
    group) and built afresh for an unhashable one."""
    from sasaki.connection import basis_ads
    from sasaki.group import SE3

    ads = basis_ads(SE3())
    assert basis_ads(SE3()) is ads and not ads.flags.writeable
    assert np.array_equal(ads, [SE3().ad(e) for e in np.eye(6)])

    class Unhashable(SE3):
        __hash__ = None  # type: ignore[assignment]

    fresh = basis_ads(Unhashable())
    assert fresh is not ads and fresh.flags.writeable and np.array_equal(fresh, ads)


def test_the_direct_rung_runs_before_the_product_continuation():
    """Seed 2026 #0 cubic: the product continuation on 2x and 4x the segments took
    11.2 s of its 20 s and left IPOPT 5.3 s, too little; the direct rung alone solves it
    in about 6 s.  So on SE(3) it runs right after Newton (the whole ladder, no time
    limit: the order, not the machine, decides)."""
    d, kw = battery.problem_se3(2026, 0, "cubic")
    sol = solve_bvp("cubic", **d, **kw, time_limit=None)
    battery.check_se3(sol, d)
    assert [r.stage for r in sol.stages] == [Stage.NEWTON, Stage.DIRECT], sol.stages


def _newton_then_direct(monkeypatch, index: int, name: str):
    """Battery seed 2026 problem ``index`` of ``name`` solved by the ladder's Newton and
    direct steps only, without a time limit (iterations decide, not the machine): the
    solution, checked against the continuous data and solved by the direct step."""
    import sasaki.bvp.solve as solve_module
    from sasaki.bvp.ladder import Direct, FromGuess

    steps = (FromGuess(Stage.NEWTON), Direct(early=True))
    monkeypatch.setattr(solve_module, "ladder", lambda continuation=True: steps)
    d, kw = battery.problem_se3(2026, index, name)
    sol = solve_bvp(name, **d, **kw, time_limit=None)
    battery.check_se3(sol, d)
    assert [r.stage for r in sol.stages] == [Stage.NEWTON, Stage.DIRECT], sol.stages
    return sol


def test_the_direct_rung_starts_on_a_quarter_of_the_intervals(monkeypatch):
    """Seed 2026 #7 cubic (T = 9.1 s, 9.2 m, 97 degrees, eigenvalue ratio 63): from the
    product guess IPOPT took 260 iterations on the rung's 65 intervals (18 s of CPU,
    near the battery's limit).  IPOPT first runs on a quarter of them (52 iterations),
    and from that optimum the run on all of them converges in a few; Newton then
    solves from it (the ladder's steps without the continuations: iterations decide,
    not the machine)."""
    sol = _newton_then_direct(monkeypatch, 7, "cubic")
    words = sol.stages[1].note.split()  # "optimum cost C on N intervals in k IPOPT ..."
    N, fine, Nc = int(words[4]), int(words[7]), int(words[14])
    assert 2 * Nc <= N, sol.stages[1].note
    assert fine <= 10, sol.stages[1].note


def test_the_direct_rung_refines_and_shortens_the_segments_on_se3(monkeypatch):
    """Seed 2026 #12 quintic in tension (T = 4.1 s, 23 m, 140 degrees): Newton fails from
    the optimum on the rung's 3 segments and on 2x and 4x them (|F| 1.2 at best).  As for
    the minimum command, the rung then refines the optimum on 4x the segments and tries
    segments of at most ``_COMMAND_TURNS`` rad of its rate, where Newton solves (48
    segments).  The ladder's steps without the continuations."""
    sol = _newton_then_direct(monkeypatch, 12, "quintic_tension")
    assert sol.stages[1].segments > 4 * sol.stages[0].segments, sol.stages


@pytest.mark.slow
def test_a_fine_run_that_stalls_from_the_coarse_optimum_starts_again_from_the_guess(
        monkeypatch):
    """Seed 2026 #83 cubic (T = 5.8 s, 10 m, a light body in an anisotropic mass: a fast
    flow): the coarse optimum on 12 intervals led IPOPT on the rung's 39 through 500
    iterations to a cost of 11.1.  After ``_FROM_COARSE_ITER`` iterations without
    convergence the run starts again from the product guess and converges to 10.02,
    from which Newton solves (the ladder's steps without the continuations; about 12 s
    of CPU)."""
    sol = _newton_then_direct(monkeypatch, 83, "cubic")
    cost = float(sol.stages[1].note.split()[2])  # "optimum cost C on N intervals ..."
    assert cost < 10.1, sol.stages[1].note


@pytest.mark.slow
def test_the_minimum_command_optimum_is_found_from_the_natural_quintics_curve(monkeypatch):
    """Battery seed 2024 #1 (T = 4.76 s, actuator lag C = 0.151 s), the minimum command
    from the natural quintic's curve (the bound's setting, ``tests/test_se3_bound.py``):
    IPOPT's first run, with its default start of the multipliers, does not converge
    in ``_ZEROED_MULT_ITER`` iterations (before, it ran 440 to a cost of 6e4 and no
    optimum); the run again from the curve with their least-squares estimate converges
    (measured 79 iterations), the optimum's cost is the shooting solution's to 1e-6,
    and both lie below the quintic's feed-forward cost (its quadrature, another route
    to the cost)."""
    from test_se3_bound import NOMINALS, _actuator_lag, _quadrature

    runs = []
    run = rigid.run_ipopt

    def recorded(*args):
        out = run(*args)
        runs.append(out[3])
        return out

    data, _ = battery.problem_se3(2024, 1, "cubic")
    C = _actuator_lag(1)
    quintic = solve_bvp("natural_quintic_tension", **data, **NOMINALS["natural_quintic_tension"],
                        backend="c", time_limit=None)
    monkeypatch.setattr(rigid, "run_ipopt", recorded)
    sol = solve_bvp("min_command", **data, C=C, K=1.0, initial=quintic, backend="c",
                    time_limit=None, step_tol=1e-6)
    zeroed, estimated = runs[0], runs[1]
    assert zeroed["status"] not in direct._CONVERGED, zeroed
    assert estimated["intervals"] == zeroed["intervals"], runs
    assert estimated["status"] in direct._CONVERGED and estimated["iterations"] <= 200, runs
    note = next(s.note for s in sol.stages if s.stage is Stage.DIRECT)
    optimum = float(note.split()[2])  # "optimum cost C on N intervals ..."
    assert abs(optimum - sol.cost) <= 1e-6 * sol.cost, (optimum, sol.cost)
    assert sol.cost < _quadrature(quintic, C, 1.0, data["metric"]), sol.cost
