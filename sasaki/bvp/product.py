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

import bisect
import functools
import logging
import math
from typing import Any

import numpy as np
import scipy.linalg

from .. import so3
from ..errors import BVPConvergenceError
from .flat import expm_small
from .instance import Instance
from .level import Deferred, initial_guess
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
    rows of the end data (:func:`_euclidean_start`).  ``stacked``: every ``expm(A t)``
    at once (:func:`_expm_stack`, equal to rounding), else one
    :func:`~sasaki.bvp.flat.expm_small` per time (the first guess's numbers).
    """
    return _euclidean_at(*_euclidean_start(name, params, T, known0, knownT), T, t, stacked)


def _euclidean_start(name: str, params: dict[str, Any], T: float,
                     known0: dict[int, np.ndarray],
                     knownT: dict[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, expm(A T), z(0))`` of :func:`euclidean_jets`: what does not depend on the
    times (a product curve computes it once)."""
    N, c = _law(name, params)
    k0, kT = sorted(known0), sorted(knownT)
    A, E, E_known, E_unknown, at_k0, at_unk = _blocks(N, tuple(sorted(c.items())), float(T),
                                                      tuple(k0), tuple(kT))
    z0 = np.zeros((2 * N, 3))
    z0[at_k0] = Z = np.array([known0[j] for j in k0])  # Z: the same numbers as z0[k0]
    rhs = np.array([knownT[j] for j in kT]) - E_known @ Z
    z0[at_unk] = np.linalg.solve(E_unknown, rhs)
    return A, E, z0


@functools.lru_cache(maxsize=64)
def _blocks(N: int, c: tuple[tuple[int, float], ...], T: float, k0: tuple[int, ...],
            kT: tuple[int, ...]) -> tuple:
    """``(A, E, E[kT][:, k0], E[kT][:, unknown], at k0, at unknown)`` of :func:`_flow`
    and the derivative orders known at both ends: the end rows' blocks, kept
    (read-only), and the rows of ``k0`` and of the unknowns (a slice where they are
    consecutive: the same rows written)."""
    A, E = _flow(N, c, T)
    unk = [j for j in range(2 * N) if j not in k0]
    E_known, E_unknown = E[list(kT)][:, list(k0)], E[list(kT)][:, unk]
    E_known.flags.writeable = E_unknown.flags.writeable = False
    return A, E, E_known, E_unknown, _rows(list(k0)), _rows(unk)


def _rows(rows: list[int]) -> slice | list[int]:
    """``rows`` as a slice when they are consecutive, else themselves."""
    if rows and rows == list(range(rows[0], rows[-1] + 1)):
        return slice(rows[0], rows[-1] + 1)
    return rows


@functools.lru_cache(maxsize=64)
def _flow(N: int, c: tuple[tuple[int, float], ...], T: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A, expm(A T))`` of the companion matrix ``A`` of ``p^(2N) = sum_j c_j p^(j)``:
    a function of the family, its tensions and the horizon only, kept (read-only) for
    the solves that share them."""
    A = np.zeros((2 * N, 2 * N))
    A[np.arange(2 * N - 1), np.arange(1, 2 * N)] = 1.0
    for j, cj in c:
        A[-1, j] = cj
    E = expm_small(A * T)
    A.flags.writeable = E.flags.writeable = False
    return A, E


def _euclidean_at(A: np.ndarray, E: np.ndarray, z0: np.ndarray, T: float, t: np.ndarray,
                  stacked: bool) -> np.ndarray:
    """:func:`euclidean_jets` at ``t`` from :func:`_euclidean_start`'s ``(A, E, z0)``."""
    if stacked:
        return np.einsum("mij,jk->mik", _expm_stack(A, np.asarray(t, float)), z0)
    # expm_small, not scipy's: on a loaded machine scipy's expm at each sample took more
    # than the SE(3) Newton itself (sasaki.bvp.flat.expm_small).  At t = T its value is
    # E (the same product A T), at t = 0 the identity (z0 itself): not recomputed
    out = np.empty((len(t),) + z0.shape)
    for i, s in enumerate(np.asarray(t, float).tolist()):
        out[i] = z0 if s == 0.0 else (E if s == T else expm_small(A * s)) @ z0
    return out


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

    traj, side = sol.trajectory, math.isqrt(nm)

    def curve(t):
        Y = _states_at(traj, t)
        R = Y[:, :nm].reshape(-1, side, side)[:, :3, :3]
        jets = Y[:, nm:].reshape(len(t), -1, d)[:, : spec.order + 1, :3]
        return R, jets

    return curve


def _states_at(traj, t: np.ndarray) -> np.ndarray:
    """``traj(t)`` (a :class:`~sasaki.integration.Trajectory`), its own step times read
    off its states: at a step time ``t_k`` (its last, where a node repeats) a trajectory
    returns ``states[k]``, no partial step; other times by ``traj(t)``."""
    t = np.asarray(t, float)
    if t.ndim == 1 and t.size <= _FEW:
        # the nodes of a guess: floats and bisect, searchsorted(side="right") of the steps
        steps, ts = traj.t.tolist(), t.tolist()
        k = [bisect.bisect_right(steps, s) - 1 for s in ts]
        if all(j >= 0 and steps[j] == s for j, s in zip(k, ts)):
            return traj.states[k]
    elif t.ndim == 1:
        kk = np.searchsorted(traj.t, t, side="right") - 1
        if bool((kk >= 0).all()) and bool((traj.t[kk] == t).all()):
            return traj.states[kk]
    return np.asarray(traj(t), float)


#: the most times :func:`_states_at` looks up in floats (numpy's calls cost more below)
_FEW = 16


def offset(metric: np.ndarray) -> np.ndarray:
    """The reference-point shift ``c`` of an SE(3) metric (module docstring): ``vee`` of
    the skew part of ``I_tt^-1 I_tr``, zero exactly for a block-diagonal metric."""
    if not metric[3:, :3].any():  # block-diagonal: no coupling, c = 0 (no solve)
        return np.zeros(3)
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
    solve fails within its share of the ``budget``
    (:class:`~sasaki.bvp.budget.TimeBudget`, read only on SE(3)).
    Solved in the frame of the metric's :func:`offset` and moved back (``frame=False``:
    in the given frame, the coupling blocks dropped), a :class:`ProductCurve` whose
    ``metric`` is :func:`product_metric`'s (``frame=False``: ``diag(I_rr, tr(I_tt)/3
    I3)`` of the given ``I``)."""
    if not _applies(spec):
        return None
    full = np.asarray(params["I"], float)
    return _product_curve(spec, params, data, budget, solve_bvp, frame, full, offset(full))


def _applies(spec) -> bool:
    """A problem the product curve is posed for: on SE(3), not a minimum-command one
    (its translation drives its rotation, the force's command carrying omega x f: no
    product of SO(3)'s and a Euclidean solution solves it)."""
    return spec.group == "SE3" and not spec.commands


def _product_curve(spec, params: dict[str, Any], data: tuple, budget, solve_bvp, frame: bool,
                   full: np.ndarray, c: np.ndarray) -> ProductCurve | None:
    """:func:`product_curve` on SE(3), given the metric ``full`` as floats and its
    :func:`offset` ``c`` (:func:`product_guesses` computes it once for both curves)."""
    seconds = _SHARE * budget.remaining()
    if seconds <= 0.0:  # the time limit is spent already: no rotation solve to run
        _log.info("product guess skipped: the time limit is spent")
        return None
    shifted = frame and bool(c.any())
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
    start: list = []  # the position's (A, E, z0), solved at the first call

    def curve(t, stacked=False):
        t = np.asarray(t, float)
        R, om = rotation(t)
        if not start:
            start.extend(_euclidean_start(spec.name, params, T, k0, kT))
        z = _euclidean_at(*start, T, t, stacked)
        Y = np.zeros((len(t), 16 + 6 * (order + 1)))
        g = Y[:, :16].reshape(len(t), 4, 4)  # a view: each row's 16 entries split
        g[:, :3, :3], g[:, :3, 3], g[:, 3, 3] = R, z[:, 0], 1.0
        W = Y[:, 16:].reshape(len(t), order + 1, 6)
        W[:, :, :3] = om
        # the translation jets R^T p^(k+1) (the covariant derivative of the product)
        W[:, :, 3:] = np.einsum("mji,mkj->mki", R, z[:, 1 : order + 2])
        if shifted:  # back to the given frame: g h^-1, and S^-1 on every jet
            g[:, :3, 3] += R @ c
            W[:, :, 3:] -= np.cross(c, W[:, :, :3])
        return Y

    metric = _product_metric(full, c) if frame else _isotropic(full)
    return ProductCurve(curve, metric)


def product_guesses(spec, params: dict[str, Any], data: tuple, budget, solve_bvp):
    """``(first, product)``: the first guess of Newton and the start of the product
    continuation (:func:`product_curve`; both ``None`` where it does not apply).  For a
    coupled metric the first guess is the product curve in the given frame: Newton
    converged from it where it diverged from the one of :func:`offset`'s frame
    (battery seed 2026 #3 cubic and #7 quintic in tension), and the continuation from
    the latter where it stalled from the former (#0 cubic in tension).  The latter is
    then a :class:`~sasaki.bvp.level.Deferred`, solved when first read (the ladder's
    product rung, the least-cost check of the cubics): a solve that converges from the
    first guess without them runs one rotation solve, not two.  Where the first fails,
    the latter is solved at once and starts Newton."""
    if not _applies(spec):
        return None, None
    full = np.asarray(params["I"], float)
    c = offset(full)
    if not c.any():
        product = _product_curve(spec, params, data, budget, solve_bvp, True, full, c)
        return product, product
    first = _product_curve(spec, params, data, budget, solve_bvp, False, full, c)
    if first is None:
        product = _product_curve(spec, params, data, budget, solve_bvp, True, full, c)
        return product, product
    return first, Deferred(
        lambda: _product_curve(spec, params, data, budget, solve_bvp, True, full, c))


def product_metric(metric: np.ndarray) -> np.ndarray:
    """The product metric whose solutions :func:`product_curve` gives exactly: in the
    frame of :func:`offset` ``c``, ``diag(D_rr, tr(D_tt)/3 I3)`` with ``D = S^-T I
    S^-1`` (its coupling dropped, its translation block made isotropic of the same
    trace), moved back, ``S^T diag(..) S``; ``diag(I_rr, tr(I_tt)/3 I3)`` when ``c``
    is zero."""
    metric = np.asarray(metric, float)
    return _product_metric(metric, offset(metric))


def _product_metric(metric: np.ndarray, c: np.ndarray) -> np.ndarray:
    """:func:`product_metric` of ``metric`` given its :func:`offset` ``c``."""
    if not c.any():
        return _isotropic(metric)
    S = _shift(c)
    return S.T @ _isotropic(_shift(-c).T @ metric @ _shift(-c)) @ S


def _isotropic(D: np.ndarray) -> np.ndarray:
    """``diag(D_rr, tr(D_tt)/3 I3)``: the coupling dropped, the translation block made
    isotropic of the same trace."""
    P = np.zeros((6, 6))
    P[:3, :3] = D[:3, :3]
    P[3, 3] = P[4, 4] = P[5, 5] = np.trace(D[3:, 3:]) / 3.0  # the rest of the block stays 0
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
