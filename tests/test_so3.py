"""Tests of the numerical SO(3) utilities in :mod:`sasaki.so3`.

Tolerances are in units of the float64 machine epsilon ``EPS = 2.2e-16`` and
are set a few times above what the algorithms attain (the attained values are
noted next to each tolerance), so that a regression of even one significant
digit fails.  The independent references are scipy's quaternion-based
``Rotation`` (``from_rotvec`` / ``as_matrix`` / ``as_rotvec``), scipy's
``expm`` / ``expm_frechet`` and, for the series coefficients, mpmath at 50
digits.
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.linalg import expm, expm_frechet, polar
from scipy.spatial.transform import Rotation

from sasaki import so3, validation

EPS = np.finfo(np.float64).eps
PI = np.pi

#: Angles for the exp/log round trips, from the identity to exactly pi.
ROUNDTRIP_ANGLES = [0.0, 1e-12, 1e-9, 1e-4, 1.0, PI - 1e-6, PI - 1e-9]
#: Angles for the Jacobians: series region, both sides of the series/closed
#: form switches (1 and 2 rad), near and at pi, and beyond pi.
JACOBIAN_ANGLES = [0.0, 1e-12, 1e-8, 1e-4, 0.3, 0.999, 1.001, 1.999, 2.001, PI - 1e-6, PI, 4.0, 5.5]


def re_shape(shape: tuple[int, ...]) -> str:
    return re.escape(str(shape))


def unit_vectors(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# --------------------------------------------------------------------------
# hat / vee
# --------------------------------------------------------------------------


def test_hat_matches_layouts_convention():
    # sasaki.layouts: hat([x, y, z]) = [[0, -z, y], [z, 0, -x], [-y, x, 0]]
    np.testing.assert_array_equal(
        so3.hat([1.0, 2.0, 3.0]), [[0, -3, 2], [3, 0, -1], [-2, 1, 0]]
    )


def test_hat_is_cross_product_and_vee_inverts(rng):
    x, y = rng.normal(size=(2, 50, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", so3.hat(x), y), np.cross(x, y),
                               rtol=0, atol=4 * EPS * 10)
    np.testing.assert_array_equal(so3.vee(so3.hat(x)), x)  # exact: (a - (-a))/2 = a


# --------------------------------------------------------------------------
# exp / log against scipy
# --------------------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e-6, 0.1, 1.0, 3.0, 10.0])
def test_exp_matches_scipy(rng, scale):
    x = scale * rng.normal(size=(500, 3))
    ours = so3.exp(x)
    ref = Rotation.from_rotvec(x).as_matrix()
    # Both are accurate to a few ulp of the entries plus the rounding of the
    # angle itself, which grows like EPS * |x| (attained: <= 2.5 EPS * max(1,|x|)).
    tol = 8 * EPS * np.maximum(1.0, np.linalg.norm(x, axis=-1))
    assert np.all(np.abs(ours - ref).max(axis=(-2, -1)) <= tol)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_log_matches_scipy_on_random_rotations(seed):
    rot = Rotation.random(2000, random_state=seed)
    # |log| <= pi; attained error <= 6 EPS.
    np.testing.assert_allclose(so3.log(rot.as_matrix()), rot.as_rotvec(), rtol=0, atol=16 * EPS)


@pytest.mark.parametrize("delta", [1e-3, 1e-6, 1e-9, 1e-12])
def test_log_matches_scipy_near_pi(rng, delta):
    # scipy goes through Shepperd's quaternion extraction, which is accurate
    # at pi; the naive (R - R^T)/(2 sin t) formula loses ~|log10 delta| digits.
    v = (PI - delta) * unit_vectors(rng, 500)
    R = Rotation.from_rotvec(v).as_matrix()
    ours = so3.log(R)
    np.testing.assert_allclose(ours, Rotation.from_matrix(R).as_rotvec(), rtol=0, atol=16 * EPS)
    np.testing.assert_allclose(ours, v, rtol=0, atol=16 * EPS)  # attained <= 4 EPS


@pytest.mark.parametrize("angle", ROUNDTRIP_ANGLES)
def test_log_exp_roundtrip(rng, angle):
    v = angle * unit_vectors(rng, 300)
    out = so3.log(so3.exp(v))
    # Absolute error a few ulp of |v| <= pi (attained <= 6 EPS) ...
    np.testing.assert_allclose(out, v, rtol=0, atol=16 * EPS)
    # ... and, for small angles, a few ulp *relative* to |v|: the tiny
    # off-diagonal entries of exp(v) carry v to full relative precision.
    if 0 < angle <= 1e-4:
        err = np.linalg.norm(out - v, axis=-1)
        assert np.all(err <= 8 * EPS * angle)


@pytest.mark.parametrize("angle", ROUNDTRIP_ANGLES + [PI])
def test_exp_log_roundtrip(rng, angle):
    R = Rotation.from_rotvec(angle * unit_vectors(rng, 300)).as_matrix()
    L = so3.log(R)
    # Attained <= 5 EPS on the entries of R.
    np.testing.assert_allclose(so3.exp(L), R, rtol=0, atol=16 * EPS)
    np.testing.assert_allclose(np.linalg.norm(L, axis=-1), angle, rtol=0, atol=16 * EPS)


def test_log_at_exactly_pi_is_defined_up_to_sign(rng):
    # Rotations by (float) pi: the skew part is ~1e-16, so the sign of the axis
    # is not determined; exp(log R) = R and |log R| = pi are.
    n = unit_vectors(rng, 300)
    R = so3.exp(PI * n)
    L = so3.log(R)
    np.testing.assert_allclose(so3.exp(L), R, rtol=0, atol=16 * EPS)  # attained 5 EPS
    np.testing.assert_allclose(np.linalg.norm(L, axis=-1), PI, rtol=0, atol=16 * EPS)
    cos = np.abs(np.einsum("ni,ni->n", L, n)) / PI
    np.testing.assert_allclose(cos, 1.0, rtol=0, atol=16 * EPS)


@pytest.mark.parametrize(
    "axis",
    [(1, 0, 0), (0, 1, 0), (0, 0, 1), (2 / 3, 2 / 3, 1 / 3), (2 / 7, -3 / 7, 6 / 7)],
)
def test_log_of_exact_half_turns(axis):
    # 2 n n^T - I is the rotation by exactly pi about n; its skew part is 0.
    n = np.array(axis)
    R = 2.0 * np.outer(n, n) - np.eye(3)
    L = so3.log(R)
    assert np.linalg.norm(L) == pytest.approx(PI, abs=8 * EPS)
    assert min(np.abs(L - PI * n).max(), np.abs(L + PI * n).max()) <= 8 * EPS
    np.testing.assert_allclose(so3.exp(L), R, rtol=0, atol=8 * EPS)


# --------------------------------------------------------------------------
# Jacobians
# --------------------------------------------------------------------------


def _directional_derivative_complex_step(x: np.ndarray, d: np.ndarray) -> np.ndarray:
    # Complex step through scipy's expm (Pade + squaring, analytic in its
    # argument): no subtractive cancellation, so h can be 1e-30 and the
    # result is as accurate as expm itself.
    h = 1e-30
    A = so3.hat(x).astype(complex) + 1j * h * so3.hat(d)
    return np.imag(expm(A)) / h


@pytest.mark.parametrize("angle", JACOBIAN_ANGLES)
def test_right_jacobian_against_complex_step_and_frechet(rng, angle):
    for n in unit_vectors(rng, 5):
        x = angle * n
        R, Jr = so3.exp(x), so3.right_jacobian(x)
        for d in np.eye(3):
            pred = R @ so3.hat(Jr @ d)  # d/ds exp(x + s d) = exp(x) hat(J_r(x) d)
            cs = _directional_derivative_complex_step(x, d)
            fr = expm_frechet(so3.hat(x), so3.hat(d), compute_expm=False)
            # Both references are accurate to a few EPS (attained <= 6 EPS).
            np.testing.assert_allclose(pred, cs, rtol=0, atol=16 * EPS)
            np.testing.assert_allclose(pred, fr, rtol=0, atol=16 * EPS)


@pytest.mark.parametrize("angle", JACOBIAN_ANGLES)
def test_jacobians_against_central_differences(rng, angle):
    # Central differences of our own exp with h = 1e-5: truncation
    # h^2/6 |d^3 exp| ~ 2e-11 plus rounding EPS/h ~ 2e-11 (attained <= 7e-11);
    # 1e-9 leaves a margin while still catching any wrong coefficient.
    h = 1e-5
    x = angle * unit_vectors(rng, 1)[0]
    R, Jr, Jl = so3.exp(x), so3.right_jacobian(x), so3.left_jacobian(x)
    for d in np.eye(3):
        fd = (so3.exp(x + h * d) - so3.exp(x - h * d)) / (2 * h)
        np.testing.assert_allclose(R @ so3.hat(Jr @ d), fd, rtol=0, atol=1e-9)
        np.testing.assert_allclose(so3.hat(Jl @ d) @ R, fd, rtol=0, atol=1e-9)


@pytest.mark.parametrize("angle", JACOBIAN_ANGLES)
def test_jacobian_identities(rng, angle):
    x = angle * unit_vectors(rng, 20)
    R = so3.exp(x)
    Jr, Jl = so3.right_jacobian(x), so3.left_jacobian(x)
    # Attained <= 3 EPS for all three identities.
    np.testing.assert_allclose(Jl, so3.right_jacobian(-x), rtol=0, atol=0)
    np.testing.assert_allclose(Jl, np.swapaxes(Jr, -1, -2), rtol=0, atol=8 * EPS)
    np.testing.assert_allclose(Jl, R @ Jr, rtol=0, atol=8 * EPS)


@pytest.mark.parametrize("angle", JACOBIAN_ANGLES)
def test_inverse_jacobians(rng, angle):
    x = angle * unit_vectors(rng, 20)
    I3 = np.broadcast_to(np.eye(3), x.shape[:-1] + (3, 3))
    # J_r has singular values 1 and 2|sin(t/2)|/t (>= 0.13 up to 5.5 rad), so
    # J J^-1 - I is a few EPS times cond(J) <= 8 (attained <= 11 EPS at 5.5 rad).
    tol = 64 * EPS
    np.testing.assert_allclose(so3.right_jacobian(x) @ so3.right_jacobian_inv(x), I3,
                               rtol=0, atol=tol)
    np.testing.assert_allclose(so3.left_jacobian_inv(x) @ so3.left_jacobian(x), I3,
                               rtol=0, atol=tol)
    np.testing.assert_allclose(so3.left_jacobian_inv(x), so3.right_jacobian_inv(-x),
                               rtol=0, atol=0)


def test_series_coefficients_against_mpmath():
    # The Jacobian coefficients switch between Taylor series and closed form
    # at 1e-3, 1 and 2 rad; check both sides to ~2 ulp (attained <= 1.7 ulp).
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 50
    t = np.unique(np.concatenate([np.geomspace(1e-9, 6.2, 300), [1e-3, 1.0, 2.0]]))
    t = np.concatenate([t, np.nextafter(t, 0.0)])
    refs = {
        so3._sinc: lambda s: mp.sin(s) / s,
        so3._coef_b: lambda s: (1 - mp.cos(s)) / s**2,
        so3._coef_c: lambda s: (s - mp.sin(s)) / s**3,
        so3._coef_d: lambda s: 1 / s**2 - (1 + mp.cos(s)) / (2 * s * mp.sin(s)),
    }
    for f, ref in refs.items():
        r = np.array([float(ref(mp.mpf(float(s)))) for s in t])
        rel = np.abs(f(t) - r) / np.abs(r)
        assert rel.max() <= 4 * EPS, (f.__name__, rel.max() / EPS, t[np.argmax(rel)])


# --------------------------------------------------------------------------
# distance, projection
# --------------------------------------------------------------------------


def test_distance_matches_scipy(rng):
    a = Rotation.random(500, random_state=3)
    b = Rotation.random(500, random_state=4)
    ref = (a.inv() * b).magnitude()
    # Attained <= 4 EPS.
    np.testing.assert_allclose(so3.distance(a.as_matrix(), b.as_matrix()), ref,
                               rtol=0, atol=16 * EPS)
    np.testing.assert_allclose(so3.distance(b.as_matrix(), a.as_matrix()), ref,
                               rtol=0, atol=16 * EPS)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-6, 1.0, PI - 1e-9, PI])
def test_distance_is_the_angle(rng, angle):
    R1 = Rotation.random(50, random_state=5).as_matrix()
    R2 = R1 @ so3.exp(angle * unit_vectors(rng, 50))
    d = so3.distance(R1, R2)
    # Absolute error a few EPS at every angle (attained <= 6 EPS); at tiny
    # angles the error is dominated by the rounding of R1^T R1 = I.
    np.testing.assert_allclose(d, angle, rtol=0, atol=16 * EPS)


def test_project_to_so3(rng):
    R = Rotation.random(200, random_state=6).as_matrix()
    np.testing.assert_allclose(so3.project_to_so3(R), R, rtol=0, atol=16 * EPS)  # attained 3.5 EPS
    M = R + 1e-3 * rng.normal(size=R.shape)
    P = so3.project_to_so3(M)
    validation.rotation(P, tol=1e-13)
    ref = np.stack([polar(m)[0] for m in M])  # det > 0 for these small perturbations
    np.testing.assert_allclose(P, ref, rtol=0, atol=1e-14)
    # A reflection is sent to a rotation (the det fix).
    Q = so3.project_to_so3(np.diag([1.0, 1.0, -1.0]) @ R[0])
    assert np.linalg.det(Q) == pytest.approx(1.0, abs=1e-14)


# --------------------------------------------------------------------------
# vectorisation
# --------------------------------------------------------------------------


@pytest.mark.parametrize("lead", [(), (1,), (7,), (2, 3), (2, 1, 4)])
def test_vectorisation_shapes_and_values(rng, lead):
    x = rng.normal(size=lead + (3,))
    xs = x.reshape(-1, 3)
    vec_fns = [so3.exp, so3.hat, so3.left_jacobian, so3.left_jacobian_inv,
               so3.right_jacobian, so3.right_jacobian_inv]
    for f in vec_fns:
        out = f(x)
        assert out.shape == lead + (3, 3), f.__name__
        loop = np.stack([f(xi) for xi in xs]).reshape(out.shape)
        np.testing.assert_array_equal(out, loop)
    R = so3.exp(x)
    for f in (so3.log, so3.vee):
        out = f(R)
        assert out.shape == lead + (3,)
        loop = np.stack([f(Ri) for Ri in R.reshape(-1, 3, 3)]).reshape(out.shape)
        # one (3, 3) matrix takes log's float-arithmetic path: the same formulas, but
        # sums in another order, so equal to rounding (a few ulp of |x| <= pi), not bitwise
        np.testing.assert_allclose(out, loop, rtol=0, atol=4 * np.finfo(float).eps * np.pi)
    assert so3.distance(R, R).shape == lead
    assert so3.project_to_so3(R).shape == lead + (3, 3)
    assert validation.rotation(R).shape == lead + (3, 3)


def test_log_vectorised_mixes_both_branches(rng):
    # One batch with angles on both sides of pi/2 (the branch switch).
    angles = np.array([0.0, 1e-9, 1.0, PI / 2 - 1e-12, PI / 2 + 1e-12, 3.0, PI - 1e-9])
    v = angles[:, None] * unit_vectors(rng, len(angles))
    np.testing.assert_allclose(so3.log(so3.exp(v)), v, rtol=0, atol=16 * EPS)


def test_distance_broadcasts():
    R1 = Rotation.random(4, random_state=7).as_matrix()[:, None]
    R2 = Rotation.random(5, random_state=8).as_matrix()
    assert so3.distance(R1, R2).shape == (4, 5)


# --------------------------------------------------------------------------
# errors
# --------------------------------------------------------------------------


@pytest.mark.parametrize("f", [so3.exp, so3.hat, so3.right_jacobian, so3.left_jacobian,
                               so3.right_jacobian_inv, so3.left_jacobian_inv])
@pytest.mark.parametrize("shape", [(), (2,), (4,), (3, 2)])
def test_vector_functions_reject_wrong_shapes(f, shape):
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\); got shape " + re_shape(shape)):
        f(np.zeros(shape))


@pytest.mark.parametrize("f", [so3.log, so3.vee, so3.project_to_so3, validation.rotation])
@pytest.mark.parametrize("shape", [(3,), (3, 4), (4, 3), (2, 2, 2), (9,)])
def test_matrix_functions_reject_wrong_shapes(f, shape):
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3, 3\); got shape " + re_shape(shape)):
        f(np.zeros(shape))


def test_validate_rotation_accepts_rotations():
    R = Rotation.random(10, random_state=9).as_matrix()
    out = validation.rotation(R.tolist())
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, R)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_validate_rotation_non_finite(bad):
    R = np.eye(3)
    R[1, 2] = bad
    with pytest.raises(ValueError, match="Q has 1 non-finite entry"):
        validation.rotation(R, name="Q")


@pytest.mark.parametrize(
    "M, orth, det",
    [
        (1.01 * np.eye(3), "3.481e-02", "1.030301"),
        (np.diag([1.0, 1.0, -1.0]), "0.000e+00", "-1"),
        (np.eye(3) + 1e-6 * np.triu(np.ones((3, 3)), 1), "2.449e-06", "1"),
    ],
)
def test_validate_rotation_reports_norm_and_det(M, orth, det):
    with pytest.raises(ValueError) as exc:
        validation.rotation(M, name="R0")
    msg = str(exc.value)
    assert msg.startswith("R0 is not a rotation matrix")
    assert f"||R^T R - I||_F = {orth}" in msg
    assert f"det = {det}" in msg
    assert ("reflection" in msg) == (float(det) < 0)


def test_validate_rotation_reports_worst_index_and_tol():
    R = np.broadcast_to(np.eye(3), (2, 3, 3, 3)).copy()
    R[1, 2] *= 1.001
    R[0, 1] *= 1.0001
    msg = r"R\[1, 2\] is not a rotation matrix \(2 of 6 matrices fail\)"
    with pytest.raises(ValueError, match=msg):
        validation.rotation(R)
    validation.rotation(R, tol=1e-2)  # loose tolerance accepts both


# --------------------------------------------------------------------------
# single-vector fast paths against the vectorised functions
# --------------------------------------------------------------------------

#: (fast path, vectorised function) pairs; the fast path evaluates the same
#: formulas, series and switch points in Python floats.
SCALAR_PATHS = [
    (so3.exp1, so3.exp),
    (so3.right_jacobian1, so3.right_jacobian),
    (so3.right_jacobian_inv1, so3.right_jacobian_inv),
    (so3.left_jacobian_inv1, so3.left_jacobian_inv),
]
#: Both sides of every series/closed-form switch (1e-3 for sin(t)/t and
#: 2e-3 for sinc(t/2), 1 and 2 rad), tiny angles and angles near and at pi.
SCALAR_ANGLES = [0.0, 1e-300, 1e-12, 1e-8, 1e-3, 2e-3, 0.3, 1.0, 2.0, 3.0, PI - 1e-9, PI, 5.5]


@pytest.mark.parametrize("fast, vec", SCALAR_PATHS, ids=lambda f: getattr(f, "__name__", ""))
@pytest.mark.parametrize("angle", SCALAR_ANGLES)
def test_scalar_paths_match_vectorised(rng, fast, vec, angle):
    for n in unit_vectors(rng, 20):
        for t in (angle, np.nextafter(angle, 0.0), np.nextafter(angle, 9.0)):
            x = t * n
            ref = vec(x)
            out = fast(x)
            assert out.shape == (3, 3) and out.dtype == np.float64
            # The same floating-point operations in the same order; only the
            # libm sin/cos may differ from numpy's by an ulp (attained: 0).
            np.testing.assert_allclose(out, ref, rtol=0, atol=2 * EPS * max(1.0, abs(ref).max()))
            np.testing.assert_array_equal(fast(x.tolist()), out)  # lists are accepted too


def test_scalar_paths_small_angles_relative(rng):
    # Near 0 the off-diagonal entries are O(t): they must be exact to a few
    # ulp *relative* to t, not just absolute.  Their coefficients (sin t / t,
    # -(1 - cos t)/t^2, +-1/2) from mpmath at 50 digits (attained <= 1 ulp).
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 50
    coefs = [
        (so3.exp1, lambda t: mp.sin(t) / t),
        (so3.right_jacobian1, lambda t: -2 * mp.sin(t / 2) ** 2 / t**2),  # -(1 - cos t)/t^2
        (so3.right_jacobian_inv1, lambda t: mp.mpf(1) / 2),
        (so3.left_jacobian_inv1, lambda t: -mp.mpf(1) / 2),
    ]
    for t in (1e-300, 1e-150, 1e-12, 1e-6, 1e-4):
        n = unit_vectors(rng, 1)[0]
        x = t * n
        for fast, coef in coefs:
            out = fast(x)
            ref = float(coef(mp.sqrt(sum(mp.mpf(float(c)) ** 2 for c in x)))) * x
            np.testing.assert_allclose(so3.vee(0.5 * (out - out.T)), ref, rtol=4 * EPS, atol=0)


# --------------------------------------------------------------------------
# log near pi: the sign and the size of the angle
# --------------------------------------------------------------------------


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("delta", [1e-3, 1e-6, 1e-9, 1e-12])
def test_log_near_pi_keeps_the_sign(axis, sign, delta):
    # geomstats issue #16: for R = rotation by pi - 1e-9 about a coordinate
    # axis, a log reading the axis from the symmetric part alone returns
    # -pi * axis (wrong sign and angle).  Both the vectorised path and the
    # single-matrix path must give (pi - delta) * sign * axis.
    v = np.zeros(3)
    v[axis] = sign * (PI - delta)
    R = Rotation.from_rotvec(v).as_matrix()
    for L in (so3.log(R), so3.log(R[None])[0], so3.log(np.stack([R, np.eye(3)]))[0]):
        # the angle pi - delta is read as atan2(sin, cos) from entries of size
        # 1 and delta: accurate to a few ulp of pi (attained <= 1 ulp)
        np.testing.assert_allclose(L, v, rtol=0, atol=4 * EPS)


@pytest.mark.parametrize("delta", [1e-4, 1e-8, 1e-12])
def test_single_matrix_log_near_pi_matches_scipy(rng, delta):
    # The one-matrix (float arithmetic) path near pi, against scipy and the
    # rotation vector (attained <= 4 EPS), and equal to the batched path.
    v = (PI - delta) * unit_vectors(rng, 200)
    Rs = Rotation.from_rotvec(v).as_matrix()
    batch = so3.log(Rs)
    for R, vi, b in zip(Rs, v, batch):
        L = so3.log(R)
        np.testing.assert_allclose(L, vi, rtol=0, atol=16 * EPS)
        np.testing.assert_allclose(L, b, rtol=0, atol=4 * EPS)


def test_log_near_pi_of_slightly_non_orthogonal_matrix():
    # A rotation by pi - 1e-6 perturbed by 1e-12 (a product of many floating
    # point rotations): the log still has angle pi - 1e-6 to ~1e-12, and
    # exp(log R) is R to the size of the perturbation.
    v = np.array([0.48, -0.6, 0.64]) * (PI - 1e-6)
    R = so3.exp(v) + 1e-12 * np.array([[0.3, -0.1, 0.2], [0.5, 0.1, -0.4], [-0.2, 0.6, 0.1]])
    for L in (so3.log(R), so3.log(R[None])[0]):
        np.testing.assert_allclose(L, v, rtol=0, atol=1e-11)
        np.testing.assert_allclose(so3.exp(L), R, rtol=0, atol=1e-11)


def test_matrix_quaternion_inverts_quaternion_matrix_and_the_product_composes():
    """Round trip through the independent closed form of quaternion_matrix, and the
    quaternion product against the matrix product, at random rotations."""
    rng = np.random.default_rng(3)
    R = so3.exp(rng.normal(size=(20, 3)))
    q = so3.matrix_quaternion(R)
    assert np.abs(np.linalg.norm(q, axis=-1) - 1.0).max() < 1e-15
    assert np.abs(so3.quaternion_matrix(q) - R).max() < 1e-14
    pq = so3.quaternion_multiply(q[:10], q[10:])
    assert np.abs(so3.quaternion_matrix(pq) - R[:10] @ R[10:]).max() < 1e-14
