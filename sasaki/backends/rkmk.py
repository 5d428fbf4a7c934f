"""Reference RKMK integrator in numpy (fallback of the C kernel's ``rk8`` entry points).

The same scheme, stage order and trivialised sensitivities as
``templates/c/kernels/rkmk.h`` (see there for the formulas): Munthe-Kaas
on an explicit tableau of :mod:`sasaki.tableaux`, with ``u' = J_r(u)^{-1}
Omega`` for each group field: the exact ``dexp^{-1}`` of SO(3), the Bernoulli
series of :mod:`sasaki.backends.group_steps` on SE(3) and SE(2).  Written once
more, from the generated numpy ``stage`` / ``stage_jacobian``, :mod:`sasaki.so3`
and the group's step primitives, so
the tests can cross-check the kernel; :func:`rkmk_step` is vectorised over
states and step lengths (the exact partial steps of
:class:`sasaki.integration.Trajectory`).
"""
from __future__ import annotations

import numpy as np

from sasaki import so3
from sasaki.backends import group_steps
from sasaki.group import DEFAULT_GROUP, Group, module_group
from sasaki.so3 import right_jacobian_inv_derivative as jrinv_derivative
from sasaki.tableaux import DOP853, Tableau

__all__ = ["rkmk_step", "rkmk_integrate", "jrinv_derivative"]


def rkmk_step(stage, Y, h, rot, vec, tableau: Tableau = DOP853, group: Group | None = None):
    """One RKMK step of length ``h`` from each state.

    Parameters
    ----------
    stage : the bound stage map, ``(m, n) -> (m, n_stage)`` (omegas, then the
        vector right-hand sides).
    Y : states, ``shape=[m, n]``.
    h : step lengths, scalar or ``shape=[m]``.
    rot, vec : group-field offsets and vector indices of the layout.
    tableau : the explicit tableau (default DOP853).
    group : the system's group (default SO(3)).

    Returns
    -------
    ``shape=[m, n]``: the states after the step.
    """
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    m = Y.shape[0]
    h = np.broadcast_to(np.asarray(h, dtype=float), (m,))[:, None]
    nr = len(rot)
    a, b = tableau.a, tableau.b
    G = group if group is not None else DEFAULT_GROUP
    d, nm, shape = G.dim, G.n_mat, G.matrix_shape
    Rs = [Y[:, o : o + nm].reshape((m,) + shape) for o in rot]
    v = Y[:, vec]

    ng = d * nr + len(vec)

    def combine(coef, K):
        inc = h * sum((c * k for c, k in zip(coef, K) if c != 0.0), np.zeros((m, ng)))
        out = np.empty_like(Y)
        us = [inc[:, d * r : d * r + d] for r in range(nr)]
        for r, o in enumerate(rot):
            out[:, o : o + nm] = (Rs[r] @ G.exp(us[r])).reshape(m, nm)
        out[:, vec] = v + inc[:, d * nr :]
        return out, us

    def slope(u, w):
        if group_steps.is_so3(G):
            return np.einsum("mij,mj->mi", so3.right_jacobian_inv(u), w)
        return group_steps.dexpinv(G, u, w)

    K: list = []
    for i in range(tableau.stages):
        Yi, us = combine(a[i, :i], K)
        g = np.asarray(stage(Yi), dtype=float).reshape(m, -1)
        Ki = g.copy()
        for r in range(nr):
            Ki[:, d * r : d * r + d] = slope(us[r], g[:, d * r : d * r + d])
        K.append(Ki)
    out, _ = combine(b, K)
    group_steps.reorthonormalise(G, out, rot)
    return out


def rkmk_integrate(mod, y0, h, n_steps, params, cols=None, tableau: Tableau = DOP853):
    """Integrate with the generated numpy module ``mod`` (on its system's group,
    :func:`sasaki.group.module_group`); one Python loop over steps.

    Returns ``states`` ``shape=[n_steps + 1, n]``, and with ``cols`` (indices
    into the trivialised layout) also the final tangent of those directions,
    ``shape=[n_triv, len(cols)]`` (the exact derivative of the discrete map).
    """
    G = module_group(mod)
    d, nm, shape = G.dim, G.n_mat, G.matrix_shape
    rot, rtriv = mod.ROT_OFFSETS, mod.ROT_TRIV_OFFSETS
    vec = np.array(mod.VEC_INDICES)
    vtriv = np.array(mod.VEC_TRIV_INDICES)
    nr = len(rot)
    states = np.empty((n_steps + 1, mod.N))
    states[0] = y0
    sens = cols is not None
    Phi = np.eye(mod.N_TRIV)[:, list(cols)] if sens else None
    a, b = tableau.a, tableau.b

    def combine(y, coef, K, dK):
        inc = h * sum((c * k for c, k in zip(coef, K) if c != 0.0), np.zeros(mod.N_STAGE))
        ynew = y.copy()
        us, Es, Ads, Jrs = [], [], [], []
        for r, o in enumerate(rot):
            u = inc[d * r : d * r + d]
            if group_steps.is_so3(G):
                E, Jr = so3.exp(u), so3.right_jacobian(u)
                Ad = E.T
            else:
                E, Ad, Jr = group_steps.factor(G, u)
            ynew[o : o + nm] = (y[o : o + nm].reshape(shape) @ E).ravel()
            us.append(u)
            Es.append(E)
            Ads.append(Ad)
            Jrs.append(Jr)
        ynew[vec] = y[vec] + inc[d * nr :]
        if not sens:
            return ynew, us, None, None
        dinc = h * sum((c * k for c, k in zip(coef, dK) if c != 0.0), np.zeros_like(Phi))
        T = np.empty_like(Phi)
        for r in range(nr):
            du = dinc[d * r : d * r + d]
            T[rtriv[r] : rtriv[r] + d] = Ads[r] @ Phi[rtriv[r] : rtriv[r] + d] + Jrs[r] @ du
        T[vtriv] = Phi[vtriv] + dinc[d * nr :]
        return ynew, us, T, dinc

    def slope(u, w):
        if group_steps.is_so3(G):
            return so3.right_jacobian_inv(u) @ w
        return group_steps.dexpinv(G, u, w)

    for k in range(n_steps):
        y = states[k]
        K: list[np.ndarray] = []
        dK: list[np.ndarray] = []
        for i in range(tableau.stages):
            Yi, us, Ti, dinc = combine(y, a[i, :i], K, dK)
            g = mod.stage(Yi, **params)
            Ki = g.copy()
            for r in range(nr):
                Ki[d * r : d * r + d] = slope(us[r], g[d * r : d * r + d])
            K.append(Ki)
            if sens:
                dg = mod.stage_jacobian(Yi, **params) @ Ti
                dKi = dg.copy()
                for r in range(nr):
                    Ji, D = group_steps.dexpinv_jacobians(G, us[r], g[d * r : d * r + d])
                    dKi[d * r : d * r + d] = (Ji @ dg[d * r : d * r + d]
                                              + D @ dinc[d * r : d * r + d])
                dK.append(dKi)
        ynew, _, Pnew, _ = combine(y, b, K, dK)
        group_steps.reorthonormalise(G, ynew[None], rot)
        states[k + 1] = ynew
        Phi = Pnew
    return (states, Phi) if sens else states
