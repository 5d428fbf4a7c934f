"""The coarse steps' rate of the groups (:func:`sasaki.bvp.instance.metric_rate`).

Independent routes: the closed form of a bi-invariant metric, the Euler-Poincare
field's derivative by finite differences, and two maps the rate must not see (the
isometry of a reference-point offset and a change of length unit) that the
eigenvalue ratio of the metric does see.
"""
import numpy as np
import pytest

from sasaki.bvp.instance import connection_operators, frequency, metric_rate, ratio_rate
from sasaki.bvp.problems import get_problem
from sasaki.group import SE2, SE3, SO3
from sasaki.so3 import hat


def _spd(rng, d, cond=50.0):
    Q, _ = np.linalg.qr(rng.normal(size=(d, d)))
    return Q @ np.diag(np.geomspace(1.0, cond, d)) @ Q.T


def _jets(rng, m, order, d):
    return rng.normal(size=(m, order + 1, d))


def test_bi_invariant_rate_is_the_jets_own():
    """For the identity metric on so(3) nabla_W = ad_W / 2: the rate is
    ``max_k |W_k|^(1 / (k + 1))``, the SO(3) estimate's first term."""
    rng = np.random.default_rng(0)
    jets = _jets(rng, 7, 2, 3)
    want = max(np.linalg.norm(jets[:, k], axis=1).max() ** (1 / (k + 1)) for k in range(3))
    assert metric_rate(SO3(), np.eye(3), jets) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("G", [SE3(), SE2()], ids=["SE3", "SE2"])
def test_operators_give_the_euler_poincare_derivative(G):
    """``nabla_W W = -I^-1 ad_W^T I W`` (Euler-Poincare), and its derivative in W is
    ``N(W) + N'(W)``: both against finite differences of that closed form."""
    rng = np.random.default_rng(1)
    d = G.dim
    I = _spd(rng, d)  # noqa: E741
    AB = connection_operators(G, I)
    A, B = AB[:, 0], AB[:, 1]
    w, V = np.linalg.eigh(I)
    S, Si = (V * np.sqrt(w)) @ V.T, (V / np.sqrt(w)) @ V.T
    W = rng.normal(size=d)
    N = Si @ np.einsum("i,ijk->jk", W, A) @ S
    Np = Si @ np.einsum("i,ijk->jk", W, B) @ S

    def f(x):
        return -np.linalg.solve(I, G.ad(x).T @ I @ x)

    assert np.allclose(N @ W, f(W), atol=1e-13)
    h = 1e-6
    D = np.array([(f(W + h * e) - f(W - h * e)) / (2 * h) for e in np.eye(d)]).T
    assert np.allclose(N + Np, D, atol=1e-8)


def _offset_metric(rng, c):
    D = np.zeros((6, 6))
    D[:3, :3] = _spd(rng, 3, 20.0)
    D[3:, 3:] = _spd(rng, 3, 5.0) * 30.0
    S = np.eye(6)
    S[3:, :3] = hat(c)
    return D, S, S.T @ D @ S


def test_rate_is_blind_to_the_offset_isometry():
    """The metric seen from a reference point at ``c`` (``I = S^T D S``, body jets
    ``W -> S W``) is an isometry: the same rate.  The eigenvalue ratio changes."""
    rng = np.random.default_rng(2)
    D, S, I = _offset_metric(rng, np.array([0.4, -0.3, 0.2]))  # noqa: E741
    jets = _jets(rng, 5, 2, 6)
    SW = jets @ S.T
    assert metric_rate(SE3(), I, jets) == pytest.approx(metric_rate(SE3(), D, SW), rel=1e-10)
    assert _ratio_bound(I, jets) != pytest.approx(_ratio_bound(D, SW), rel=1e-2)


def _ratio_bound(I, jets):  # noqa: E741
    """The eigenvalue-ratio bound ``(l_max / l_min - 1) max |W0|`` of SO(3)'s estimate,
    taken to a 6 x 6 metric (the groups' coarse steps before the metric rate)."""
    ev = np.linalg.eigvalsh(I)
    return (ev[-1] / ev[0] - 1.0) * np.linalg.norm(jets[:, 0], axis=1).max()


@pytest.mark.parametrize("G,r", [(SE3(), 3), (SE2(), 1)], ids=["SE3", "SE2"])
def test_rate_is_blind_to_the_unit_of_length(G, r):
    """Metres to millimetres: ``v -> 1000 v`` is an automorphism of the algebra, and
    the metric follows (``I -> L^-1 I L^-1``), so the rate is the same."""
    rng = np.random.default_rng(3)
    d = G.dim
    I = _spd(rng, d)  # noqa: E741
    jets = _jets(rng, 4, 4, d)
    L = np.diag([1.0] * r + [1e3] * (d - r))
    Li = np.linalg.inv(L)
    assert metric_rate(G, Li @ I @ Li, jets @ L) == pytest.approx(metric_rate(G, I, jets),
                                                                  rel=1e-10)


def test_so3_keeps_its_own_estimate():
    """SO(3) solves keep the eigenvalue-ratio estimate (bit for bit); the groups get
    the metric rate with the same tension terms."""
    rng = np.random.default_rng(4)
    J = _spd(rng, 3, 8.0)
    jets = _jets(rng, 3, 4, 3)
    so3 = get_problem("quintic_tension")
    params = {"J": J, "eps1": 4.0, "eps2": 0.5}
    assert frequency(so3, params, jets) == ratio_rate(so3, params, jets)
    se3 = get_problem("quintic_tension", "SE3")
    I = _spd(rng, 6)  # noqa: E741
    jets6 = _jets(rng, 3, 4, 6)
    lam = frequency(se3, {"I": I, "eps1": 1e6, "eps2": 0.5}, jets6)
    assert lam == max(1e3, 2.0 * metric_rate(SE3(), I, jets6))
    assert frequency(se3, {"I": I}, jets6) == 2.0 * metric_rate(SE3(), I, jets6)


def _nabla_entries(G, I):  # noqa: E741
    """``nabla_{e_i} e_j`` entry by entry from the formula, the reference of the
    vectorised basis."""
    E, Iinv = np.eye(G.dim), np.linalg.inv(I)
    ads = [np.asarray(G.ad(e), float) for e in E]
    N = np.empty((G.dim, G.dim, G.dim))
    for i in range(G.dim):
        for j in range(G.dim):
            N[i][:, j] = 0.5 * (ads[i] @ E[j]
                                - Iinv @ (ads[i].T @ I @ E[j] + ads[j].T @ I @ E[i]))
    return N


@pytest.mark.parametrize("G", [SE3(), SE2(), SO3()], ids=["SE3", "SE2", "SO3"])
def test_nabla_basis_is_the_formula_entry_by_entry(G):
    """The vectorised basis against the formula entry by entry, and on SO(3) against
    the closed form ``so3.nabla_matrix``."""
    from sasaki import so3
    from sasaki.connection import nabla_basis

    rng = np.random.default_rng(6)
    I = _spd(rng, G.dim)  # noqa: E741
    assert np.allclose(nabla_basis(G, I), _nabla_entries(G, I), rtol=0, atol=1e-13)
    if isinstance(G, SO3):
        assert np.allclose(nabla_basis(G, I), [so3.nabla_matrix(I, e) for e in np.eye(3)],
                           rtol=0, atol=1e-13)

