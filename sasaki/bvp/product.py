"""The product first guess of an SE(3) problem: its rotation and its position solved apart.

For a block-diagonal metric ``diag(I_rr, m I3)`` the metric on SE(3) = SO(3) x R^3
is a product: along ``g = [[R, p], [0, 1]]`` the body twist is ``(omega, v)`` with
``p' = R v``, so ``|v|^2 = |p'|^2``, and the covariant derivative's translation part
is ``R^T`` times the world derivative (``nabla_xi eta = (.., omega x v_eta)`` for this
metric: the coupling terms of ``ad^T`` cancel).  Every family's functional then
splits into SO(3)'s with ``J = I_rr`` and ``m`` times the Euclidean one of ``p``,
whatever ``m``: the rotation is the SO(3) solve and the position the closed form of
the linear equation of the same family (geodesic ``p'' = 0``, cubic ``p'''' = 0``,
cubic in tension ``p'''' = eps^2 p''``, quintic in tension ``p^(6) = eps2^2 p^(4) -
eps1^2 p''``), its end derivatives the data's ``p' = R v``, ``p'' = R W1_v``.

:func:`product_curve` is that curve for the data of any SE(3) metric (its coupling
blocks dropped, its translation block taken as isotropic): exact when the metric is
such a product, and otherwise the first iterate of Newton on the true metric, far
closer than the flat screw motion when the translation is large.  Its jets are the
product curve's own, ``W_k = (omega_k, R^T p^(k+1))`` with ``omega_k`` the SO(3)
solution's: the jets of the product metric, in which the curve is exact (the jets of
the true metric along the same curve would not make it a solution either).

A metric measured at a reference point off the body's centre (``I = S^T D S`` with
``S = [[1, 0], [hat(c), 1]]`` and ``D`` block-diagonal: the velocity of the point at
``-c`` is ``v + c x omega``) couples rotation and translation, yet the right
translation ``g -> g h``, ``h = (1, -c)``, is an isometry onto ``D``'s left-invariant
metric that maps every body jet ``W_k`` to ``S W_k``: every family's solutions are
its solutions for ``D`` moved back.  So the product guess is solved in that frame, with
``c`` the one that removes the coupling (:func:`offset`, exact for such a metric, the
skew part's otherwise): the rotation on ``D_rr`` (``I_rr``'s Schur complement for such
a metric) and the position of the point at ``-c``, exact whenever ``D``'s translation
block is isotropic, however strong the coupling.
"""
from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
import scipy.linalg

from .. import so3
from ..errors import BVPConvergenceError
from .flat import expm_small
from .instance import Instance
from .level import initial_guess
from .paths import Family

__all__ = ["ProductCurve", "ProductPath", "euclidean_jets", "offset", "product_curve",
           "product_guesses", "product_metric"]

_log = logging.getLogger("sasaki.bvp")

#: the share of the solve's remaining time the rotation's solve may take
_SHARE = 0.3
#: the Taylor degree of :func:`_expm_stack` (that of sasaki.bvp.flat.expm_small)
_TAYLOR = 10


def _law(name: str, params: dict[str, Any]) -> tuple[int, dict[int, float]]:
    """The Euclidean equation of the family ``name``: ``(N, c)`` with ``p^(2N) = sum_j
    c[j] p^(j)``."""
    if name == "geodesic":
        return 1, {}
    if name == "cubic":
        return 2, {}
    if name == "cubic_tension":
        return 2, {2: params["eps"] ** 2}
    if name in ("quintic_tension", "natural_quintic_tension"):
        return 3, {4: params["eps2"] ** 2, 2: -params["eps1"] ** 2}
    raise ValueError(f"no product guess for the problem {name!r}")


def euclidean_jets(name: str, params: dict[str, Any], T: float, known0: dict[int, np.ndarray],
                   knownT: dict[int, np.ndarray], t: np.ndarray,
                   stacked: bool = False) -> np.ndarray:
    """The derivatives ``(p, p', .., p^(2N - 1))`` at ``t`` of the Euclidean solution of
    the family ``name``: ``(len(t), 2N, 3)``.

    ``known0``, ``knownT``: derivative order -> ``(3,)`` world vector at each end (``N``
    of them each).  The state ``z = (p, .., p^(2N - 1))`` of each axis is ``expm(A t)
    z(0)`` with ``A`` the companion matrix; the unknown initial derivatives solve the
    rows of the end data.  ``stacked``: every ``expm(A t)`` at once (:func:`_expm_stack`,
    equal to rounding), else one :func:`~sasaki.bvp.flat.expm_small` per time (the
    first guess's numbers).
    """
    N, c = _law(name, params)
    A = np.zeros((2 * N, 2 * N))
    A[np.arange(2 * N - 1), np.arange(1, 2 * N)] = 1.0
    for j, cj in c.items():
        A[-1, j] = cj
    E = expm_small(A * T)
    k0, kT = sorted(known0), sorted(knownT)
    unk = [j for j in range(2 * N) if j not in known0]
    z0 = np.zeros((2 * N, 3))
    z0[k0] = np.array([known0[j] for j in k0])
    rhs = np.array([knownT[j] for j in kT]) - E[kT][:, k0] @ z0[k0]
    z0[unk] = np.linalg.solve(E[kT][:, unk], rhs)
    if stacked:
        return np.einsum("mij,jk->mik", _expm_stack(A, np.asarray(t, float)), z0)
    # expm_small, not scipy's: on a loaded machine scipy's expm at each sample took more
    # than the SE(3) Newton itself (sasaki.bvp.flat.expm_small)
    return np.array([expm_small(A * s) @ z0 for s in t])


def _expm_stack(A: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``expm(A t_i)`` for every ``t_i``, ``(len(t), d, d)``: scaling and squaring of the
    Taylor polynomial of :func:`~sasaki.bvp.flat.expm_small`, one scaling for the
    whole stack, numpy's stacked products."""
    X = A[None] * t[:, None, None]
    norm = float(np.abs(X).sum(axis=1).max(initial=0.0))
    sc = max(0, math.ceil(math.log2(8.0 * norm))) if 0.0 < norm < math.inf else 0
    X = X * 2.0**-sc
    eye = np.eye(A.shape[0])
    E = eye + X / _TAYLOR
    for k in range(_TAYLOR - 1, 0, -1):
        E = eye + (X @ E) / k
    for _ in range(sc):
        E = E @ E
    return E


def _ends(spec, data: tuple, R0: np.ndarray, RT: np.ndarray) -> tuple[dict, dict]:
    """The world derivatives of the position given at both ends (order -> ``(3,)``)."""
    T, g0, gT, Om0, OmT, W1_0, W1_T = data
    k0: dict[int, np.ndarray] = {0: g0[:3, 3]}
    kT: dict[int, np.ndarray] = {0: gT[:3, 3]}
    if spec.name != "geodesic":
        k0[1], kT[1] = R0 @ Om0[3:], RT @ OmT[3:]
    if spec.name == "quintic_tension":
        k0[2], kT[2] = R0 @ W1_0[3:], RT @ W1_T[3:]
    elif spec.name == "natural_quintic_tension":
        k0[3] = kT[3] = np.zeros(3)
    return k0, kT


def _rotation(spec, params: dict[str, Any], data: tuple, seconds: float, solve_bvp):
    """The rotation's solve on ``J = I_rr`` by ``solve_bvp``: a curve ``t -> (R (m, 3,
    3), omega jets (m, order + 1, 3))``; raises its ``BVPConvergenceError``."""
    T, g0, gT, Om0, OmT, W1_0, W1_T = data
    Irr = params["I"][:3, :3]  # the rotation block of the decoupled frame's metric
    limit = seconds if math.isfinite(seconds) else None
    if spec.name == "geodesic":
        # no geodesic problem on SO(3): the SE(3) one without translation (its own
        # product guess is its flat guess, no recursion)
        pose0, poseT = np.eye(4), np.eye(4)
        pose0[:3, :3], poseT[:3, :3] = g0[:3, :3], gT[:3, :3]
        metric = scipy.linalg.block_diag(Irr, np.eye(3))
        sol = solve_bvp("geodesic", T, pose0, poseT, group="SE3", metric=metric,
                        time_limit=limit)
        nm, d = 16, 6
    else:
        kw = {p: params[p] for p in spec.scalars}
        if spec.name == "quintic_tension":
            kw.update(W1_0=W1_0[:3], W1_T=W1_T[:3])
        sol = solve_bvp(spec.name, T, g0[:3, :3], gT[:3, :3], Om0[:3], OmT[:3], J=Irr,
                        time_limit=limit, **kw)
        nm, d = 9, 3

    def curve(t):
        Y = np.asarray(sol(t), float)
        R = Y[:, :nm].reshape(-1, int(math.isqrt(nm)), int(math.isqrt(nm)))[:, :3, :3]
        jets = Y[:, nm:].reshape(len(t), -1, d)[:, : spec.order + 1, :3]
        return R, jets

    return curve


def offset(metric: np.ndarray) -> np.ndarray:
    """The reference-point shift ``c`` of an SE(3) metric (module docstring): ``vee`` of
    the skew part of ``I_tt^-1 I_tr``, zero exactly for a block-diagonal metric."""
    X = np.linalg.solve(metric[3:, 3:], metric[3:, :3])
    return so3.vee(0.5 * (X - X.T))


def _shift(c: np.ndarray) -> np.ndarray:
    """``S = [[1, 0], [hat(c), 1]]``: the body twist in the frame of :func:`offset`."""
    S = np.eye(6)
    S[3:, :3] = so3.hat(c)
    return S


def _decoupled(params: dict[str, Any], data: tuple, c: np.ndarray) -> tuple[dict, tuple]:
    """The parameters (the metric ``S^-T I S^-1``) and the data of the frame at ``-c``."""
    S, Si = _shift(c), _shift(-c)
    h = np.eye(4)
    h[:3, 3] = -c

    def tw(x):
        return None if x is None else S @ x

    T, g0, gT, Om0, OmT, W1_0, W1_T = data
    return ({**params, "I": Si.T @ params["I"] @ Si},
            (T, g0 @ h, gT @ h, tw(Om0), tw(OmT), tw(W1_0), tw(W1_T)))


class ProductCurve:
    """A product first guess (:func:`product_curve`): ``curve(t (m,))`` its states ``(m,
    16 + 6 (order + 1))``, and ``metric``, the product metric whose jets they are (the
    curve is exact in it; the jets of another metric along the same curve differ by
    that metric's connection, :mod:`sasaki.bvp.least_cost`)."""

    def __init__(self, states, metric: np.ndarray) -> None:
        self._states = states
        self.metric = metric

    def __call__(self, t) -> np.ndarray:
        return self._states(t)

    def stacked(self, t) -> np.ndarray:
        """The same states, the position's exponentials all at once (equal to
        rounding, :func:`euclidean_jets`): for the cost of the curve, not the guess."""
        return self._states(t, stacked=True)


def product_curve(spec, params: dict[str, Any], data: tuple, budget, solve_bvp,
                  frame: bool = True) -> ProductCurve | None:
    """The product first guess of the SE(3) problem ``spec`` with ``data`` (the validated
    ``(T, g0, gT, xi0, xiT, W1_0, W1_T)``; ``solve_bvp`` solves the rotation, passed in
    so that this module does not import :mod:`sasaki.bvp.solve`): a curve ``t (m,) ->
    states (m, 16 + 6 (order + 1))``, or ``None`` when it does not apply (another
    group, a minimum-command problem, no translation to solve for) or the rotation's
    solve fails within its share of the ``budget`` (:class:`~sasaki.bvp.budget.TimeBudget`, read only on SE(3)).
    Solved in the frame of the metric's :func:`offset` and moved back (``frame=False``:
    in the given frame, the coupling blocks dropped), a :class:`ProductCurve` whose
    ``metric`` is :func:`product_metric`'s (``frame=False``: ``diag(I_rr, tr(I_tt)/3
    I3)`` of the given ``I``)."""
    if spec.group != "SE3" or spec.commands:
        # the minimum command's translation drives its rotation (the force's command
        # carries omega x f): no product of SO(3)'s and a Euclidean solution solves it
        return None
    seconds = _SHARE * budget.remaining()
    if seconds <= 0.0:  # the time limit is spent already: no rotation solve to run
        _log.info("product guess skipped: the time limit is spent")
        return None
    full = np.asarray(params["I"], float)
    c = offset(full)
    shifted = frame and bool(np.any(c))
    if shifted:
        params, data = _decoupled(params, data, c)
    T, g0, gT = data[0], data[1], data[2]
    if spec.name == "geodesic" and not np.any(g0[:3, 3]) and not np.any(gT[:3, 3]):
        return None  # the flat guess is the product guess already
    try:
        rotation = _rotation(spec, params, data, seconds, solve_bvp)
    except BVPConvergenceError as e:
        _log.info("product guess skipped: its rotation did not solve (%s)", e)
        return None
    k0, kT = _ends(spec, data, g0[:3, :3], gT[:3, :3])
    order = spec.order

    def curve(t, stacked=False):
        t = np.asarray(t, float)
        R, om = rotation(t)
        z = euclidean_jets(spec.name, params, T, k0, kT, t, stacked)
        Y = np.zeros((len(t), 16 + 6 * (order + 1)))
        g = np.zeros((len(t), 4, 4))
        g[:, :3, :3], g[:, :3, 3], g[:, 3, 3] = R, z[:, 0], 1.0
        W = Y[:, 16:].reshape(len(t), order + 1, 6)
        W[:, :, :3] = om
        # the translation jets R^T p^(k+1) (the covariant derivative of the product)
        W[:, :, 3:] = np.einsum("mji,mkj->mki", R, z[:, 1 : order + 2])
        if shifted:  # back to the given frame: g h^-1, and S^-1 on every jet
            g[:, :3, 3] += R @ c
            W[:, :, 3:] -= np.cross(c, W[:, :, :3])
        Y[:, :16] = g.reshape(len(t), 16)
        return Y

    metric = product_metric(full) if frame else _isotropic(full)
    return ProductCurve(curve, metric)


def product_guesses(spec, params: dict[str, Any], data: tuple, budget, solve_bvp):
    """``(first, product)``: the first guess of Newton and the start of the product
    continuation (:func:`product_curve`; both ``None`` where it does not apply).  For a
    coupled metric the first guess is the product curve in the given frame: Newton
    converged from it where it diverged from the one of :func:`offset`'s frame
    (battery seed 2026 #3 cubic and #7 quintic in tension), and the continuation from
    the latter where it stalled from the former (#0 cubic in tension)."""
    product = product_curve(spec, params, data, budget, solve_bvp)
    if product is None or not np.any(offset(np.asarray(params["I"], float))):
        return product, product
    first = product_curve(spec, params, data, budget, solve_bvp, frame=False)
    return (product if first is None else first), product


def product_metric(metric: np.ndarray) -> np.ndarray:
    """The product metric whose solutions :func:`product_curve` gives exactly: in the
    frame of :func:`offset` ``c``, ``diag(D_rr, tr(D_tt)/3 I3)`` with ``D = S^-T I
    S^-1`` (its coupling dropped, its translation block made isotropic of the same
    trace), moved back, ``S^T diag(..) S``; ``diag(I_rr, tr(I_tt)/3 I3)`` when ``c``
    is zero."""
    c = offset(np.asarray(metric, float))
    S = _shift(c)
    D = _shift(-c).T @ metric @ _shift(-c) if np.any(c) else metric
    P = _isotropic(D)
    return S.T @ P @ S if np.any(c) else P


def _isotropic(D: np.ndarray) -> np.ndarray:
    """``diag(D_rr, tr(D_tt)/3 I3)``: the coupling dropped, the translation block made
    isotropic of the same trace."""
    P = np.zeros((6, 6))
    P[:3, :3] = D[:3, :3]
    P[3:, 3:] = np.trace(D[3:, 3:]) / 3.0 * np.eye(3)
    return P


class ProductPath:
    """The data as given with the metric ``(1 - s) P + s I``, ``P`` the
    :func:`product_metric` of ``I``, from the product solution at ``s = 0``."""

    def begin(self, ctx, rung) -> Family | None:
        """The family, or ``None`` without a product guess."""
        curve = ctx.problem.product
        if curve is None:
            return None
        key = ctx.spec.metric
        full, P = np.asarray(ctx.params[key], float), product_metric(ctx.params[key])

        def instance(s: float) -> Instance:
            if s == 1.0:
                return ctx.full
            s = min(1.0, max(0.0, s))
            bound = ctx.system.bind(**{**ctx.params, key: (1.0 - s) * P + s * full})
            T, g0, g1, xi0, xi1, w0, w1 = ctx.data
            return Instance(ctx.spec, T, g0, g1, xi0, xi1, w0, w1, bound=bound)

        return Family(instance, initial_guess(ctx.spec, ctx.full, curve, rung.M)[0])
