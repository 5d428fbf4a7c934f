"""Multiple shooting on SO(3) with exact CF4 sensitivities, damped Newton, continuation.

Unknowns (``Iterate``): the unknown initial jets ``u0`` of the problem
(:mod:`sasaki.bvp.problems`) and, for ``M`` segments, the full states at the
``M - 1`` interior nodes.  Node rotations are updated on the group,
``R_i <- R_i exp(hat(d theta_i))``.

Residuals, all on the group:

* continuity at node ``i``: ``[vee log(R_i^T Rend_{i-1}), vend_{i-1} - v_i]``;
* end: ``[vee log(R1^T Rend_{M-1}), matched jets of vend_{M-1} - targets]``.

Jacobian (exact): the discrete flow's trivialised STM from
``integrate_fixed_sens`` (perturbation ``R -> R exp(hat(theta))``) composed
with ``d log(A^T B exp(hat theta)) = J_r^{-1}(x) theta`` at the segment end and
``d log(exp(-hat delta) X) = -J_l^{-1}(x) delta`` at the node, ``x`` the
current logarithm.  Newton steps are damped by a backtracking line search on
``|F|_2``.  Convergence: ``|F|_inf <= tol`` and the Newton step from the
accepted iterate ``|dz|_inf <= step_tol * max(1, |z|_inf)`` (the step is then
applied).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sasaki import so3

from .kernel import SensKernel
from .problems import STATE, TRIV

__all__ = ["Iterate", "Shooter", "euclidean_guess"]


# ---------------------------------------------------------------------------
# Initial guess: the Euclidean (flat, J = I) linear problem in the log chart
# ---------------------------------------------------------------------------
def _companion(spec, params):
    if spec.order == 2:
        d = 4
        c = np.zeros(d)  # x'''' = eps^2 x''
        c[2] = params.get("eps", 0.0) ** 2
    else:
        d = 6
        c = np.zeros(d)  # x^(6) = eps2^2 x^(4) - eps1^2 x''
        c[4] = params["eps2"] ** 2
        c[2] = -params["eps1"] ** 2
    A = np.zeros((d, d))
    A[np.arange(d - 1), np.arange(1, d)] = 1.0
    A[d - 1] = c
    return A


def _expm(A):
    """``exp(A)`` of a small matrix: scaling and squaring of an 18-term Taylor sum.

    ``scipy.linalg.expm`` costs milliseconds per call on a busy machine for
    these 4x4 / 6x6 companion matrices; after scaling ``|A / 2^s|_1 <= 1/2``
    the truncation is below ``0.5^19 / 19! ~ 1e-23``, far below rounding.
    """
    nrm = float(np.abs(A).sum(axis=0).max())
    s = max(0, int(math.ceil(math.log2(nrm))) + 1) if nrm > 0.5 else 0
    B = A / 2.0**s
    E = np.eye(A.shape[0])
    term = np.eye(A.shape[0])
    for k in range(1, 19):
        term = term @ B / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def euclidean_guess(spec, params, T, X, Om0, Om1, jets0, jetsT, times):
    """Jets ``W0..W_order`` at ``times`` of the flat problem ``R = R0 exp(hat(x))``.

    ``x`` solves the linear Euclidean ODE of the problem (per axis) with
    ``x(0) = 0``, ``x(T) = X``, ``x'(0) = Omega0``, ``x'(T) = J_r(X)^{-1} Omega1``
    and the extra jet conditions (``W_k ~ x^(k+1)``).  Exact for ``J = I`` and
    motion about one fixed axis.  Returns ``(x (m, 3), jets (m, order+1, 3))``.
    """
    A = _companion(spec, params)
    d = A.shape[0]
    E = _expm(A * T)
    known = {0: np.zeros(3), 1: np.asarray(Om0, float)}
    for f, v in jets0.items():
        known[int(f[1:]) + 1] = np.asarray(v, float)
    endc = {0: np.asarray(X, float), 1: so3.right_jacobian_inv(X) @ np.asarray(Om1, float)}
    for f, v in jetsT.items():
        endc[int(f[1:]) + 1] = np.asarray(v, float)
    unk = [i for i in range(d) if i not in known]
    rows = sorted(endc)
    Z0 = np.zeros((d, 3))
    for i, v in known.items():
        Z0[i] = v
    M = E[np.ix_(rows, unk)]
    rhs = np.stack([endc[r] for r in rows]) - E[rows] @ Z0
    Z0[unk] = np.linalg.solve(M, rhs)
    times = np.asarray(times, float)
    Zt = np.stack([_expm(A * t) @ Z0 for t in times])  # (m, d, 3)
    x = Zt[:, 0]
    jets = Zt[:, 1 : spec.order + 2].copy()
    jets[:, 0] = np.einsum("mij,mj->mi", so3.right_jacobian(x), jets[:, 0])
    return x, jets


# ---------------------------------------------------------------------------
# Single-matrix fast paths of so3.log / right_jacobian_inv / left_jacobian_inv
# (the same formulas; numpy's per-call overhead dominates for one 3x3, and the
# residual calls them once per segment and iteration)
# ---------------------------------------------------------------------------
def _log1(Q):
    """``so3.log`` of one rotation ``(3, 3)``; angles > pi/2 go to ``so3.log``."""
    q = Q.tolist()
    c = 0.5 * (q[0][0] + q[1][1] + q[2][2] - 1.0)
    if not c >= 0.0:  # far from the identity (or NaN): the general, stable-at-pi code
        return so3.log(Q)
    w0 = 0.5 * (q[2][1] - q[1][2])
    w1 = 0.5 * (q[0][2] - q[2][0])
    w2 = 0.5 * (q[1][0] - q[0][1])
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    r = math.atan2(s, c) / s if s > 0.0 else 1.0
    return np.array([r * w0, r * w1, r * w2])


def _jinv1(x, sign):
    """``I + sign/2 hat(x) + d hat(x)^2``: ``J_r^{-1}`` (sign +1) or ``J_l^{-1}`` (-1)."""
    a, b, c = float(x[0]), float(x[1]), float(x[2])
    t2 = a * a + b * b + c * c
    if t2 < 1e-4:  # series of d = 1/t^2 - (1 + cos t)/(2 t sin t); truncation < 1e-20
        d = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 / 1209600.0))
    else:
        t = math.sqrt(t2)
        d = 1.0 / t2 - (1.0 + math.cos(t)) / (2.0 * t * math.sin(t))
    e = 1.0 - d * t2
    h = 0.5 * sign
    return np.array([
        [e + d * a * a, -h * c + d * a * b, h * b + d * a * c],
        [h * c + d * b * a, e + d * b * b, -h * a + d * b * c],
        [-h * b + d * c * a, h * a + d * c * b, e + d * c * c],
    ])


# ---------------------------------------------------------------------------
# Iterates and the shooting residual
# ---------------------------------------------------------------------------
@dataclass
class Iterate:
    u0: np.ndarray  # unknown initial jets, (k0,)
    nodes: list = field(default_factory=list)  # interior node states, each (n,)

    def copy(self):
        return Iterate(self.u0.copy(), [y.copy() for y in self.nodes])

    def vector(self):
        return np.concatenate([self.u0] + [y for y in self.nodes]) if self.nodes else self.u0


class Shooter:
    """Residual, Jacobian and Newton for one problem instance (``M`` segments, ``n`` steps each)."""

    def __init__(self, spec, bound, T, R0, R1, y0_known, targets, segments, steps, kernel=None):
        self.spec = spec
        self.bound = bound
        self.kernel = kernel if kernel is not None else SensKernel(bound)
        self.last_jac = None  # the last Jacobian computed (for chord iterations)
        self.T = float(T)
        self.R0 = R0
        self.R1 = R1
        self.y0_known = y0_known  # full initial state with the unknown jets zeroed
        self.targets = targets  # dict field -> (3,) at t = T
        self.M = int(segments)
        self.steps = int(steps)
        self.ucols = spec.unknown_cols()
        self.k0 = self.ucols.size
        self.nt = spec.n_triv
        self.ucols_state = np.concatenate(
            [np.arange(spec.n)[STATE[f]] for f in spec.unknown]
        )
        self.match_triv = [TRIV[f] for f in spec.matched]
        self.match_state = [STATE[f] for f in spec.matched]
        self.t_nodes = np.linspace(0.0, self.T, self.M + 1)
        self.n_unknowns = self.k0 + (self.M - 1) * self.nt
        self.all_cols = np.arange(self.nt)

    # -- states ----------------------------------------------------------------
    def start_states(self, it: Iterate):
        y0 = self.y0_known.copy()
        y0[self.ucols_state] = it.u0
        return [y0] + list(it.nodes)

    def _h(self, i):
        return (self.t_nodes[i + 1] - self.t_nodes[i]) / self.steps

    def integrate(self, it, sens):
        starts = self.start_states(it)
        outs = []
        for i, y in enumerate(starts):
            h = self._h(i)
            if sens:
                # only the columns Newton uses: the unknown jets of the first segment
                cols = self.ucols if i == 0 else self.all_cols
                outs.append(self.kernel.run(y, self.t_nodes[i], h, self.steps, cols))
            else:
                outs.append((self.bound.integrate_fixed(y, self.t_nodes[i], h, self.steps), None))
        return starts, outs

    # -- residual --------------------------------------------------------------
    def residual(self, it, jac=False):
        starts, outs = self.integrate(it, jac)
        nt, k0, M = self.nt, self.k0, self.M
        F = np.empty(self.n_unknowns)
        Jm = np.zeros((self.n_unknowns, self.n_unknowns)) if jac else None
        row = 0
        for i in range(M):
            states, stm = outs[i]
            yend = states[-1]
            Rend = yend[:9].reshape(3, 3)
            last = i == M - 1
            Rref = self.R1 if last else starts[i + 1][:9].reshape(3, 3)
            x = _log1(Rref.T @ Rend)
            if last:
                pairs = zip(self.match_state, self.spec.matched)
                rv = [yend[s] - self.targets[f] for s, f in pairs]
                Fi = np.concatenate([x] + rv)
            else:
                Fi = np.concatenate([x, yend[9:] - starts[i + 1][9:]])
            F[row : row + Fi.size] = Fi
            if jac:
                # columns of the segment's own start
                if i == 0:
                    cols = slice(0, k0)
                    S = stm  # already the unknown columns
                else:
                    c = k0 + (i - 1) * nt
                    cols = slice(c, c + nt)
                    S = stm
                Jr_inv = _jinv1(x, 1.0)
                if last:
                    block = np.vstack([Jr_inv @ S[0:3]] + [S[s] for s in self.match_triv])
                else:
                    block = np.vstack([Jr_inv @ S[0:3], S[3:]])
                Jm[row : row + Fi.size, cols] = block
                if not last:
                    c = k0 + i * nt
                    Jm[row : row + 3, c : c + 3] = -_jinv1(x, -1.0)
                    Jm[row + 3 : row + nt, c + 3 : c + nt] = -np.eye(nt - 3)
            row += Fi.size
        return F, Jm, outs

    def apply(self, it, dz, alpha=1.0):
        new = Iterate(it.u0 + alpha * dz[: self.k0], [])
        for i, y in enumerate(it.nodes):
            d = alpha * dz[self.k0 + i * self.nt : self.k0 + (i + 1) * self.nt]
            z = y.copy()
            z[:9] = (y[:9].reshape(3, 3) @ so3.exp(d[:3])).ravel()
            z[9:] = y[9:] + d[3:]
            new.nodes.append(z)
        return new

    def scale(self, it):
        return max(1.0, float(np.abs(it.vector()).max()))

    # -- Newton ----------------------------------------------------------------
    def newton(self, it, tol=1e-10, step_tol=1e-12, max_iter=40, history=None, best=None,
               final_step=True):
        """Damped Newton from ``it``.  Returns ``(ok, iterate, iterations, outs, F)``.

        Every Jacobian is the exact derivative of the discrete residual at the
        iterate where it is taken.  Once ``|F|_inf <= tol`` the step for the
        convergence test is first tried with the Jacobian of the previous
        iterate (no new sensitivity integration); if that step is not below
        ``step_tol`` the exact Jacobian is computed and Newton continues.
        ``final_step=False`` (a coarse level) returns as soon as
        ``|F|_inf <= tol``, without the step test.
        """
        history = [] if history is None else history
        F, Jm, outs = self.residual(it, jac=True)
        self.last_jac = Jm
        fresh = True  # Jm is the Jacobian at it
        fn = float(np.abs(F).max()) if np.isfinite(F).all() else math.inf
        history.append(fn)
        if best is not None:
            best.offer(fn, it)
        k = 0
        while k < max_iter:
            if not math.isfinite(fn):
                return False, it, k, outs, F
            if fn <= tol and not final_step:
                return True, it, k, outs, F  # a coarse level: no step test
            if not fresh and fn > tol:
                F, Jm, outs = self.residual(it, jac=True)
                self.last_jac = Jm
                fresh = True
            try:
                dz = -np.linalg.solve(Jm, F)
            except np.linalg.LinAlgError:
                dz = -np.linalg.lstsq(Jm, F, rcond=None)[0]
            if not np.isfinite(dz).all():
                return False, it, k, outs, F
            step = float(np.abs(dz).max()) / self.scale(it)
            if fn <= tol:
                if step <= step_tol:
                    it = self.apply(it, dz)
                    F, _, outs = self.residual(it, jac=False)
                    history.append(float(np.abs(F).max()))
                    return True, it, k, outs, F
                if not fresh:
                    F, Jm, outs = self.residual(it, jac=True)
                    self.last_jac = Jm
                    fresh = True
                    continue
            k += 1
            # backtracking on |F|_2
            f2 = float(F @ F)
            alpha = 1.0
            while True:
                trial = self.apply(it, dz, alpha)
                Ft, _, outs_t = self.residual(trial, jac=False)
                ok = np.isfinite(Ft).all()
                with np.errstate(over="ignore"):  # a far-off trial's |F|^2 may be inf: rejected
                    ft2 = float(Ft @ Ft) if ok else np.inf
                if ok and ft2 <= (1.0 - 1e-4 * alpha) * f2:
                    break
                if ok and fn <= 1e3 * tol and ft2 <= 4.0 * f2:
                    break  # at rounding level: accept the full step
                alpha *= 0.5
                if alpha < 1.0 / 1024:
                    trial = None
                    break
            if trial is None:
                # the Newton direction does not descend (near-singular Jacobian or a
                # narrow valley): Levenberg-Marquardt steps from the same exact Jacobian
                if not fresh:
                    F, Jm, outs = self.residual(it, jac=True)
                    self.last_jac = Jm
                    fresh = True
                got = self._levenberg_marquardt(it, F, Jm)
                if got is None:
                    return False, it, k, outs, F
                trial, Ft, outs_t = got
            it, F, outs, fresh = trial, Ft, outs_t, False
            fn = float(np.abs(F).max())
            history.append(fn)
            if best is not None:
                best.offer(fn, it)
        return False, it, k, outs, F

    def _levenberg_marquardt(self, it, F, Jm, tries=12):
        """One accepted step of ``(Jm^T Jm + mu D) dz = -Jm^T F`` (``D`` the diagonal of
        ``Jm^T Jm``), ``mu`` from ``1e-6`` up by 10x until ``|F|_2`` decreases.

        A descent step only: convergence is still decided by :meth:`newton`'s own
        test.  Returns ``(iterate, F, outs)`` or ``None``.
        """
        f2 = float(F @ F)
        A = Jm.T @ Jm
        g = Jm.T @ F
        D = np.maximum(np.diag(A), 1e-12 * max(1.0, float(np.diag(A).max())))
        mu = 1e-6
        for _ in range(tries):
            try:
                dz = -np.linalg.solve(A + mu * np.diag(D), g)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            if np.isfinite(dz).all():
                trial = self.apply(it, dz)
                Ft, _, outs_t = self.residual(trial, jac=False)
                with np.errstate(over="ignore"):
                    f2t = float(Ft @ Ft) if np.isfinite(Ft).all() else math.inf
                if f2t <= (1.0 - 1e-4) * f2:
                    return trial, Ft, outs_t
            mu *= 10.0
        return None

    def chord(self, it, Jm, tol=1e-10, step_tol=1e-12, max_iter=8, history=None, best=None):
        """Simplified Newton with a fixed Jacobian ``Jm`` (LU factorised once).

        ``Jm`` is the exact Jacobian of the same residual on a coarser step
        count at a nearby iterate: it differs from this residual's Jacobian
        by the coarse integration error (relative 1e-4 or less), so every
        iteration contracts the residual by about that factor and costs one
        plain integration, no sensitivities.  Convergence is the same test
        as :meth:`newton` (``|F|_inf <= tol`` and step ``<= step_tol * scale``,
        the step then applied).  Stops with ``ok = False`` as soon as a step
        fails to halve ``|F|_inf`` (the caller then falls back to Newton with
        exact Jacobians).  Returns ``(ok, iterate, iterations, outs, F)``.
        """
        from scipy.linalg import lu_factor, lu_solve

        history = [] if history is None else history
        try:
            lu = lu_factor(Jm, check_finite=True)
        except (ValueError, np.linalg.LinAlgError):
            return False, it, 0, None, None
        F, _, outs = self.residual(it, jac=False)
        fn = float(np.abs(F).max()) if np.isfinite(F).all() else math.inf
        history.append(fn)
        for k in range(max_iter + 1):
            if not math.isfinite(fn):
                return False, it, k, outs, F
            dz = -lu_solve(lu, F, check_finite=False)
            if not np.isfinite(dz).all():
                return False, it, k, outs, F
            step = float(np.abs(dz).max()) / self.scale(it)
            if fn <= tol and step <= step_tol:
                it = self.apply(it, dz)
                F, _, outs = self.residual(it, jac=False)
                history.append(float(np.abs(F).max()))
                return True, it, k, outs, F
            if k == max_iter:
                break
            trial = self.apply(it, dz)
            Ft, _, outs_t = self.residual(trial, jac=False)
            ft = float(np.abs(Ft).max()) if np.isfinite(Ft).all() else math.inf
            history.append(ft)
            # contraction test; at rounding level (|F| ~ tol) a full step may not halve |F|
            if not (ft <= 0.5 * fn or (fn <= 1e3 * tol and ft <= 4.0 * fn)):
                return False, it, k, outs, F
            it, F, outs, fn = trial, Ft, outs_t, ft
            if best is not None:
                best.offer(fn, it)
        return False, it, max_iter, outs, F


class Best:
    """The iterate with the smallest residual seen (for BVPConvergenceError)."""

    def __init__(self):
        self.fn = math.inf
        self.it = None
        self.y0 = None

    def offer(self, fn, it, shooter=None):
        if fn < self.fn:
            self.fn = fn
            self.it = it.copy()
