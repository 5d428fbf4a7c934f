"""Helpers of tests/test_bvp*.py and test_integrate*.py: systems, independent functionals."""
from __future__ import annotations

import functools

import _toy_systems as toys
import numpy as np
import pytest

from sasaki import so3
from sasaki.dynamics import load_system
from sasaki.scenario import PAPER

PAPER_J = PAPER.J
PAPER_EPS = {"eps1": PAPER.eps1, "eps2": PAPER.eps2}
SYSTEM_OF = {
    "cubic": "cubic",
    "cubic_tension": "cubic_tension",
    "quintic_tension": "quintic_tension",
    "natural_quintic_tension": "quintic_tension",
    "min_command": "min_command",
    "min_command_clamped": "min_command",
}


@functools.cache
def _system(name):
    # the generated package when `make derive` has run; toys.source_for would
    # also re-derive the symbolic system (~75 s), which these tests never use
    if toys.generated_available(name):
        return load_system(name)
    src = toys.source_for(name)
    if src is None:
        return None
    return load_system(name, directory=src[0])


def system(name):
    s = _system(name)
    if s is None:
        pytest.skip(toys.SKIP_REASON.format(name=name))
    return s


def nabla(J, Jinv, a, b):
    """Levi-Civita connection of the left-invariant metric (paper, rigid-body section)."""
    return 0.5 * (np.cross(a, b) - (Jinv @ (np.cross(a @ J, b) + np.cross(b @ J, a)).T).T)


def _panels(T, panels, order):
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, T, panels + 1)
    return edges, x, w


def _ddt(vals, x, half):
    """Derivative of the polynomial interpolant on GL nodes x (in [-1, 1]) of each column."""
    L = np.polynomial.legendre
    c = L.legfit(x, vals, len(x) - 1)
    return L.legval(x, L.legder(c)).T / half


def functional_along(sol_eval, T, J, weights, eta=None, s=0.0, panels=24, order=18,
                     edges=None):
    """1/2 int w0|W0|^2 + w1|W1|^2 + w2|W2|^2 of R(t) exp(s hat(eta(t))), computed independently.

    ``sol_eval(t) -> (R (m,3,3), Omega (m,3))`` is the base curve and its body
    velocity; ``eta(t) -> (eta, eta')``.  The jets of the varied curve are
    built from Omega_s = vee(R_s^T dR_s/dt) and differentiated spectrally per
    panel (Legendre interpolation on Gauss nodes); nabla is the paper's
    formula.  Nothing of the generated code is used.  ``weights`` may instead be
    a callable ``(J, Jinv, W0, W1, W2) -> density (m,)`` (:func:`command_density`).
    ``edges``: the panel ends, in place of ``panels`` equal ones on ``[0, T]`` (a
    spline's knots, each interval split in ``panels``: the jets may jump there).
    """
    Jinv = np.linalg.inv(J)
    if edges is None:
        edges, x, w = _panels(T, panels, order)
    else:
        x, w = np.polynomial.legendre.leggauss(order)
        k = np.asarray(edges, float)
        edges = np.concatenate([np.linspace(a, b, panels + 1)[:-1] for a, b in zip(k[:-1], k[1:])]
                               + [k[-1:]])
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        half = 0.5 * (b - a)
        t = a + half * (x + 1.0)
        R, Om = sol_eval(t)
        if eta is not None and s != 0.0:
            e, de = eta(t)
            E = so3.exp(s * e)
            # R_s = R E: Omega_s = E^T Omega + J_r(s e) s e'
            Om = np.einsum("mji,mj->mi", E, Om) + np.einsum(
                "mij,mj->mi", so3.right_jacobian(s * e), s * de
            )
        W0 = Om
        W1 = _ddt(W0, x, half) + nabla(J, Jinv, W0, W0)
        W2 = _ddt(W1, x, half) + nabla(J, Jinv, W0, W1)
        if callable(weights):
            dens = weights(J, Jinv, W0, W1, W2)
        else:
            dens = sum(
                wk * np.einsum("mi,ij,mj->m", W, J, W)
                for wk, W in zip(weights, (W0, W1, W2)) if wk
            )
        total += half * float(w @ dens)
    return 0.5 * total


def command_density(C, K):
    """``|M|_J^2`` with the paper's plant, ``M = (C taudot + tau) / K``, ``tau = J W1``,
    ``taudot = J (W2 - nabla_W0 W1)``, written here from the plant."""

    def density(J, Jinv, W0, W1, W2):
        tau, taudot = W1 @ J.T, (W2 - nabla(J, Jinv, W0, W1)) @ J.T
        M = (C * taudot + tau) / K
        return np.einsum("mi,ij,mj->m", M, J, M)

    return density


def sol_eval(sol):
    def f(t):
        Y = sol(t)
        return Y[:, :9].reshape(-1, 3, 3), Y[:, 9:12]

    return f


def bump(T, c, power):
    """eta(t) = (4 t (T - t) / T^2)^power c (maximum |c| at T/2) and its derivative."""
    c = np.asarray(c, float)

    def f(t):
        u = 4 * t * (T - t) / T**2
        du = 4 * (T - 2 * t) / T**2
        return (u**power)[:, None] * c, (power * u ** (power - 1) * du)[:, None] * c

    return f


def random_problem(rng, J=None):
    ang = np.deg2rad(rng.uniform(0, 170))
    ax = rng.normal(size=3)
    ax /= np.linalg.norm(ax)
    R0 = so3.exp(rng.uniform(0, np.pi) * _unit(rng))
    R1 = R0 @ so3.exp(ang * ax)

    def om():
        return rng.uniform(0, 2.0) * _unit(rng)

    if J is None:
        if rng.uniform() < 0.5:
            J = PAPER_J
        else:
            A = rng.normal(size=(3, 3))
            J = A @ A.T + 0.3 * np.eye(3)
            J = J / np.trace(J) * rng.uniform(0.2, 3.0)
    return dict(T=rng.uniform(1, 8), R0=R0, RT=R1, Omega0=om(), OmegaT=om(), J=J)


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)
