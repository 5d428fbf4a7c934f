"""Reference CF4 integrator in numpy (fallback of ``integrate_fixed`` without C).

Same method, same stage order and same trivialised sensitivities as the C
kernel (``templates/c/cf4_kernel.c.jinja``; see there for the scheme), written
with the generated numpy ``stage`` / ``stage_jacobian`` functions.  One Python
loop over steps: slow (tens of microseconds per step), but independent of the
C code, so the tests also use it to cross-check the kernel.
"""
from __future__ import annotations

import numpy as np

__all__ = ["so3_exp", "so3_right_jacobian", "cf4_integrate"]


def _coeffs(a):
    t2 = float(a @ a)
    if t2 < 0.25:
        out = []
        for m in (1, 2, 3):
            r = 1.0
            for k in range(7, 0, -1):
                r = 1.0 - t2 / ((2 * k + m - 1) * (2 * k + m)) * r
            out.append(r / (1, 1, 2, 6)[m])
        return t2, out[0], out[1], out[2]
    t = np.sqrt(t2)
    s = np.sin(t)
    sh = np.sin(0.5 * t) / (0.5 * t)
    return t2, s / t, 0.5 * sh * sh, (t - s) / (t2 * t)


def _hat(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def so3_exp(a):
    """exp(hat(a)) for one 3-vector (Rodrigues, series for small angles)."""
    t2, s1, s2, _ = _coeffs(a)
    return (1.0 - s2 * t2) * np.eye(3) + s1 * _hat(a) + s2 * np.outer(a, a)


def so3_right_jacobian(a):
    """Jr(a): d/de exp(hat(a + e d)) = exp(hat(a)) hat(Jr(a) d)."""
    t2, _, s2, s3 = _coeffs(a)
    return (1.0 - s3 * t2) * np.eye(3) - s2 * _hat(a) + s3 * np.outer(a, a)


_S2 = (0.5, 0.0, 0.0, 0.0)
_S3 = (0.0, 0.5, 0.0, 0.0)
_S4R = (-0.5, 0.0, 1.0, 0.0)
_S4V = (0.0, 0.0, 1.0, 0.0)
_O1 = (3 / 12, 2 / 12, 2 / 12, -1 / 12)
_O2 = (-1 / 12, 2 / 12, 2 / 12, 3 / 12)
_OV = (1 / 6, 2 / 6, 2 / 6, 1 / 6)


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
            a = h * sum(c[j] * G[j][3 * r : 3 * r + 3] for j in range(4) if c[j])
            E = so3_exp(a)
            R = ybase[rot[r] : rot[r] + 9].reshape(3, 3)
            ydst[rot[r] : rot[r] + 9] = (R @ E).ravel()
            if sens:
                dc = h * sum(c[j] * dG[j][3 * r : 3 * r + 3] for j in range(4) if c[j])
                th = Tbase[rtriv[r] : rtriv[r] + 3]
                Tdst[rtriv[r] : rtriv[r] + 3] = E.T @ th + so3_right_jacobian(a) @ dc

    def vec_update(ybase, Tbase, G, dG, c, ydst, Tdst):
        ydst[vec] = ybase[vec] + h * sum(c[j] * G[j][3 * nrot :] for j in range(4) if c[j])
        if sens:
            Tdst[vtriv] = Tbase[vtriv] + h * sum(
                c[j] * dG[j][3 * nrot :] for j in range(4) if c[j]
            )

    for k in range(n_steps):
        y = states[k]
        G = [None] * 4
        dG = [None] * 4
        Y = [y.copy() for _ in range(4)]
        T = [Phi.copy() for _ in range(4)]
        G[0], dG[0] = evaluate(Y[0], T[0])
        for i, (cr, cv, base) in enumerate(((_S2, _S2, 0), (_S3, _S3, 0), (_S4R, _S4V, 1)), 1):
            src_y, src_T = (y, Phi) if base == 0 else (Y[1], T[1])
            rot_factor(src_y, src_T, G, dG, cr, Y[i], T[i])
            vec_update(y, Phi, G, dG, cv, Y[i], T[i])
            G[i], dG[i] = evaluate(Y[i], T[i])
        ytmp, Ttmp = y.copy(), Phi.copy()
        rot_factor(y, Phi, G, dG, _O1, ytmp, Ttmp)
        ynew, Pnew = y.copy(), Phi.copy()
        rot_factor(ytmp, Ttmp, G, dG, _O2, ynew, Pnew)
        vec_update(y, Phi, G, dG, _OV, ynew, Pnew)
        for r in range(nrot):  # one Newton-Schulz step, as the C kernel
            R = ynew[rot[r] : rot[r] + 9].reshape(3, 3)
            ynew[rot[r] : rot[r] + 9] = (R @ (1.5 * np.eye(3) - 0.5 * (R.T @ R))).ravel()
        states[k + 1] = ynew
        if sens:
            Phi = Pnew
            stms[k + 1] = Phi
    return (states, stms) if sens else states
