"""Reference CF4 integrator in numpy (fallback of ``integrate_fixed`` without C).

Same method, same stage order and same trivialised sensitivities as the C
kernel (``templates/c/kernels/cf4.h``; see there for the scheme), written
with the generated numpy ``stage`` / ``stage_jacobian`` functions, the
coefficients of :data:`sasaki.tableaux.CF4` and the single-vector
exponential of :mod:`sasaki.so3` and the re-orthonormalisation of
:mod:`sasaki.newton_schulz`.  One Python loop over steps: slow (tens of
microseconds per step), but independent of the C code, so the tests also use
it to cross-check the kernel.
"""
from __future__ import annotations

import numpy as np

from sasaki import so3
from sasaki.newton_schulz import reorthonormalise
from sasaki.tableaux import CF4

__all__ = ["cf4_integrate"]


def cf4_integrate(mod, y0, h, n_steps, params, sens=False):
    """Integrate with the generated numpy module ``mod``.

    Returns ``states`` of shape ``(n_steps+1, n)``, and if ``sens`` also the
    trivialised STMs ``(n_steps+1, n_triv, n_triv)``.
    """
    n, nt = mod.N, mod.N_TRIV
    rot, rtriv = mod.ROT_OFFSETS, mod.ROT_TRIV_OFFSETS
    vec = np.array(mod.VEC_INDICES)
    vtriv = np.array(mod.VEC_TRIV_INDICES)
    nrot = len(rot)
    states = np.empty((n_steps + 1, n))
    states[0] = y0
    stms = np.empty((n_steps + 1, nt, nt)) if sens else None
    Phi = np.eye(nt)
    if sens:
        stms[0] = Phi

    def evaluate(y, T):
        g = mod.stage(y, **params)
        dg = mod.stage_jacobian(y, **params) @ T if sens else None
        return g, dg

    def rot_factor(ybase, Tbase, G, dG, c, ydst, Tdst):
        for r in range(nrot):
            a = h * sum(c[j] * G[j][3 * r : 3 * r + 3] for j in range(len(c)) if c[j])
            E = so3.exp1(a)
            R = ybase[rot[r] : rot[r] + 9].reshape(3, 3)
            ydst[rot[r] : rot[r] + 9] = (R @ E).ravel()
            if sens:
                dc = h * sum(c[j] * dG[j][3 * r : 3 * r + 3] for j in range(len(c)) if c[j])
                th = Tbase[rtriv[r] : rtriv[r] + 3]
                Tdst[rtriv[r] : rtriv[r] + 3] = E.T @ th + so3.right_jacobian1(a) @ dc

    def vec_update(ybase, Tbase, G, dG, c, ydst, Tdst):
        ydst[vec] = ybase[vec] + h * sum(c[j] * G[j][3 * nrot :] for j in range(len(c)) if c[j])
        if sens:
            Tdst[vtriv] = Tbase[vtriv] + h * sum(
                c[j] * dG[j][3 * nrot :] for j in range(len(c)) if c[j]
            )

    for k in range(n_steps):
        y = states[k]
        G = [None] * CF4.rk.stages
        dG = [None] * CF4.rk.stages
        Y = [y.copy() for _ in range(CF4.rk.stages)]
        T = [Phi.copy() for _ in range(CF4.rk.stages)]
        G[0], dG[0] = evaluate(Y[0], T[0])
        for i, (base, alpha) in enumerate(CF4.stages, 1):
            rot_factor(Y[base], T[base], G, dG, alpha, Y[i], T[i])
            vec_update(y, Phi, G, dG, CF4.rk.a[i], Y[i], T[i])
            G[i], dG[i] = evaluate(Y[i], T[i])
        ynew, Pnew = y, Phi
        for beta in CF4.output:
            ysrc, Tsrc = ynew, Pnew
            ynew, Pnew = y.copy(), Phi.copy()
            rot_factor(ysrc, Tsrc, G, dG, beta, ynew, Pnew)
        vec_update(y, Phi, G, dG, CF4.rk.b, ynew, Pnew)
        reorthonormalise(ynew, rot)  # as the C kernel
        states[k + 1] = ynew
        if sens:
            Phi = Pnew
            stms[k + 1] = Phi
    return (states, stms) if sens else states
