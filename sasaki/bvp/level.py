"""One level solve of :func:`sasaki.solve_bvp`: coarse Newton, step-count control, chord.

A :class:`Context` is what every step of the rescue ladder shares: the
:class:`Problem` (immutable: the problem, its data, the solver options, the
budget) and the :class:`SolveState` (the residual history, the best iterate,
the shooters packed so far, keyed by value); :func:`solve_level` solves one
instance of the boundary data from one starting iterate and returns a
:class:`LevelResult`.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from sasaki.integration import Trajectory
from sasaki.stepcontrol import Steps, first_steps, refine, richardson

from ..status import Status
from .budget import BudgetSpent, TimeBudget, TooLarge, c_level_caps, memory_bytes, memory_limit
from .floor import FLOOR_CAP, Floor, accept_at_floor
from .instance import Instance, auto_steps, flat_guess
from .kernel import SensKernel
from .newton import Best, CLevel, Iterate, NewtonResult, SegmentOut
from .problems import ProblemSpec
from .shooting import Shooter

__all__ = ["Context", "Deferred", "LevelResult", "Options", "Problem", "SolveState", "curve_states",
           "shooter_key", "solve_level", "trajectory"]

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
        return richardson(self.order)


@dataclass(frozen=True)
class LevelResult:
    """The outcome of :func:`solve_level`.

    ``iterate`` is the last iterate and ``shooter`` the shooter at ``steps``
    steps per segment; when ``ok``, ``outs`` are the segment states at
    ``steps`` (``outs[i][0]`` is ``(steps + 1, n)``) and ``err`` the
    integration-error estimate of the residual (``None`` when ``steps`` was
    fixed or the level was not final); ``floor`` the measured rounding floor of a
    level accepted there (:func:`sasaki.bvp.floor.accept_at_floor`).
    """

    ok: bool
    iterate: Iterate
    shooter: Shooter
    outs: list[SegmentOut] | None
    steps: int
    err: float | None = None
    #: the measured rounding floor where the level was accepted at it
    #: (:mod:`sasaki.bvp.floor`), else ``None``
    floor: Floor | None = None


#: the validated boundary data ``(T, R0, R1, Omega0, Omega1, W1_0, W1_T)`` (``W1_*``:
#: ``None`` unless the problem has them)
BVPData = tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None,
                np.ndarray | None]

#: the curve that starts a solve in place of the flat guess: ``t (m,) -> states (m, n')``
Curve = Callable[[np.ndarray], Any]


class Deferred:
    """A value computed when first asked for, then kept: the product first guess of a
    solve that starts from a given curve, which only the ladder's product rungs read
    (a solve that converges before them never pays its rotation solve)."""

    def __init__(self, make: Callable[[], Any]) -> None:
        self._make: Callable[[], Any] | None = make
        self._value: Any = None

    def get(self) -> Any:
        """The value, ``make()`` on the first call."""
        if self._make is not None:
            self._value, self._make = self._make(), None
        return self._value


@dataclass(frozen=True, eq=False)
class Problem:
    """A boundary-value problem as the ladder solves it: fixed for the whole solve.

    ``spec`` the problem, ``params`` its parameters, ``system`` and ``bound`` its
    system (loaded, and bound to ``params``), ``data`` the validated ``(T, R0, R1,
    Omega0, Omega1, W1_0, W1_T)`` from which continuation instances are scaled,
    ``opts`` the solver settings, ``budget`` the solve's deadline (the ladder and
    the shooters it makes ask it, :mod:`sasaki.bvp.budget`), ``initial`` a curve
    that starts the solve in place of the flat guess (``solve_bvp(initial=...)``)
    or ``None``, ``K`` the actuator's gain of the minimum-command problems (it only
    scales their cost), ``product`` the product first guess on SE(3)
    (:mod:`sasaki.bvp.product`) or ``None`` (given as a :class:`Deferred`: computed
    when first read); ``full`` the instance of the given data.
    """

    spec: ProblemSpec
    params: dict[str, Any]
    system: Any
    bound: Any
    data: BVPData
    opts: Options
    budget: TimeBudget = field(default_factory=lambda: TimeBudget(math.inf))
    initial: Curve | None = None
    K: float = 1.0
    product_source: Curve | Deferred | None = None
    full: Instance = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "full", Instance(self.spec, *self.data, bound=self.bound))

    @property
    def product(self) -> Curve | None:
        """The product first guess, or ``None``."""
        p = self.product_source
        return p.get() if isinstance(p, Deferred) else p

    def instance(self, s_rot: float, s_vel: float, s_J: float) -> Instance:
        """The data scaled by ``s_rot`` (rotation) and ``s_vel`` (velocities), with the
        inertia ``(1 - s_J) tr(J)/3 I + s_J J`` (the group's ``blend_inertia`` of its
        metric)."""
        return Instance(self.spec, *self.data, s_rot, s_vel, bound=self._bound_at(s_J))

    def _bound_at(self, sigma: float) -> Any:
        if sigma == 1.0:
            return self.bound
        key = self.spec.metric
        Js = self.spec.G.blend_inertia(self.params[key], sigma)
        return self.system.bind(**{**self.params, key: Js})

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


@dataclass
class SolveState:
    """What the ladder's steps accumulate over one solve.

    ``history`` ``|F|`` of every residual, ``best`` the best iterate of the data's
    own instance, ``iterations`` the Newton iterations, ``c_status`` the statuses of
    the C level solves of the current step, ``spent`` why the budget ended the
    ladder, ``too_large`` the last step refused for its memory; ``optimum`` the
    direct rung's optimum (:func:`sasaki.bvp.direct.minimise`) once ``tried_direct``
    (the same NLP on every rung: later rungs only hand it to more segments;
    ``refined_direct`` once the minimum command's is refined, ladder.Direct);
    ``found`` the solutions found so far (:class:`sasaki.bvp.select.Candidate`);
    ``seen`` the cost of each feasible curve seen (``K = 1``), by what it was, and
    ``ceiling`` the lowest of them with its name (the answer must not cost more,
    :mod:`sasaki.bvp.select`);
    ``shooters`` the packed shooters, keyed by what defines them
    (:func:`shooter_key`).
    """

    history: list[float] = field(default_factory=list)
    best: Best = field(default_factory=Best)
    iterations: int = 0
    c_status: list[int] = field(default_factory=list)
    spent: str = ""
    too_large: str = ""
    optimum: Any = None
    tried_direct: bool = False
    refined_direct: bool = False
    found: list[Any] = field(default_factory=list)
    seen: dict[str, float] = field(default_factory=dict)
    ceiling: tuple[float, str] = (math.inf, "")
    shooters: dict[tuple, Shooter] = field(default_factory=dict)
    #: the :func:`shooter_key` of each instance whose shooter is kept, by ``(id, M)``:
    #: ``(instance, key)`` (the instance held, so that its id stays its own; instances
    #: are not changed once made)
    keys: dict[tuple[int, int], tuple[Instance, tuple]] = field(default_factory=dict)


def shooter_key(inst: Instance, M: int) -> tuple:
    """What a shooter of ``inst`` on ``M`` segments is a function of (besides the
    problem and the step count): the horizon, the end rotations, the known initial
    state, the targets and the bound parameters, by value (the bytes of their
    float64 arrays)."""
    def b(x: Any) -> bytes:
        return np.ascontiguousarray(x, dtype=float).tobytes()

    params = inst.bound.params
    return (M, float(inst.T), b(inst.R0), b(inst.R1), b(inst.y0_known()),
            tuple((f, b(v)) for f, v in sorted(inst.targets().items())),
            tuple((k, b(params[k])) for k in sorted(params)))


class Context:
    """The problem (:class:`Problem`, immutable) and the solve's state
    (:class:`SolveState`), as every step of the rescue ladder sees them.

    The problem's fields and the state's ``history``, ``best``, ``found``,
    ``ceiling`` and ``tried_direct`` read through (the continuation and the
    selection use them); the ladder's own code writes ``ctx.state``.
    """

    def __init__(self, spec: ProblemSpec, params: dict[str, Any], system: Any, bound: Any,
                 data: BVPData, opts: Options, budget: TimeBudget | None = None,
                 initial: Curve | None = None, K: float = 1.0,
                 product: Curve | Deferred | None = None) -> None:
        self.problem = Problem(spec, params, system, bound, data, opts,
                               TimeBudget(math.inf) if budget is None else budget, initial, K,
                               product)
        self.state = SolveState()

    # the problem, read only
    spec = property(lambda self: self.problem.spec)
    params = property(lambda self: self.problem.params)
    system = property(lambda self: self.problem.system)
    bound = property(lambda self: self.problem.bound)
    data = property(lambda self: self.problem.data)
    opts = property(lambda self: self.problem.opts)
    budget = property(lambda self: self.problem.budget)
    initial = property(lambda self: self.problem.initial)
    K = property(lambda self: self.problem.K)
    full = property(lambda self: self.problem.full)

    # the state the continuation and the selection read and write
    history = property(lambda self: self.state.history)
    best = property(lambda self: self.state.best)
    found = property(lambda self: self.state.found)

    @property
    def ceiling(self) -> tuple[float, str]:
        return self.state.ceiling

    @ceiling.setter
    def ceiling(self, value: tuple[float, str]) -> None:
        self.state.ceiling = value

    @property
    def tried_direct(self) -> bool:
        return self.state.tried_direct

    def instance(self, s_rot: float, s_vel: float, s_J: float) -> Instance:
        """:meth:`Problem.instance`."""
        return self.problem.instance(s_rot, s_vel, s_J)

    def guess(self, inst: Instance, M: int) -> tuple[Iterate, np.ndarray]:
        """:meth:`Problem.guess`."""
        return self.problem.guess(inst, M)

    def coarse_steps(self, jets: np.ndarray, M: int) -> int:
        """:meth:`Problem.coarse_steps`."""
        return self.problem.coarse_steps(jets, M)

    def start_steps(self, it: Iterate, M: int, n: int) -> int:
        """The coarse steps of a rung whose start ``it`` (on ``M`` segments) is a given
        curve: ``n``, or fewer, off SO(3) only: ``MIN_STEPS`` or twice that where ``it``
        meets ``coarse_tol`` on them already, else ``MIN_STEPS`` where the residual is
        resolved on them (:meth:`_resolved`).

        The coarse steps serve Newton far from a solution; a start that needs no coarse
        iteration needs them only for the first Jacobian, which on SE(3) costs 22
        plain steps per step (the product guess of a metric without coupling meets
        ``coarse_tol`` on 2 or 4 steps, where the benchmark's metric rate gave it 5 to
        10).  A plain residual on each decides.  SO(3) keeps its coarse steps (and its
        results bit for bit).
        """
        m, tol = MIN_STEPS[self.opts.method], self.opts.coarse_tol
        if self.initial is None or self.spec.group == "SO3" or m >= n:
            return n
        Fm = self._start_residual(it, M, m)
        if Fm is None or Fm[1] <= tol:
            return n if Fm is None else m
        F2m = self._start_residual(it, M, 2 * m)
        if F2m is None:
            return n
        if 2 * m < n and F2m[1] <= tol:
            return 2 * m
        return m if self._resolved(it, Fm[0], F2m[0], Fm[2]) else n

    def _start_residual(self, it: Iterate, M: int,
                        k: int) -> tuple[np.ndarray, float, Shooter] | None:
        """``(F, |F|, shooter)`` of ``it`` on ``k`` steps per segment (the full
        instance), or ``None`` when the budget or the memory refuses its shooter (the
        rung's own steps then say so)."""
        try:
            sh = self.shooter(self.full, M, k)
            F, _, _ = sh.residual(it)
        except (BudgetSpent, TooLarge):
            return None
        return F, sh.norm(F, it), sh

    def _resolved(self, it: Iterate, Fm: np.ndarray, F2m: np.ndarray, sh: Shooter) -> bool:
        """Whether the residual ``Fm`` of ``it`` on ``MIN_STEPS`` is that of the
        undiscretised problem to within ``coarse_tol``: its error, Richardson's ``|F_m -
        F_2m| 2^p / (2^p - 1)`` (``F2m`` on twice the steps), is at most ``coarse_tol``,
        the accuracy at which the coarse Newton stops.  The coarse level on
        ``MIN_STEPS`` then solves the problem that more steps would solve, for half the
        cost of each Jacobian (on ``se3-auv``'s product guesses the error is 2e-6 where
        ``|F|`` is 0.6); the final level chooses and verifies its own step count from
        the coarse solution as before."""
        o = self.opts
        return bool(sh.norm(Fm - F2m, it) * (o.rich + 1.0) / o.rich <= o.coarse_tol)

    def shooter(self, inst: Instance, M: int, n: int, keep: bool = True) -> Shooter:
        """The shooter of ``inst`` on ``M`` segments at ``n`` steps (packed once per
        :func:`shooter_key`; ``keep=False``: not kept, for instances used once).
        Raises :class:`~sasaki.bvp.budget.TooLarge` when it would allocate more than
        the memory limit, :class:`~sasaki.bvp.budget.BudgetSpent` when the budget is
        spent."""
        pb = self.problem
        pb.budget.check()
        need = memory_bytes(M, n, pb.spec.n, pb.spec.n_triv)
        if need > memory_limit():
            raise TooLarge(f"{M} segments x {n} steps need ~{need / 2**30:.3g} GiB")
        hit = self.state.keys.get((id(inst), M))
        if hit is None or hit[0] is not inst:
            hit = (inst, shooter_key(inst, M))
            if keep:  # an instance used once is not held
                self.state.keys[id(inst), M] = hit
        key = hit[1]
        kept = self.state.shooters.get(key)
        if kept is not None:
            return kept.with_steps(n)
        sh = Shooter.of(inst, M, n, kernel=SensKernel.of(inst.bound), method=pb.opts.method)
        sh.budget = pb.budget
        if keep:
            self.state.shooters[key] = sh
        return sh

    def best_of(self, inst: Instance) -> Best | None:
        """The best iterate to offer ``inst``'s iterates to: only those of the data's own
        instance are candidates (a continuation instance's residual is not the
        problem's)."""
        return self.state.best if inst is self.problem.full else None


def trajectory(ctx: Context, res: LevelResult) -> Trajectory:
    """The curve of a converged final level: every segment's states at its ``steps``."""
    sh, n = res.shooter, res.steps
    if res.outs is None:
        raise ValueError("trajectory() needs a converged level (its outs are None)")
    ts = [sh.segment_times(i, n) for i in range(sh.M)]
    states = [res.outs[i][0] for i in range(sh.M)]
    return Trajectory(ctx.bound, np.concatenate(ts), np.concatenate(states), ctx.opts.method)


def curve_states(curve: Curve, t: np.ndarray, name: str = "initial",
                 sizes: tuple[int, int] = (3, 9)) -> np.ndarray:
    """``curve(t)`` as states ``(len(t), n_mat + d k)``, ``k >= 1`` (``sizes = (d,
    n_mat)`` of the group, default SO(3)'s ``9 + 3 k``); ``ValueError`` naming ``name``
    and the expected shape when it returns anything else."""
    Y = np.asarray(curve(t))
    m, (d, nm) = len(t), sizes
    if (Y.ndim != 2 or Y.shape[0] != m or Y.shape[1] < nm + d or (Y.shape[1] - nm) % d
            or not np.issubdtype(Y.dtype, np.number)):
        raise ValueError(
            f"{name}(t) for {m} times must return states of shape ({m}, {nm} + {d} k), "
            f"k >= 1 (the element row-major, then W0 .. W_(k-1)), got shape {Y.shape} "
            f"of {Y.dtype}"
        )
    Y = Y.astype(float)
    if not np.isfinite(Y).all():
        raise ValueError(f"{name}(t) returned non-finite states (nan or inf)")
    return Y


def initial_guess(spec: ProblemSpec, inst: Instance, curve: Curve,
                  M: int) -> tuple[Iterate, np.ndarray]:
    """The iterate of ``inst`` read off ``curve(t) -> states (m, n')`` at the nodes: its
    rotation and its jets ``W0..`` (those the two layouts share; the rest zero)."""
    d, nm = spec.dim, spec.n_mat
    Y = curve_states(curve, np.array([inst.T * i / M for i in range(M + 1)]),
                     sizes=(d, nm))
    k = min(spec.order + 1, (Y.shape[1] - nm) // d)
    jets = np.zeros((M + 1, spec.order + 1, d))
    jets[:, :k] = Y[:, nm : nm + d * k].reshape(M + 1, k, d)
    u0 = np.concatenate([jets[0, int(f[1:])] for f in spec.unknown])
    nodes = []
    for i in range(1, M):
        y = np.empty(spec.n)
        y[:nm] = Y[i, :nm]
        y[nm:] = jets[i].ravel()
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
       repeats (steps 2-4: :func:`sasaki.stepcontrol.refine`).

    A final level runs in the generated C kernel when the system has it.
    """
    o, st = ctx.opts, ctx.state
    iters = o.max_iter if iters is None else iters
    sh_c = ctx.shooter(inst, M, n_c)
    if final and sh_c.c_kernel is not None:
        res = _c_level(ctx, inst, sh_c, it, n_c, iters)
        if res is not None:
            return _met_tol(ctx, res)
    r = sh_c.newton(it, tol=o.coarse_tol, step_tol=math.inf, max_iter=iters,
                    history=st.history, best=ctx.best_of(inst), final_step=False)
    st.iterations += r.iterations
    if not r.ok or not final:
        return LevelResult(r.ok, r.iterate, sh_c, r.outs, n_c)
    assert r.F is not None  # converged: its residual was evaluated
    return _met_tol(ctx, _fine(ctx, inst, r.iterate, M, n_c, r.F, sh_c.last_jac))


def _met_tol(ctx: Context, res: LevelResult) -> LevelResult:
    """A final level counts as solved only if the iterate it returns meets ``tol``.

    Newton converges when ``|F| <= tol`` and the step is small, then applies that
    last step; at the rounding floor of a problem the stepped iterate can come out
    just above ``tol`` (found by tests/test_fuzz.py: 1.2e-10 for tol = 1e-10), and
    such a level is not a solution: the ladder goes on.
    """
    hist = ctx.state.history
    if res.ok and res.floor is None and hist and not hist[-1] <= ctx.opts.tol:
        return dataclasses.replace(res, ok=False)
    return res


def _c_level(ctx: Context, inst: Instance, sh_c: Shooter, it: Iterate, n_c: int,
             iters: int) -> LevelResult | None:
    """Steps 1-4 of :func:`solve_level` in one call of the generated C kernel; ``None``
    when it fails in a way the Python path can do better on (``PYTHON_HELPS``: that
    path adds Levenberg-Marquardt steps and least squares, from the same start)."""
    o, st, c = ctx.opts, ctx.state, sh_c.c_kernel
    assert c is not None  # the caller's test
    caps = c_level_caps(ctx.budget, sh_c.M, n_c, c.n_cap(ctx.spec.n, memory_limit()), iters,
                        ctx.spec.n_triv)
    if caps is None or caps[1] < 2 * n_c or (o.steps is not None and o.steps > caps[1]):
        return None  # beyond the C buffers or the budget: the Python path, checked per residual
    idle, best = _python_idle(ctx), ctx.best_of(inst)
    run_best = Best() if idle else best  # this run's best: a candidate at its floor
    r = c.solve_level(
        it, n_c, 0 if o.steps is None else int(o.steps), o.order, o.coarse_tol, o.tol,
        o.step_tol, o.int_tol, caps[0], st.history, run_best, n_cap=caps[1],
    )
    st.iterations += r.iterations
    st.c_status.append(r.status)
    if idle and best is not None and run_best is not None and run_best.it is not None:
        best.offer(run_best.fn, run_best.it)
    if r.status == Status.OK:
        return LevelResult(True, r.iterate, sh_c.with_steps(r.steps), r.outs, r.steps, r.err)
    if idle and o.steps is None and r.steps >= 2 * n_c:
        at = _at_floor(ctx, inst, sh_c.M, r, run_best)
        if at is not None:
            return at
    if r.status not in PYTHON_HELPS or idle:
        # not converged, non-finite or unverified: the Python path would repeat the
        # same iterations
        return LevelResult(False, r.iterate, sh_c, None, n_c)
    return None


def _at_floor(ctx: Context, inst: Instance, M: int, r: CLevel, run_best: Best | None
              ) -> LevelResult | None:
    """A failed C level of the minimum command on a group other than SO(3), solved at
    its rounding floor (:mod:`sasaki.bvp.floor`): the lower of the run's last and best
    iterates on the run's last step count ``r.steps``, if the floor's tests accept it."""
    o, n = ctx.opts, int(r.steps)
    seen = math.inf if run_best is None else run_best.fn
    if r.F is not None:
        seen = min(seen, ctx.shooter(inst, M, n).norm(r.F, r.iterate))
    if not seen <= FLOOR_CAP * o.tol:  # nowhere near a floor: no residual spent on it
        return None
    sh = ctx.shooter(inst, M, n)
    cands = [r.iterate]
    if run_best is not None and run_best.it is not None and len(run_best.it.nodes) == M - 1:
        cands.append(run_best.it)
    it = min(cands, key=lambda c: sh.norm(sh.residual(c, jac=False)[0], c))
    out = accept_at_floor(sh, ctx.shooter(inst, M, n // 2), it, o.tol, o.int_tol, o.rich)
    if out is None or not out[0].accepted:
        return None
    fl, outs = out
    ctx.state.history.append(fl.residual)
    return LevelResult(True, it, sh, outs, n, fl.err, floor=fl)


def _python_idle(ctx: Context) -> bool:
    """Whether the Python path cannot help a failed C level: the minimum command on a
    group other than SO(3).  On the SE(3) battery (seed 2024 #0-19) its
    Levenberg-Marquardt steps never solved a level the C Newton had failed, and spent
    11 s from the quintic's curve (#4, #13) and up to 90 s after an attempt from the
    optimum (#2, #5): its Jacobians cost seconds there."""
    return ctx.spec.group_command


def _fine(ctx: Context, inst: Instance, it: Iterate, M: int, n_c: int, F: np.ndarray,
          Jc: np.ndarray | None) -> LevelResult:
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
    assert Jc is not None
    if o.steps is not None:
        n = int(o.steps)
    else:
        e_c = sh2.norm(F2 - F, it) * (o.rich + 1.0) / o.rich
        n = int(first_steps(n_c, e_c, order=o.order, int_tol=o.int_tol))
    # Newton step plus Richardson extrapolation: F_inf ~ F + (2^p/(2^p-1))(F_{2n_c} - F) is
    # the residual of the undiscretised problem up to o(h^p), so the chord iterations
    # at n steps start about an order closer than from the coarse solution.
    try:
        dz = -np.linalg.solve(Jc, F + ((o.rich + 1.0) / o.rich) * (F2 - F))
        if np.isfinite(dz).all():
            it = sh2.apply(it, dz)
    except np.linalg.LinAlgError:
        pass
    fine = _FineLevel(ctx, inst, M, n_c, it, Jc, sh2)
    r = refine(fine, n, order=o.order, int_tol=o.int_tol, verify=o.steps is None)
    err = None if r.err is None or not r.ok else float(r.err)
    return LevelResult(r.ok, fine.it, fine.sh, fine.outs, int(r.steps), err)


class _FineLevel:
    """Steps 3 and 4 of :func:`solve_level` as :class:`sasaki.stepcontrol.Refinable`:
    converge at ``n`` steps (:func:`_converge_at`), ``|F_(n/2) - F_n|`` there."""

    def __init__(self, ctx: Context, inst: Instance, M: int, n_c: int, it: Iterate,
                 Jc: np.ndarray, sh: Shooter) -> None:
        self.ctx, self.inst, self.M, self.n_c = ctx, inst, M, n_c
        self.it, self.Jc, self.sh = it, Jc, sh
        self.outs: list[SegmentOut] | None = None
        self.F: np.ndarray | None = None

    def converge_at(self, n: Steps) -> bool:
        self.sh = self.ctx.shooter(self.inst, self.M, int(n))
        r, self.Jc = _converge_at(self.ctx, self.inst, self.sh, self.n_c, self.it, self.Jc)
        self.it, self.outs, self.F = r.iterate, r.outs, r.F
        return r.ok

    def difference_at(self, n: Steps) -> float:
        assert self.F is not None  # converged at n
        Fh, _, _ = self.ctx.shooter(self.inst, self.M, int(n) // 2).residual(self.it, jac=False)
        return self.sh.norm(Fh - self.F, self.it)


def _converge_at(ctx: Context, inst: Instance, sh: Shooter, n_c: int, it: Iterate,
                 Jc: np.ndarray) -> tuple[NewtonResult, np.ndarray]:
    """Step 3 of :func:`solve_level` at ``sh``'s step count: chord iterations with ``Jc``,
    then exact Newton; the last run's result and the Jacobian for the next chord."""
    o, st, best = ctx.opts, ctx.state, ctx.best_of(inst)
    r = sh.chord(it, Jc, tol=o.tol, step_tol=o.step_tol, history=st.history, best=best)
    st.iterations += r.iterations
    if not r.ok:
        # the coarse Jacobian is too far off: a fresh exact one at an intermediate
        # step count (at most a quarter of the cost of one at n) usually restores
        # contraction
        m = (4 if sh.steps > 4 * n_c else 2) * n_c
        _, J_m, _ = ctx.shooter(inst, sh.M, m).residual(r.iterate, jac=True)
        assert J_m is not None
        Jc = J_m
        r = sh.chord(r.iterate, Jc, tol=o.tol, step_tol=o.step_tol, history=st.history,
                     best=best)
        st.iterations += r.iterations
    if not r.ok:  # exact Newton at this step count
        r = sh.newton(r.iterate, tol=o.tol, step_tol=o.step_tol, max_iter=o.max_iter,
                      history=st.history, best=best)
        st.iterations += r.iterations
        if r.ok and sh.last_jac is not None:
            Jc = sh.last_jac
    return r, Jc
