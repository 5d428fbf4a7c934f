"""The CF4 step in numpy: the reference integrator and the vectorised partial step.

Same method, same stage order and same trivialised sensitivities as the C
kernel (``templates/c/kernels/cf4.h``; see there for the scheme), written
with the generated numpy ``stage`` / ``stage_jacobian`` functions, the
coefficients of :data:`sasaki.tableaux.CF4` and the group's step primitives
(:mod:`sasaki.backends.group_steps`: on SO(3) the exponentials of
:mod:`sasaki.so3` and the re-orthonormalisation of :mod:`sasaki.newton_schulz`;
every group field of the state, ``n_mat`` entries, stepped the same way).
The step's structure (which stage starts from which, the output factors, the
vector parts) is written once, in :func:`_scheme`; two arithmetics plug into it:

* :func:`cf4_integrate`: one state per step, with the tangent of the
  state-transition matrix (the fallback of ``integrate_fixed`` without C).
  One Python loop over steps: slow (tens of microseconds per step), but
  independent of the C code, so the tests also use it to cross-check the
  kernel.
* :func:`cf4_step`: one step from each of many states, each of its own
  length (the exact partial steps of :class:`sasaki.integration.Trajectory`).
"""
from __future__ import annotations

import numpy as np

from sasaki.backends import group_steps
from sasaki.group import DEFAULT_GROUP, Group, module_group
from sasaki.tableaux import CF4

__all__ = ["cf4_integrate", "cf4_step"]


def _scheme(start, evaluate, rotate, shift):
    """One step of :data:`sasaki.tableaux.CF4` from ``start``, in any arithmetic.

    ``evaluate(point)`` is a stage's stage map; ``rotate(base, G, c)`` a new
    point whose rotations are ``base``'s times ``exp(h sum_j c_j omega_j)``;
    ``shift(point, start, G, c)`` sets the vector part of ``point`` to
    ``start``'s plus ``h sum_j c_j k_j`` (``G``: the stage maps so far).
    Returns the new point, before its re-orthonormalisation.
    """
    points, G = [start], [evaluate(start)]
    for i, (base, alpha) in enumerate(CF4.stages, 1):
        point = rotate(points[base], G, alpha)
        shift(point, start, G, CF4.rk.a[i])
        points.append(point)
        G.append(evaluate(point))
    new = start
    for beta in CF4.output:
        new = rotate(new, G, beta)
    shift(new, start, G, CF4.rk.b)
    return new


def cf4_integrate(mod, y0, h, n_steps, params, sens=False):
    """Integrate with the generated numpy module ``mod`` (on its system's group,
    :func:`sasaki.group.module_group`).

    Returns ``states`` of shape ``(n_steps+1, n)``, and if ``sens`` also the
    trivialised STMs ``(n_steps+1, n_triv, n_triv)``.
    """
    G = module_group(mod)
    d, nm, shape = G.dim, G.n_mat, G.matrix_shape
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

    # a point is (state, tangent), a stage map (g, dg)
    def evaluate(point):
        y, T = point
        g = mod.stage(y, **params)
        dg = mod.stage_jacobian(y, **params) @ T if sens else None
        return g, dg

    def rotate(base, S, c):
        (ybase, Tbase), (ydst, Tdst) = base, (np.empty(n), np.empty((nt, nt)))
        for r in range(nrot):
            a = h * sum(c[j] * S[j][0][d * r : d * r + d] for j in range(len(c)) if c[j])
            E, Ad_inv, Jr = group_steps.factor(G, a)
            R = ybase[rot[r] : rot[r] + nm].reshape(shape)
            ydst[rot[r] : rot[r] + nm] = (R @ E).ravel()
            if sens:
                dc = h * sum(c[j] * S[j][1][d * r : d * r + d] for j in range(len(c)) if c[j])
                th = Tbase[rtriv[r] : rtriv[r] + d]
                Tdst[rtriv[r] : rtriv[r] + d] = Ad_inv @ th + Jr @ dc
        return ydst, Tdst

    def shift(point, start, S, c):
        (ydst, Tdst), (y, T) = point, start
        ydst[vec] = y[vec] + h * sum(c[j] * S[j][0][d * nrot :] for j in range(len(c)) if c[j])
        if sens:
            Tdst[vtriv] = T[vtriv] + h * sum(
                c[j] * S[j][1][d * nrot :] for j in range(len(c)) if c[j]
            )

    for k in range(n_steps):
        ynew, Pnew = _scheme((states[k], Phi), evaluate, rotate, shift)
        group_steps.reorthonormalise(G, ynew, rot)
        states[k + 1] = ynew
        if sens:
            Phi = Pnew
            stms[k + 1] = Phi
    return (states, stms) if sens else states


def cf4_step(stage, Y, h, rot, vec, group: Group | None = None):
    """One CF4 step of size ``h`` (scalar or ``shape=[m]``) from each state ``Y``
    (``shape=[m, n]``), vectorised; the arguments are those of
    :func:`sasaki.backends.rkmk.rkmk_step` (``group`` the system's, default SO(3)).

    Returns
    -------
    ndarray, shape=[m, n]
        The states after the step: the scheme of :func:`cf4_integrate` and of the
        C kernel (they agree to rounding, tested).
    """
    Y = np.ascontiguousarray(np.atleast_2d(Y), dtype=float)
    m = Y.shape[0]
    h = np.broadcast_to(np.asarray(h, dtype=float), (m,))[:, None]
    nr = len(rot)
    G = group if group is not None else DEFAULT_GROUP
    d, nm, shape = G.dim, G.n_mat, G.matrix_shape

    def combine(S, c, part):
        acc = 0.0
        for j in range(len(c)):
            if c[j]:
                acc = acc + c[j] * (S[j][:, : d * nr] if part == "r" else S[j][:, d * nr :])
        return h * acc

    def rotate(base, S, c):
        a = combine(S, c, "r")
        Z = np.empty_like(Y)
        for r, o in enumerate(rot):
            R = base[:, o : o + nm].reshape((m,) + shape)
            Z[:, o : o + nm] = (R @ G.exp(a[:, d * r : d * r + d])).reshape(m, nm)
        return Z

    def shift(Z, start, S, c):
        Z[:, vec] = start[:, vec] + combine(S, c, "v")

    Yn = _scheme(Y, stage, rotate, shift)
    group_steps.reorthonormalise(G, Yn, rot)
    return Yn
