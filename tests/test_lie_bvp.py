"""Boundary-value problems on SE(3) and SE(2): every family and the geodesic solved to
1e-10, checked by re-integration, by the decoupling of a product metric, by the
offset isometry, by the conservation of the geodesic's spatial momentum, and the
one-line errors of bad poses and metrics."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

import sasaki
from sasaki import lie_flow, so3
from sasaki.bvp.problems import GROUP_PROBLEMS
from sasaki.errors import BVPConvergenceError, InputError
from sasaki.group import SE2, SE3

T = 2.0
#: the body's inertia about its centre of mass (kg m^2) and its mass (kg)
J_C = np.array([[1.0, 0.1, -0.05], [0.1, 1.6, 0.08], [-0.05, 0.08, 2.2]])
MASS = 2.0
#: an ideal fluid's added inertia and anisotropic added mass (body axes)
J_A = np.diag([0.2, 0.1, 0.3])
M_A = np.array([[0.5, 0.2, 0.0], [0.2, 1.5, -0.3], [0.0, -0.3, 3.0]])
#: kirchhoff(J, m, J_a, M_a) of sasaki.derive.lie.metric: diag(J + J_a, m I3 + M_a)
KIRCHHOFF = scipy.linalg.block_diag(J_C + J_A, MASS * np.eye(3) + M_A)
PRODUCT = scipy.linalg.block_diag(J_C, MASS * np.eye(3))
#: a full SPD metric on se(2), its rotation coupled to both translations
SE2_METRIC = np.array([[1.5, 0.3, -0.2], [0.3, 2.0, 0.4], [-0.2, 0.4, 1.2]])

POSE0 = {"SE3": (Rotation.from_rotvec([0.1, -0.2, 0.05]), [0.2, -0.1, 0.3]),
         "SE2": (0.2, [0.1, -0.3])}
POSET = {"SE3": (Rotation.from_rotvec([0.6, -0.3, 0.8]), [1.0, 0.4, -0.5]),
         "SE2": (1.1, [0.9, 0.5])}
TWIST0 = {"SE3": np.array([0.2, 0.0, -0.1, 0.3, 0.1, 0.0]), "SE2": np.array([0.2, 0.3, -0.1])}
TWISTT = {"SE3": np.array([-0.1, 0.2, 0.1, 0.0, -0.2, 0.1]), "SE2": np.array([-0.1, 0.2, 0.1])}
ACC0 = {"SE3": np.array([0.1, -0.1, 0.0, 0.05, 0.0, -0.1]), "SE2": np.array([0.1, 0.0, 0.2])}
ACCT = {"SE3": np.array([0.0, 0.1, -0.1, 0.0, 0.1, 0.05]), "SE2": np.array([0.0, -0.1, 0.1])}
METRIC = {"SE3": KIRCHHOFF, "SE2": SE2_METRIC}
GROUPS = {"SE3": SE3(), "SE2": SE2()}
#: the group solves' backend: the generated C (its shooting kernel, shoot.h) where a
#: compiler is; the family test runs the Python reference (sasaki.bvp.shooting) on the
#: generated numpy systems too
BACKEND = "auto"
TENSIONS = {"cubic_tension": {"eps": 0.8}, "quintic_tension": {"eps1": 0.7, "eps2": 1.1},
            "natural_quintic_tension": {"eps1": 0.7, "eps2": 1.1}}


def _pose(group, value):
    return sasaki.validation.pose_like(value, group)


def _solve(problem, group, metric=None, pose0=None, poseT=None, twist0=None, twistT=None,
           **kw):
    """The solve of ``problem`` on ``group`` with this module's data (or the given)."""
    args = {} if problem == "geodesic" else {
        "Omega0": TWIST0[group] if twist0 is None else twist0,
        "OmegaT": TWISTT[group] if twistT is None else twistT}
    if problem == "quintic_tension":
        args.update(W1_0=ACC0[group], W1_T=ACCT[group])
    return sasaki.solve_bvp(problem, T, POSE0[group] if pose0 is None else pose0,
                            POSET[group] if poseT is None else poseT, group=group,
                            metric=METRIC[group] if metric is None else metric,
                            **{"backend": BACKEND, **TENSIONS.get(problem, {}), **args, **kw})


@pytest.mark.parametrize("backend", ["auto", "numpy"])
@pytest.mark.parametrize("group", ["SE3", "SE2"])
@pytest.mark.parametrize("problem", GROUP_PROBLEMS)
def test_each_family_solves_and_its_start_state_reaches_the_data(problem, group, backend):
    sol = _solve(problem, group, backend=backend)
    assert sol.residual <= 1e-10
    assert sol.info["backend"] == sasaki.load_system(sol.system_name, backend=backend).backend
    assert sol.group == group and sol.system_name.startswith(group.lower() + "_")
    g0, gT = _pose(group, POSE0[group]), _pose(group, POSET[group])
    # an independent integration of the returned start state: another step count
    tr = sasaki.integrate(sol.system_name, sol.y0, T, n_steps=300, method="rk8",
                          backend=BACKEND, **sol.params)
    G, st = GROUPS[group], sol.spec.state
    y0, y1 = tr.y0, tr.y1
    assert np.abs(G.element(y0) - g0).max() <= 1e-12
    assert np.abs(G.element(y1) - gT).max() <= 1e-9
    if problem != "geodesic":
        assert np.abs(y0[st["W0"]] - TWIST0[group]).max() <= 1e-12
        assert np.abs(y1[st["W0"]] - TWISTT[group]).max() <= 1e-9
    if problem == "quintic_tension":
        assert np.abs(y0[st["W1"]] - ACC0[group]).max() <= 1e-12
        assert np.abs(y1[st["W1"]] - ACCT[group]).max() <= 1e-9
    if problem == "natural_quintic_tension":
        assert np.abs(y0[st["W2"]]).max() <= 1e-12
        assert np.abs(y1[st["W2"]]).max() <= 1e-9
    # the poses out: the homogeneous matrices, their rotation and translation
    t = np.linspace(0.0, T, 5)
    n = G.matrix_shape[0]
    assert sol.pose(t).shape == (5, n, n)
    assert np.abs(sol.pose(T) - gT).max() <= 1e-9
    assert np.abs(sol.translation(T) - gT[: n - 1, n - 1]).max() <= 1e-9
    assert np.abs(sol.twist(t) - tr(t)[:, st["W0"]]).max() <= 1e-9
    R3 = np.eye(3)
    R3[: n - 1, : n - 1] = gT[: n - 1, : n - 1]  # SE(2): the rotation about z
    assert np.abs(sol.rotation(T).as_matrix() - R3).max() <= 1e-9
    assert sol.rotation(t).as_matrix().shape == (5, 3, 3)
    r = 3 if group == "SE3" else 1
    assert np.array_equal(sol.angular_velocity(t), sol.twist(t)[:, :r])


def test_newton_from_the_product_guess_solves_where_the_flat_guess_diverged():
    """Data on which Newton from the flat guess diverges (170 degrees, fast twists; the
    continuation from the free motion solved them): Newton from the product guess
    (:mod:`sasaki.bvp.product`) solves them at the first step, and the start state
    reaches the end pose."""
    gT = _pose("SE3", ([-2.8184, -0.927, 0.0293], [-0.4392, -0.0296, 0.9615]))
    x0 = np.array([-4.0667, -2.8335, -0.2622, -0.6333, 0.3205, 0.326])
    xT = np.array([3.1768, -1.668, -0.5664, 3.0642, 0.9701, 0.9946])
    sol = _solve("cubic", "SE3", pose0=np.eye(4), poseT=gT, twist0=x0, twistT=xT,
                 time_limit=None)
    assert sol.residual <= 1e-10
    stages = [(r.stage.value, r.ok) for r in sol.stages]
    assert stages == [("newton", True)]
    tr = sasaki.integrate("se3_cubic", sol.y0, T, n_steps=400, method="rk8", backend=BACKEND,
                          I=KIRCHHOFF)
    assert np.abs(SE3().element(tr.y1) - gT).max() <= 1e-9
    assert np.abs(tr.y1[sol.spec.state["W0"]] - xT).max() <= 1e-9


def test_a_group_solve_keeps_the_time_limit():
    with pytest.raises(BVPConvergenceError, match="time limit"):
        _solve("quintic_tension", "SE3", time_limit=1e-4)


@pytest.mark.parametrize("group", ["SE3", "SE2"])
def test_a_failure_stopped_before_any_residual_still_has_a_finite_best(group):
    """A time limit spent before the ladder's first residual: the error's best is the
    first guess's own residual (finite, in the history) and its start state, never
    ``inf`` with no iterate."""
    with pytest.raises(BVPConvergenceError, match="time limit") as info:
        _solve("cubic", group, time_limit=1e-4)
    e = info.value
    assert np.isfinite(e.best_residual) and e.best_residual in e.residual_history
    assert e.best_iterate is not None and np.isfinite(e.best_iterate).all()
    assert f"best |F| {e.best_residual:.3e}" in str(e)


def _cubic_fit_residual(t, p):
    """The largest residual of the least-squares cubic through ``p(t)`` (each column)."""
    fit = np.polynomial.Polynomial.fit
    return max(float(np.abs(fit(t, p[:, i], 3)(t) - p[:, i]).max()) for i in range(p.shape[1]))


def _rotation_data():
    R0 = POSE0["SE3"][0].as_matrix()
    RT = POSET["SE3"][0].as_matrix()
    return R0, RT, TWIST0["SE3"][:3], TWISTT["SE3"][:3]


def test_se3_cubic_of_a_product_metric_is_a_cubic_in_position_and_the_so3_cubic():
    sol = _solve("cubic", "SE3", metric=PRODUCT)
    assert sol.residual <= 1e-10
    t = np.linspace(0.0, T, 41)
    p = sol.translation(t)
    assert _cubic_fit_residual(t, p) <= 1e-10
    # and it is the Hermite cubic of the end positions and world velocities p' = R v
    R0, RT, w0, wT = _rotation_data()
    p0, pT = np.asarray(POSE0["SE3"][1]), np.asarray(POSET["SE3"][1])
    d0, dT = R0 @ TWIST0["SE3"][3:], RT @ TWISTT["SE3"][3:]
    s = t[:, None] / T
    h = ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * T * d0
         + (-2 * s**3 + 3 * s**2) * pT + (s**3 - s**2) * T * dT)
    assert np.abs(p - h).max() <= 1e-9
    rot = sasaki.solve_bvp("cubic", T, R0, RT, w0, wT, J=J_C)
    assert np.abs(sol.R(t) - rot.R(t)).max() <= 1e-10


def _euclidean_quintic(p0, d0, a0, pT, dT, aT, eps1, eps2, t):
    """The closed-form solution of the linear boundary problem
    ``p^(6) = eps2^2 p^(4) - eps1^2 p''`` with ``p, p', p''`` given at both ends, at
    ``t``: the state ``(p, .., p^(5))`` of each axis is ``expm(A t) z0`` with ``A`` the
    companion matrix, and the three unknown initial derivatives solve the end rows."""
    A = np.zeros((6, 6))
    A[np.arange(5), np.arange(1, 6)] = 1.0
    A[5, 2], A[5, 4] = -eps1**2, eps2**2
    E = scipy.linalg.expm(A * T)
    known0 = np.array([p0, d0, a0])  # (3 derivatives, 3 axes)
    rhs = np.array([pT, dT, aT]) - E[:3, :3] @ known0
    z0 = np.vstack([known0, np.linalg.solve(E[:3, 3:], rhs)])
    return np.array([(scipy.linalg.expm(A * s) @ z0)[0] for s in t])


def test_se3_quintic_in_tension_of_a_product_metric_follows_the_euclidean_law():
    """The metric ``diag(J, m I3)`` is the product of SO(3)'s ``J`` and ``m`` times the
    Euclidean metric of the position ``p``.  Along ``g = [[R, p], [0, 1]]`` the body
    twist is ``(omega, v)`` with ``p' = R v`` and the covariant acceleration's
    translation part is ``R^T p''`` (``nabla_xi xi = (J^-1 (omega x J omega), omega x
    v)`` for this metric), and ``W2``'s is ``R^T p'''``.  So the functional
    ``1/2 int eps1^2 |W0|^2 + eps2^2 |W1|^2 + |W2|^2`` is SO(3)'s plus
    ``m/2 int eps1^2 |p'|^2 + eps2^2 |p''|^2 + |p'''|^2``.  Its first variation in
    ``p`` is ``m int eps1^2 p' dp' + eps2^2 p'' dp'' + p''' dp'''``; integrating by
    parts (the variations vanish with their first two derivatives at both ends) it
    is ``m int (-eps1^2 p'' + eps2^2 p^(4) - p^(6)) dp``, so the Euler-Lagrange
    equation is ``p^(6) = eps2^2 p^(4) - eps1^2 p''``, and ``p, p', p''`` are the
    boundary data (``p'' = R W1_trans``)."""
    eps1, eps2 = TENSIONS["quintic_tension"]["eps1"], TENSIONS["quintic_tension"]["eps2"]
    sol = _solve("quintic_tension", "SE3", metric=PRODUCT)
    assert sol.residual <= 1e-10
    R0, RT, w0, wT = _rotation_data()
    t = np.linspace(0.0, T, 21)
    ref = _euclidean_quintic(
        np.asarray(POSE0["SE3"][1]), R0 @ TWIST0["SE3"][3:], R0 @ ACC0["SE3"][3:],
        np.asarray(POSET["SE3"][1]), RT @ TWISTT["SE3"][3:], RT @ ACCT["SE3"][3:],
        eps1, eps2, t)
    assert np.abs(sol.translation(t) - ref).max() <= 1e-9
    # a cubic is not the answer: the check sees the difference
    assert _cubic_fit_residual(t, ref) > 1e-4
    rot = sasaki.solve_bvp("quintic_tension", T, R0, RT, w0, wT, J=J_C, eps1=eps1, eps2=eps2,
                           W1_0=ACC0["SE3"][:3], W1_T=ACCT["SE3"][:3])
    assert np.abs(sol.R(t) - rot.R(t)).max() <= 1e-10


def _offset_metric(J, m, c):
    """``rigid_body(J, m, offset=c)`` of ``sasaki.derive.lie.metric`` in numpy: ``T^T
    diag(J, m I3) T`` with ``T (omega, v) = (omega, v + c x omega)``, the twist of the
    centre of mass at ``-c`` from the reference point (body frame)."""
    Tm = np.eye(6)
    Tm[3:, :3] = so3.hat(c)
    return Tm.T @ scipy.linalg.block_diag(J, m * np.eye(3)) @ Tm


def test_the_offset_metric_moves_the_centre_of_mass_on_the_decoupled_curve():
    c = np.array([0.3, -0.2, 0.25])
    sol = _solve("cubic", "SE3", metric=_offset_metric(J_C, MASS, c))
    assert sol.residual <= 1e-10
    t = np.linspace(0.0, T, 41)
    R, p = sol.R(t), sol.translation(t)
    centre = p - np.einsum("mij,j->mi", R, c)
    assert _cubic_fit_residual(t, centre) <= 1e-10
    assert _cubic_fit_residual(t, p) > 1e-4  # the reference point's path is no cubic
    R0, RT, w0, wT = _rotation_data()
    rot = sasaki.solve_bvp("cubic", T, R0, RT, w0, wT, J=J_C)
    assert np.abs(R - rot.R(t)).max() <= 1e-10


def test_an_anisotropic_added_mass_couples_the_position():
    sol = _solve("cubic", "SE3", metric=KIRCHHOFF)
    assert sol.residual <= 1e-10
    t = np.linspace(0.0, T, 41)
    assert _cubic_fit_residual(t, sol.translation(t)) > 1e-4


@pytest.mark.parametrize("group", ["SE3", "SE2"])
def test_geodesic_conserves_spatial_momentum_and_is_the_reference_flow(group):
    sol = _solve("geodesic", group)
    assert sol.residual <= 1e-10
    G, I = GROUPS[group], METRIC[group]  # noqa: E741
    t = np.linspace(0.0, T, 21)
    g, xi = sol.pose(t), sol.twist(t)
    mu = np.einsum("mji,jk,mk->mi", G.adjoint(G.inverse(g)), I, xi)  # Ad_{g^-1}^T I xi
    assert np.abs(mu - mu[0]).max() <= 1e-9 * max(1.0, float(np.abs(mu).max()))
    ref = lie_flow.integrate_geodesic(G, I, sol.pose(0.0), sol.twist(0.0), T, 1000)
    assert np.abs(ref.g[-1] - _pose(group, POSET[group])).max() <= 1e-8
    assert np.abs(ref.xi[-1] - sol.twist(T)).max() <= 1e-8


BAD = [
    ("R0", np.diag([1.0, 1.0, 1.0, 2.0]), "last row"),
    ("R0", np.diag([1.0, 2.0, 1.0, 1.0]), "rotation block"),
    ("R0", (np.eye(3), [1.0, 2.0]), "translation"),
    ("R0", np.eye(3), "(4, 4)"),
    ("metric", -np.eye(6), "positive definite"),
    ("metric", np.eye(3), "6x6"),
    ("metric", np.ones((6, 6)) + np.triu(np.ones((6, 6))), "symmetric"),
]


@pytest.mark.parametrize("where,value,words", BAD, ids=[w for _, _, w in BAD])
def test_bad_poses_and_metrics_are_one_line_input_errors(where, value, words):
    kw = {"metric": KIRCHHOFF}
    pose0 = POSE0["SE3"]
    if where == "metric":
        kw["metric"] = value
    else:
        pose0 = value
    with pytest.raises(InputError) as e:
        sasaki.solve_bvp("cubic", T, pose0, POSET["SE3"], group="SE3", **kw)
    msg = str(e.value)
    assert "\n" not in msg and words in msg and where in msg


def test_the_metric_and_the_group_are_asked_for_once():
    with pytest.raises(InputError, match="metric"):
        sasaki.solve_bvp("cubic", T, POSE0["SE3"], POSET["SE3"], group="SE3")
    with pytest.raises(InputError, match="J= is the SO"):
        sasaki.solve_bvp("cubic", T, POSE0["SE3"], POSET["SE3"], group="SE3", J=J_C)
    with pytest.raises(InputError, match="not both"):
        sasaki.solve_bvp("cubic", T, np.eye(3), [0.1, 0.2, 0.3], J=J_C, metric=J_C)
    with pytest.raises(ValueError, match="group must be one of"):
        sasaki.solve_bvp("cubic", T, np.eye(3), [0.1, 0.2, 0.3], J=J_C, group="SE4")
    with pytest.raises(InputError, match="geodesic"):
        sasaki.solve_bvp("geodesic", T, POSE0["SE2"], POSET["SE2"], group="SE2",
                         metric=SE2_METRIC, Omega0=[0.0, 0.1, 0.0])
    # metric= on SO(3) is J=
    a = sasaki.solve_bvp("cubic", T, np.eye(3), [0.1, 0.2, 0.3], metric=J_C)
    b = sasaki.solve_bvp("cubic", T, np.eye(3), [0.1, 0.2, 0.3], J=J_C)
    assert np.array_equal(a.y0, b.y0)


def test_the_group_comes_from_the_system_too():
    from sasaki.dynamics import load_system

    system = load_system("se3_geodesic", backend=BACKEND)
    sol = sasaki.solve_bvp("geodesic", T, POSE0["SE3"], POSET["SE3"], metric=KIRCHHOFF,
                           system=system)
    assert sol.group == "SE3" and sol.residual <= 1e-10
    by_object = sasaki.solve_bvp("geodesic", T, POSE0["SE3"], POSET["SE3"], metric=KIRCHHOFF,
                                 group=SE3(), backend=BACKEND)
    assert by_object.group == "SE3" and np.array_equal(by_object.y0, sol.y0)
    with pytest.raises(InputError, match="se3_geodesic.*is on SE3"):
        sasaki.solve_bvp("geodesic", T, POSE0["SE2"], POSET["SE2"], metric=SE2_METRIC,
                         system=system, group="SE2")


def test_a_group_solution_file_reads_back_on_its_group(tmp_path):
    sol = _solve("cubic", "SE2")
    back = sasaki.BVPSolution.load(sol.save(tmp_path / "se2"), backend=BACKEND)
    assert back.group == "SE2" and back.system_name == "se2_cubic"
    t = np.linspace(0.0, T, 7)
    assert np.array_equal(back.pose(t), sol.pose(t))
    assert np.array_equal(back.params["I"], sol.params["I"])


def test_the_direct_rung_runs_on_se2_once_with_its_optimum_in_the_record():
    from sasaki.bvp.ladder import Direct, walk
    from sasaki.bvp.level import Context, Options
    from sasaki.bvp.problems import get_problem
    from sasaki.bvp.rung import Rung
    from sasaki.dynamics import load_system

    spec, system = get_problem("cubic", "SE2"), load_system("se2_cubic", backend=BACKEND)
    params = {"I": SE2_METRIC}
    data = (T, _pose("SE2", POSE0["SE2"]), _pose("SE2", POSET["SE2"]), TWIST0["SE2"],
            TWISTT["SE2"], None, None)
    opts = Options(tol=1e-10, step_tol=1e-12, max_iter=40, coarse_tol=1e-6, int_tol=1e-10,
                   steps=None, method="rk8", steps_per_unit=0.25)
    ctx = Context(spec, params, system, system.bind(**params), data, opts)
    records = []
    # the early and the late place of the rung in the ladder: one applies to any data
    res = walk(ctx, (Direct(early=True), Direct(early=False)), Rung.at(ctx, 1), records)
    assert res is not None and res.ok
    assert [r.stage.value for r in records] == ["direct"]
    assert records[0].ok and records[0].note.startswith("optimum cost "), records[0]


@pytest.mark.parametrize("group", ["SE3", "SE2"])
@pytest.mark.parametrize("k", [1, -1, 2])
def test_a_lifted_guess_ends_at_the_same_pose_one_turn_further(group, k):
    from sasaki.bvp.instance import Instance
    from sasaki.bvp.problems import get_problem

    spec = get_problem("cubic", group)
    g0, gT = _pose(group, POSE0[group]), _pose(group, POSET[group])
    inst = Instance(spec, T, g0, gT, TWIST0[group], TWISTT[group], None, None)
    new, sign = inst.lifted(k)
    G, r = GROUPS[group], 3 if group == "SE3" else 1
    assert np.abs(G.compose(g0, G.exp(new.X)) - gT).max() <= 1e-12
    assert abs(np.linalg.norm(new.X[:r] - inst.X[:r]) - 2 * np.pi * abs(k)) <= 1e-12
    assert sign in (1.0, -1.0)


@pytest.mark.parametrize("group", ["SE3", "SE2"])
def test_the_flat_guess_of_the_geodesic_is_the_one_parameter_subgroup(group):
    """``x'' = 0`` with ``x(0) = 0``, ``x(T) = X``: ``x = t X / T``, whose twist ``J_r(x)
    x' = X / T`` is constant (``J_r(s X) X = X``)."""
    from sasaki.bvp.flat import euclidean_guess
    from sasaki.bvp.problems import get_problem

    spec = get_problem("geodesic", group)
    G = GROUPS[group]
    X = G.log(G.between(_pose(group, POSE0[group]), _pose(group, POSET[group])))
    d = spec.dim
    x, jets = euclidean_guess(spec, {}, T, X, np.zeros(d), np.zeros(d), {}, {},
                              np.linspace(0.0, T, 5))
    assert jets.shape == (5, 1, d)
    assert np.abs(x[-1] - X).max() <= 1e-15 * max(1.0, float(np.abs(X).max())) * 4
    assert np.abs(jets[:, 0] - X / T).max() <= 1e-14


def _se3_data(problem):
    """The validated data tuple ``(T, g0, gT, xi0, xiT, W1_0, W1_T)`` of this module's
    SE(3) problem."""
    geo = problem == "geodesic"
    w1 = problem == "quintic_tension"
    return (T, _pose("SE3", POSE0["SE3"]), _pose("SE3", POSET["SE3"]),
            np.zeros(6) if geo else TWIST0["SE3"], np.zeros(6) if geo else TWISTT["SE3"],
            ACC0["SE3"] if w1 else None, ACCT["SE3"] if w1 else None)


@pytest.mark.parametrize("problem", GROUP_PROBLEMS)
def test_the_product_guess_is_an_exact_solution_on_a_product_metric(problem):
    """On ``diag(J, m I3)`` the product curve (the SO(3) solve of the rotation and the
    Euclidean closed form of the position) meets the data and is a trajectory of the
    SE(3) system: integrated from its own start state by another integrator it stays
    on itself to 1e-9."""
    from sasaki.bvp.budget import TimeBudget
    from sasaki.bvp.problems import get_problem
    from sasaki.bvp.product import product_curve

    spec = get_problem(problem, "SE3")
    params = {"I": PRODUCT, **TENSIONS.get(problem, {})}
    data = _se3_data(problem)
    curve = product_curve(spec, params, data, TimeBudget(np.inf), sasaki.solve_bvp)
    t = np.linspace(0.0, T, 5)
    Y = curve(t)
    G = SE3()
    assert np.abs(G.element(Y[0]) - data[1]).max() <= 1e-12
    assert np.abs(G.element(Y[-1]) - data[2]).max() <= 1e-9
    W = Y[:, 16:].reshape(len(t), -1, 6)
    if problem != "geodesic":
        assert np.abs(W[0, 0] - data[3]).max() <= 1e-9
        assert np.abs(W[-1, 0] - data[4]).max() <= 1e-9
    if problem == "quintic_tension":
        assert np.abs(W[0, 1] - data[5]).max() <= 1e-9
        assert np.abs(W[-1, 1] - data[6]).max() <= 1e-9
    name = spec.system
    p = {"I": PRODUCT, "Iinv": np.linalg.inv(PRODUCT), **TENSIONS.get(problem, {})}
    for i in range(1, len(t)):
        tr = sasaki.integrate(name, Y[0], t[i], n_steps=400, method="rk8", backend=BACKEND,
                              **p)
        assert np.abs(tr.y1 - Y[i]).max() <= 1e-8, (problem, i)


@pytest.mark.parametrize("problem", ["geodesic", "cubic", "cubic_tension",
                                     "natural_quintic_tension"])
def test_newton_from_the_product_guess_converges_at_once_on_a_product_metric(problem):
    """From the product guess the first ladder step converges, in at most 2 Newton
    iterations over its coarse and final levels (from the flat screw-motion guess these
    data took 4 or 5)."""
    sol = _solve(problem, "SE3", metric=PRODUCT)
    assert sol.residual <= 1e-10
    assert [r.stage.value for r in sol.stages] == ["newton"]
    assert sol.iterations <= 2


#: pose pairs of benchmarks/bench_se3.py (Kirchhoff metric, T = 1 s) on which Newton
#: from the flat screw-motion guess failed and the ladder needed the direct rung and the
#: continuation from the free motion
BENCH_PAIRS = (9, 13, 24)


@pytest.mark.parametrize("index", BENCH_PAIRS)
def test_bench_geodesics_solve_at_the_first_newton_from_the_product_guess(index):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import bench_se3

    I, L = bench_se3.kirchhoff()  # noqa: E741
    g0, g1 = bench_se3.pose_pairs(index + 1, L)[index]
    sol = sasaki.solve_bvp("geodesic", 1.0, g0, g1, group="SE3", metric=I, backend=BACKEND)
    assert sol.residual <= 1e-10
    assert [(r.stage.value, r.ok) for r in sol.stages] == [("newton", True)]
    # an independent re-integration of the start twist: RKMK4 of the Euler-Poincare flow
    xi = sol.twist(np.array([0.0]))[0]
    end = lie_flow.integrate_geodesic(SE3(), I, g0, xi, 1.0, 4000).g[-1]
    assert np.abs(end - g1).max() <= 1e-6
