"""The SO(3) collocation transcription as a user's tool: a slew with bounded rates."""
from __future__ import annotations

import numpy as np
import pytest

from sasaki import so3
from sasaki.ocp import collocation as col

pytest.importorskip("casadi")

J = np.diag([1.0, 2.0, 3.0])
JINV = np.linalg.inv(J)
W_MAX = 0.15  # rad/s; the unbounded optimum peaks near 1.5 * 1.2 rad / 10 s = 0.18
R1 = so3.exp([1.2, 0.3, -0.2])


def _rhs(ca, v, u):  # J Omegadot = J Omega x Omega + u
    return ca.mtimes(ca.DM(JINV), ca.cross(ca.mtimes(ca.DM(J), v), v) + u)


def _energy(ca, v, u):
    return 0.5 * ca.dot(u, u)


def _rate_bound(ca, v, u):
    return ca.vertcat(v, -v) / W_MAX


def _slew(path) -> col.Transcription:
    return col.Transcription(T=10.0, R0=np.eye(3), R1=R1, N=24, col=col.Gauss.of_degree(3),
                             nv=3, nu=3, rhs=_rhs, lagrangian=_energy, v0=np.zeros(3),
                             v1=np.zeros(3), path=path)


def test_rest_to_rest_slew_with_a_rate_bound():
    P_bound, P_free = _slew(_rate_bound), _slew(None)
    bound, free = col.solve(P_bound), col.solve(P_free)
    rates = bound.grid.X[:, 1:, 3:6]  # Omega at the Gauss points, where the bound is imposed
    assert np.abs(rates).max() <= W_MAX * (1.0 + 1e-8)
    # the ends: the attitude recomposed through every interval, the rates at the nodes
    assert bound.grid.end_error <= 1e-8
    assert np.abs(bound.grid.v[0]).max() <= 1e-8 and np.abs(bound.grid.v[-1]).max() <= 1e-8
    R, Omega, _ = col.evaluate(P_bound, bound.grid, [0.0])
    assert np.allclose(R[0], np.eye(3), atol=1e-12)
    # the bound binds: the unbounded optimum is faster and cheaper, the bounded one no cheaper
    assert np.abs(free.grid.X[:, 1:, 3:6]).max() > W_MAX * 1.05
    assert free.grid.end_error <= 1e-8
    assert bound.cost >= free.cost
    assert bound.cost > free.cost * (1.0 + 1e-3)
