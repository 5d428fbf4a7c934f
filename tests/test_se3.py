"""The closed forms of :mod:`sasaki.se3` and :mod:`sasaki.se2` against independent
references: ``scipy.linalg.expm`` of the twist's matrix, the series of ``ad``
summed by one ``expm`` of a block matrix, the double series of the Q block,
central finite differences, and :class:`sasaki.group.MatrixGroup` on the
se(3) and se(2) bases.  Angles run from 1e-9 through the series' switch points
(1e-3, 1, 1.5, 2) to pi and, for the Jacobians, past it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from sasaki import se2, se3, so3
from sasaki.errors import InputError
from sasaki.group import SE2, SE3, SO3, MatrixGroup

SEED = 20261224
#: angles at and around every switch between a series and its closed form
ANGLES = (1e-9, 1e-5, 9.99e-4, 1.001e-3, 0.3, 0.999, 1.001, 1.499, 1.501, 1.999, 2.001, 2.8,
          np.pi - 1e-3)
MODULES = {"se3": se3, "se2": se2}


def _twists(mod, angles, seed: int = SEED, scale: float = 3.0) -> np.ndarray:
    """One twist per angle: random axis (or sign) and a random translation (m)."""
    rng = np.random.default_rng(seed)
    out = []
    for t in angles:
        if mod is se3:
            n = rng.normal(size=3)
            w = t * n / np.linalg.norm(n)
            out.append(np.concatenate((w, scale * rng.normal(size=3))))
        else:
            out.append(np.concatenate(([t * rng.choice([-1.0, 1.0])], scale * rng.normal(size=2))))
    return np.array(out)


def _expm_each(M: np.ndarray) -> np.ndarray:
    return np.array([scipy.linalg.expm(m) for m in M])


def _phi1_each(A: np.ndarray) -> np.ndarray:
    """``sum_k A^k/(k+1)!`` for each ``A``: the top-right block of ``expm([[A, I], [0, 0]])``."""
    d = A.shape[-1]
    out = []
    for a in A:
        M = np.zeros((2 * d, 2 * d))
        M[:d, :d], M[:d, d:] = a, np.eye(d)
        out.append(scipy.linalg.expm(M)[:d, d:])
    return np.array(out)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_exp_is_expm_of_the_twist(name):
    mod = MODULES[name]
    x = _twists(mod, ANGLES)  # up to pi, translations ~3 m
    want = _expm_each(mod.hat(x))
    assert np.abs(mod.exp(x) - want).max() <= 1e-14
    big = _twists(mod, (4.0, 6.0, 9.0))  # past pi: both sides round at ~|x| ulp
    assert np.abs(mod.exp(big) - _expm_each(mod.hat(big))).max() <= 1e-13
    # vectorised over two leading axes, each entry that of the flat batch
    stacked = mod.exp(np.concatenate((x, x[:2])).reshape(3, 5, -1))
    assert stacked.shape == (3, 5) + want.shape[1:]
    flat = stacked.reshape((15,) + want.shape[1:])
    assert np.abs(flat[: len(x)] - mod.exp(x)).max() <= 1e-15
    assert np.abs(mod.exp(x[3]) - want[3]).max() <= 1e-14  # one twist, no leading axis


@pytest.mark.parametrize("name", sorted(MODULES))
def test_hat_vee_and_ad_are_the_matrix_bracket(name):
    mod = MODULES[name]
    x, y = _twists(mod, ANGLES, 1), _twists(mod, ANGLES, 2)
    assert np.array_equal(mod.vee(mod.hat(x)), x)
    X, Y = mod.hat(x), mod.hat(y)
    bracket = mod.vee(X @ Y - Y @ X)
    assert np.abs((mod.ad(x) @ y[..., None])[..., 0] - bracket).max() <= 1e-13


@pytest.mark.parametrize("name", sorted(MODULES))
def test_log_inverts_exp_up_to_pi(name):
    mod = MODULES[name]
    angles = np.linspace(1e-9, np.pi - 1e-6, 60)
    x = _twists(mod, tuple(angles), 3)
    assert np.abs(mod.log(mod.exp(x)) - x).max() <= 1e-12
    rng = np.random.default_rng(4)
    # the near-pi branch: the principal angle may flip the axis, so compare on the group
    for t in (np.pi - 1e-6, np.pi - 1e-9, np.pi - 1e-12, np.pi):
        g = mod.exp(_twists(mod, (t,) * 20, int(rng.integers(1 << 30))))
        lg = mod.log(g)
        assert np.abs(mod.exp(lg) - g).max() <= 1e-12, t
        w = lg[..., :3] if mod is se3 else lg[..., :1]
        assert np.linalg.norm(w, axis=-1).max() <= np.pi + 1e-15


def test_se3_log_near_pi_reads_the_rotation_from_so3():
    """The rotation part of the logarithm is :func:`sasaki.so3.log`'s, bit for bit."""
    x = _twists(se3, (np.pi - 1e-7, 3.0, 0.5) * 5, 5)
    g = se3.exp(x)
    assert np.array_equal(se3.log(g)[..., :3], so3.log(g[..., :3, :3]))


@pytest.mark.parametrize("name", sorted(MODULES))
def test_jacobians_are_the_series_of_ad(name):
    """``J_l(x) = sum_k ad_x^k/(k+1)!`` and ``J_r(x) = J_l(-x)``, summed exactly by expm."""
    mod = MODULES[name]
    x = _twists(mod, ANGLES + (4.0, 6.0), 6)
    A = mod.ad(x)
    assert np.abs(mod.left_jacobian(x) - _phi1_each(A)).max() <= 1e-13
    assert np.abs(mod.right_jacobian(x) - _phi1_each(-A)).max() <= 1e-13
    eye = np.eye(x.shape[-1])
    for J, Ji in ((mod.right_jacobian, mod.right_jacobian_inv),
                  (mod.left_jacobian, mod.left_jacobian_inv)):
        assert np.abs(J(x) @ Ji(x) - eye).max() <= 1e-12
        assert np.abs(Ji(x) @ J(x) - eye).max() <= 1e-12


def test_q_block_is_its_double_series():
    """``Q = sum_{n,m} W^n V W^m/(n+m+2)!``, summed to 40 orders, across the switch at 1.5."""
    x = _twists(se3, ANGLES, 7)
    for w, v in zip(x[:, :3], x[:, 3:]):
        W, V = so3.hat(w), so3.hat(v)
        powers = [np.linalg.matrix_power(W, k) for k in range(41)]
        want = sum(powers[n] @ V @ powers[m] / math.factorial(n + m + 2)
                   for n in range(41) for m in range(41 - n))
        got = se3.q_block(w, v)
        assert np.abs(got - want).max() <= 1e-14 * (1 + np.abs(want).max()), w


@pytest.mark.parametrize("name", sorted(MODULES))
@pytest.mark.parametrize("side", ["right", "left"])
def test_jacobians_against_central_differences(name, side):
    """``J_r(x) d = d/dh log(exp(x)^{-1} exp(x + h d))``, ``J_l(x) d = d/dh log(exp(x +
    h d) exp(x)^{-1})`` at 0 (``h = 1e-5``: error ~1e-10 |x|^2 plus rounding)."""
    mod = MODULES[name]
    h = 1e-5
    xs = _twists(mod, ANGLES + (np.pi - 1e-2,), 8)
    ds = _twists(mod, (1.0,) * len(xs), 9, scale=1.0)
    for x, d in zip(xs, ds):
        E = mod.exp(x)
        Ei = mod.inverse(E)

        def chart(e, E=E, Ei=Ei):
            return mod.log(Ei @ mod.exp(e)) if side == "right" else mod.log(mod.exp(e) @ Ei)

        fd = (chart(x + h * d) - chart(x - h * d)) / (2 * h)
        J = mod.right_jacobian(x) if side == "right" else mod.left_jacobian(x)
        assert np.abs(fd - J @ d).max() <= 1e-8 * (1 + np.abs(x).max() ** 2), (x, d)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_adjoint_conjugates_the_exponential(name):
    mod = MODULES[name]
    g = mod.exp(_twists(mod, ANGLES, 10))
    x = _twists(mod, ANGLES[::-1], 11)
    want = np.array([gi @ scipy.linalg.expm(Xi) @ np.linalg.inv(gi) for gi, Xi in
                     zip(g, mod.hat(x))])
    assert np.abs(mod.exp((mod.adjoint(g) @ x[..., None])[..., 0]) - want).max() <= 1e-12
    assert np.abs(mod.inverse(g) @ g - np.eye(g.shape[-1])).max() <= 1e-14
    assert np.abs(mod.compose(g, mod.inverse(g)) - np.eye(g.shape[-1])).max() <= 1e-14


@pytest.mark.parametrize("G, basis", [(SE3(), se3.hat(np.eye(6))), (SE2(), se2.hat(np.eye(3)))],
                         ids=["SE3", "SE2"])
def test_matrix_group_on_the_basis_agrees_with_the_closed_forms(G, basis):
    M = MatrixGroup(basis, name=G.name)
    mod = se3 if G.dim == 6 else se2
    x = _twists(mod, ANGLES, 12)
    g = G.exp(x)
    assert np.abs(M.exp(x) - g).max() <= 1e-9
    assert np.abs(M.log(g) - G.log(g)).max() <= 1e-9
    assert np.abs(M.adjoint(g) - G.adjoint(g)).max() <= 1e-9
    assert np.abs(M.ad(x) - G.ad(x)).max() <= 1e-12
    for f in ("right_jacobian", "left_jacobian", "right_jacobian_inv", "left_jacobian_inv"):
        assert np.abs(getattr(M, f)(x) - getattr(G, f)(x)).max() <= 1e-9, f


def test_matrix_group_on_so3_agrees_with_the_seams_so3():
    G, M = SO3(), MatrixGroup(so3.hat(np.eye(3)), name="SO(3)")
    x = np.array([t * n / np.linalg.norm(n) for t, n in
                  zip(ANGLES, np.random.default_rng(13).normal(size=(len(ANGLES), 3)))])
    g = G.exp(x)
    assert np.abs(M.exp(x) - g).max() <= 1e-13
    assert np.abs(M.log(g) - G.log(g)).max() <= 1e-9
    assert np.abs(M.adjoint(g) - G.adjoint(g)).max() <= 1e-13
    for f in ("right_jacobian", "left_jacobian", "right_jacobian_inv", "left_jacobian_inv"):
        assert np.abs(getattr(M, f)(x) - getattr(G, f)(x)).max() <= 1e-12, f


def test_matrix_group_jacobians_on_sl2_against_central_differences():
    """A group with no closed form here, SL(2, R): ``J_r`` against the differences
    of ``log(exp(x)^{-1} exp(x + h d))``, and ``det exp(x) = 1``."""
    M = MatrixGroup([[[1.0, 0.0], [0.0, -1.0]], [[0.0, 1.0], [0.0, 0.0]],
                     [[0.0, 0.0], [1.0, 0.0]]], name="SL(2)")
    rng = np.random.default_rng(14)
    h = 1e-5
    for x, d in zip(0.8 * rng.normal(size=(10, 3)), rng.normal(size=(10, 3))):
        E = M.exp(x)
        assert abs(np.linalg.det(E) - 1.0) <= 1e-13
        fd = (M.log(M.between(E, M.exp(x + h * d)))
              - M.log(M.between(E, M.exp(x - h * d)))) / (2 * h)
        assert np.abs(fd - M.right_jacobian(x) @ d).max() <= 1e-8, x


def test_matrix_group_refuses_what_is_not_a_lie_algebra():
    B = se3.hat(np.eye(6))
    with pytest.raises(InputError, match="shape"):
        MatrixGroup(B[0])
    with pytest.raises(InputError, match="linearly independent"):
        MatrixGroup(np.concatenate((B, B[:1] + B[1:2])))
    with pytest.raises(InputError, match="Lie algebra"):
        MatrixGroup(B[:2])  # [E_wx, E_wy] = E_wz is missing
    M = MatrixGroup(B)
    with pytest.raises(InputError, match="real principal logarithm"):
        M.log(se3.exp([np.pi, 0.0, 0.0, 1.0, 2.0, 3.0]))
    with pytest.raises(InputError, match="not in"):
        M.log(2.0 * np.eye(4))
    with pytest.raises(InputError, match=r"\(\.\.\., 6\)"):
        M.exp(np.zeros(5))


@pytest.mark.parametrize("call, arg", [(se3.exp, np.zeros(5)), (se3.log, np.eye(3)),
                                       (se2.exp, np.zeros(6)), (se2.adjoint, np.eye(4))])
def test_a_wrong_shape_is_one_input_error(call, arg):
    with pytest.raises(InputError, match="must have shape"):
        call(arg)
