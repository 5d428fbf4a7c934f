"""Variational splines: anchors, stationarity, minimality, the band Jacobian,
bad input.

Independent routes: the two-point BVP solver (a spline with two waypoints is
one), the BVP's own curve resampled as waypoints, the cost of varied curves
computed from their attitudes alone (tests/_bvp_helpers.functional_along:
spectral derivatives per panel, the paper's connection, no generated code),
finite differences of the residual, and scipy's RotationSpline.
"""
from __future__ import annotations

import warnings
import zlib

import _bvp_helpers as H
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, RotationSpline

from sasaki import so3, solve_bvp
from sasaki.bvp.problems import get_problem
from sasaki.scenario import PAPER as PAPER_SCENARIO
from sasaki.spline import SplineWarning, load_spline, solve_spline
from sasaki.spline.conditions import SPLINE_PROBLEMS, knot_maps
from sasaki.spline.newton import Segments

PAPER = PAPER_SCENARIO.bvp_data()
J = np.asarray(PAPER["J"], float)
EPS = {"cubic": {}, "cubic_tension": {"eps": 0.8}, "quintic_tension": H.PAPER_EPS,
       "natural_quintic_tension": H.PAPER_EPS}


def _waypoints(rng, N, step=0.5, dt=(0.6, 1.4)):
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(*dt, N))])
    R = [so3.exp(rng.normal(size=3) * 0.5)]
    for _ in range(N):
        R.append(R[-1] @ so3.exp(rng.normal(size=3) * step))
    return t, np.array(R)


def _weights(problem):
    return get_problem(problem).cost_weights({k: v for k, v in EPS[problem].items()})


@pytest.mark.parametrize("problem", sorted(SPLINE_PROBLEMS))
def test_two_waypoints_are_the_two_point_problem(problem):
    """The issue's anchor: equal to 1e-10.  Both solves at tol = int_tol = 1e-12, so
    that each is within ~1e-12 of the exact curve and the bound tests the spline's
    end conditions, not two stopping points (at tol 1e-10 the spline's W4, of size
    ~40 here, stopped 1.4e-10 from the BVP's)."""
    kw = dict(EPS[problem])
    extra = ({"W1_0": [0.3, -0.2, 0.1], "W1_T": [-0.1, 0.4, 0.2]}
             if problem == "quintic_tension" else {})
    b = solve_bvp(problem, **PAPER, **kw, **extra, tol=1e-12, int_tol=1e-12)
    s = solve_spline(problem, [0.0, PAPER["T"]], [PAPER["R0"], PAPER["RT"]], J=J,
                     Omega0=PAPER["Omega0"], OmegaT=PAPER["OmegaT"], tol=1e-12, int_tol=1e-12,
                     **kw, **extra)
    t = np.linspace(0.0, PAPER["T"], 41)
    assert np.abs(s(t) - b(t)).max() <= 1e-10
    assert abs(s.cost - b.cost) <= 1e-10 * b.cost


@pytest.fixture(scope="module")
def quintic_bvp():
    return solve_bvp("quintic_tension", **PAPER, **H.PAPER_EPS, W1_0=[0.3, -0.2, 0.1],
                     W1_T=[-0.1, 0.4, 0.2], int_tol=1e-12)


@pytest.mark.parametrize("with_velocities", [False, True])
def test_waypoints_sampled_from_a_solution_reproduce_it(quintic_bvp, with_velocities):
    """The BVP curve is smooth and meets every knot condition, so it is the spline
    through its own samples.  Tolerances per jet: Newton stops at |F| <= 1e-12 on
    rows that weigh W_k through ~h^k/k! over segments of h = 0.4 s, so the top jets
    are resolved to ~1e-12 k! / h^k: 1e-9 for W3, 1e-8 for W4 (measured 4e-9)."""
    b = quintic_bvp
    tk = np.linspace(0.0, b.T, 6)
    kw = {"velocities": b.field("W0", tk)} if with_velocities else {
        "Omega0": b.field("W0", 0.0), "OmegaT": b.field("W0", b.T)}
    s = solve_spline("quintic_tension", tk, b.R(tk), J=J, W1_0=b.field("W1", 0.0),
                     W1_T=b.field("W1", b.T), tol=1e-12, int_tol=1e-12, **H.PAPER_EPS, **kw)
    t = np.linspace(0.0, b.T, 57)
    d = np.abs(s(t) - b(t))
    assert d[:, :9].max() <= 1e-10 and d[:, 9:18].max() <= 1e-9
    assert d[:, 18:21].max() <= 1e-8 and d[:, 21:24].max() <= 1e-7
    assert abs(s.cost - b.cost) <= 1e-10 * b.cost


# ---------------------------------------------------------------------------
# Stationarity and minimality under variations that keep the waypoints
# ---------------------------------------------------------------------------
CASES = {  # (problem, end velocities given?, interior velocity knots)
    "cubic": ("cubic", True, ()),
    "cubic natural ends": ("cubic", False, ()),
    "cubic_tension": ("cubic_tension", True, ()),
    "cubic velocity knot": ("cubic", True, (2,)),
    "quintic_tension": ("quintic_tension", True, ()),
    "natural_quintic_tension": ("natural_quintic_tension", True, ()),
    "quintic free ends": ("natural_quintic_tension", False, ()),
    "quintic velocity knot": ("natural_quintic_tension", True, (1,)),
}


def _case_solution(name):
    problem, ends, vknots = CASES[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # hash() is salted per process
    t, R = _waypoints(rng, 4, step=0.6)
    kw = dict(EPS[problem])
    if ends:
        kw.update(Omega0=rng.normal(size=3) * 0.4, OmegaT=rng.normal(size=3) * 0.4)
    if vknots:
        kw["velocities"] = {i: rng.normal(size=3) * 0.5 for i in vknots}
    return solve_spline(problem, t, R, J=J, **kw), problem, ends, vknots


def _variation(sol, c, ends_fixed, vknots, extra_end):
    """eta(t) = phi(t) c: zero at every knot, with zero derivative at the knots whose
    velocity is given (and zero second derivative at ends whose W1 is given)."""
    k = sol.knots
    mult = np.ones(len(k))
    if ends_fixed:
        mult[[0, -1]] = 2 + extra_end
    for i in vknots:
        mult[i] = 2
    scale = np.prod([(k[-1] - k[0]) ** m for m in mult]) ** (1.0 / len(k))
    c = np.asarray(c, float)

    def f(t):
        t = np.asarray(t, float)
        phi = np.ones_like(t)
        dphi = np.zeros_like(t)
        for ti, m in zip(k, mult):
            # d/dt prod (t - ti)^m = phi * sum m / (t - ti), written without division
            dphi = dphi * (t - ti) ** m + phi * m * (t - ti) ** (m - 1)
            phi = phi * (t - ti) ** m
        return (phi / scale)[:, None] * c, (dphi / scale)[:, None] * c

    return f


def _stationarity(name, minimal=True) -> float:
    """max over three directions of |dG/ds| at the spline / |dG/ds| at another curve."""
    sol, problem, ends, vknots = _case_solution(name)
    w = _weights(problem)
    f = H.sol_eval(sol)
    extra = 1 if problem == "quintic_tension" else 0

    def G(eta, s, base=f):
        return H.functional_along(base, sol.T, J, w, eta, s, panels=4, edges=sol.knots)

    def dG(eta, base=f):
        h = 1e-3
        return (8 * (G(eta, h, base) - G(eta, -h, base))
                - (G(eta, 2 * h, base) - G(eta, -2 * h, base))) / (12 * h)

    off = _variation(sol, [0.4, -0.3, 0.5], ends, vknots, extra)

    def other(t):
        R, Om = f(t)
        e, de = off(t)
        E = so3.exp(e)
        return R @ E, (np.einsum("mji,mj->mi", E, Om)
                       + np.einsum("mij,mj->mi", so3.right_jacobian(e), de))

    base = G(None, 0.0)
    assert abs(base - sol.cost) <= 1e-9 * max(1.0, base)
    worst = 0.0
    for c in ([1.0, 0.0, 0.0], [0.2, 0.7, -0.4], [-0.5, 0.1, 0.9]):
        eta = _variation(sol, c, ends, vknots, extra)
        worst = max(worst, abs(dG(eta)) / abs(dG(eta, other)))
        for s in (-0.05, 0.05):
            assert not minimal or G(eta, s) > base
    if minimal:  # random admissible perturbations: phi(t) times a random quadratic
        rng = np.random.default_rng(len(name))
        phi = _variation(sol, [1.0, 1.0, 1.0], ends, vknots, extra)
        for _ in range(3):
            C = rng.normal(size=(3, 3)) * 0.05 / sol.T ** np.arange(3)[:, None]

            def eta(t, C=C):
                e, de = phi(t)  # smooth: the perturbed curve stays in the spline's class
                p = np.polynomial.polynomial.polyval(t, C).T
                dp = np.polynomial.polynomial.polyval(t, C[1:] * np.arange(1, 3)[:, None]).T
                return e * p, de * p + e * dp

            assert G(eta, 1.0) > base
    return worst


@pytest.mark.parametrize("name", sorted(CASES))
def test_stationary_and_minimal_under_admissible_variations(name):
    """dG/ds = 0 at s = 0 along curves R(t) exp(s eta(t)) through the same waypoints,
    eta free (nonzero eta') at attitude-only knots and at free ends: this tests the
    derived knot and natural-end conditions, not only the Euler-Lagrange equations
    on each segment.  Reference: the same derivative at a curve that is not the
    spline (bound 1e-6 of it, as the BVP's test).  And the cost grows both ways."""
    assert _stationarity(name) <= 1e-6


@pytest.mark.parametrize("name, corrupt", [
    ("natural_quintic_tension", ("quintic_tension", "attitude_knot",
                         {"continuous": ["W0", "W1", "W2", "W4"], "jumps": ["W3"]})),
    ("cubic natural ends", ("cubic_tension", "natural_end",
                            {"velocity_free": {"W2": {}}, "velocity_given": {}})),
])
def test_wrong_knot_conditions_are_caught(monkeypatch, name, corrupt):
    """The stationarity test has teeth: with a knot or end condition other than the
    derived one the solver still converges, to a curve that is not stationary."""
    import copy

    from sasaki.spline import conditions

    bad = copy.deepcopy(conditions.knot_conditions())
    f, key, value = corrupt
    bad[f][key] = value
    monkeypatch.setattr(conditions, "knot_conditions", lambda group="SO3": bad)
    assert _stationarity(name, minimal=False) >= 1e-3


def test_knot_jets_continuous_and_top_jet_jumps():
    """At attitude-only knots W0..W_(2k-3) are continuous (derived) and the top jet
    jumps (a nonzero jump: otherwise the spline would be one smooth curve)."""
    rng = np.random.default_rng(5)
    t, R = _waypoints(rng, 5, step=0.7)
    for problem, top in (("cubic", 2), ("natural_quintic_tension", 4)):
        s = solve_spline(problem, t, R, J=J, Omega0=np.zeros(3), OmegaT=np.zeros(3),
                         **EPS[problem])
        jumps = np.abs(s.jumps)  # (N - 1, m, 3)
        assert jumps[:, :top].max() <= 1e-9
        assert jumps[:, top].max(axis=1).min() >= 1e-3


def test_band_jacobian_matches_finite_differences():
    rng = np.random.default_rng(3)
    t, R = _waypoints(rng, 4)
    prob = SPLINE_PROBLEMS["natural_quintic_tension"]
    from sasaki.dynamics import load_system

    bound = load_system("quintic_tension").bind(J=J, **H.PAPER_EPS)
    vel = np.full((5, 3), np.nan)
    vel[0], vel[2] = [0.1, 0.2, 0.0], [0.3, -0.1, 0.2]  # a velocity knot among them
    maps = knot_maps(prob, dict(H.PAPER_EPS), vel, {"W1_0": np.zeros(3), "W1_T": np.zeros(3)})
    seg = Segments(bound, t, R, maps, 5, np.full(4, 6))
    z = rng.normal(size=seg.nz) * 0.3
    F, B, _ = seg.residual(z, jac=True)
    dense = np.zeros((seg.nz, seg.nz))
    kl, ku = B.kl, B.ku
    for j in range(seg.nz):
        for i in range(max(0, j - ku), min(seg.nz, j + kl + 1)):
            dense[i, j] = B.ab[kl + ku + i - j, j]
    fd = np.empty_like(dense)
    h = 1e-6
    for j in range(seg.nz):
        e = np.zeros(seg.nz)
        e[j] = h
        fd[:, j] = (seg.residual(z + e)[0] - seg.residual(z - e)[0]) / (2 * h)
    # central differences: truncation ~h^2 |F'''| and rounding ~1e-16 |F| / h
    assert np.abs(dense - fd).max() <= 1e-7 * max(1.0, np.abs(fd).max())


def test_cubic_is_no_costlier_than_rotation_spline():
    """For J = I, scipy's RotationSpline (C2 cubic in rotation-vector coordinates)
    through the same attitudes and times, with our end velocities set to its own:
    the Riemannian cubic is the minimiser of 1/2 int |nabla_t qdot|^2 over such
    curves, so its cost is no larger (the ratio is reported in the README)."""
    rng = np.random.default_rng(11)
    I3 = np.eye(3)
    ratios = []
    for _ in range(4):
        t, R = _waypoints(rng, 6, step=0.8)
        rs = RotationSpline(t, Rotation.from_matrix(R))

        def rs_eval(tt, rs=rs):
            return rs(tt).as_matrix(), rs(tt, 1)

        c_rs = H.functional_along(rs_eval, t[-1], I3, (0.0, 1.0, 0.0), panels=4, edges=t)
        s = solve_spline("cubic", t, R, J=I3, Omega0=rs(t[0], 1), OmegaT=rs(t[-1], 1))
        assert s.cost <= c_rs * (1 + 1e-9)
        ratios.append(s.cost / c_rs)
    assert max(ratios) < 1.0  # strictly better on every set: RotationSpline is not the minimiser


def test_save_load_roundtrip(tmp_path):
    rng = np.random.default_rng(2)
    t, R = _waypoints(rng, 3)
    s = solve_spline("natural_quintic_tension", t, R, J=J, Omega0=np.zeros(3),
                     OmegaT=np.zeros(3), **H.PAPER_EPS)
    p = s.save(tmp_path / "spline")
    s2 = load_spline(p)
    tt = np.linspace(0, t[-1], 23)
    assert np.array_equal(s2(tt), s(tt)) and s2.cost == s.cost
    assert np.array_equal(s2.knots, s.knots) and np.array_equal(s2.jumps, s.jumps)


def test_rotation_forms_and_half_turn_warning():
    rng = np.random.default_rng(4)
    t, R = _waypoints(rng, 3)
    a = solve_spline("cubic", t, R, J=J)
    b = solve_spline("cubic", t, Rotation.from_matrix(R), J=J)
    c = solve_spline("cubic", t, so3.log(R), J=J)
    assert abs(a.cost - b.cost) <= 1e-12 * a.cost and abs(a.cost - c.cost) <= 1e-9 * a.cost
    R2 = np.array([np.eye(3), so3.exp([0.0, 0.0, np.pi - 0.01]), so3.exp([0.0, 0.0, 0.2])])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        solve_spline("cubic", [0.0, 2.0, 3.0], R2, J=J, Omega0=np.zeros(3),
                     OmegaT=np.zeros(3))
    assert any(issubclass(r.category, SplineWarning) and "waypoints 0 and 1" in str(r.message)
               for r in rec)


BAD = [
    (dict(times=[0.0, 1.0, 1.0]), r"times\[2\] = 1.0 <= times\[1\]"),
    (dict(times=[0.0, 2.0, 1.0]), r"times\[2\]"),
    (dict(times=[0.0]), "at least 2"),
    (dict(times=[0.0, np.nan, 2.0]), r"times\[1\] must be finite"),
    (dict(times=[0.0, 1.0]), "2 knot times"),
    (dict(rotations="bad"), "rotations"),
    (dict(velocities=np.zeros((2, 3))), r"velocities must have shape \(3, 3\)"),
    (dict(velocities={5: [0, 0, 0]}), "not a knot index"),
    (dict(velocities={1: [0, 0]}), r"velocities\[1\]"),
    (dict(Omega0=[0, 0, np.inf]), "Omega0"),
    (dict(eps1=0.5), "eps1 is not a parameter of the cubic"),
    (dict(J=-np.eye(3)), "J"),
    (dict(problem="quartic"), "problem must be one of"),
    (dict(rotations=np.zeros((3, 4))), "rotations"),
]


def test_optimal_times_refuse_a_non_positive_duration():
    R = np.array([np.eye(3), so3.exp([0.3, 0, 0]), so3.exp([0.3, 0.2, 0])])
    from sasaki.spline import optimal_times

    for T in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="T"):
            optimal_times("cubic", R, T)


@pytest.mark.parametrize("change, match", BAD)
def test_bad_input_named(change, match):
    R = np.array([np.eye(3), so3.exp([0.3, 0, 0]), so3.exp([0.3, 0.2, 0])])
    R_bad = R.copy()
    R_bad[1] *= 2.0
    kw = dict(problem="cubic", times=[0.0, 1.0, 2.0], rotations=R, J=np.eye(3))
    kw.update(change)
    with pytest.raises(ValueError, match=match):
        solve_spline(**kw)
    with pytest.raises(ValueError, match=r"rotations\[1\]"):
        solve_spline("cubic", [0.0, 1.0, 2.0], R_bad)


def test_optimal_times_lower_the_cost_and_are_stationary():
    """Knot times for a given duration: the cost drops below uniform times', and the
    optimum is stationary: moving any interior knot by +-1e-3 s (an independent
    probe, not the optimiser's softmax coordinates) raises the cost."""
    from sasaki.spline import optimal_times

    rng = np.random.default_rng(7)
    R = [so3.exp(rng.normal(size=3) * 0.5)]
    for _ in range(4):
        R.append(R[-1] @ so3.exp(rng.normal(size=3) * 0.6))
    kw = dict(J=J, Omega0=np.zeros(3), OmegaT=np.zeros(3))
    sol, info = optimal_times("cubic", np.array(R), 5.0, **kw)
    assert info["stopped"] == "" and info["reduction"] > 0.05
    assert sol.knots[0] == 0.0 and abs(sol.knots[-1] - 5.0) <= 1e-12
    uniform = solve_spline("cubic", np.linspace(0, 5.0, 5), np.array(R), **kw)
    assert abs(info["uniform_cost"] - uniform.cost) <= 1e-10 * uniform.cost
    for i in range(1, 4):
        for d in (-1e-3, 1e-3):
            t = sol.knots.copy()
            t[i] += d
            assert solve_spline("cubic", t, np.array(R), tol=1e-12, **kw).cost > sol.cost
