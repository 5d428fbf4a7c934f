"""One level solve of :func:`sasaki.solve_bvp`: coarse Newton, step-count control, chord.

A :class:`Context` holds what every step of the rescue ladder shares (the
problem, the solver options, the shooters packed so far, the residual
history and the best iterate); :func:`solve_level` solves one instance of the
boundary data from one starting iterate and returns a :class:`LevelResult`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from sasaki.group import DEFAULT_GROUP as GROUP
from sasaki.integration import Trajectory

from ..status import Status
from .budget import TimeBudget, TooLarge, c_level_caps, memory_bytes, memory_limit
from .instance import Instance, auto_steps, flat_guess
from .kernel import SensKernel
from .problems import ProblemSpec
from .shooting import Best, Iterate, Shooter

__all__ = ["Context", "LevelResult", "Options", "curve_states", "solve_level", "trajectory"]

# the integrators: order, and the coarse level's steps per unit of T * (time-scale) and
# per segment at least.  The coarse level only has to be accurate enough for its
# Jacobian to drive the chord iterations (relative error ~1e-3): two order-8 steps per
# segment give that on the paper's problems, CF4 needs ~8; the fewer sensitivity steps,
# the cheaper a solve (measured in benchmarks/bench_bvp.py)
ORDER = {"rk8": 8, "cf4": 4}
STEPS_PER_UNIT = {"rk8": 0.25, "cf4": 8.0}
MIN_STEPS = {"rk8": 2, "cf4": 8}
# statuses of the C level solve after which the Python path can do better: a failed
# line search (it adds Levenberg-Marquardt), a singular Jacobian (least squares), a
# step count beyond the C buffer
PYTHON_HELPS = (Status.LINE_SEARCH_FAILED, Status.SINGULAR, Status.STEPS_CAPPED)


class Options(NamedTuple):  # immutable, and built per solve: a tuple is cheapest
    """The solver settings of :func:`sasaki.solve_bvp` (its docstring has their meaning).

    ``steps`` is the fixed final step count per segment, ``None`` for the
    automatic one; ``coarse_tol`` is already ``max(coarse_tol, tol)``.
    """

    tol: float
    step_tol: float
    max_iter: int
    coarse_tol: float
    int_tol: float
    steps: int | None
    method: str
    steps_per_unit: float

    @property
    def order(self) -> int:
        return ORDER[self.method]

    @property
    def rich(self) -> float:
        """Richardson: ``e(n) ~ (F_{n/2} - F_n) / (2^p - 1)``."""
        return 2.0 ** self.order - 1.0


@dataclass
class LevelResult:
    """The outcome of :func:`solve_level`.

    ``iterate`` is the last iterate and ``shooter`` the shooter at ``steps``
    steps per segment; when ``ok``, ``outs`` are the segment states at
    ``steps`` (``outs[i][0]`` is ``(steps + 1, n)``) and ``err`` the
    integration-error estimate of the residual (``None`` when ``steps`` was
    fixed or the level was not final).
    """

    ok: bool
    iterate: Iterate
    shooter: Shooter
    outs: list | None
    steps: int
    err: float | None = None


@dataclass
class Context:
    """A problem as the ladder solves it, and what its steps accumulate.

    ``full`` is the instance of the given data; ``data`` the validated
    ``(T, R0, R1, Omega0, Omega1, W1_0, W1_T)`` from which continuation
    instances are scaled; ``budget`` the solve's deadline (the ladder
    and the shooters it makes ask it, :mod:`sasaki.bvp.budget`).
    """

    spec: ProblemSpec
    params: dict
    system: object
    bound: object
    data: tuple
    opts: Options
    budget: TimeBudget = field(default_factory=lambda: TimeBudget(math.inf))
    #: ``t (m,) -> states (m, n')`` of a curve that starts the solve in place of the
    #: flat guess of the data (``solve_bvp(initial=...)``), or ``None``
    initial: object = None
    #: the actuator's gain of the minimum-command problems (it only scales their cost)
    K: float = 1.0
    full: Instance = field(init=False)
    history: list = field(default_factory=list, init=False)  # |F|_inf of every residual
    best: Best = field(default_factory=Best, init=False)
    iterations: int = field(default=0, init=False)
    c_status: list = field(default_factory=list, init=False)  # of C level solves, per step
    spent: str = field(default="", init=False)  # why the budget ended the ladder
    too_large: str = field(default="", init=False)  # the last step refused for its memory
    #: the direct rung's optimum (:func:`sasaki.bvp.direct.minimise`), once tried: the
    #: same NLP on every rung, so later rungs only hand it to more segments
    optimum: object = field(default=None, init=False)
    tried_direct: bool = field(default=False, init=False)
    #: the solutions found so far, as :class:`sasaki.bvp.select.Candidate`
    found: list = field(default_factory=list, init=False)
    #: the lowest cost of a feasible curve seen (``K = 1``) and what that curve was: the
    #: answer must not cost more (:mod:`sasaki.bvp.select`)
    ceiling: tuple = field(default=(math.inf, ""), init=False)
    _shooters: dict = field(default_factory=dict, init=False)  # (id(inst), M) -> (inst, Shooter)

    def __post_init__(self):
        self.full = Instance(self.spec, *self.data, bound=self.bound)

    def instance(self, s_rot: float, s_vel: float, s_J: float) -> Instance:
        """The data scaled by ``s_rot`` (rotation) and ``s_vel`` (velocities), with the
        inertia ``(1 - s_J) tr(J)/3 I + s_J J``."""
        return Instance(self.spec, *self.data, s_rot, s_vel, bound=self._bound_at(s_J))

    def _bound_at(self, sigma):
        if sigma == 1.0:
            return self.bound
        J = self.params["J"]
        Js = GROUP.blend_inertia(J, sigma)
        return self.system.bind(**{**self.params, "J": Js})

    def shooter(self, inst: Instance, M: int, n: int, keep: bool = True) -> Shooter:
        """The shooter of ``inst`` on ``M`` segments at ``n`` steps (packed once per
        instance and ``M``; ``keep=False``: not kept, for instances used once).  Raises
        :class:`~sasaki.bvp.budget.TooLarge` when it would allocate more than
        the memory limit, :class:`~sasaki.bvp.budget.BudgetSpent` when the budget is
        spent."""
        self.budget.check()
        need = memory_bytes(M, n, self.spec.n, self.spec.n_triv)
        if need > memory_limit():
            raise TooLarge(f"{M} segments x {n} steps need ~{need / 2**30:.3g} GiB")
        key = (id(inst), M)
        if key not in self._shooters:
            b = inst.bound
            sh = Shooter(
                self.spec, b, inst.T, inst.R0, inst.R1, inst.y0_known(), inst.targets(), M, n,
                SensKernel.of(b), self.opts.method,
            )
            sh.budget = self.budget
            if not keep:
                return sh
            self._shooters[key] = (inst, sh)  # inst kept alive: its id stays unique
        else:
            sh = self._shooters[key][1].with_steps(n)
        return sh

    def best_of(self, inst: Instance) -> Best | None:
        """The best iterate to offer ``inst``'s iterates to: only those of the data's own
        instance are candidates (a continuation instance's residual is not the
        problem's)."""
        return self.best if inst is self.full else None

    def guess(self, inst: Instance, M: int) -> tuple[Iterate, np.ndarray]:
        """The first iterate of ``inst`` on ``M`` segments and its jets ``(M + 1, order + 1,
        3)``: the flat guess, or for the data's own instance the ``initial`` curve."""
        if self.initial is None or inst is not self.full:
            return flat_guess(self.spec, self.params, inst, M)
        return initial_guess(self.spec, inst, self.initial, M)

    def coarse_steps(self, jets: np.ndarray, M: int) -> int:
        """The coarse steps per segment for a guess with ``jets``."""
        o = self.opts
        return auto_steps(self.spec, self.params, self.full.T, jets, M, o.steps_per_unit,
                          MIN_STEPS[o.method])


def trajectory(ctx: Context, res: LevelResult) -> Trajectory:
    """The curve of a converged final level: every segment's states at its ``steps``."""
    sh, n = res.shooter, res.steps
    ts, states = [], []
    for i in range(sh.M):
        t = sh.t_nodes[i] + sh._h(i) * np.arange(n + 1)
        t[-1] = sh.t_nodes[i + 1]
        ts.append(t)
        states.append(res.outs[i][0])
    return Trajectory(ctx.bound, np.concatenate(ts), np.concatenate(states), ctx.opts.method)


def curve_states(curve, t: np.ndarray, name: str = "initial") -> np.ndarray:
    """``curve(t)`` as states ``(len(t), 9 + 3 k)``, ``k >= 1``; ``ValueError`` naming
    ``name`` and the expected shape when it returns anything else."""
    Y = np.asarray(curve(t))
    m = len(t)
    if (Y.ndim != 2 or Y.shape[0] != m or Y.shape[1] < 12 or (Y.shape[1] - 9) % 3
            or not np.issubdtype(Y.dtype, np.number)):
        raise ValueError(
            f"{name}(t) for {m} times must return states of shape ({m}, 9 + 3 k), k >= 1 "
            f"(R row-major, then W0 .. W_(k-1)), got shape {Y.shape} of {Y.dtype}"
        )
    Y = Y.astype(float)
    if not np.isfinite(Y).all():
        raise ValueError(f"{name}(t) returned non-finite states (nan or inf)")
    return Y


def initial_guess(spec: ProblemSpec, inst: Instance, curve, M: int) -> tuple[Iterate, np.ndarray]:
    """The iterate of ``inst`` read off ``curve(t) -> states (m, n')`` at the nodes: its
    rotation and its jets ``W0..`` (those the two layouts share; the rest zero)."""
    Y = curve_states(curve, np.array([inst.T * i / M for i in range(M + 1)]))
    k = min(spec.order + 1, (Y.shape[1] - 9) // 3)
    jets = np.zeros((M + 1, spec.order + 1, 3))
    jets[:, :k] = Y[:, 9 : 9 + 3 * k].reshape(M + 1, k, 3)
    u0 = np.concatenate([jets[0, int(f[1:])] for f in spec.unknown])
    nodes = []
    for i in range(1, M):
        y = np.empty(spec.n)
        y[:9] = Y[i, :9]
        y[9:] = jets[i].ravel()
        nodes.append(y)
    return Iterate(u0, nodes), jets


def solve_level(ctx: Context, inst: Instance, it: Iterate, M: int, n_c: int, final: bool,
                iters: int | None = None) -> LevelResult:
    """Solve one instance from ``it`` on ``M`` segments, starting at ``n_c`` steps.

    1. Damped Newton with exact Jacobians on ``n_c`` steps per segment
       (cheap: the sensitivities are the expensive part) to
       ``|F| <= coarse_tol``, at most ``iters`` (default ``max_iter``)
       iterations.  Not final (a continuation stage): done.
    2. The step count ``n`` for the integration-error target ``int_tol``
       from the order-p law, ``e(n) = e(n_c) (n_c / n)^p`` (p = 8 for
       ``rk8``, 4 for ``cf4``), with ``e(n_c)`` from the coarse residual
       at ``n_c`` and ``2 n_c`` steps.
    3. Chord iterations at ``n`` with the last Jacobian of step 1 (plain
       integrations only); if they stop contracting, again with a fresh
       Jacobian at ``2 n_c`` (``4 n_c`` if ``n > 4 n_c``), then Newton with
       exact Jacobians at ``n``.  Convergence: ``|F| <= tol``, step ``<= step_tol``.
    4. Verification: ``e(n) ~ |F_{n/2} - F_n| / (2^p - 1) <= int_tol`` at
       the converged iterate, else ``n`` grows by the order-p law and 3
       repeats.

    A final level runs in the generated C kernel when the system has it.
    """
    o = ctx.opts
    iters = o.max_iter if iters is None else iters
    sh_c = ctx.shooter(inst, M, n_c)
    if final and sh_c._c is not None:
        res = _c_level(ctx, inst, sh_c, it, n_c, iters)
        if res is not None:
            return _met_tol(ctx, res)
    ok, it, k, outs, F = sh_c.newton(
        it, tol=o.coarse_tol, step_tol=math.inf, max_iter=iters, history=ctx.history,
        best=ctx.best_of(inst), final_step=False,
    )
    ctx.iterations += k
    if not ok or not final:
        return LevelResult(ok, it, sh_c, outs, n_c)
    return _met_tol(ctx, _fine(ctx, inst, it, M, n_c, F, sh_c.last_jac))


def _met_tol(ctx: Context, res: LevelResult) -> LevelResult:
    """A final level counts as solved only if the iterate it returns meets ``tol``.

    Newton converges when ``|F| <= tol`` and the step is small, then applies that
    last step; at the rounding floor of a problem the stepped iterate can come out
    just above ``tol`` (found by tests/test_fuzz.py: 1.2e-10 for tol = 1e-10), and
    such a level is not a solution: the ladder goes on.
    """
    if res.ok and ctx.history and not ctx.history[-1] <= ctx.opts.tol:
        res.ok = False
    return res


def _c_level(ctx: Context, inst: Instance, sh_c: Shooter, it: Iterate, n_c: int, iters: int):
    """Steps 1-4 of :func:`solve_level` in one call of the generated C kernel; ``None``
    when it fails in a way the Python path can do better on (``PYTHON_HELPS``: that
    path adds Levenberg-Marquardt steps and least squares, from the same start)."""
    o = ctx.opts
    caps = c_level_caps(ctx.budget, sh_c.M, n_c, sh_c._c.n_cap(ctx.spec.n, memory_limit()), iters,
                        ctx.spec.n_triv)
    if caps is None or caps[1] < 2 * n_c or (o.steps is not None and o.steps > caps[1]):
        return None  # beyond the C buffers or the budget: the Python path, checked per residual
    rc, it_c, k, n, err, _exact, outs, _F = sh_c._c.solve_level(
        it, n_c, 0 if o.steps is None else int(o.steps), o.order, o.coarse_tol, o.tol,
        o.step_tol, o.int_tol, caps[0], ctx.history, ctx.best_of(inst), n_cap=caps[1],
    )
    ctx.iterations += k
    ctx.c_status.append(rc)
    if rc == Status.OK:
        return LevelResult(True, it_c, sh_c.with_steps(n), outs, n, err)
    if rc not in PYTHON_HELPS:
        # not converged, non-finite or unverified: the Python path would repeat the
        # same iterations
        return LevelResult(False, it_c, sh_c, None, n_c)
    return None


def _fine(ctx: Context, inst: Instance, it: Iterate, M: int, n_c: int, F, Jc) -> LevelResult:
    """Steps 2-4 of :func:`solve_level` from the coarse solution ``it`` (residual ``F``;
    ``Jc``: the coarse Newton's last Jacobian)."""
    o = ctx.opts
    # The coarse Jacobian serves the chord iterations below: a fresh one at 2 n_c
    # contracts them faster, but on M segments it costs as much as 4-8 fine plain
    # integrations (the stage Jacobians dominate a sensitivity step), more than the
    # chord iterations it saves (_converge_at falls back on it when they stall).
    sh2 = ctx.shooter(inst, M, 2 * n_c)
    F2, _, _ = sh2.residual(it, jac=False)
    if Jc is None:  # pragma: no cover - the coarse Newton always forms one
        _, Jc, _ = sh2.residual(it, jac=True)
    if o.steps is not None:
        n = int(o.steps)
    else:
        e_c = sh2.norm(F2 - F, it) * (o.rich + 1.0) / o.rich
        n = max(n_c, int(math.ceil(n_c * (e_c / (0.5 * o.int_tol)) ** (1.0 / o.order))))
    # Newton step plus Richardson extrapolation: F_inf ~ F + (2^p/(2^p-1))(F_{2n_c} - F) is
    # the residual of the undiscretised problem up to o(h^p), so the chord iterations
    # at n steps start about an order closer than from the coarse solution.
    try:
        dz = -np.linalg.solve(Jc, F + ((o.rich + 1.0) / o.rich) * (F2 - F))
        if np.isfinite(dz).all():
            it = sh2.apply(it, dz)
    except np.linalg.LinAlgError:
        pass
    for _ in range(6):
        n += n % 2
        sh = ctx.shooter(inst, M, n)
        ok, it_n, outs, F, Jc = _converge_at(ctx, inst, sh, M, n_c, it, Jc)
        if not ok:
            return LevelResult(False, it_n, sh, outs, n)
        it = it_n
        if o.steps is not None:
            return LevelResult(True, it, sh, outs, n)
        Fh, _, _ = ctx.shooter(inst, M, n // 2).residual(it, jac=False)
        err = sh.norm(Fh - F, it) / o.rich
        if err <= o.int_tol:
            return LevelResult(True, it, sh, outs, n, err)
        n = int(math.ceil(n * max(1.25, (err / (0.5 * o.int_tol)) ** (1.0 / o.order))))
    return LevelResult(False, it, sh, outs, n)


def _converge_at(ctx: Context, inst: Instance, sh: Shooter, M: int, n_c: int, it: Iterate, Jc):
    """Step 3 of :func:`solve_level` at ``sh``'s step count: chord iterations with ``Jc``,
    then exact Newton; ``(ok, iterate, outs, F, Jacobian for the next chord)``."""
    o, hist, best = ctx.opts, ctx.history, ctx.best_of(inst)
    ok, it_n, k, outs, F = sh.chord(it, Jc, tol=o.tol, step_tol=o.step_tol, history=hist,
                                    best=best)
    ctx.iterations += k
    if not ok:
        # the coarse Jacobian is too far off: a fresh exact one at an intermediate
        # step count (at most a quarter of the cost of one at n) usually restores
        # contraction
        m = (4 if sh.steps > 4 * n_c else 2) * n_c
        _, Jc, _ = ctx.shooter(inst, M, m).residual(it_n, jac=True)
        ok, it_n, k, outs, F = sh.chord(it_n, Jc, tol=o.tol, step_tol=o.step_tol, history=hist,
                                        best=best)
        ctx.iterations += k
    if not ok:  # exact Newton at this step count
        ok, it_n, k, outs, F = sh.newton(it_n, tol=o.tol, step_tol=o.step_tol,
                                         max_iter=o.max_iter, history=hist, best=best)
        ctx.iterations += k
        if ok:
            Jc = sh.last_jac
    return ok, it_n, outs, F, Jc
