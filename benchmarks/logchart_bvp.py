"""The boundary-value baseline: ``scipy.integrate.solve_bvp`` in a logarithmic chart, numpy RHS.

The approach of the paper's published scripts: the curve is written as
``R(t) = R0 exp(hat(xi(t)))``, so ``xi' = J_r(xi)^{-1} Omega`` (``J_r`` the
right Jacobian of ``exp``, :mod:`sasaki.so3`), and the jets ``W0 .. W_order``
follow the generated numpy right-hand side of the system (the same equations
as sasaki's, evaluated vectorised over the mesh).  ``scipy.integrate.solve_bvp``
then solves the collocation problem at ``tol = 1e-3`` from a 50-node mesh
with the straight-line initial guess ``xi(t) = (t / T) log(R0^T R1)`` and
zero jets, its Jacobians by its own finite differences (no ``fun_jac``).

Boundary conditions (``order`` 4: the natural quintic; 2: the cubic):
``xi(0) = 0``, ``W0(0) = Omega0``, ``xi(T) = log(R0^T R1)``,
``W0(T) = Omega1`` and, for the natural quintic, ``W2(0) = W2(T) = 0``.
"""
from __future__ import annotations

import numpy as np

from sasaki import so3

__all__ = ["log_chart_bvp"]


def log_chart_bvp(system_np, data: dict, params: dict, order: int, tol: float = 1e-3,
                  nodes: int = 50):
    """Solve one problem with ``scipy.integrate.solve_bvp`` in the log chart.

    Parameters
    ----------
    system_np : a ``System`` loaded with ``backend="numpy"`` (``cubic`` or
        ``quintic_tension``).
    data : ``T``, ``R0``, ``R1`` (3, 3), ``Omega0``, ``Omega1`` (3,).
    params : the system's parameters (``J`` and the tensions).
    order : 2 (cubic) or 4 (natural quintic in tension).

    Returns
    -------
    scipy's ``solve_bvp`` result (``.status`` 0 on success; ``.sol(t)`` rows:
    ``xi`` (3), then ``W0 .. W_order``).
    """
    from scipy.integrate import solve_bvp as sp_bvp

    b = system_np.bind(**params)
    nj = order + 1
    R0, T = np.asarray(data["R0"], float), float(data["T"])
    X = so3.log(R0.T @ np.asarray(data["RT"], float))

    def f(t, Y):
        xi = Y[:3].T
        m = xi.shape[0]
        full = np.zeros((m, system_np.n))
        full[:, :9] = (R0 @ so3.exp(xi)).reshape(m, 9)
        full[:, 9:] = Y[3:].T
        dv = b.rhs(full)[:, 9:]
        dxi = np.einsum("mij,mj->mi", so3.right_jacobian_inv(xi), Y[3:6].T)
        return np.vstack([dxi.T, dv.T])

    def bc(ya, yb):
        r = [ya[:3], ya[3:6] - data["Omega0"], yb[:3] - X, yb[3:6] - data["OmegaT"]]
        if order == 4:
            r += [ya[9:12], yb[9:12]]
        return np.concatenate(r)

    t = np.linspace(0.0, T, nodes)
    Y = np.zeros((3 + 3 * nj, t.size))
    Y[:3] = np.outer(X, t / T)
    return sp_bvp(f, bc, t, Y, tol=tol)
