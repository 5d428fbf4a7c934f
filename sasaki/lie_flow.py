"""Geodesics of a left-invariant metric on any group of the seam (:mod:`sasaki.group`).

The metric is ``<xi, eta> = xi^T I eta`` on the algebra, ``I`` symmetric
positive definite ``shape=[dim, dim]``, left-translated over the group.  Its
geodesics are the Euler–Poincaré flow (body momentum ``mu = I xi``)::

    I xi-dot = ad*_xi (I xi),     ad*_xi mu = ad_xi^T mu,     g-dot = g hat(xi),

where ``ad_xi eta = vee([hat(xi), hat(eta)])`` and ``ad*_xi`` is its dual,
``<ad*_xi mu, eta> = <mu, ad_xi eta>`` (the sign of a left-invariant metric:
on SO(3), ``J Omega-dot = (J Omega) x Omega``, Euler's equations).  Along a
geodesic the spatial momentum ``Ad_{g^{-1}}^T mu`` (the dual ``Ad*_{g^{-1}}``,
the transpose of the adjoint of ``g^{-1}``) and the energy ``xi^T I xi / 2``
are constant.

The flow is stepped by Runge–Kutta–Munthe-Kaas of order 4 (Munthe-Kaas, BIT 39,
1999; Iserles, Munthe-Kaas, Nørsett & Zanna, Acta Numerica 9, 2000): on each
step ``g(t_n + s) = g_n exp(u(s))`` with ``u(0) = 0`` and
``u-dot = J_r(u)^{-1} xi`` (the group's right Jacobian inverse is ``dexp^{-1}``
of the left-trivialised velocity), integrated together with the twist by the
classical four-stage tableau, and ``g_{n+1} = g_n exp(u_{n+1})``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sasaki import so3
from sasaki.errors import InputError
from sasaki.group import Group
from sasaki.validation import integer, positive, real_array

__all__ = ["LieGeodesic", "integrate_geodesic"]

Array = NDArray[np.float64]

#: the integrators :func:`integrate_geodesic` knows
METHODS = ("rkmk4",)

#: relative asymmetry of ``I`` that is still taken as symmetric
_SYMMETRY_TOL = 1e-12


def _ad(group: Group, x: Array) -> Array:
    """``ad_x``, ``shape=[dim, dim]``: the group's own ``ad`` when it has one,
    else (SO(3)) ``hat(x)``, since ``ad_x y = x cross y`` there."""
    ad = getattr(group, "ad", None)
    if ad is not None:
        return np.asarray(ad(x), dtype=np.float64)
    return so3.hat(x)


@dataclass(frozen=True, eq=False)
class LieGeodesic:
    """A geodesic of a left-invariant metric, sampled on a uniform grid.

    Attributes
    ----------
    group : Group
        The configuration group.
    I : ndarray, shape=[dim, dim]
        The metric (for a rigid body its inertia, kg m^2 and kg).
    t : ndarray, shape=[n_steps + 1]
        Times (s), ``t[0] = 0`` and ``t[-1] = T``.
    g : ndarray, shape=[n_steps + 1, *group.matrix_shape]
        Poses ``g(t_k)``.
    xi : ndarray, shape=[n_steps + 1, dim]
        Body twists ``xi(t_k)``, ``g-dot = g hat(xi)`` (rad/s, m/s).
    method : str
        The integrator.
    """

    group: Group
    I: Array  # noqa: E741 (the paper's metric 𝕀)
    t: Array
    g: Array
    xi: Array
    method: str

    def body_momentum(self) -> Array:
        """``mu = I xi``, ``shape=[n_steps + 1, dim]``."""
        return np.asarray(self.xi @ self.I.T, dtype=np.float64)

    def spatial_momentum(self) -> Array:
        """``Ad_{g^{-1}}^T (I xi)``, ``shape=[n_steps + 1, dim]``: constant along a geodesic."""
        Ad_inv = self.group.adjoint(self.group.inverse(self.g))
        mu = self.body_momentum()
        return np.asarray(np.einsum("kji,kj->ki", Ad_inv, mu), dtype=np.float64)

    def energy(self) -> Array:
        """``xi^T I xi / 2``, ``shape=[n_steps + 1]``: constant along a geodesic."""
        return np.asarray(0.5 * np.einsum("ki,ki->k", self.xi, self.body_momentum()),
                          dtype=np.float64)


def _finite(v: ArrayLike, name: str, shape: tuple[int, ...], what: str) -> Array:
    """``v`` as a new finite float64 array of ``shape`` (``what`` names the group)."""
    a = real_array(v, name, f"a finite real array of shape {shape}")
    if a.shape != shape:
        raise InputError(f"{name} must have shape {shape} for {what}; got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(f"{name} must be finite; got a NaN or inf entry in {name}")
    return a


def _metric(I: ArrayLike, dim: int, what: str) -> Array:  # noqa: E741
    """``I`` checked: finite, ``shape=[dim, dim]``, symmetric, positive definite."""
    M = _finite(I, "I", (dim, dim), what)
    scale = float(np.abs(M).max(initial=0.0))
    asym = float(np.abs(M - M.T).max(initial=0.0))
    if asym > _SYMMETRY_TOL * max(scale, 1.0):
        raise InputError(f"I must be symmetric; I - I^T has an entry of {asym:.3g}: "
                         "pass (I + I^T) / 2")
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        eig = float(np.linalg.eigvalsh(M).min())
        raise InputError(f"I must be positive definite; its smallest eigenvalue is "
                         f"{eig:.3g}") from None
    return M


def _inputs(group: Any, I: ArrayLike, g0: ArrayLike, xi0: ArrayLike,  # noqa: E741
            T: Any, n_steps: Any, method: Any) -> tuple[Array, Array, Array, float, int]:
    """Every argument of :func:`integrate_geodesic` checked, in the order they are passed."""
    if not isinstance(group, Group):
        raise InputError(f"group must be a sasaki.group.Group (SO3(), SE3(), SE2(), "
                         f"MatrixGroup(basis)); got {type(group).__name__}")
    M = _metric(I, group.dim, group.name)
    g = _finite(g0, "g0", tuple(group.matrix_shape), group.name)
    xi = _finite(xi0, "xi0", (group.dim,), group.name)
    Tf = positive(T, "T")
    n = integer(n_steps, "n_steps", 1)
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(map(repr, METHODS))}; "
                         f"got {method!r}")
    return M, g, xi, Tf, n


def _rkmk4_step(group: Group, M: Array, Minv: Array, g: Array, xi: Array,
                h: float) -> tuple[Array, Array]:
    """One step of RKMK4 from ``(g, xi)`` by ``h``: the next pose and twist."""

    def rhs(u: Array, x: Array) -> tuple[Array, Array]:
        du = group.right_jacobian_inv(u) @ x
        dx = Minv @ (_ad(group, x).T @ (M @ x))
        return du, dx

    u0 = np.zeros(group.dim)
    k1u, k1x = rhs(u0, xi)
    k2u, k2x = rhs(0.5 * h * k1u, xi + 0.5 * h * k1x)
    k3u, k3x = rhs(0.5 * h * k2u, xi + 0.5 * h * k2x)
    k4u, k4x = rhs(h * k3u, xi + h * k3x)
    u = h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
    x = xi + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
    return group.compose(g, group.exp(u)), x


def integrate_geodesic(group: Group, I: ArrayLike, g0: ArrayLike, xi0: ArrayLike,  # noqa: E741
                       T: float, n_steps: int, *, method: str = "rkmk4") -> LieGeodesic:
    """The geodesic of the left-invariant metric ``I`` from ``g0`` with body twist
    ``xi0``, over ``[0, T]`` in ``n_steps`` equal steps (the module docstring).

    Parameters
    ----------
    group : Group
        The configuration group (:class:`sasaki.group.SO3`, ``SE3``, ``SE2``,
        ``MatrixGroup``).
    I : array_like, shape=[dim, dim]
        Symmetric positive-definite metric on the algebra, in the group's twist
        coordinates (SE(3): ``(omega, v)``, e.g. ``diag(J, m I_3)``).
    g0 : array_like, shape=group.matrix_shape
        Initial pose.
    xi0 : array_like, shape=[dim]
        Initial body twist (rad/s, m/s).
    T : float
        Final time (s), positive.
    n_steps : int
        Number of steps, at least 1; the error of RKMK4 is ``O((T / n_steps)^4)``.
    method : {"rkmk4"}, optional
        The integrator.

    Returns
    -------
    LieGeodesic
        Times, poses and twists at the ``n_steps + 1`` grid points.

    Raises
    ------
    InputError
        An argument is of the wrong type, shape or value (named in the message).

    Examples
    --------
    >>> import numpy as np
    >>> from sasaki.group import SO3
    >>> geo = integrate_geodesic(SO3(), np.diag([1.0, 2.0, 3.0]), np.eye(3),
    ...                          [0.1, 1.0, 0.1], 1.0, 100)
    >>> bool(np.ptp(geo.energy()) < 1e-9)
    True
    """
    M, g, xi, Tf, n = _inputs(group, I, g0, xi0, T, n_steps, method)
    Minv: Array = np.asarray(np.linalg.inv(M), dtype=np.float64)
    h = Tf / n
    gs = np.empty((n + 1,) + tuple(group.matrix_shape))
    xis = np.empty((n + 1, group.dim))
    gs[0], xis[0] = g, xi
    for k in range(n):
        g, xi = _rkmk4_step(group, M, Minv, g, xi, h)
        gs[k + 1], xis[k + 1] = g, xi
    t = np.linspace(0.0, Tf, n + 1)
    for a in (M, t, gs, xis):
        a.setflags(write=False)
    return LieGeodesic(group=group, I=M, t=t, g=gs, xi=xis, method=method)
