"""The minimum-command functional on SE(3) and SE(2): derived by the engine, checked
exactly, its structure (what decouples and what does not) and its boundary problems.

The command of the lag ``C w' + w = K M`` along a curve is
``M = I (C (W2 - nabla_W0 W1) + W1) / K`` and the cost ``1/2 int |M|_I^2`` with
``|x|_I^2 = x^T I x`` (SO(3)'s ``|M|_J^2``, ``sasaki.bvp.solution.feedforward_cost``).
"""
from __future__ import annotations

import random

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import sympy as sp
from scipy.spatial.transform import Rotation

import sasaki
from sasaki.bvp import direct
from sasaki.bvp.instance import Instance
from sasaki.connection import nabla_basis
from sasaki.derive import min_command as mc
from sasaki.derive.first_order import state_symbols
from sasaki.derive.functionals import param_symbol
from sasaki.derive.lie import min_command as gmc
from sasaki.derive.lie.instances import so3
from sasaki.derive.lie.metric import rigid_body, spd
from sasaki.derive.lie.systems import GroupChain, group_fields, rational_metric
from sasaki.derive.so3 import Inertia
from sasaki.errors import BVPConvergenceError
from sasaki.layouts import LAYOUTS
from sasaki.ocp import collocation as col
from sasaki.ocp import rigid
from sasaki.ocp.plant import rigid_min_command_transcription

R = sp.Rational


def _env(defs, vals: dict) -> dict:
    """``vals`` with every intermediate of ``defs`` evaluated in order, exactly."""
    env = dict(vals)
    for s, e in defs:
        env[s] = sp.sympify(e).xreplace(env)
    return env


def _rhs(system, vals: dict) -> list:
    env = _env(system.intermediates, vals)
    return [sp.sympify(e).xreplace(env) for e in system.rhs]


def _rand(rng) -> sp.Rational:
    return R(rng.randint(-20, 20), rng.randint(1, 9))


# -- the exact verification against the engine ------------------------------------

def test_se2_system_equals_the_engines_derivation():
    """Every row of ``se2_min_command`` (symbolic I) equals the engine's derivation of the
    functional on SE(2), exactly, on two full SPD metrics."""
    assert gmc.verify_group("SE2", points=3) == 6


#: a rigid body measured at a point off its centre of mass: rotation and translation
#: coupled (``I``'s off-diagonal block is ``m hat(c)``-like, nonzero)
_OFFSET = rigid_body(sp.Matrix([[2, R(1, 3), 0], [R(1, 3), 3, R(-1, 4)], [0, R(-1, 4), 4]]),
                     R(5, 2), offset=[R(1, 2), R(-1, 3), R(1, 4)])


@pytest.mark.slow
def test_se3_system_equals_the_engines_derivation_on_a_coupled_metric():
    """The same on SE(3) for an offset rigid body (rotation and translation coupled), and
    its natural condition (``make derive`` checks a full random SPD metric)."""
    assert gmc.verify_group("SE3", metrics=(_OFFSET,), points=2) == 2
    assert gmc.verify_group_natural("SE3", metrics=(_OFFSET,), points=2) == 2


def test_a_corrupted_system_fails_the_verification():
    built = gmc.group_min_command_system("SE2")
    defs = list(built.intermediates)
    i = next(i for i, (s, _) in enumerate(defs) if s.name.startswith("Pi1"))
    defs[i] = (defs[i][0], defs[i][1] + R(1, 7) * defs[i][1])
    broken = type(built)(**{**built.__dict__, "extra": {**built.extra,
                                                         "intermediates": tuple(defs)}})
    with pytest.raises(AssertionError, match="differs from the engine"):
        gmc.verify_group("SE2", broken, metrics=("spd",), points=1)


def test_the_natural_condition_of_a_free_wrench_is_m_zero():
    """The engine's boundary term ``b_2`` is ``I^3 (W2 - nabla_W0 W1 + W1 / C)``, so a
    free wrench end has ``M = 0`` (what ``ProblemSpec.linear_maps`` imposes)."""
    assert gmc.verify_group_natural("SE2", points=3) == 6


def test_the_so3_instance_is_todays_min_command():
    """On so(3) in the hat basis the group form (``ad``, the metric's ``nabla``) is
    SO(3)'s ``top_derivative`` (cross products) exactly, at a full rational J."""
    J = sp.Matrix([[3, R(1, 2), R(-1, 3)], [R(1, 2), 2, R(1, 5)], [R(-1, 3), R(1, 5), 4]])
    fields = state_symbols(tuple(LAYOUTS["min_command"]))
    W = [fields[f"W{k}"] for k in range(5)]
    lam = param_symbol("lam")
    chain = GroupChain(so3(), spd(J))
    group_top = gmc.group_top_derivative(chain, W, lam)
    so3_chain = mc._Chain()
    so3_top = so3_chain.vec("W4dot", mc.top_derivative(Inertia(J, J.inv()), W, lam,
                                                       so3_chain))
    rng = random.Random(3)
    for _ in range(3):
        vals = {s: _rand(rng) for w in W for s in w}
        vals[lam] = R(rng.randint(1, 9), rng.randint(1, 4))
        a = _env(chain.defs, vals)
        b = _env(so3_chain.defs, vals)
        assert [a[s] for s in group_top] == [b[s] for s in so3_top]


# -- decoupling: I = diag(J, m I3) ---------------------------------------------

_J = sp.Matrix([[2, R(1, 3), 0], [R(1, 3), 3, R(-1, 4)], [0, R(-1, 4), R(5, 2)]])
_MASS = R(7, 2)


@pytest.fixture(scope="module")
def rigid_system():
    """``se3_min_command`` with the exact metric ``diag(J, m I3)``."""
    return gmc.group_min_command_system("SE3", spd(sp.diag(_J, _MASS, _MASS, _MASS)))


def _state(system, omega, v, rng):
    """Exact values of ``system``'s state: a random pose, jets ``(omega_k, v_k)``."""
    fields = group_fields(system.name)
    vals = {s: _rand(rng) for s in fields["g"]}
    for k in range(5):
        vals.update(zip(fields[f"W{k}"], list(omega[k]) + list(v[k])))
    vals[param_symbol("C")] = R(3, 2)
    return fields, vals


def _rows(system, fields, out):
    """The rhs rows of ``W_k``: ``{k: (omega part, v part)}``."""
    at, rows = len(fields["g"]), {}
    for k in range(5):
        rows[k] = (out[at:at + 3], out[at + 3:at + 6])
        at += 6
    return rows


def test_without_translation_the_rotation_is_so3s_min_command(rigid_system):
    """With zero translational jets the force, its command and its share of the cost
    vanish to second order, so the rotation obeys SO(3)'s minimum-command equation of J
    and the translation stays zero."""
    rng = random.Random(5)
    omega = [[_rand(rng) for _ in range(3)] for _ in range(5)]
    fields, vals = _state(rigid_system, omega, [[0, 0, 0]] * 5, rng)
    rows = _rows(rigid_system, fields, _rhs(rigid_system, vals))
    so3_sys = mc.min_command_system(Inertia(_J, _J.inv()))
    so3_fields = state_symbols(tuple(LAYOUTS["min_command"]))
    so3_vals = {s: vals[t] for k in range(5)
                for s, t in zip(so3_fields[f"W{k}"], fields[f"W{k}"][:3])}
    so3_vals.update({s: 0 for s in so3_fields["R"]})
    so3_vals[param_symbol("C")] = vals[param_symbol("C")]
    so3_out = _rhs(so3_sys, so3_vals)
    for k in range(5):
        assert rows[k][1] == [0, 0, 0]
        assert rows[k][0] == so3_out[9 + 3 * k:12 + 3 * k]


def test_a_straight_translation_without_rotation_is_the_euclidean_analogue(rigid_system):
    """With ``omega = 0`` and every translational jet along one line, ``nabla`` vanishes
    (translations commute and ``ad_v^T m u + ad_u^T m v = 0``), the body frame is fixed and
    the cost is ``m^3 / (2 K^2) int |C x''' + x''|^2`` of the position ``x``: per axis
    its Euler-Lagrange equation is ``-C^2 x^(6) + x^(4) = 0`` (vary ``x``, integrate by
    parts), i.e. ``W4' = W3 / C^2`` with ``W_k = x^(k+1)``; the rotation stays zero."""
    rng = random.Random(6)
    e = [R(2, 3), R(-1, 3), R(2, 3)]
    v = [[a * x for x in e] for a in (_rand(rng) for _ in range(5))]
    fields, vals = _state(rigid_system, [[0, 0, 0]] * 5, v, rng)
    rows = _rows(rigid_system, fields, _rhs(rigid_system, vals))
    C = vals[param_symbol("C")]
    for k in range(4):
        assert rows[k] == ([0, 0, 0], v[k + 1])
    assert rows[4] == ([0, 0, 0], [x / C**2 for x in v[3]])


def test_a_turning_translation_drives_the_rotation(rigid_system):
    """The wrench's derivative is taken in the body frame (``w' = I (W2 - nabla_W0 W1)``),
    so the force's command carries ``omega x f`` and the rotation is not decoupled from a
    translation whose direction turns: at ``omega = 0`` the rotational equation keeps a
    term in ``f x f''``.  (So ``I = diag(J, m I3)`` splits the problem only in the two
    cases above.)"""
    rng = random.Random(7)
    v = [[_rand(rng) for _ in range(3)] for _ in range(5)]
    fields, vals = _state(rigid_system, [[0, 0, 0]] * 5, v, rng)
    rows = _rows(rigid_system, fields, _rhs(rigid_system, vals))
    assert rows[4][0] != [0, 0, 0]


def test_the_metrics_of_the_verification_are_coupled():
    """The metrics of the SE(3) verifications couple rotation and translation (their
    off-diagonal block is nonzero), so neither is a decoupled case."""
    for metric in (_OFFSET, rational_metric("SE3", "spd")):
        assert any(metric.I[i, j] != 0 for i in range(3) for j in range(3, 6))


# -- the boundary problems and the direct route ----------------------------------

T_BVP = 2.0
#: an offset rigid body (kg m^2, kg, m): rotation and translation coupled
_JC = np.array([[1.0, 0.1, -0.05], [0.1, 1.6, 0.08], [-0.05, 0.08, 2.2]])
_C_OFF = np.array([0.2, -0.1, 0.15])
_T_OFF = np.block([[np.eye(3), np.zeros((3, 3))],
                   [-np.array([[0, -_C_OFF[2], _C_OFF[1]], [_C_OFF[2], 0, -_C_OFF[0]],
                               [-_C_OFF[1], _C_OFF[0], 0]]), np.eye(3)]])
OFFSET_METRIC = _T_OFF.T @ scipy.linalg.block_diag(_JC, 2.0 * np.eye(3)) @ _T_OFF
POSE0 = (Rotation.from_rotvec([0.1, -0.2, 0.05]), [0.2, -0.1, 0.3])
POSET = (Rotation.from_rotvec([0.6, -0.3, 0.8]), [1.0, 0.4, -0.5])
TWIST0 = np.array([0.2, 0.0, -0.1, 0.3, 0.1, 0.0])
TWISTT = np.array([-0.1, 0.2, 0.1, 0.0, -0.2, 0.1])
ACTUATOR = {"C": 0.4, "K": 2.0}
#: the solves run on the generated numpy systems: ``c_se3_min_command.c`` (1.25 MB) takes
#: about two minutes to compile on a fresh machine, the numpy shooting seconds; without a time
#: limit (``SOLVE``), so that no answer depends on the machine's speed or load
BACKEND = "numpy"
SOLVE = {**ACTUATOR, "backend": BACKEND, "time_limit": None}


@pytest.fixture(scope="module")
def se3_solution():
    return sasaki.solve_bvp("min_command", T_BVP, POSE0, POSET, TWIST0, TWISTT, group="SE3",
                            metric=OFFSET_METRIC, **SOLVE)


def _cost(sol_or_curve, spec, params, K, weight, n=4001):
    """``1/2 int M^T weight M`` of a curve ``t -> states`` by Simpson's rule on ``n``
    points (the same rule for every curve compared)."""
    t = np.linspace(0.0, T_BVP, n)
    Y = np.asarray(sol_or_curve(t), float)
    M = spec.command(params, K, *(Y[:, spec.state[f"W{k}"]] for k in range(3)))
    return 0.5 * scipy.integrate.simpson(np.einsum("mi,ij,mj->m", M, weight, M), x=t)


def _instance(sol):
    d = sol.data
    return Instance(sol.spec, d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], d["W1_0"],
                    d["W1_T"])


def test_se3_min_command_solves_with_its_natural_ends(se3_solution):
    """The solve meets its residual, the poses and twists, and the natural condition of
    the free wrench ends, ``M = 0`` at ``t = 0`` and ``T``."""
    sol = se3_solution
    assert sol.residual <= 1e-10
    G = sol.spec.G
    for t, pose, twist in ((0.0, POSE0, TWIST0), (T_BVP, POSET, TWISTT)):
        g = sasaki.validation.pose_like(pose, "SE3")
        assert np.abs(G.log(G.between(g, sol.pose(t)))).max() <= 1e-9
        assert np.abs(sol.twist(t) - twist).max() <= 1e-9
    Y = sol(np.array([0.0, T_BVP]))
    M = sol.spec.command(sol.params, sol.data["K"], *(Y[:, sol.spec.state[f"W{k}"]]
                                                       for k in range(3)))
    assert np.abs(M).max() <= 1e-8
    assert np.abs(sol(np.linspace(0, T_BVP, 9))[:, sol.spec.state["W1"]]).max() > 0.1


def test_se3_min_command_agrees_with_the_direct_route(se3_solution):
    """CasADi + IPOPT collocation on SE(3) (``ocp.plant.rigid_min_command_transcription``)
    of the same problem: its optimum's cost is the shooting solution's to 1e-6."""
    sol = se3_solution
    res = direct.minimise(sol.spec, sol.params, _instance(sol), 8, 1e6, tol=1e-10)
    assert res is not None and res.feasible
    K = sol.data["K"]
    assert abs(res.cost / K**2 - sol.cost) <= 1e-6 * sol.cost
    assert abs(_cost(res.curve, sol.spec, sol.params, K, OFFSET_METRIC) - sol.cost) <= (
        1e-6 * sol.cost)


def test_min_command_is_at_or_below_the_cubics_feedforward(se3_solution):
    """Every curve with the poses and twists is flown by its feed-forward command; the
    minimum command costs no more than the SE(3) cubic's on the same data."""
    sol = se3_solution
    cubic = sasaki.solve_bvp("cubic", T_BVP, POSE0, POSET, TWIST0, TWISTT, group="SE3",
                             metric=OFFSET_METRIC, time_limit=None)
    ff = cubic.feedforward_cost(ACTUATOR["C"], ACTUATOR["K"])
    assert sol.cost <= ff
    assert ff == pytest.approx(_cost(cubic, sol.spec, sol.params, ACTUATOR["K"],
                                     OFFSET_METRIC), rel=1e-8)


def test_the_bound_fails_in_a_wrong_norm(se3_solution):
    """The minimum is that of ``|M|_I^2 = M^T I M``: in the norm of ``I^-1`` the same data
    have a curve (the collocation optimum of that norm) cheaper than the solution, so
    the bound of the test above would fail there, while in ``I``'s norm that curve costs
    more than the solution."""
    sol = se3_solution
    spec, params, K = sol.spec, sol.params, sol.data["K"]
    inst, wrong = _instance(sol), np.linalg.inv(OFFSET_METRIC)
    P = rigid_min_command_transcription(
        spec.G, rigid.CHARTS["SE3"], inst.T, inst.R0, inst.R1, inst.Om0, inst.Om1,
        OFFSET_METRIC, ACTUATOR["C"], 1.0, None, None, 32, col.Gauss.of_degree(direct.DEGREE),
        weight=wrong)
    guess = direct._rigid_command_start(spec, params, inst, sol)
    x, _, sl, stats = rigid.run_ipopt(col.casadi_module(), P, guess,
                                      {"tol": 1e-10, "print_level": 0, "sb": "yes"})
    assert stats["infeasibility"] <= 1e-8
    Nb = nabla_basis(spec.G, OFFSET_METRIC)
    opt = rigid.unpack(P, x, sl)
    other = lambda t: direct.rigid_command_states(spec, params, Nb, P, opt, t)  # noqa: E731
    assert _cost(other, spec, params, K, wrong) < (1 - 1e-3) * _cost(sol, spec, params, K,
                                                                     wrong)
    assert _cost(other, spec, params, K, OFFSET_METRIC) > (1 + 1e-3) * sol.cost


@pytest.mark.slow
def test_given_wrench_ends_and_the_order_of_the_three_problems(se3_solution):
    """``min_command_clamped`` meets both given wrenches ``I W1``, ``min_command_mixed`` the
    first and ``M = 0`` at ``T``; their feasible sets are nested (free ends contain mixed
    contain clamped), and so are their minima."""
    w0 = np.array([0.1, -0.2, 0.05, 0.3, 0.0, -0.1])
    wT = np.array([0.0, 0.1, -0.1, -0.2, 0.1, 0.2])
    out = {}
    for problem, ends in (("min_command_clamped", {"tau0": w0, "tauT": wT}),
                          ("min_command_mixed", {"tau0": w0})):
        sol = sasaki.solve_bvp(problem, T_BVP, POSE0, POSET, TWIST0, TWISTT, group="SE3",
                               metric=OFFSET_METRIC, **SOLVE, **ends)
        assert sol.residual <= 1e-10
        Y = sol(np.array([0.0, T_BVP]))
        w = Y[:, sol.spec.state["W1"]] @ OFFSET_METRIC.T
        assert np.abs(w[0] - w0).max() <= 1e-10
        if problem == "min_command_clamped":
            assert np.abs(w[1] - wT).max() <= 1e-10
        else:
            M = sol.spec.command(sol.params, ACTUATOR["K"],
                                 *(Y[1:, sol.spec.state[f"W{k}"]] for k in range(3)))
            assert np.abs(M).max() <= 1e-8
        out[problem] = sol.cost
    assert se3_solution.cost <= out["min_command_mixed"] <= out["min_command_clamped"]


def test_se2_min_command_agrees_with_the_direct_route():
    """The same problem on SE(2) with a full SPD metric (the numpy systems)."""
    metric = np.array([[1.5, 0.3, -0.2], [0.3, 2.0, 0.4], [-0.2, 0.4, 1.2]])
    sol = sasaki.solve_bvp("min_command", T_BVP, (0.2, [0.1, -0.3]), (1.1, [0.9, 0.5]),
                           [0.2, 0.3, -0.1], [-0.1, 0.2, 0.1], group="SE2", metric=metric,
                           **SOLVE)
    assert sol.residual <= 1e-10
    res = direct.minimise(sol.spec, sol.params, _instance(sol), 8, 1e6, tol=1e-10)
    assert res is not None and res.feasible
    assert abs(res.cost / ACTUATOR["K"] ** 2 - sol.cost) <= 1e-6 * sol.cost


def test_a_wrench_of_the_wrong_size_and_a_missing_actuator_are_refused():
    with pytest.raises(ValueError, match="tau0"):
        sasaki.solve_bvp("min_command_clamped", T_BVP, POSE0, POSET, TWIST0, TWISTT,
                         group="SE3", metric=OFFSET_METRIC, **ACTUATOR, tau0=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="needs the actuator's C"):
        sasaki.solve_bvp("min_command", T_BVP, POSE0, POSET, TWIST0, TWISTT, group="SE3",
                         metric=OFFSET_METRIC, K=1.0)


def test_a_minimum_command_solve_on_se3_keeps_the_time_limit():
    with pytest.raises(BVPConvergenceError, match="time limit"):
        sasaki.solve_bvp("min_command", T_BVP, POSE0, POSET, TWIST0, TWISTT, group="SE3",
                         metric=OFFSET_METRIC, **ACTUATOR, backend=BACKEND, time_limit=1e-4)


def test_a_saved_solution_reads_back_with_its_cost(se3_solution, tmp_path):
    from sasaki.bvp.solution import load_solution

    back = load_solution(se3_solution.save(tmp_path / "mc.npz"), backend=BACKEND)
    assert (back.spec.name, back.group) == ("min_command", "SE3")
    t = np.linspace(0.0, T_BVP, 7)
    assert np.array_equal(back(t), se3_solution(t))
    assert back.cost == se3_solution.cost


# -- the generated code: its Jacobian (reverse accumulation) and its backends ----------

def _generated_case(name: str, backend: str, seed: int = 21):
    """The generated system ``name`` bound to a random SPD metric, and random states."""
    from sasaki.dynamics import load_system

    s = load_system(name, backend=backend)
    rng = np.random.default_rng(seed)
    d = s.group.dim
    A = rng.standard_normal((d, d))
    bound = s.bind(I=A @ A.T + d * np.eye(d), C=0.4)
    return bound, 0.5 * rng.standard_normal((3, s.n))


@pytest.mark.parametrize("name", ["se2_min_command", "se3_min_command"])
def test_generated_jacobian_matches_central_differences(name):
    """``jacobian`` of the generated numpy system (its adjoints named,
    ``codegen.core.jacobian_reverse``) against 4th-order central differences of ``rhs``."""
    b, Y = _generated_case(name, "numpy")
    for y in Y:
        J = b.jacobian(y)
        n = y.size
        fd = np.empty((n, n))
        for j in range(n):
            h = 1e-3 * max(1.0, abs(y[j]))
            e = np.zeros(n)
            e[j] = h
            fd[:, j] = (-b.rhs(y + 2 * e) + 8 * b.rhs(y + e) - 8 * b.rhs(y - e)
                        + b.rhs(y - 2 * e)) / (12 * h)
        assert np.abs(J - fd).max() <= 1e-8 * max(1.0, np.abs(J).max()), np.abs(J - fd).max()


@pytest.mark.parametrize("name", ["se2_min_command",
                                  # its first compile: about two minutes of CPU
                                  pytest.param("se3_min_command", marks=pytest.mark.slow)])
def test_generated_c_matches_numpy(name):
    """The C backend (compiled on first use) and the numpy one on the same states:
    ``rhs``, ``jacobian``, ``stage``, ``stage_jacobian``."""
    c, Y = _generated_case(name, "auto")
    if c.system.clib is None:
        pytest.skip("no C backend")
    n, _ = _generated_case(name, "numpy")
    for y in Y:
        for f in ("rhs", "jacobian", "stage", "stage_jacobian"):
            a, want = getattr(c, f)(y), getattr(n, f)(y)
            assert np.abs(a - want).max() <= 1e-12 * max(1.0, np.abs(want).max()), f
