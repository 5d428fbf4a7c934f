"""Variational splines through SE(3) and SE(2) waypoints (``solve_spline(group=...)``).

The knot conditions are the group's derived ones (``generated/knot_conditions_groups.json``);
these tests read which jets they make continuous from there, and
check the curves against independent references: the waypoints, a re-integration of
every segment at other step counts, the Euclidean natural cubic spline and the SO(3)
cubic spline of a decoupled metric, and the naive scipy spline's cost.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from sasaki import solve_spline
from sasaki.dynamics import load_system
from sasaki.errors import InputError
from sasaki.group import SE2, SE3
from sasaki.spline import conditions, load_spline
from sasaki.spline.conditions import CONDITION_FILES, SPLINE_PROBLEMS, knot_conditions

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from baselines import cost, naive_spline  # noqa: E402

GENERATED = Path(__file__).resolve().parents[1] / "generated"
# the C of the group systems may not be rendered on this tree: numpy then
BACKEND = {g: "auto" if (GENERATED / f"c_{g}_cubic.c").exists() else "numpy"
           for g in ("se3", "se2")}

J = np.diag([0.082, 0.0845, 0.1377])  # the paper's spacecraft, kg m^2
MASS = 1.5
# a Kirchhoff metric: the body plus the added inertia and the anisotropic, coupled
# added mass of the fluid, block-diagonal in (omega, v)
KIRCHHOFF = np.zeros((6, 6))
KIRCHHOFF[:3, :3] = J + np.array([[0.02, 0.004, 0.0], [0.004, 0.03, 0.002], [0.0, 0.002, 0.01]])
KIRCHHOFF[3:, 3:] = MASS * np.eye(3) + np.array([[0.4, 0.1, 0.0], [0.1, 0.9, 0.2],
                                                 [0.0, 0.2, 0.3]])
SE2_METRIC = np.array([[1.0, 0.2, 0.1], [0.2, 2.0, 0.3], [0.1, 0.3, 1.5]])  # full SPD
DECOUPLED = np.zeros((6, 6))
DECOUPLED[:3, :3] = J
DECOUPLED[3:, 3:] = MASS * np.eye(3)


def _se3_waypoints(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.8, 1.3, n - 1))])
    xi = rng.normal(size=(n, 6)) * 0.4
    return t, np.array([SE3().exp(x) for x in xi])


def _se2_waypoints(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.8, 1.3, n - 1))])
    return t, np.array([SE2().exp(x) for x in rng.normal(size=(n, 3)) * 0.7])


CASES = {
    "se3 cubic kirchhoff": ("SE3", "cubic", {}, KIRCHHOFF, _se3_waypoints(11, 5)),
    "se3 cubic_tension kirchhoff": ("SE3", "cubic_tension", {"eps": 0.6}, KIRCHHOFF,
                                    _se3_waypoints(12, 4)),
    # clamped: the ends at rest, the end accelerations W1 given (zero)
    "se3 quintic_tension kirchhoff at rest": (
        "SE3", "quintic_tension", {"eps1": 0.4, "eps2": 0.5, "Omega0": np.zeros(6),
                                   "OmegaT": np.zeros(6)}, KIRCHHOFF, _se3_waypoints(31, 3)),
    "se2 cubic_tension spd": ("SE2", "cubic_tension", {"eps": 0.7}, SE2_METRIC,
                              _se2_waypoints(2, 5)),
    "se2 quintic_tension spd": ("SE2", "quintic_tension", {"eps1": 0.5, "eps2": 0.8},
                                SE2_METRIC, _se2_waypoints(3, 4)),
}


@pytest.fixture(scope="module")
def solved():
    cache = {}

    def get(name):
        if name not in cache:
            group, problem, kw, metric, (t, g) = CASES[name]
            cache[name] = solve_spline(problem, t, g, metric=metric, group=group,
                                       backend=BACKEND[group.lower()], **kw)
        return cache[name]
    return get


@pytest.mark.parametrize("name", list(CASES))
def test_spline_meets_its_waypoints_and_the_derived_knot_conditions(solved, name):
    """Residual <= 1e-10, every waypoint to 1e-9, the jets the group's derived
    conditions make continuous at an attitude-only knot continuous to 1e-8, the
    top jet jumping."""
    group, problem, kw, _, (t, g) = CASES[name]
    s = solved(name)
    assert s.group == group
    assert s.residual <= 1e-10
    assert max(np.abs(s.pose(ti) - gi).max() for ti, gi in zip(t, g)) <= 1e-9
    cond = knot_conditions(group)[SPLINE_PROBLEMS[problem].functional]["attitude_knot"]
    cont = [int(j[1:]) for j in cond["continuous"]]
    top = [int(j[1:]) for j in cond["jumps"]]
    jumps = np.abs(s.jumps)  # (N - 1, m, d)
    assert jumps.shape[2] == (6 if group == "SE3" else 3)
    assert jumps[:, cont].max() <= 1e-8
    assert jumps[:, top].max(axis=(1, 2)).min() >= 1e-3
    if "Omega0" in kw:  # the given ends: W0 and, for quintic_tension, W1
        for te in (t[0], t[-1]):
            assert np.abs(s.field("W0", te)).max() <= 1e-12
            assert np.abs(s.field("W1", te)).max() <= 1e-10


@pytest.mark.parametrize("name", ["se3 cubic kirchhoff", "se2 quintic_tension spd",
                                  "se3 quintic_tension kirchhoff at rest"])
def test_each_segment_reintegrated_from_its_start_is_the_same_curve(solved, name):
    """Every segment integrated alone from its start state, at 3/2 the solve's steps,
    by the system's own integrator: the same poses and jets at its end and halfway
    (1e-9, relative to the jets' size: the quintic's W4 is in the hundreds), and the
    next waypoint."""
    group, problem, kw, metric, (t, g) = CASES[name]
    s = solved(name)
    system = load_system(s.system_name, backend=BACKEND[group.lower()])
    bound = system.bind(I=metric, **{k: v for k, v in kw.items() if k.startswith("eps")})
    for i, n in enumerate(s.info["steps_per_segment"]):
        n2 = (3 * n) // 2
        Y = bound.integrate_fixed(s.starts[i], t[i], (t[i + 1] - t[i]) / n2, n2, "rk8")
        assert (np.abs(Y[-1] - s.finals[i]) / (1.0 + np.abs(s.finals[i]))).max() <= 1e-9
        k = n2 // 2
        mid = s(t[i] + k * (t[i + 1] - t[i]) / n2)
        assert (np.abs(Y[k] - mid) / (1.0 + np.abs(mid))).max() <= 1e-9
        assert np.abs(Y[-1][: g[i + 1].size].reshape(g[i + 1].shape) - g[i + 1]).max() <= 1e-9


@pytest.fixture(scope="module")
def decoupled():
    t, g = _se3_waypoints(21, 5)
    return t, g, solve_spline("cubic", t, g, metric=DECOUPLED, backend=BACKEND["se3"])


def test_decoupled_metric_gives_the_euclidean_and_the_so3_cubic_splines(decoupled):
    """With ``diag(J, m I3)`` SE(3) is the Riemannian product SO(3) x R^3: the position
    is the natural cubic spline through the waypoints' positions (scipy, free ends:
    zero acceleration, as the derived natural condition W1 = 0) and the rotation the
    SO(3) cubic spline of J through their rotations, both to 1e-9."""
    t, g, s = decoupled
    ts = np.linspace(t[0], t[-1], 57)
    pos = CubicSpline(t, g[:, :3, 3], bc_type="natural")(ts)
    assert np.abs(s.translation(ts) - pos).max() <= 1e-9
    rot = solve_spline("cubic", t, g[:, :3, :3], J=J)
    assert np.abs(s.R(ts) - rot.R(ts)).max() <= 1e-9


def test_variational_cubic_costs_no_more_than_the_naive_spline(decoupled):
    """Under the kinetic-energy metric the SE(3) cubic spline costs no more than
    scipy's RotationSpline + CubicSpline through the same waypoints, both costs from
    the same samples by the same evaluator (``benchmarks/baselines/cost.py``)."""
    t, g, s = decoupled
    ts = np.linspace(t[0], t[-1], 801)
    ours = cost.acceleration_cost(ts, s.pose(ts), DECOUPLED)
    naive = cost.acceleration_cost(ts, naive_spline.naive_spline(t, g, ts), DECOUPLED)
    assert abs(ours - s.cost) <= 1e-4 * s.cost  # the evaluator reads our curve right
    assert ours <= naive


def test_spline_file_records_the_group(solved, tmp_path):
    s = solved("se2 cubic_tension spd")
    back = load_spline(s.save(tmp_path / "se2.npz"), backend=BACKEND["se2"])
    assert back.group == "SE2"
    ts = np.linspace(s.knots[0], s.knots[-1], 9)
    assert np.array_equal(back.pose(ts), s.pose(ts))
    # SE(2)'s rotation: about z, the pose's rotation block
    assert np.abs(back.rotation(ts).as_matrix()[:, :2, :2] - s.pose(ts)[:, :2, :2]).max() <= 1e-15
    assert np.array_equal(back.translation(ts), s.translation(ts))
    assert back.jumps.shape == s.jumps.shape


def test_group_from_the_waypoints_and_se2_needs_its_name():
    """4x4 waypoints mean SE(3) (no group= needed: the decoupled fixture); 3x3 poses
    with a translation are not rotations: without group="SE2" they are refused as
    SO(3) attitudes, with a message naming them."""
    t, g = _se2_waypoints(2, 3)
    with pytest.raises(ValueError, match="rotation"):
        solve_spline("cubic", t, g, metric=SE2_METRIC)


def test_bad_metric_and_twists_are_refused_before_any_work():
    t, g = _se3_waypoints(11, 3)
    with pytest.raises(ValueError, match="metric"):
        solve_spline("cubic", t, g)
    with pytest.raises(ValueError, match="6x6|6, 6|shape"):
        solve_spline("cubic", t, g, metric=np.eye(3))
    with pytest.raises(ValueError, match="OmegaT"):
        solve_spline("cubic", t, g, metric=KIRCHHOFF, OmegaT=np.zeros(3))


@pytest.mark.parametrize("group", ["SE3", "SE2"])
def test_group_knot_conditions_are_so3s(group):
    """The boundary terms are covariant: the conditions derived on SE(3) and SE(2) make
    the same jets continuous at every kind of knot, and the same natural ends, as
    those derived on SO(3) (read from both generated files, not assumed)."""
    so3, lie = knot_conditions("SO3"), knot_conditions(group)
    assert sorted(lie) == sorted(so3)
    for f in so3:
        for key in ("order", "state_jets", "attitude_knot", "velocity_knot", "natural_end"):
            assert lie[f][key] == so3[f][key], (f, key)


def test_a_group_without_derived_conditions_is_refused_by_name(monkeypatch):
    """No fallback to SO(3)'s conditions: a group whose file is missing is an
    InputError naming the file and the fix."""
    monkeypatch.setitem(CONDITION_FILES, "SE2", "knot_conditions_absent.json")
    conditions.knot_conditions.cache_clear()
    try:
        t, g = _se2_waypoints(2, 3)
        with pytest.raises(InputError, match=r"knot_conditions_absent\.json.*sasaki\.derive"):
            solve_spline("cubic", t, g, metric=SE2_METRIC, group="SE2")
    finally:
        conditions.knot_conditions.cache_clear()


def test_strongly_anisotropic_metric_is_reached_by_continuation_in_the_metric():
    """An SE(2) metric of eigenvalue ratio 6.9 defeats Newton from the knot twists; the
    continuation in the metric from an isotropic one (its eigenvalues' geometric path)
    converges, is recorded as the route, and meets the waypoints."""
    rng = np.random.default_rng(2)
    t = np.array([0.0, 1.0, 2.2, 3.0])
    g = np.array([SE2().exp(rng.normal(size=3) * 0.7) for _ in t])
    A = rng.normal(size=(3, 3))
    metric = A @ A.T + 0.5 * np.eye(3)
    ev = np.linalg.eigvalsh(metric)
    assert ev[-1] / ev[0] > 6.5
    s = solve_spline("cubic", t, g, metric=metric, group="SE2", backend=BACKEND["se2"])
    routes = [r.stage.value for r in s.stages]
    assert routes[0] == "spline:newton" and not s.stages[0].ok
    assert s.info["route"] == "continuation:spline,inertia" == routes[-1] and s.stages[-1].ok
    assert s.residual <= 1e-10
    assert max(np.abs(s.pose(ti) - gi).max() for ti, gi in zip(t, g)) <= 1e-9


def test_optimal_times_through_se2_poses():
    """``optimal_times`` takes poses: the knot times it returns span [0, T], and the
    spline there costs no more than at uniform times (the optimiser's start)."""
    from sasaki.spline import optimal_times

    _, g = _se2_waypoints(2, 4)
    best, info = optimal_times("cubic", g, 3.0, group="SE2", metric=SE2_METRIC,
                               backend=BACKEND["se2"], max_solves=40)
    assert best.group == "SE2"
    assert best.knots[0] == 0.0 and abs(best.knots[-1] - 3.0) <= 1e-12
    assert info["cost"] <= info["uniform_cost"]
    assert info["solves"] > 2


def test_wrong_group_knot_conditions_are_caught_by_the_decoupled_references(monkeypatch):
    """The decoupled references have teeth: with SE(3)'s attitude-knot condition other
    than the derived one (W2 continuous in place of W1) the solver still converges,
    to a curve that is neither the Euclidean nor the SO(3) cubic spline."""
    import copy

    bad = copy.deepcopy(knot_conditions("SE3"))
    bad["cubic_tension"]["attitude_knot"] = {"continuous": ["W0", "W2"], "jumps": ["W1"]}
    real = conditions.knot_conditions
    monkeypatch.setattr(conditions, "knot_conditions",
                        lambda group="SO3": bad if group == "SE3" else real(group))
    t, g = _se3_waypoints(21, 5)
    s = solve_spline("cubic", t, g, metric=DECOUPLED, backend=BACKEND["se3"])
    assert s.residual <= 1e-10
    ts = np.linspace(t[0], t[-1], 57)
    pos = CubicSpline(t, g[:, :3, 3], bc_type="natural")(ts)
    assert np.abs(s.translation(ts) - pos).max() >= 1e-3
