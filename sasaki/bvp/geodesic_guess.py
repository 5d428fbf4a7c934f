"""The first guess of the SE(3) geodesic: the discrete geodesic of least energy.

Newton on the geodesic's shooting problem from the screw motion or the product
curve converges, for a strongly coupled metric (a body in water: added mass of
220 to 480 kg against an inertia of 5 to 23 kg m^2), to a geodesic that meets the
end poses but is not the one of least energy: it spins at 100 rad/s where the
least one turns at 10 (the benchmark's pairs, ``benchmarks/bench_se3.py``, on
about half of them).  The least-energy geodesic is the Riemannian log, and the
one geomstats' collocation finds where it converges.

The guess here minimises the discrete energy of ``N + 1`` poses ``g_0 = g0, ..,
g_N = gT`` at the times ``t_k = k T / N``,

    E = N / (2 T) sum_k |log(g_k^{-1} g_{k+1})|_I^2,

from the screw motion ``g0 exp(t_k X)``, ``X = log(g0^{-1} gT)``: a least-squares
problem (residuals ``sqrt(N / T) L^T u_k``, ``I = L L^T``) solved by
Levenberg-Marquardt with the exact Jacobian (``d u_k`` is ``J_r(u_k)^{-1}`` of a
right perturbation of ``g_{k+1}`` and ``-J_r(-u_k)^{-1}`` of one of ``g_k``).
Descending the energy it stays on the least branch, where Newton on the
shooting problem jumps.  The solve then shoots on ``SEGMENTS`` segments whose
nodes are the discrete poses (single shooting of a geodesic that spins is too
sensitive to its start for Newton to stay near the guess), the twists the
segments' ``u_k N / T`` interpolated at their midpoints.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import leastsq

from .. import se3, so3

__all__ = ["POSES", "SEGMENTS", "discrete_geodesic", "start"]

#: discrete poses ``N + 1`` of the guess's path: ``N`` intervals
POSES = 8
#: the shooting segments the guess starts (its nodes the discrete poses)
SEGMENTS = POSES
#: Levenberg-Marquardt's relative tolerances (a guess: Newton polishes it)
_TOL = 1e-4


def discrete_geodesic(T: float, g0: np.ndarray, gT: np.ndarray, I: np.ndarray,  # noqa: E741
                      N: int = POSES) -> tuple[np.ndarray, np.ndarray]:
    """The poses ``(N + 1, 4, 4)`` of least discrete energy from ``g0`` to ``gT`` and the
    body twists ``(N, 6)`` of their intervals, ``log(g_k^{-1} g_{k+1}) N / T``."""
    X = se3.log(se3.inverse(g0) @ gT)
    base = g0 @ se3.exp(np.linspace(0.0, 1.0, N + 1)[:, None] * X)
    Lt = np.sqrt(N / T) * np.linalg.cholesky(I).T
    path = _Path(base, Lt)
    n = 6 * (N - 1)
    # MINPACK's lmder as least_squares(method="lm") calls it (its factor, diag,
    # gtol and evaluation cap), without that wrapper's per-call overhead
    x = leastsq(path.residual, np.zeros(n), Dfun=path.jacobian, full_output=True,
                xtol=_TOL, ftol=_TOL, gtol=1e-8, maxfev=100 * n, factor=100.0)[0]
    g, u, _ = path.at(x)
    return g, u * (N / T)


class _Path:
    """The poses ``g_k = base_k exp(d_k)`` (``d_0 = d_N = 0``: the ends fixed) of an
    iterate ``z`` (the interior ``d_k`` stacked) and their steps ``u_k =
    log(g_k^{-1} g_{k+1})``, kept for the last ``z``: Levenberg-Marquardt asks for the
    residual and the Jacobian at the same point, and the poses are most of either."""

    def __init__(self, base: np.ndarray, Lt: np.ndarray) -> None:
        self.base, self.Lt = base, Lt
        self.z: np.ndarray | None = None
        self.value: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.jz: np.ndarray | None = None
        self.jvalue: np.ndarray | None = None

    def at(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(g (N + 1, 4, 4), u (N, 6), d (N - 1, 6))`` at ``z``."""
        if self.z is None or not np.array_equal(z, self.z):
            self.z = z.copy()  # kept apart: lmder reuses its arrays in place
            d = self.z.reshape(-1, 6)
            g = self.base.copy()
            g[1:-1] = g[1:-1] @ se3.exp(d)
            u = se3.log(se3.inverse(g[:-1]) @ g[1:])
            self.value = (g, u, d)
        assert self.value is not None
        return self.value

    def residual(self, z: np.ndarray) -> np.ndarray:
        """The residuals ``Lt u_k`` stacked, ``(6 N,)``."""
        return (self.at(z)[1] @ self.Lt.T).ravel()

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        """:func:`_jacobian` at ``z``, kept for the last ``z`` (leastsq checks its shape
        at the start, where lmder asks for it again), a copy each time: lmder
        factorises the array it is given in place."""
        if self.jz is None or not np.array_equal(z, self.jz):
            self.jz, self.jvalue = z.copy(), _jacobian(self.Lt, *self.at(z)[1:])
        assert self.jvalue is not None
        return self.jvalue.copy()


def _jacobian(Lt: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The residuals' Jacobian ``(6 N, 6 (N - 1))`` in the interior ``d_k``: block row
    ``k`` has ``Lt J_r(u_k)^-1 J_r(d_{k+1})`` at ``d_{k+1}`` and ``-Lt J_r(-u_k)^-1
    J_r(d_k)`` at ``d_k`` (both Jacobian inverses of one call, ``J_r`` of the fixed
    ends the identity)."""
    N = len(u)
    inv, Jd = _right_jacobians(np.concatenate((u, -u)), d)
    J = np.zeros((N, 6, N - 1, 6))
    k = np.arange(N - 1)
    J[k, :, k, :] = Lt @ inv[:N - 1] @ Jd
    J[k + 1, :, k, :] = -Lt @ inv[N + 1:] @ Jd
    return J.reshape(6 * N, 6 * (N - 1))


def _right_jacobians(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(se3.right_jacobian_inv(x), se3.right_jacobian(y))``, the same numbers, with
    one :func:`sasaki.se3.q_block` call for both (``J_r(x) = J_l(-x)``): the blocks
    ``[[A, 0], [-A Q A, A]]`` and ``[[J, 0], [Q, J]]``."""
    m = len(x)
    w = -np.concatenate((x, y))
    Q = se3.q_block(w[:, :3], w[:, 3:])
    A, J = so3.left_jacobian_inv(w[:m, :3]), so3.left_jacobian(w[m:, :3])
    inv, jac = np.zeros((m, 6, 6)), np.zeros((len(y), 6, 6))
    inv[:, :3, :3] = inv[:, 3:, 3:] = A
    inv[:, 3:, :3] = -(A @ Q[:m] @ A)
    jac[:, :3, :3] = jac[:, 3:, 3:] = J
    jac[:, 3:, :3] = Q[m:]
    return inv, jac


def _curve(T: float, g: np.ndarray, u: np.ndarray):
    """``t -> states (m, 16 + 6)`` of the discrete path: the pose along each interval's
    one-parameter subgroup, the twist interpolated linearly between the intervals'
    midpoints (extrapolated beyond the first and the last)."""
    N = len(u)
    h = T / N
    mid = (np.arange(N) + 0.5) * h
    slope = np.diff(u, axis=0) / h

    def states(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        i = np.clip((t / h).astype(int), 0, N - 1)
        pose = g[i] @ se3.exp((t - i * h)[:, None] * u[i])
        j = np.clip(np.searchsorted(mid, t) - 1, 0, N - 2)
        W = u[j] + (t - mid[j])[:, None] * slope[j]
        return np.concatenate([pose.reshape(len(t), 16), W], axis=1)

    return states


def start(spec: Any, data: tuple, params: dict[str, Any], initial: Any, segments: Any,
          continuation: Any) -> tuple[Any, Any]:
    """``(initial, segments)`` for :func:`sasaki.solve_bvp`: the discrete geodesic's
    curve and :data:`SEGMENTS` for the SE(3) geodesic when the caller gave neither,
    continuation is on (``continuation=False`` keeps Newton from the flat guess) and
    an end pose has a translation; the caller's own otherwise."""
    if (spec.name != "geodesic" or spec.group != "SE3" or initial is not None
            or segments is not None or continuation is False):
        return initial, segments
    T, g0, gT = data[0], data[1], data[2]
    if not np.any(g0[:3, 3]) and not np.any(gT[:3, 3]):
        # a rotation alone (the product guess's own solve, product.py): the screw
        # motion is its guess, the discrete path's time would double every solve's
        return initial, segments
    g, u = discrete_geodesic(T, g0, gT, np.asarray(params[spec.metric], dtype=float))
    return _curve(T, g, u), SEGMENTS
