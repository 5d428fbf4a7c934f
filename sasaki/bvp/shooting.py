"""Multiple shooting on SO(3) (or the problem's group, ``ProblemSpec.G``) with exact CF4
sensitivities, damped Newton, continuation.

Unknowns (``Iterate``): the unknown initial jets ``u0`` of the problem
(:mod:`sasaki.bvp.problems`) and, for ``M`` segments, the full states at the
``M - 1`` interior nodes.  Node rotations are updated on the group,
``R_i <- R_i exp(hat(d theta_i))``.

Residuals, all on the group:

* continuity at node ``i``: ``[vee log(R_i^T Rend_{i-1}), vend_{i-1} - v_i]``;
* end: ``[vee log(R1^T Rend_{M-1}), matched jets of vend_{M-1} - targets]``.

Jacobian (exact): the discrete flow's trivialised STM from
``integrate_sens_cols`` (perturbation ``R -> R exp(hat(theta))``) composed
with ``d log(A^T B exp(hat theta)) = J_r^{-1}(x) theta`` at the segment end and
``d log(exp(-hat delta) X) = -J_l^{-1}(x) delta`` at the node, ``x`` the
current logarithm.  Newton steps are damped by a backtracking line search on
``|F|_2``.  Convergence: ``|F| <= tol`` (:meth:`Shooter.norm`: ``|F|_inf``, or
for a problem with ``relative_residual`` each jet row of a node relative to that
jet's size there) and the Newton step from the accepted iterate
``|dz|_inf <= step_tol * max(1, |z|_inf)`` (the step is then applied).
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Protocol

import numpy as np

# module level: ``from scipy.linalg import ...`` inside a function costs ~1.5 ms per call
# (scipy's lazy submodule loading), more than a whole solve
from scipy.linalg import lu_factor, lu_solve  # type: ignore[import-untyped]

from sasaki.defaults import BVP_TOL, STEP_TOL
from sasaki.status import Status

from .budget import TimeBudget, c_iterations, seconds_per_residual
from .kernel import SensKernel
from .newton import (
    LM_DESCENT,
    LM_SOLVE,
    Best,
    CLevel,
    Iterate,
    LMSchedule,
    LMStep,
    NewtonResult,
    SegmentOut,
)
from .problems import ProblemSpec


class ShootingData(Protocol):
    """What :meth:`Shooter.of` reads off a problem instance
    (:class:`sasaki.bvp.instance.Instance` is one)."""

    spec: ProblemSpec
    bound: Any
    T: float
    R0: np.ndarray
    R1: np.ndarray

    def y0_known(self) -> np.ndarray: ...

    def targets(self) -> dict[str, np.ndarray]: ...

__all__ = ["Best", "CLevel", "Iterate", "LMSchedule", "NewtonResult", "Shooter"]


@functools.cache
def _unknown_indices(spec: ProblemSpec) -> tuple[np.ndarray, np.ndarray]:
    """The indices of the jets the unknowns write at t = 0 (``spec.written``):
    trivialised and state layout (per problem, once)."""
    ucols = np.concatenate([np.arange(spec.n_triv)[spec.triv[f]] for f in spec.written])
    ustate = np.concatenate([np.arange(spec.n)[spec.state[f]] for f in spec.written])
    ucols.flags.writeable = ustate.flags.writeable = False
    return ucols, ustate


@functools.cache
def _identity_maps(spec: ProblemSpec) -> tuple[np.ndarray, np.ndarray]:
    """``ProblemSpec.linear_maps`` of a problem whose conditions are plain jets: its two
    identities, the same for every instance (per problem, once; read-only)."""
    E, P = spec.linear_maps({}, None, None)
    E.flags.writeable = P.flags.writeable = False
    return E, P


@functools.cache
def _all_cols(nt: int) -> np.ndarray:
    """``arange(nt)``, every trivialised column (per size, once; read-only)."""
    cols = np.arange(nt)
    cols.flags.writeable = False
    return cols


@functools.cache
def _matched_indices(spec: ProblemSpec) -> tuple[np.ndarray, np.ndarray]:
    """The indices of the end jets the rows read (``spec.read``): state and trivialised
    layout (per problem, once)."""
    none = np.zeros(0, dtype=int)  # the geodesic matches only the element
    m_state = np.concatenate([none] + [np.arange(spec.n)[spec.state[f]] for f in spec.read])
    m_triv = np.concatenate([none] + [np.arange(spec.n_triv)[spec.triv[f]] for f in spec.read])
    return m_state, m_triv


def _shallow_copy(obj: Any) -> Any:
    """``copy.copy`` of an object of plain attributes (a shooter's): a new instance of its
    class sharing its attribute values, without the copy protocol's lookups."""
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    return new


class Shooter:
    """Residual, Jacobian and Newton for one problem instance (``M`` segments, ``n`` steps each).

    Parameters
    ----------
    spec : ProblemSpec
        The problem (:mod:`sasaki.bvp.problems`).
    bound : BoundSystem
        Its system with the parameters bound.
    T : float
        The horizon, s.
    R0, R1 : ndarray, shape=[3, 3]
        The end rotations (on another group, ``spec.G``: its end elements).
    y0_known : ndarray, shape=[n]
        The initial state with the unknown jets zeroed.
    targets : dict
        Field name -> ``(d,)`` value at ``t = T``.
    segments, steps : int
        ``M`` shooting segments of ``steps`` integration steps each.
    kernel : SensKernel, optional
        The sensitivity kernel (default: one of ``bound``).
    method : {"rk8", "cf4"}
        The integrator (RKMK8 or CF4).
    use_c : bool
        Use the generated C shooting kernel when the system has one.
    """

    def __init__(self, spec: ProblemSpec, bound: Any, T: float, R0: np.ndarray, R1: np.ndarray,
                 y0_known: np.ndarray, targets: dict[str, np.ndarray], segments: int,
                 steps: int, *, kernel: SensKernel | None = None, method: str = "rk8",
                 use_c: bool = True) -> None:
        self.spec = spec
        self.G = spec.G  # the configuration group (sasaki.group)
        self.method = method  # the integrator: "rk8" (RKMK8) or "cf4"
        self.bound = bound
        self.kernel = kernel if kernel is not None else SensKernel(bound)
        self.last_jac: np.ndarray | None = None  # the last Jacobian (for chord iterations)
        self.T = float(T)
        self.R0 = R0
        self.R1 = R1
        self.y0_known = y0_known  # full initial state with the unknown jets zeroed
        self.targets = targets  # dict field -> (3,) at t = T
        self.M = int(segments)
        self.steps = int(steps)
        self.ucols, self.ucols_state = _unknown_indices(spec)
        self.k0 = spec.dim * len(spec.unknown)
        self.nt = spec.n_triv
        self.match_state, self.match_triv = _matched_indices(spec)
        # the boundary conditions as linear maps of the jets (ProblemSpec.linear_maps;
        # identities of the problem, packed once, unless the minimum command's "M" rows)
        self.E, self.P = (_identity_maps(spec) if "M" not in spec.matched else
                          spec.linear_maps(bound.params, y0_known[spec.state["W0"]],
                                           targets["W0"]))
        self.target_vector = np.concatenate([np.zeros(0)] + [targets[f] for f in spec.matched])
        self.t_nodes = np.array([self.T * i / self.M for i in range(self.M + 1)])
        self.n_unknowns = self.k0 + (self.M - 1) * self.nt
        self.all_cols = _all_cols(self.nt)
        self._c = _CShooter.of(self) if use_c else None
        self.budget: TimeBudget | None = None  # caps the iterations of each C Newton call

    @classmethod
    def of(cls, inst: ShootingData, segments: int, steps: int, *, bound: Any = None,
           kernel: SensKernel | None = None, method: str = "rk8",
           use_c: bool = True) -> Shooter:
        """The shooter of the instance ``inst`` (its data and targets; ``bound``
        defaults to ``inst.bound``) on ``segments`` segments of ``steps`` steps."""
        b = inst.bound if bound is None else bound
        return cls(inst.spec, b, inst.T, inst.R0, inst.R1, inst.y0_known(), inst.targets(),
                   segments, steps, kernel=kernel, method=method, use_c=use_c)

    @property
    def backend(self) -> str:
        """Where the residuals are evaluated: ``"c"`` (the generated shooting kernel)
        or ``"numpy"``."""
        return "numpy" if self._c is None else "c"

    @property
    def c_kernel(self) -> _CShooter | None:
        """The generated C shooting kernel of this shooter, ``None`` without one."""
        return self._c

    def segment_times(self, i: int, n: int | None = None) -> np.ndarray:
        """The ``n + 1`` step times of segment ``i`` (``n`` defaults to ``steps``), s;
        the last one exactly the node time."""
        n = self.steps if n is None else int(n)
        t = self.t_nodes[i] + (self.t_nodes[i + 1] - self.t_nodes[i]) / n * np.arange(n + 1)
        t[-1] = self.t_nodes[i + 1]
        return t

    def with_steps(self, steps: int) -> Shooter:
        """The same problem at another step count (shares everything packed once)."""
        new = _shallow_copy(self)
        new.steps = int(steps)
        new.last_jac = None
        if self._c is not None:
            new._c = self._c.with_shooter(new)
        return new

    # -- states ----------------------------------------------------------------
    def start_states(self, it: Iterate) -> list[np.ndarray]:
        """Every segment's start state: the initial one (unknowns written), the nodes."""
        y0 = self.y0_known.copy()
        y0[self.ucols_state] += self.E @ it.u0
        return [y0] + list(it.nodes)

    def _h(self, i: int) -> float:
        return (self.t_nodes[i + 1] - self.t_nodes[i]) / self.steps

    def integrate(self, it: Iterate, sens: bool
                  ) -> tuple[list[np.ndarray], list[SegmentOut]]:
        """Every segment's states (and with ``sens`` its STM columns) from ``it``.

        A far-off trial iterate can blow up: the overflow then gives NaN states (and
        a NaN STM), which the Newton line searches reject, instead of the warnings
        and domain errors of the integrator's scalar functions.
        """
        starts = self.start_states(it)
        outs = []
        for i, y in enumerate(starts):
            h = self._h(i)
            # only the columns Newton uses: the unknown jets of the first segment
            cols = self.ucols if i == 0 else self.all_cols
            try:
                with np.errstate(all="ignore"):
                    if sens:
                        outs.append(self.kernel.run(y, self.t_nodes[i], h, self.steps, cols,
                                                    self.method))
                    else:
                        outs.append((self.bound.integrate_fixed(y, self.t_nodes[i], h, self.steps,
                                                                self.method), None))
            except (ValueError, OverflowError, ZeroDivisionError, FloatingPointError):
                if np.isfinite(y).all() and math.isfinite(h):
                    nan = np.full((self.steps + 1, self.spec.n), np.nan)
                    outs.append((nan, np.full((self.nt, cols.size), np.nan) if sens else None))
                else:
                    raise
        return starts, outs

    # -- residual --------------------------------------------------------------
    def residual(self, it: Iterate, jac: bool = False
                 ) -> tuple[np.ndarray, np.ndarray | None, list[SegmentOut]]:
        """``(F, Jm or None, outs)`` at ``it``; ``outs[i] = (states of segment i, ...)``.

        With a ``budget``, raises :class:`~sasaki.bvp.budget.BudgetSpent` before the
        evaluation when it is spent or the evaluation's estimated cost would overrun it.
        """
        if self.budget is not None:
            be = "numpy" if self._c is None else "c"
            self.budget.check(seconds_per_residual(self.M, self.steps, self.nt, be, jac))
        if self._c is not None:
            return self._c.residual(it, jac)
        return self.residual_py(it, jac)

    def residual_py(self, it: Iterate, jac: bool = False
                    ) -> tuple[np.ndarray, np.ndarray | None, list[SegmentOut]]:
        """The reference implementation of :meth:`residual` (the C kernel's is compared to it)."""
        starts, outs = self.integrate(it, jac)
        nt, k0, M, GROUP = self.nt, self.k0, self.M, self.G
        F = np.empty(self.n_unknowns)
        Jm = np.zeros((self.n_unknowns, self.n_unknowns)) if jac else None
        row = 0
        for i in range(M):
            states, stm = outs[i]
            yend = states[-1]
            Rend = GROUP.element(yend)
            last = i == M - 1
            Rref = self.R1 if last else GROUP.element(starts[i + 1])
            x = GROUP.log(GROUP.between(Rref, Rend))
            if last:
                rv = self.P @ yend[self.match_state] - self.target_vector
                Fi = np.concatenate([x, rv])
            else:
                nm = GROUP.n_mat
                Fi = np.concatenate([x, yend[nm:] - starts[i + 1][nm:]])
            F[row : row + Fi.size] = Fi
            if Jm is not None:
                # columns of the segment's own start
                if i == 0:
                    cols = slice(0, k0)
                    S = stm @ self.E  # the written columns, composed with u0 -> them
                else:
                    c = k0 + (i - 1) * nt
                    cols = slice(c, c + nt)
                    S = stm
                Jr_inv, g = GROUP.right_jacobian_inv1(x), GROUP.dim
                if last:
                    block = np.vstack([Jr_inv @ S[0:g], self.P @ S[self.match_triv]])
                else:
                    block = np.vstack([Jr_inv @ S[0:g], S[g:]])
                Jm[row : row + Fi.size, cols] = block
                if not last:
                    c = k0 + i * nt
                    Jm[row : row + g, c : c + g] = -GROUP.left_jacobian_inv1(x)
                    Jm[row + g : row + nt, c + g : c + nt] = -np.eye(nt - g)
            row += Fi.size
        return F, Jm, outs

    def apply(self, it: Iterate, dz: np.ndarray, alpha: float = 1.0) -> Iterate:
        """``it`` moved by ``alpha dz`` (node rotations on the group)."""
        new, GROUP = Iterate(it.u0 + alpha * dz[: self.k0], []), self.G
        for i, y in enumerate(it.nodes):
            d = alpha * dz[self.k0 + i * self.nt : self.k0 + (i + 1) * self.nt]
            z, g, nm = y.copy(), GROUP.dim, GROUP.n_mat
            z[:nm] = GROUP.compose(GROUP.element(y), GROUP.exp(d[:g])).ravel()
            z[nm:] = y[nm:] + d[g:]
            new.nodes.append(z)
        return new

    def difference(self, a: Iterate, b: Iterate) -> np.ndarray:
        """``dz`` with ``apply(a, dz) == b`` (node rotations by ``log(R_a^T R_b)``)."""
        parts, GROUP = [b.u0 - a.u0], self.G
        nm = GROUP.n_mat
        for ya, yb in zip(a.nodes, b.nodes):
            parts.append(GROUP.log(GROUP.between(GROUP.element(ya), GROUP.element(yb))))
            parts.append(yb[nm:] - ya[nm:])
        return np.concatenate(parts)

    def scale(self, it: Iterate) -> float:
        return max(1.0, float(np.abs(it.vector()).max()))

    def norm(self, F: np.ndarray, it: Iterate) -> float:
        """``|F|`` of the convergence test at ``it``: ``|F|_inf``, or with the problem's
        ``relative_residual`` (:class:`~sasaki.bvp.problems.ProblemSpec`) the rows
        ``v_end - v_i`` of each jet ``v`` in node ``i``'s continuity block divided by
        ``max(1, |v_i|_inf)``, the node's value of that jet (its rotation rows and the
        end rows stay absolute).  The C kernel's ``sh_norm`` is the same map.

        A relative test where the jets are large: scipy's ``solve_bvp`` scales its
        residuals the same way (by ``1 + |f|``).  The zeros and the Newton steps are
        those of ``F``; only the test and the records change.
        """
        a = np.abs(F)
        if not self.spec.relative_residual or self.M == 1:
            return float(a.max())
        m, nt, d, nm = self.M - 1, self.nt, self.spec.dim, self.spec.n_mat
        blocks = a[: m * nt].reshape(m, nt)
        size = np.abs(np.array([y[nm:] for y in it.nodes])).reshape(m, -1, d).max(axis=2)
        jets = blocks[:, d:].reshape(m, -1, d) / np.maximum(1.0, size)[:, :, None]
        return float(max(blocks[:, :d].max(), jets.max(), a[m * nt:].max()))

    # -- Newton ----------------------------------------------------------------
    def newton(self, it: Iterate, tol: float = BVP_TOL, step_tol: float = STEP_TOL,
               max_iter: int = 40, history: list[float] | None = None,
               best: Best | None = None, final_step: bool = True) -> NewtonResult:
        """Damped Newton from ``it``.

        Every Jacobian is the exact derivative of the discrete residual at the
        iterate where it is taken.  Once ``|F|_inf <= tol``
        the step for the convergence test is first tried with the Jacobian
        of the previous iterate (no new sensitivity integration); if that
        step is not below ``step_tol`` the exact Jacobian is computed and
        Newton continues.  ``final_step=False`` (a coarse level) returns as
        soon as ``|F|_inf <= tol``, without the step test.

        With the generated C shooting kernel the loop runs there (the same
        algorithm); a failed line search then continues here, with
        Levenberg-Marquardt steps.  ``history`` gets ``|F|`` of every residual,
        ``best`` is offered every iterate.
        """
        history = [] if history is None else history
        if self._c is not None:
            k_c = max_iter if self.budget is None else c_iterations(
                self.budget, self.M, self.steps, self.nt, max_iter)
            res = self._c.solve(it, 0, tol, step_tol, k_c, final_step, None, history, best)
            # converged, or failed for good (Levenberg-Marquardt steps and least squares
            # can do better after a failed line search or at a singular Jacobian)
            if res.status not in (Status.LINE_SEARCH_FAILED, Status.SINGULAR):
                return res
            py = self._newton_py(res.iterate, tol, step_tol, max_iter - res.iterations,
                                 history, best, final_step)
            return dataclasses.replace(py, iterations=res.iterations + py.iterations)
        return self._newton_py(it, tol, step_tol, max_iter, history, best, final_step)

    def _jacobian(self, it: Iterate) -> tuple[np.ndarray, np.ndarray, list[SegmentOut]]:
        """``residual(it, jac=True)``, its Jacobian kept as ``last_jac``."""
        F, Jm, outs = self.residual(it, jac=True)
        assert Jm is not None  # jac=True: always formed
        self.last_jac = Jm
        return F, Jm, outs

    def _final_step(self, it: Iterate, dz: np.ndarray, tol: float,
                    history: list[float]) -> tuple[Iterate, np.ndarray, list[SegmentOut]]:
        """The last step of a converged run (``|F(it)| <= tol``, the step small): the
        stepped iterate with its ``F`` and segment states, unless its ``|F|`` is above
        ``tol`` (at a rounding floor the noise of that step can raise it: battery seed 7
        #36 of ``min_command``, 7.4e-11 to 3.7e-10), when ``it`` stays.  Both norms go
        to ``history``; its last entry is the returned iterate's."""
        new = self.apply(it, dz)
        F, _, outs = self.residual(new, jac=False)
        fn = self.norm(F, new)
        history.append(fn)
        if fn <= tol:
            return new, F, outs
        F, _, outs = self.residual(it, jac=False)
        history.append(self.norm(F, it))
        return it, F, outs

    def _newton_py(self, it: Iterate, tol: float, step_tol: float, max_iter: int,
                   history: list[float], best: Best | None, final_step: bool) -> NewtonResult:
        F, Jm, outs = self._jacobian(it)
        fresh = True  # Jm is the Jacobian at it
        fn = self.norm(F, it) if np.isfinite(F).all() else math.inf
        history.append(fn)
        if best is not None:
            best.offer(fn, it)
        k = 0
        while k < max_iter:
            if not math.isfinite(fn):
                return NewtonResult(False, it, k, outs, F)
            if fn <= tol and not final_step:
                return NewtonResult(True, it, k, outs, F)  # a coarse level: no step test
            if not fresh and fn > tol:
                F, Jm, outs = self._jacobian(it)
                fresh = True
            try:
                dz = -np.linalg.solve(Jm, F)
            except np.linalg.LinAlgError:
                dz = -np.linalg.lstsq(Jm, F, rcond=None)[0]
            if not np.isfinite(dz).all():
                return NewtonResult(False, it, k, outs, F)
            step = float(np.abs(dz).max()) / self.scale(it)
            if fn <= tol:
                if step <= step_tol:
                    it, F, outs = self._final_step(it, dz, tol, history)
                    return NewtonResult(True, it, k, outs, F)
                if not fresh:
                    F, Jm, outs = self._jacobian(it)
                    fresh = True
                    continue
            k += 1
            got = self._line_search(it, dz, F, fn, tol)
            if got is None:
                # the Newton direction does not descend (near-singular Jacobian or a
                # narrow valley): Levenberg-Marquardt steps from the same exact Jacobian
                if not fresh:
                    F, Jm, outs = self._jacobian(it)
                    fresh = True
                lm = self._lm_step(it, F, Jm, LM_DESCENT.mu0, LM_DESCENT)
                if lm is None:
                    return NewtonResult(False, it, k, outs, F)
                got = lm.iterate, lm.F, lm.outs
            it, F, outs = got
            fresh = False
            fn = self.norm(F, it)
            history.append(fn)
            if best is not None:
                best.offer(fn, it)
        return NewtonResult(False, it, k, outs, F)

    def _line_search(self, it: Iterate, dz: np.ndarray, F: np.ndarray, fn: float,
                     tol: float) -> tuple[Iterate, np.ndarray, list[SegmentOut]] | None:
        """Backtracking on ``|F|_2`` along the Newton step ``dz`` from ``it`` (``|F| =
        fn``): the accepted ``(iterate, F, outs)``, ``None`` below ``alpha = 1/1024``.
        Far-off trials may overflow: they are rejected."""
        with np.errstate(over="ignore", invalid="ignore"):
            f2 = float(F @ F)
        alpha = 1.0
        while True:
            with np.errstate(over="ignore", invalid="ignore"):
                trial = self.apply(it, dz, alpha)
                Ft, _, outs_t = self.residual(trial, jac=False)
            ok = np.isfinite(Ft).all()
            with np.errstate(over="ignore"):  # a far-off trial's |F|^2 may be inf: rejected
                ft2 = float(Ft @ Ft) if ok else np.inf
            if ok and ft2 <= (1.0 - 1e-4 * alpha) * f2:
                return trial, Ft, outs_t
            if ok and fn <= 1e3 * tol and ft2 <= 4.0 * f2:
                return trial, Ft, outs_t  # at rounding level: accept the full step
            alpha *= 0.5
            if alpha < 1.0 / 1024:
                return None

    def levenberg_marquardt(self, it: Iterate, tol: float, max_iter: int = 150,
                            history: list[float] | None = None,
                            best: Best | None = None) -> NewtonResult:
        """Levenberg-Marquardt from ``it`` to ``|F| <= tol``.

        Steps of :meth:`_lm_step` on the schedule ``LM_SOLVE``, with the exact
        Jacobian at every accepted iterate; ``mu`` / 5 after an accepted step, x 4
        until ``|F|_2`` decreases.  Slower than Newton near a solution but monotone
        in ``|F|_2`` from far away, where damped Newton can wander (the flat guess
        for strongly anisotropic J and long horizons).  Stops at ``max_iter`` or
        when no ``mu`` up to ``1e12`` decreases ``|F|_2``.
        """
        history = [] if history is None else history
        with np.errstate(over="ignore", invalid="ignore"):
            F, Jm, outs = self.residual(it, jac=True)
            f2 = float(F @ F)
        if Jm is None or not math.isfinite(f2):
            return NewtonResult(False, it, 0, outs, F)
        mu = LM_SOLVE.mu0
        for k in range(max_iter):
            fn = self.norm(F, it)
            history.append(fn)
            if best is not None:
                best.offer(fn, it)
            if fn <= tol:
                return NewtonResult(True, it, k, outs, F)
            step = self._lm_step(it, F, Jm, mu, LM_SOLVE)
            if step is None:
                return NewtonResult(False, it, k, outs, F)
            it, F, outs = step.iterate, step.F, step.outs
            assert step.J is not None  # LM_SOLVE evaluates the trials' Jacobians
            Jm = step.J
            mu = max(step.mu / 5.0, 1e-12)
        return NewtonResult(self.norm(F, it) <= tol, it, max_iter, outs, F)

    def _lm_step(self, it: Iterate, F: np.ndarray, Jm: np.ndarray, mu: float,
                 schedule: LMSchedule) -> LMStep | None:
        """One accepted Levenberg-Marquardt step from ``it`` (residual ``F``, Jacobian
        ``Jm``), damping from ``mu`` on ``schedule`` (:class:`LMSchedule`); ``None``
        when no trial is accepted or ``F``, ``Jm`` are not finite.

        A descent step only: convergence is decided by the caller's test.
        """
        with np.errstate(over="ignore", invalid="ignore"):  # far-off iterates: rejected below
            f2 = float(F @ F)
            A = Jm.T @ Jm
            g = Jm.T @ F
        if not (math.isfinite(f2) and np.isfinite(A).all() and np.isfinite(g).all()):
            return None
        D = np.maximum(np.diag(A), 1e-12 * max(1.0, float(np.diag(A).max())))
        tries = 0
        while tries < schedule.tries and mu <= schedule.mu_max:
            tries += 1
            try:
                dz = -np.linalg.solve(A + mu * np.diag(D), g)
            except np.linalg.LinAlgError:
                mu *= schedule.grow
                continue
            if np.isfinite(dz).all():
                with np.errstate(over="ignore", invalid="ignore"):
                    trial = self.apply(it, dz)
                    Ft, Jt, outs_t = self.residual(trial, jac=schedule.jacobian)
                    ft2 = float(Ft @ Ft) if np.isfinite(Ft).all() else math.inf
                if schedule.accepts(ft2, f2):
                    return LMStep(trial, Ft, Jt, outs_t, mu)
            mu *= schedule.grow
        return None

    def chord(self, it: Iterate, Jm: np.ndarray, tol: float = BVP_TOL, step_tol: float = STEP_TOL,
              max_iter: int = 8, history: list[float] | None = None,
              best: Best | None = None) -> NewtonResult:
        """Simplified Newton with a fixed Jacobian ``Jm`` (LU factorised once).

        ``Jm`` is the exact Jacobian of the same residual on a coarser step
        count at a nearby iterate: it differs from this residual's Jacobian
        by the coarse integration error (relative 1e-4 or less), so every
        iteration contracts the residual by about that factor and costs one
        plain integration, no sensitivities.  Convergence is the same test
        as :meth:`newton` (``|F|_inf <= tol`` and step ``<= step_tol * scale``,
        the step then applied).  Stops with ``ok = False`` as soon as a step
        fails to halve ``|F|_inf`` (the caller then falls back to Newton with
        exact Jacobians).
        """
        history = [] if history is None else history
        if self._c is not None:
            if self.budget is not None:  # max_iter plain residuals and the LU
                self.budget.check(max_iter * seconds_per_residual(self.M, self.steps, self.nt,
                                                                   "c", jac=False))
            res = self._c.solve(it, 1, tol, step_tol, max_iter, True, Jm, history, best)
            return dataclasses.replace(res, ok=res.status == Status.OK)
        try:
            lu = lu_factor(Jm, check_finite=True)
        except (ValueError, np.linalg.LinAlgError):
            return NewtonResult(False, it, 0, None, None)
        return self._chord_py(it, lu, tol, step_tol, max_iter, history, best)

    def _chord_py(self, it: Iterate, lu: Any, tol: float, step_tol: float, max_iter: int,
                  history: list[float], best: Best | None) -> NewtonResult:
        F, _, outs = self.residual(it, jac=False)
        fn = self.norm(F, it) if np.isfinite(F).all() else math.inf
        history.append(fn)
        for k in range(max_iter + 1):
            if not math.isfinite(fn):
                return NewtonResult(False, it, k, outs, F)
            dz = -lu_solve(lu, F, check_finite=False)
            if not np.isfinite(dz).all():
                return NewtonResult(False, it, k, outs, F)
            step = float(np.abs(dz).max()) / self.scale(it)
            if fn <= tol and step <= step_tol:
                it, F, outs = self._final_step(it, dz, tol, history)
                return NewtonResult(True, it, k, outs, F)
            if k == max_iter:
                break
            trial = self.apply(it, dz)
            Ft, _, outs_t = self.residual(trial, jac=False)
            ft = self.norm(Ft, trial) if np.isfinite(Ft).all() else math.inf
            history.append(ft)
            # contraction test; at rounding level (|F| ~ tol) a full step may not halve |F|
            if not (ft <= 0.5 * fn or (fn <= 1e3 * tol and ft <= 4.0 * fn)):
                return NewtonResult(False, it, k, outs, F)
            it, F, outs, fn = trial, Ft, outs_t, ft
            if best is not None:
                best.offer(fn, it)
        return NewtonResult(False, it, max_iter, outs, F)



@functools.lru_cache(maxsize=256)
def _packed_ints(spec: ProblemSpec, method: int, M: int, k0: int, rows: int) -> np.ndarray:
    """The integer block of the C shooting kernel's packed problem (:class:`_CShooter`,
    the layout of ``templates/c/kernels/shoot.h``): a function of the problem, the
    method and the segments only (once per them; read-only)."""
    m_state, m_triv = _matched_indices(spec)
    ucols, ustate = _unknown_indices(spec)
    ip = np.ascontiguousarray(np.concatenate([
        [method, M, k0, rows, ucols.size, m_state.size],
        ustate, ucols, m_state, m_triv, [int(spec.relative_residual)],
    ]), dtype=np.intc)
    ip.flags.writeable = False
    return ip


def _c_failure(fn: str, rc: int, M: int, steps: int) -> None:
    """The typed error of a negative status of the C shooting kernel (``rc >= 0``: none):
    ``Status.BAD_ARGUMENTS`` (``ValueError``), ``Status.NO_MEMORY`` (``MemoryError``)."""
    if rc == Status.BAD_ARGUMENTS:
        raise ValueError(f"{fn} rejected the problem: segments={M}, steps={steps} "
                         "(steps >= 1; the final step count at most twice the coarse one)")
    if rc == Status.NO_MEMORY:
        raise MemoryError(f"{fn}: out of memory at segments={M}, steps={steps}")
    if rc < 0:
        raise RuntimeError(f"{fn} returned the unknown status {rc}")


class _CShooter:
    """The generated C shooting kernel (``templates/c/kernels/shoot.h``) for one shooter.

    Packs the problem once (see the template's header for the layout) and
    owns the output buffers; ``None`` from :meth:`of` when the library lacks
    the kernel (numpy backend, or a system with more than one rotation).
    """

    _METHOD = {"cf4": 0, "rk8": 1}

    @classmethod
    def of(cls, sh: Shooter) -> _CShooter | None:
        clib = sh.bound.system.clib
        if clib is None or getattr(clib, "shoot_newton_p", None) is None:
            return None
        return cls(sh, clib)

    def __init__(self, sh: Shooter, clib: Any) -> None:
        self.sh = sh
        spec, n = sh.spec, sh.spec.n
        self.ip = _packed_ints(spec, self._METHOD[sh.method], sh.M, sh.k0, sh.P.shape[0])
        self.dp = np.ascontiguousarray(np.concatenate(
            [sh.t_nodes, sh.y0_known, np.asarray(sh.R1, float).ravel(), sh.target_vector,
             sh.E.ravel(), sh.P.ravel()]
        ))
        self.nz = sh.k0 + (sh.M - 1) * n
        self.nu = sh.n_unknowns
        self.n = n
        self.states = np.empty((sh.M, sh.steps + 1, n))
        self.P = sh.bound.c_params
        self._res = clib.shoot_residual_p
        self._newton = clib.shoot_newton_p
        self._solve = getattr(clib, "shoot_solve_p", None)

    def with_shooter(self, sh: Shooter) -> _CShooter:
        new = _shallow_copy(self)
        new.sh = sh
        new.states = np.empty((sh.M, sh.steps + 1, self.n))
        return new

    def _z(self, it: Iterate) -> np.ndarray:
        return np.array(it.vector(), dtype=float)  # a copy: the kernel updates z in place

    def _iterate(self, z: np.ndarray) -> Iterate:
        k0, n = self.sh.k0, self.n
        return Iterate(z[:k0].copy(), [z[k0 + i * n : k0 + (i + 1) * n].copy()
                                      for i in range(self.sh.M - 1)])

    def _outs(self) -> list[SegmentOut]:
        return [(self.states[i].copy(), None) for i in range(self.sh.M)]

    def residual(self, it: Iterate, jac: bool = False
                 ) -> tuple[np.ndarray, np.ndarray | None, list[SegmentOut]]:
        """:meth:`Shooter.residual` in the C kernel."""
        z = self._z(it)
        F = np.empty(self.nu)
        Jm = np.empty((self.nu, self.nu)) if jac else None
        rc = self._res(self.P, self.ip.ctypes.data, self.dp.ctypes.data, self.sh.steps,
                       z.ctypes.data, F.ctypes.data, None if Jm is None else Jm.ctypes.data,
                       self.states.ctypes.data)
        _c_failure("shoot_residual_p", rc, self.sh.M, self.sh.steps)
        if jac:
            self.sh.last_jac = Jm
        return F, Jm, self._outs()

    def solve(self, it: Iterate, mode: int, tol: float, step_tol: float, max_iter: int,
              final_step: bool, Jm: np.ndarray | None, history: list[float],
              best: Best | None) -> NewtonResult:
        """One C Newton (mode 0) or chord (mode 1) run, its ``status`` the kernel's."""
        z = self._z(it)
        F = np.empty(self.nu)
        J = np.ascontiguousarray(Jm, dtype=float) if mode == 1 else np.empty((self.nu, self.nu))
        cap = 4 * max_iter + 16
        hist = np.empty(cap)
        info = np.zeros(2, dtype=np.intc)
        zb = np.empty(self.nz)
        fb = np.array([math.inf])
        rc = self._newton(
            self.P, self.ip.ctypes.data, self.dp.ctypes.data, self.sh.steps, mode, float(tol),
            float(step_tol), int(max_iter), int(bool(final_step)), z.ctypes.data,
            J.ctypes.data, F.ctypes.data, self.states.ctypes.data, hist.ctypes.data, cap,
            info.ctypes.data, zb.ctypes.data, fb.ctypes.data,
        )
        _c_failure("shoot_newton_p", rc, self.sh.M, self.sh.steps)
        history.extend(hist[: min(int(info[0]), cap)].tolist())
        if best is not None and fb[0] < best.fn:
            best.offer(float(fb[0]), self._iterate(zb))
        if mode == 0:
            self.sh.last_jac = J
        return NewtonResult(rc == Status.OK, self._iterate(z), int(info[1]), self._outs(), F,
                            status=rc)

    # the largest final step count of solve_level (its states buffer)
    N_CAP = 4096

    def n_cap(self, N: int, limit: float) -> int:
        """The largest final step count whose states buffer (and the C scratch copy) fits
        ``limit`` bytes, at most ``N_CAP``."""
        return int(min(self.N_CAP, limit / (16.0 * self.sh.M * N) - 1))

    def solve_level(self, it: Iterate, n_c: int, n_fixed: int, order: int, coarse_tol: float,
                    tol: float, step_tol: float, int_tol: float, max_iter: int,
                    history: list[float], best: Best | None, n_cap: int = N_CAP) -> CLevel:
        """The whole final-level solve in one C call (``shoot_solve_p``; the steps of
        :func:`sasaki.bvp.level.solve_level`).

        ``self.sh`` must be the shooter at ``n_c`` steps.  ``status`` 0 is converged
        (``outs`` the segment states at the final step count), anything else a reason
        to take the Python path (:class:`sasaki.status.Status`).
        """
        fn = self._solve
        if fn is None:
            return CLevel(Status.BAD_ARGUMENTS, it, 0, 0, None, 0, None, None)
        z = self._z(it)
        F = np.empty(self.nu)
        states = np.empty(self.sh.M * (n_cap + 1) * self.n)
        cap = 16 * max_iter + 64
        hist = np.empty(cap)
        info = np.zeros(5, dtype=np.intc)
        err = np.empty(1)
        zb = np.empty(self.nz)
        fb = np.array([math.inf])
        rc = fn(
            self.P, self.ip.ctypes.data, self.dp.ctypes.data, int(n_c), int(n_fixed), int(n_cap),
            int(order), float(coarse_tol), float(tol), float(step_tol), float(int_tol),
            int(max_iter), z.ctypes.data, F.ctypes.data, states.ctypes.data, hist.ctypes.data, cap,
            info.ctypes.data, err.ctypes.data, zb.ctypes.data, fb.ctypes.data,
        )
        _c_failure("shoot_solve_p", rc, self.sh.M, n_c)
        history.extend(hist[: min(int(info[0]), cap)].tolist())
        if best is not None and fb[0] < best.fn:
            best.offer(float(fb[0]), self._iterate(zb))
        n = int(info[2])
        outs = None
        if rc == Status.OK:
            st = states[: self.sh.M * (n + 1) * self.n].reshape(self.sh.M, n + 1, self.n)
            outs = [(st[i], None) for i in range(self.sh.M)]
        e = float(err[0])
        return CLevel(rc, self._iterate(z), int(info[1]), n, e if math.isfinite(e) else None,
                      int(info[3]), outs, F)
