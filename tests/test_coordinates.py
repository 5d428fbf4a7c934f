"""The engine agrees with a derivation in local coordinates.

:mod:`sasaki.derive.coordinates` derives the cubic in tension (paper eq.
``cubic_in_tension_variational_principle``) and the quintic in tension (eq.
``quintic_in_tension_variational_principle``) in ZYX Euler angles, with the
Christoffel symbols of ``g = E^T J E`` and the Euler-Lagrange operator
``sum_m (-d/dt)^m dL/dx^(m)``, without the reduced engine.  These tests check
that derivation's pieces (chart, connection, jet maps, EL operator against
sympy's ``euler_equations``, the fixed-axis reduction) and then compare its
``dW_n/dt`` with the engine's first-order systems at random states for a
random full SPD inertia, to 1e-10 relative.  The minimum-command functional
(``L = 1/2 mu^T J mu``, ``mu = taudot + tau / C``, :mod:`.coordinates.command`)
is compared with the committed generated system (``load_system("min_command")``)
to 1e-11 relative (``MC_TOL``), and corrupted versions of it must fail.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp
from sympy.calculus.euler import euler_equations

from sasaki import so3
from sasaki.derive import coordinates as C
from sasaki.derive.coordinates.command import (
    body_velocity_jets,
    command_jets,
    min_command_lagrangian,
)
from sasaki.derive.coordinates.euler_chart import _Geometry, _matvec
from sasaki.derive.coordinates.jet_maps import _cross, _curve_series
from sasaki.derive.coordinates.lagrangian import _lagrangian_value

N_STATES = 24
TOL = 1e-10
EPS = {"cubic_tension": {"eps": 0.7}, "quintic_tension": {"eps1": 0.3, "eps2": 0.9}}


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _random_spd(rng: np.random.Generator) -> np.ndarray:
    """A full (non-diagonal) symmetric positive-definite inertia."""
    A = rng.normal(size=(3, 3))
    J = A @ A.T + 0.5 * np.eye(3)
    return (J + J.T) / 2


def _random_rotations(rng: np.random.Generator, n: int, min_cos: float = 0.35) -> np.ndarray:
    """Haar-random rotations, rejecting those near the chart's gimbal lock."""
    out = []
    while len(out) < n:
        q = rng.normal(size=4)
        w, x, y, z = q / np.linalg.norm(q)
        R = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        if np.hypot(R[2, 1], R[2, 2]) > min_cos:  # |cos(theta)|
            out.append(R)
    return np.array(out)


def _engine_top(system, field: str, J: np.ndarray, params: dict):
    """The engine's rhs of ``field``, lambdified, and a function of (R, W)."""
    offsets, i = {}, 0
    for f, size in system.layout:
        offsets[f] = slice(i, i + size)
        i += size
    values: dict[sp.Symbol, float] = {}
    Jinv = np.linalg.inv(J)
    for p in system.params:
        if p.name in ("J", "Jinv"):
            M = J if p.name == "J" else Jinv
            for s, v in zip(p.symbols, M.ravel()):
                if isinstance(s, sp.Symbol):
                    values[s] = v
        else:
            values[p.symbols[0]] = params[p.name]
    args = list(system.state) + list(values)
    fn = sp.lambdify(args, list(system.rhs[offsets[field]]), cse=True)
    pv = list(values.values())

    def rhs(R: np.ndarray, W: np.ndarray) -> np.ndarray:
        y = np.concatenate([R.ravel(), W.ravel()])
        return np.array(fn(*y, *pv), dtype=float)

    return rhs


def _compare_with_engine(name: str, identity: bool = False) -> float:
    from sasaki.derive.pipeline import first_order_system

    base = name.removesuffix("_tension")
    fn = C.COORDINATE_FUNCTIONALS[name]
    n = fn.top_jet
    params = EPS.get(name, {})
    rng = np.random.default_rng(20240601 + len(name) + 7 * identity)
    J = np.eye(3) if identity else _random_spd(rng)
    R = _random_rotations(rng, N_STATES)
    W = rng.normal(size=(N_STATES, n + 1, 3))

    coord = C.trivialised_top_derivative(name, J, params)(R, W)
    engine = _engine_top(first_order_system(name, identity), f"W{n}", J, params)
    errs = []
    for s in range(N_STATES):
        e = engine(R[s], W[s])
        errs.append(np.linalg.norm(coord[s] - e) / np.linalg.norm(e))
    worst = int(np.argmax(errs))
    assert errs[worst] < TOL, (
        f"{name} ({base}): coordinate derivation and engine differ, rel. error "
        f"{errs[worst]:.3e} at R={R[worst].tolist()}, W={W[worst].tolist()}, J={J.tolist()}"
    )
    return max(errs)


# ---------------------------------------------------------------------------
# the coordinate derivation itself
# ---------------------------------------------------------------------------


def test_chart_E_is_body_velocity(rng):
    """``R(x)^T dR/dt = hat(E(x) x')`` along random curves (Taylor arithmetic)."""
    S = 6
    xj = rng.normal(size=(S, 4, 3))
    xj[:, 0, 1] *= 0.5
    geo = _Geometry(np.eye(3), "float64")
    x = _curve_series(xj, 4)
    R = geo("R", x)
    Rd = [[r.derivative() if isinstance(r, C.TaylorJet) else 0 for r in row] for row in R]
    A = [[sum(R[k][i] * Rd[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    om = _matvec(geo("E", x), [xi.derivative() for xi in x])
    hat = [[0, -om[2], om[1]], [om[2], 0, -om[0]], [-om[1], om[0], 0]]
    for i in range(3):
        for j in range(3):
            d = A[i][j] - hat[i][j]
            if isinstance(d, C.TaylorJet):
                assert np.abs(d.value[:3]).max() < 1e-12  # orders 0..2 are exact
    Rn = C.euler_zyx(xj[:, 0])
    assert np.allclose(np.einsum("sji,sjk->sik", Rn, Rn), np.eye(3), atol=1e-14)
    assert np.allclose(C.euler_zyx_angles(Rn), xj[:, 0], atol=1e-13)


def test_chart_metric_and_christoffel(rng):
    """``g ginv = I``; Gamma torsion-free and metric-compatible, at random points."""
    J = _random_spd(rng)
    geo = _Geometry(J, "float64")
    h = 1e-6
    for _ in range(5):
        x = rng.normal(size=3) * np.array([3, 0.8, 3])
        g = np.array(geo("g", list(x)), dtype=float)
        ginv = np.array(geo("ginv", list(x)), dtype=float)
        G = np.array(geo("gamma", list(x)), dtype=float)  # G[i, j, k] = Gamma^i_jk
        dG = np.array(geo("dgamma", list(x)), dtype=float)  # dG[l, i, j, k]
        assert np.allclose(g @ ginv, np.eye(3), atol=1e-12)
        assert np.allclose(G, G.transpose(0, 2, 1), atol=1e-12)
        for m in range(3):
            e = np.zeros(3)
            e[m] = h
            gp = np.array(geo("g", list(x + e)), dtype=float)
            gm = np.array(geo("g", list(x - e)), dtype=float)
            dg = (gp - gm) / (2 * h)
            # d_m g_ij = Gamma^l_mi g_lj + Gamma^l_mj g_il
            compat = np.einsum("li,lj->ij", G[:, m, :], g) + np.einsum("lj,il->ij", G[:, m, :], g)
            assert np.allclose(dg, compat, atol=1e-7)
            Gp = np.array(geo("gamma", list(x + e)), dtype=float)
            Gm = np.array(geo("gamma", list(x - e)), dtype=float)
            assert np.allclose((Gp - Gm) / (2 * h), dG[m], atol=1e-6)


def test_jet_maps_round_trip_and_agree(rng):
    """Coordinates <-> W_k are inverse; the so(3) recursion with the paper's
    ``nabla^{so(3)}`` equals ``E(x) D_t^k x'`` with the Christoffel symbols."""
    J = _random_spd(rng)
    R = _random_rotations(rng, 8)
    W = rng.normal(size=(8, 5, 3))
    xj = C.coordinate_jets(R, W, J)
    assert np.allclose(C.euler_zyx(xj[:, 0].astype(float)), R, atol=1e-14)
    for method in ("so3", "christoffel"):
        back = C.trivialised_jets(xj, J, 5, method=method).astype(float)
        assert np.abs(back[:, :5] - W).max() < 1e-13
    xj2 = C.coordinate_jets(R, W, J, method="christoffel")
    assert np.abs((xj - xj2).astype(float)).max() / np.abs(xj.astype(float)).max() < 1e-15


@pytest.mark.parametrize("order", [2, 3])
def test_euler_lagrange_operator_matches_sympy(order, rng):
    """The Taylor/forward-mode EL operator equals ``sympy``'s ``euler_equations``."""
    ch = C.chart()
    a, b, c = ch.x
    X = [sp.Matrix(ch.x)] + [
        sp.Matrix(sp.symbols(f"y{m}_0:3", real=True)) for m in range(1, order + 1)
    ]
    top = X[order]
    L = (
        (2 + sp.sin(b) * sp.cos(c)) * (top.T * top)[0]
        + sp.cos(c) * X[2][0] * X[1][2] * top[1]
        + (X[1].T * ch.E.T * sp.diag(3, 2, 1) * ch.E * X[1])[0]
        + sp.sin(a + b) * X[2][2] ** 2 / (2 + sp.cos(b))
    )
    t = sp.Symbol("t", real=True)
    f = [sp.Function(f"q{i}")(t) for i in range(3)]
    to_t = {X[m][i]: f[i].diff(t, m) for m in range(order + 1) for i in range(3)}
    el = euler_equations(L.xreplace(to_t), f, t)
    jets = [sp.Matrix(sp.symbols(f"z{m}_0:3", real=True)) for m in range(2 * order + 1)]
    back = {
        (f[i].diff(t, m) if m else f[i]): jets[m][i] for m in range(2 * order + 1) for i in range(3)
    }
    ref_fn = sp.lambdify([s for j in jets for s in j], [e.lhs.xreplace(back) for e in el])
    xj = rng.normal(size=(5, 2 * order + 1, 3))
    ref = np.array([ref_fn(*xj[s].ravel()) for s in range(5)], dtype=float)
    Lf = sp.lambdify([s for v in X for s in v], L, modules=[C.MODULE])
    ours = C.euler_lagrange(lambda Y: Lf(*[y for row in Y for y in row]), order, xj)
    assert np.abs(ours - ref).max() <= 1e-13 * np.abs(ref).max()


@pytest.mark.parametrize(
    "name", ["cubic_tension", pytest.param("quintic_tension", marks=pytest.mark.slow)]
)
def test_symbolic_lagrangian_matches_evaluation(name, rng):
    """:func:`coordinate_lagrangian` (sympy) and the numeric Lagrangian agree."""
    fn = C.COORDINATE_FUNCTIONALS[name]
    J = _random_spd(rng)
    L, X = C.coordinate_lagrangian(name)
    ch = C.chart()
    w = sp.symbols(f"w_0:{fn.order}", real=True)
    geo = _Geometry(J, "float64")
    f = sp.lambdify([s for v in X for s in v] + list(w) + ch.params, L, cse=True)
    jets = rng.normal(size=(fn.order + 1, 3))
    jets[0, 1] *= 0.5
    weights = (0.09, 0.81, 1.0)[-fn.order :]
    sym_val = f(*jets.ravel(), *weights, *geo.params)
    x0 = list(jets[0])
    num_val = _lagrangian_value(
        fn,
        weights,
        [list(r) for r in jets],
        geo("g", x0),
        geo("gamma", x0),
        geo("dgamma", x0),
    )
    assert abs(sym_val - num_val) <= 1e-12 * abs(num_val)


@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_top_derivative_solves_euler_lagrange(name, rng):
    """The solved ``x^(2k)`` zeroes the EL expression; its slope is ``(-1)^k 2 g``."""
    fn = C.COORDINATE_FUNCTIONALS[name]
    k = fn.order
    J = _random_spd(rng)
    xj = rng.normal(size=(6, 2 * k, 3))
    xj[:, 0, 1] *= 0.6
    top, res = C.coordinate_top_derivative(name, J, EPS[name])(xj, return_residual=True)
    assert res.astype(float).max() < 1e-15
    geo = _Geometry(J, "float64")
    lag = C.COORDINATE_FUNCTIONALS[name]
    weights = lag.weights(EPS[name])

    def L(X):
        x0 = X[0]
        return _lagrangian_value(
            lag, weights, X, geo("g", x0), geo("gamma", x0), geo("dgamma", x0)
        )

    full = np.concatenate([xj, np.zeros((6, 1, 3))], axis=1)
    base = C.euler_lagrange(L, k, full)
    for j in range(3):
        full[:, 2 * k] = 0
        full[:, 2 * k, j] = 1e3
        slope = (C.euler_lagrange(L, k, full) - base) / 1e3
        g = np.array([np.array(geo("g", list(x)), dtype=float)[:, j] for x in xj[:, 0]])
        assert np.allclose(slope, (-1) ** k * 2 * g, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_fixed_axis_reduction(name, rng):
    """Rotation about a principal axis: ``psi^(2k) = eps2^2 psi^(2k-2) - eps1^2 psi^(2k-4)``
    (quintic), ``psi^(4) = eps^2 psi^(2)`` (cubic), the other angles stay 0."""
    J = np.array([[2.0, 0.3, 0.0], [0.3, 1.5, 0.0], [0.0, 0.0, 3.0]])  # e3 principal
    k = C.COORDINATE_FUNCTIONALS[name].order
    xj = np.zeros((5, 2 * k, 3))
    xj[:, :, 0] = rng.normal(size=(5, 2 * k))
    top = C.coordinate_top_derivative(name, J, EPS[name])(xj).astype(float)
    psi = xj[:, :, 0]
    if k == 2:
        expect = EPS[name]["eps"] ** 2 * psi[:, 2]
    else:
        e1, e2 = EPS[name]["eps1"], EPS[name]["eps2"]
        expect = e2**2 * psi[:, 4] - e1**2 * psi[:, 2]
    assert np.allclose(top[:, 0], expect, rtol=1e-12, atol=1e-12)
    assert np.abs(top[:, 1:]).max() < 1e-12


# ---------------------------------------------------------------------------
# the comparison with the engine
# ---------------------------------------------------------------------------


@pytest.mark.xdist_group("derive")
def test_cubic_tension_matches_engine():
    _compare_with_engine("cubic_tension")


@pytest.mark.xdist_group("derive")
def test_cubic_matches_engine():
    _compare_with_engine("cubic")


@pytest.mark.xdist_group("derive")
def test_cubic_tension_matches_engine_bi_invariant():
    _compare_with_engine("cubic_tension", identity=True)


@pytest.mark.xdist_group("derive")
def test_quintic_tension_matches_engine():
    _compare_with_engine("quintic_tension")


@pytest.mark.xdist_group("derive")
def test_quintic_matches_engine():
    _compare_with_engine("quintic")


@pytest.mark.slow
def test_longdouble_against_mpmath(rng):
    """The default extended precision is accurate: compare with 30-digit mpmath."""
    mpmath = pytest.importorskip("mpmath")
    J = _random_spd(rng)
    R = _random_rotations(rng, 2)
    W = rng.normal(size=(2, 5, 3))
    with mpmath.workdps(30):
        ref = C.trivialised_top_derivative(
            "quintic_tension", J, EPS["quintic_tension"], precision="mpmath"
        )(R, W)
    ld = C.trivialised_top_derivative("quintic_tension", J, EPS["quintic_tension"])(R, W)
    assert np.abs(ld - ref).max() < 1e-13 * np.abs(ref).max()


# ---------------------------------------------------------------------------
# min_command: L = 1/2 mu^T J mu, mu = taudot + tau / C, in coordinates
# ---------------------------------------------------------------------------

#: Relative tolerance of the min_command comparison.  Both sides are exact up
#: to rounding: the coordinate route in x87 extended precision (~1e-19) loses
#: ~cond(E^T J^3 E) * (cancellation in EL) digits, the generated float64 code
#: ~1e-15 times a modest power of cond(J); measured max 9.1e-14 over the
#: 6 x 24 states below (cond(J) <= 12.3, median 1.5e-15), so 1e-11 leaves a
#: margin of ~100, while a wrong term (a power of lam, the sign of the
#: gyroscopic torque) moves dW4/dt by 0.2 .. 25 relative.  Ill-conditioned J
#: needs mpmath (:func:`test_min_command_ill_conditioned_inertia_mpmath`).
MC_TOL = 1e-11


def _rotated_inertia(eigs=(0.4, 1.3, 3.1), axis=(0.7, -0.5, 0.9)) -> np.ndarray:
    """``Q diag(eigs) Q^T`` with a generic ``Q``: strongly non-diagonal."""
    Q = so3.exp(np.array(axis))
    J = Q @ np.diag(eigs) @ Q.T
    J = (J + J.T) / 2
    off = np.abs(J - np.diag(np.diag(J))).max()
    assert off > 0.5 * np.diag(J).min(), "test inertia is not strongly non-diagonal"
    return J


def _min_command_inertia(kind: str) -> np.ndarray:
    if kind == "scaled_identity":  # no gyroscopic torque; catches wrong powers of J
        return 1.7 * np.eye(3)
    if kind == "rotated":
        return _rotated_inertia()
    return _random_spd(np.random.default_rng(int(kind.removeprefix("random"))))


def _min_command_errors(functional, J: np.ndarray, C_value: float, seed: int) -> np.ndarray:
    """Relative errors of the coordinate ``dW4/dt`` against the generated system's rhs."""
    from sasaki.dynamics import load_system

    rng = np.random.default_rng(seed)
    R = _random_rotations(rng, N_STATES)
    W = rng.normal(size=(N_STATES, 5, 3))
    coord = C.trivialised_top_derivative(functional, J, {"C": C_value})(R, W)
    y = np.concatenate([R.reshape(N_STATES, 9), W.reshape(N_STATES, 15)], axis=1)
    gen = load_system("min_command").rhs(y, J=J, C=C_value)[:, -3:]
    return np.linalg.norm(coord - gen, axis=1) / np.linalg.norm(gen, axis=1)


def _bad_min_command(build) -> C.CoordinateFunctional:
    return dataclasses.replace(C.COORDINATE_FUNCTIONALS["min_command"], custom=build)


def _lam_squared(geo, params):
    """Corruption: ``lam^2`` in place of ``lam`` (``1/C^2`` for ``1/C``)."""
    return min_command_lagrangian(geo, {"C": params["C"] ** 2})


def _gyro_sign_flipped(geo, params):
    """Corruption: ``tau = J Omegadot + (J Omega) x Omega`` (wrong gyroscopic sign)."""
    lam, J = 1 / geo.convert(params["C"])[()], geo.J.tolist()

    def lagrangian(X):
        om, omd, omdd = body_velocity_jets(X)
        mu = command_jets(J, lam, om, omd, omdd)
        # command_jets subtracts (J om) x om (in tau) and its derivative (in taudot)
        gyro = [a + b for a, b in zip(_cross(_matvec(J, omd), om), _cross(_matvec(J, om), omd))]
        gyro0 = _cross(_matvec(J, om), om)
        mu = [m + 2 * g + 2 * lam * g0 for m, g, g0 in zip(mu, gyro, gyro0)]
        return sum(a * b for a, b in zip(_matvec(J, mu), mu)) / 2

    return lagrangian


def test_min_command_body_velocity_total_derivatives(rng):
    """``body_velocity_jets`` (symbolic total derivatives of ``E(x) x'``) equals the
    Taylor-series derivatives of ``Omega(t) = E(x(t)) x'(t)`` along random curves."""
    S = 6
    xj = rng.normal(size=(S, 6, 3))
    xj[:, 0, 1] *= 0.5
    geo = _Geometry(np.eye(3), "float64")
    x = _curve_series(xj, 6)
    om_series = _matvec(geo("E", x), [xi.derivative() for xi in x])
    om, omd, omdd = body_velocity_jets([list(xj[:, m].T) for m in range(4)])
    for i in range(3):
        c = om_series[i].value  # [t^k] Omega = Omega^(k) / k!, exact for k <= 3
        scale = np.abs(c[:3]).max()
        assert np.abs(om[i] - c[0]).max() < 1e-14 * scale
        assert np.abs(omd[i] - c[1]).max() < 1e-14 * scale
        assert np.abs(omdd[i] - 2 * c[2]).max() < 1e-14 * scale


def test_min_command_top_derivative_solves_euler_lagrange(rng):
    """The solved ``x^(6)`` zeroes EL; its slope is ``-E^T J^3 E`` (from
    ``L = 1/2 (J E x''')^T J (J E x''') + lower``, three ``-d/dt``)."""
    J = _rotated_inertia()
    xj = rng.normal(size=(6, 6, 3))
    xj[:, 0, 1] *= 0.6
    params = {"C": 0.4}
    _, res = C.coordinate_top_derivative("min_command", J, params)(xj, return_residual=True)
    assert res.astype(float).max() < 1e-15
    geo = _Geometry(J, "float64")
    L = min_command_lagrangian(geo, params)
    full = np.concatenate([xj, np.zeros((6, 1, 3))], axis=1)
    base = C.euler_lagrange(L, 3, full)
    for j in range(3):
        full[:, 6] = 0
        full[:, 6, j] = 1e3
        slope = (C.euler_lagrange(L, 3, full) - base) / 1e3
        E = np.array([np.array(geo("E", list(x)), dtype=float) for x in xj[:, 0]])
        expect = -np.einsum("sai,ab,sb->si", E, J @ J @ J, E[:, :, j])
        assert np.allclose(slope, expect, rtol=1e-7, atol=1e-7 * np.abs(expect).max())


def test_min_command_fixed_axis_reduction(rng):
    """About a principal axis e3 (``x = (psi, 0, 0)``, ``Omega = psi' e3``, no
    gyroscopic torque) ``L = J33^3 (psi''' + lam psi'')^2 / 2``, whose EL equation
    ``lam (psi''' + lam psi'')'' - (psi''' + lam psi'')''' = 0`` is
    ``psi^(6) = lam^2 psi^(4)``; the other angles stay 0."""
    J = np.array([[2.0, 0.3, 0.0], [0.3, 1.5, 0.0], [0.0, 0.0, 3.0]])
    xj = np.zeros((5, 6, 3))
    xj[:, :, 0] = rng.normal(size=(5, 6))
    for C_value in (0.25, 1.0, 3.0):
        top = C.coordinate_top_derivative("min_command", J, {"C": C_value})(xj).astype(float)
        expect = xj[:, 4, 0] / C_value**2
        assert np.allclose(top[:, 0], expect, rtol=1e-12, atol=1e-12)
        assert np.abs(top[:, 1:]).max() < 1e-12


def test_min_command_parameters_checked():
    J = np.eye(3)
    with pytest.raises(ValueError, match="parameter"):
        C.coordinate_top_derivative("min_command", J, {})
    with pytest.raises(ValueError, match="C"):
        C.coordinate_top_derivative("min_command", J, {"C": -1.0})
    with pytest.raises(ValueError, match="no symbolic form"):
        C.coordinate_lagrangian("min_command")


@pytest.mark.parametrize(
    ("kind", "C_value"),
    [
        ("random11", 0.3),
        ("random12", 2.0),
        ("rotated", 0.1),
        ("rotated", 1.0),
        ("rotated", 5.0),
        ("scaled_identity", 0.7),
    ],
)
def test_min_command_matches_generated(kind, C_value):
    """Coordinate ``dW4/dt`` of ``min_command`` equals the generated system's rhs of W4."""
    J = _min_command_inertia(kind)
    errs = _min_command_errors("min_command", J, C_value, seed=len(kind) + int(10 * C_value))
    assert errs.max() < MC_TOL, (
        f"min_command ({kind}, C={C_value}): coordinate route and generated system "
        f"differ, max rel. error {errs.max():.3e}, J={J.tolist()}"
    )


@pytest.mark.parametrize("corrupt", [_lam_squared, _gyro_sign_flipped])
def test_min_command_corrupted_lagrangian_detected(corrupt):
    """A wrong coordinate Lagrangian fails the comparison (the test can fail)."""
    J = _rotated_inertia()
    good = _min_command_errors("min_command", J, 0.5, seed=5)
    bad = _min_command_errors(_bad_min_command(corrupt), J, 0.5, seed=5)
    assert good.max() < MC_TOL
    assert np.median(bad) > 1e6 * MC_TOL, f"{corrupt.__name__} not detected: {bad}"


@pytest.mark.slow
def test_min_command_ill_conditioned_inertia_mpmath():
    """At ``cond(J) = 1e3`` (``E^T J^3 E`` ~ 1e9) x87 precision is not enough for the
    coordinate route (errors up to ~0.2 measured); 40-digit mpmath still agrees
    with the generated float64 system."""
    mpmath = pytest.importorskip("mpmath")
    J = _rotated_inertia((0.05, 1.0, 50.0))
    rng = np.random.default_rng(8)
    R = _random_rotations(rng, 2)
    W = rng.normal(size=(2, 5, 3))
    with mpmath.workdps(40):
        ref = C.trivialised_top_derivative("min_command", J, {"C": 0.3}, precision="mpmath")(R, W)
    from sasaki.dynamics import load_system

    y = np.concatenate([R.reshape(2, 9), W.reshape(2, 15)], axis=1)
    gen = load_system("min_command").rhs(y, J=J, C=0.3)[:, -3:]
    err = np.linalg.norm(ref - gen, axis=1) / np.linalg.norm(ref, axis=1)
    assert err.max() < 1e-9, err
