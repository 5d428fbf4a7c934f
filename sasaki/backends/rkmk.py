"""Reference RKMK integrator in numpy (fallback of the C kernel's ``rk8`` entry points).

The same scheme, stage order and trivialised sensitivities as
``templates/c/kernels/rkmk.h`` (see there for the formulas): Munthe-Kaas
on an explicit tableau of :mod:`sasaki.tableaux`, with the exact
``dexp^{-1}`` of SO(3), ``u' = J_r(u)^{-1} Omega``.  Written once more, from
the generated numpy ``stage`` / ``stage_jacobian`` and :mod:`sasaki.so3`, so
the tests can cross-check the kernel; :func:`rkmk_step` is vectorised over
states and step lengths (the exact partial steps of
:class:`sasaki.integration.Trajectory`).
"""
from __future__ import annotations

import numpy as np

from sasaki import so3
from sasaki.newton_schulz import reorthonormalise
from sasaki.so3 import right_jacobian_inv_derivative as jrinv_derivative
from sasaki.tableaux import DOP853, Tableau

__all__ = ["rkmk_step", "rkmk_integrate", "jrinv_derivative"]


def rkmk_step(stage, Y, h, rot, vec, tableau: Tableau = DOP853):
    """One RKMK step of length ``h`` from each state.

    Parameters
    ----------
    stage : the bound stage map, ``(m, n) -> (m, n_stage)`` (omegas, then the
        vector right-hand sides).
    Y : states, ``shape=[m, n]``.
    h : step lengths, scalar or ``shape=[m]``.
    rot, vec : rotation offsets and vector indices of the layout.

    Returns
    -------
    ``shape=[m, n]``: the states after the step.
    """
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    m = Y.shape[0]
    h = np.broadcast_to(np.asarray(h, dtype=float), (m,))[:, None]
    nr = len(rot)
    a, b = tableau.a, tableau.b
    Rs = [Y[:, o : o + 9].reshape(m, 3, 3) for o in rot]
    v = Y[:, vec]

    ng = 3 * nr + len(vec)

    def combine(coef, K):
        inc = h * sum((c * k for c, k in zip(coef, K) if c != 0.0), np.zeros((m, ng)))
        out = np.empty_like(Y)
        us = [inc[:, 3 * r : 3 * r + 3] for r in range(nr)]
        for r, o in enumerate(rot):
            out[:, o : o + 9] = (Rs[r] @ so3.exp(us[r])).reshape(m, 9)
        out[:, vec] = v + inc[:, 3 * nr :]
        return out, us

    K: list = []
    for i in range(tableau.stages):
        Yi, us = combine(a[i, :i], K)
        g = np.asarray(stage(Yi), dtype=float).reshape(m, -1)
        Ki = g.copy()
        for r in range(nr):
            Ki[:, 3 * r : 3 * r + 3] = np.einsum(
                "mij,mj->mi", so3.right_jacobian_inv(us[r]), g[:, 3 * r : 3 * r + 3]
            )
        K.append(Ki)
    out, _ = combine(b, K)
    reorthonormalise(out, rot)
    return out


def rkmk_integrate(mod, y0, h, n_steps, params, cols=None, tableau: Tableau = DOP853):
    """Integrate with the generated numpy module ``mod``; one Python loop over steps.

    Returns ``states`` ``shape=[n_steps + 1, n]``, and with ``cols`` (indices
    into the trivialised layout) also the final tangent of those directions,
    ``shape=[n_triv, len(cols)]`` (the exact derivative of the discrete map).
    """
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
        us, Es, Jrs = [], [], []
        for r, o in enumerate(rot):
            u = inc[3 * r : 3 * r + 3]
            E = so3.exp(u)
            ynew[o : o + 9] = (y[o : o + 9].reshape(3, 3) @ E).ravel()
            us.append(u)
            Es.append(E)
            Jrs.append(so3.right_jacobian(u))
        ynew[vec] = y[vec] + inc[3 * nr :]
        if not sens:
            return ynew, us, None, None
        dinc = h * sum((c * k for c, k in zip(coef, dK) if c != 0.0), np.zeros_like(Phi))
        T = np.empty_like(Phi)
        for r in range(nr):
            du = dinc[3 * r : 3 * r + 3]
            T[rtriv[r] : rtriv[r] + 3] = Es[r].T @ Phi[rtriv[r] : rtriv[r] + 3] + Jrs[r] @ du
        T[vtriv] = Phi[vtriv] + dinc[3 * nr :]
        return ynew, us, T, dinc

    for k in range(n_steps):
        y = states[k]
        K: list[np.ndarray] = []
        dK: list[np.ndarray] = []
        for i in range(tableau.stages):
            Yi, us, Ti, dinc = combine(y, a[i, :i], K, dK)
            g = mod.stage(Yi, **params)
            Ki = g.copy()
            for r in range(nr):
                Ki[3 * r : 3 * r + 3] = so3.right_jacobian_inv(us[r]) @ g[3 * r : 3 * r + 3]
            K.append(Ki)
            if sens:
                dg = mod.stage_jacobian(Yi, **params) @ Ti
                dKi = dg.copy()
                for r in range(nr):
                    u, w = us[r], g[3 * r : 3 * r + 3]
                    dKi[3 * r : 3 * r + 3] = (
                        so3.right_jacobian_inv(u) @ dg[3 * r : 3 * r + 3]
                        + jrinv_derivative(u, w) @ dinc[3 * r : 3 * r + 3]
                    )
                dK.append(dKi)
        ynew, _, Pnew, _ = combine(y, b, K, dK)
        reorthonormalise(ynew[None], rot)
        states[k + 1] = ynew
        Phi = Pnew
    return (states, Phi) if sens else states
