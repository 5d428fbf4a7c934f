"""``solve_bvp``: validate the data, build the flat guess, walk the rescue ladder."""
from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sasaki import validation
from sasaki.backends import BACKEND_CHOICES
from sasaki.defaults import BVP_TOL, COARSE_TOL
from sasaki.errors import BVPConvergenceError, InputError
from sasaki.layouts import GROUP_OF
from sasaki.validation import RotationLike

from . import geodesic_guess, select
from .budget import (
    DEFAULT_TIME_LIMIT,
    MAX_TURN,
    MIN_HORIZON,
    TimeBudget,
    check_memory,
    memory_bytes,
    memory_limit,
    seconds_per_residual,
)
from .budget import time_limit as budget_seconds
from .ladder import Rung, Step, ladder, walk
from .level import (
    ORDER,
    STEPS_PER_UNIT,
    BVPData,
    Context,
    Deferred,
    LevelResult,
    Options,
    curve_states,
    trajectory,
)
from .problems import ProblemSpec, get_problem, group_key, user_problem
from .product import product_curve, product_guesses
from .shooting import Shooter
from .solution import BVPSolution
from .stages import StageRecord

__all__ = ["solve_bvp"]


def solve_bvp(problem: str, T: float, R0: RotationLike, RT: RotationLike | None = None,
              Omega0: ArrayLike | None = None, OmegaT: ArrayLike | None = None, *,
              J: ArrayLike | None = None, eps: float | None = None, eps1: float | None = None,
              eps2: float | None = None, W1_0: ArrayLike | None = None,
              W1_T: ArrayLike | None = None, C: float | None = None, K: float | None = None,
              tau0: ArrayLike | None = None, tauT: ArrayLike | None = None,
              segments: int | None = None, steps: int | None = None, tol: float = BVP_TOL,
              step_tol: float | None = None, max_iter: int = 40, continuation: bool = True,
              int_tol: float | None = None, coarse_tol: float = COARSE_TOL,
              steps_per_unit: float | None = None, method: str = "rk8", system: Any = None,
              backend: str = "auto", time_limit: float | None = DEFAULT_TIME_LIMIT,
              initial: Any = None, R1: RotationLike | None = None,
              Omega1: ArrayLike | None = None, group: Any = None,
              metric: ArrayLike | None = None) -> BVPSolution:
    """Solve a boundary-value problem on SO(3), SE(3) or SE(2) by multiple shooting with
    exact sensitivities.

    Parameters
    ----------
    problem : str
        ``"cubic"``, ``"cubic_tension"``, ``"quintic_tension"``,
        ``"natural_quintic_tension"``, ``"min_command"``, ``"min_command_clamped"``
        or ``"min_command_mixed"`` (see :mod:`sasaki.bvp.problems`); on SE(3) and
        SE(2) the four jet families and ``"geodesic"`` (unknown ``W0`` at ``t = 0``,
        only the pose matched at ``T``).
    T : float
        The horizon, s, ``>= MIN_HORIZON``.
    R0, RT : rotation, or pose on SE(3) / SE(2)
        The attitudes at ``t = 0`` and ``t = T``: each a ``(3, 3)`` matrix, a rotation
        vector ``(3,)`` (rad), a :class:`sasaki.Quaternion` (its order stated) or a
        single scipy ``Rotation`` (:func:`sasaki.validation.rotation_like`).  ``RT``
        is required.  On SE(3) (SE(2)) the poses ``g0``, ``gT``: a ``(4, 4)``
        (``(3, 3)``) homogeneous matrix or a pair ``(rotation, translation)``
        (:func:`sasaki.validation.pose_like`).
    Omega0, OmegaT : array_like, shape=[3], optional
        Body angular velocities at both ends, rad/s (default zero: at rest); on
        SE(3) body twists ``(omega, v)`` (rad/s, m/s; shape [6]), on SE(2)
        ``(omega, v_x, v_y)``.  Not data of the ``geodesic`` (its ``W0`` is the
        unknown).
    J : array_like, shape=[3, 3]
        The inertia, kg m^2, symmetric positive definite: SO(3) only; one of ``J``
        and ``metric`` is required (an :class:`~sasaki.errors.InputError` names it
        when missing, or when both are given).
    eps, eps1, eps2 : float, optional
        The tension of ``cubic_tension`` (default 0); the tensions of the quintics
        (default 0: the plain quintic).  Keyword only, as is everything below.
    W1_0, W1_T : array_like, shape=[3], optional
        Covariant accelerations at both ends, rad/s^2 (``quintic_tension`` only;
        default zero).
    C, K : float
        The actuator ``C taudot + tau = K M`` (``min_command`` and
        ``min_command_clamped`` only, both ``> 0``): ``C`` (s) shapes the curve,
        ``K`` only scales its cost ``1/2 int |M|_J^2``.
    tau0, tauT : array_like, shape=[3], optional
        Torques at both ends, N m (``min_command_clamped``; default 0, the plant at
        rest), ``tau0`` only for ``min_command_mixed`` (``tau(T)`` free);
        ``min_command`` leaves both free (then ``M = 0`` at both ends).
    segments : int, optional
        Number of shooting segments (default ``ceil(T / 2)``, ``ceil(T / 1)`` for
        the ``min_command`` problems: ``ProblemSpec.segment_length``).
    steps : int, optional
        Integrator steps per segment of the final solve (default: the estimated
        integration error of the residual is ``<= int_tol``).
    tol, step_tol : float
        Convergence: ``|F|_inf <= tol`` and Newton step
        ``<= step_tol * max(1, |z|_inf)``, both at the final step count (default
        ``step_tol``: 1e-12, 1e-8 for the ``min_command`` problems and every problem
        on SE(3) and SE(2), whose steps at their rounding floor are larger, 1e-6 for
        the ``min_command`` problems there: ``sasaki.bvp.problems.STEP_TOL_MC``,
        ``GROUP_STEP_TOL``, ``GROUP_STEP_TOL_MC``).
    max_iter : int
        Newton iterations per level.
    continuation : bool
        On failure, walk the rescue ladder (its steps and their order:
        :func:`sasaki.bvp.ladder.ladder`).
    int_tol : float, optional
        Integration-error target of the residual (default ``tol``).
    coarse_tol, steps_per_unit : float
        The coarse level: Newton with exact Jacobians on
        ``~ steps_per_unit * T * (time-scale of the guess)`` steps, to
        ``|F| <= coarse_tol`` (:func:`sasaki.bvp.level.solve_level`).
    method : str
        The integrator, ``"rk8"`` (RKMK on DOP853, order 8; default) or ``"cf4"``
        (order 4), also of the returned trajectory's partial steps.
    system : System, optional
        A loaded system (default ``load_system(spec.system, backend)``).
    backend : str
        ``"auto"``, ``"c"`` or ``"numpy"`` (of the default ``system``).
    time_limit : float or None
        Seconds, a finite number ``> 0``, or ``None`` for none (default
        ``DEFAULT_TIME_LIMIT``, 20 s; :mod:`sasaki.bvp.budget` says why and how it
        is kept).  Each ladder step is logged at INFO on ``sasaki.bvp``.
    initial : BVPSolution or callable, optional
        A :class:`BVPSolution` with the same ``T``, or a callable ``t (m,) -> states
        (m, 9 + 3 k)``, ``k >= 1`` (``R`` row-major, ``W0..W_{k-1}``; on SE(3)
        ``(m, 16 + 6 k)``, the pose first): its curve
        starts the solve in place of the flat guess (the ``min_command`` problems:
        Newton's and the direct route's start; a nominal with the problem's end
        data bounds the answer's cost by its feed-forward cost).  Another shape is
        a ``ValueError``.
    R1, Omega1 : optional
        Deprecated names of ``RT`` and ``OmegaT`` (a ``DeprecationWarning``).
    group : str or sasaki.group.Group, optional
        ``"SO3"`` (default), ``"SE3"`` or ``"SE2"``, or ``sasaki.group.SE3()`` ...;
        default the group of ``system`` when one is given
        (:data:`sasaki.layouts.GROUP_OF`), else SO(3).  A user's group
        (:mod:`sasaki.derive.lie.user`) is its loaded system,
        ``load_system("DIR/numpy_<name>_<family>.py")``, passed as ``system=`` (or
        as ``group=``); ``group=`` may then also be its
        :class:`sasaki.group.MatrixGroup` (the same basis).  Its poses are
        ``(n, n)`` matrices of the group, its twists coordinates in its basis; it
        runs on the numpy backend.
    metric : array_like, shape=[d, d]
        The left-invariant metric, symmetric positive definite: on SE(3) ``d = 6``
        on twists ``(omega, v)`` (blocks kg m^2, kg m, kg; e.g. ``diag(J, m I3)``),
        on SE(2) ``d = 3``; on SO(3) the same as ``J``.  The direct rung of the
        ladder (collocation) runs on SO(3), SE(3) and SE(2): on a user's group it is
        skipped, its stage record saying why.

    Returns
    -------
    BVPSolution
        Its ``stages`` record the ladder steps that ran, the one whose solution it
        is marked ``chosen``.  The ``min_command`` problems compare every solution
        found with the direct route's optimum (:mod:`sasaki.bvp.select`) and return
        the cheapest, never one that costs more than a feasible curve seen.

    Raises
    ------
    sasaki.errors.InputError
        Bad input (a ``ValueError``), before any work, or beyond the memory limit
        (:class:`sasaki.errors.MemoryLimitError`,
        :func:`sasaki.bvp.budget.memory_limit`).
    sasaki.errors.BVPConvergenceError
        No convergence, or the time is spent.

    Examples
    --------
    >>> import numpy as np, sasaki
    >>> sol = sasaki.solve_bvp("cubic", 2.0, np.eye(3), [0.3, -0.2, 0.9],
    ...                        J=np.diag([1.0, 2.0, 3.0]))       # rest to rest
    >>> sol.angular_velocity(np.linspace(0.0, 2.0, 5)).shape    # rad/s, body frame
    (5, 3)
    """
    RT = validation.renamed("RT", RT, "R1", R1, "solve_bvp")
    OmegaT = validation.renamed("OmegaT", OmegaT, "Omega1", Omega1, "solve_bvp")
    spec, system = _problem(problem, group, system)
    if RT is None:
        what = "rotation" if spec.group == "SO3" else "pose"
        raise InputError(f"solve_bvp: RT (the {what} at t = T) is required")
    data, params, K = _boundary(spec, (T, R0, RT, Omega0, OmegaT, W1_0, W1_T),
                                (_metric(spec, J, metric), eps, eps1, eps2), C, K, tau0, tauT)
    initial, segments = geodesic_guess.start(spec, data, params, initial, segments,
                                             _flag(continuation, "continuation"))
    system, M0 = _system(spec, system, backend), _segments(segments, data[0], spec.segment_length)
    opts = _options(method, tol, spec.step_tol if step_tol is None else step_tol, max_iter,
                    coarse_tol, int_tol, steps, steps_per_unit)
    return _solve(spec, system, data, params, K, initial, M0, opts,
                  _flag(continuation, "continuation"), time_limit)


def _solve(spec: ProblemSpec, system: Any, data: BVPData, params: dict[str, Any],
           K: float | None, initial: Any, M0: int, opts: Options, continuation: bool,
           time_limit: float | None) -> BVPSolution:
    """:func:`solve_bvp` from its validated arguments: the first guess (the product
    guess's rotation solved by :func:`_rotation_solve`) and the ladder."""
    steps_list = ladder(continuation)
    _check_memory(spec, data[0], M0, opts.steps)
    budget = TimeBudget(budget_seconds(time_limit))
    first, start, product = _initial(initial, data[0], spec), None, None
    if continuation and first is None:
        start, product = product_guesses(spec, params, data, budget, _rotation_solve)
    elif continuation:  # only the ladder's product rungs read it
        product = Deferred(lambda: product_curve(spec, params, data, budget, _rotation_solve))
    ctx = Context(spec, params, system, system.bind(**params), data, opts, budget,
                  start if first is None else first, K or 1.0, product)
    return _walk(ctx, steps_list, M0, initial, K)


def _rotation_solve(problem: str, T: float, R0: np.ndarray, RT: np.ndarray,
                    Omega0: np.ndarray | None = None, OmegaT: np.ndarray | None = None, *,
                    J: np.ndarray | None = None, group: Any = None,
                    metric: np.ndarray | None = None, time_limit: float | None = None,
                    W1_0: np.ndarray | None = None, W1_T: np.ndarray | None = None,
                    **scalars: Any) -> BVPSolution:
    """:func:`solve_bvp` of the product guess's rotation (:mod:`sasaki.bvp.product`),
    whose data are blocks of the SE(3) solve's validated data: on SO(3) (``group``
    ``None``) they are taken as they are, copied as :func:`_data` copies them (the same
    arrays, without checking them again); the inertia and the tensions are checked as
    every solve checks them (the inertia symmetrised, a decoupled frame's block is
    symmetric only to rounding).  With ``group``: :func:`solve_bvp` itself."""
    if group is not None:
        return solve_bvp(problem, T, R0, RT, Omega0, OmegaT, group=group, metric=metric,
                         time_limit=time_limit, W1_0=W1_0, W1_T=W1_T, **scalars)
    spec = get_problem(problem, "SO3")
    d = spec.dim
    Om0 = np.zeros(d) if Omega0 is None else np.array(Omega0, float)
    Om1 = np.zeros(d) if OmegaT is None else np.array(OmegaT, float)
    if spec.name == "quintic_tension":
        W1_0 = np.zeros(d) if W1_0 is None else np.array(W1_0, float)
        W1_T = np.zeros(d) if W1_T is None else np.array(W1_T, float)
    T = float(T)
    data = (T, np.array(R0, float), np.array(RT, float), Om0, Om1, W1_0, W1_T)
    params = _params(spec, J, scalars.get("eps"), scalars.get("eps1"), scalars.get("eps2"), T)
    return _solve(spec, _system(spec, None, "auto"), data, params, None, None,
                  _segments(None, T, spec.segment_length), _default_options(spec.step_tol),
                  True, time_limit)


@functools.lru_cache(maxsize=8)
def _default_options(step_tol: float) -> Options:
    """The :class:`Options` of :func:`solve_bvp`'s defaults (a problem's ``step_tol``)."""
    return _options("rk8", BVP_TOL, step_tol, 40, COARSE_TOL, None, None, None)


def _boundary(spec: ProblemSpec, given: tuple, inertia: tuple[Any, Any, Any, Any], C: Any,
              K: Any, tau0: Any,
              tauT: Any) -> tuple[BVPData, dict[str, Any], float | None]:
    """The validated data ``(T, R0, R1, Omega0, Omega1, W1_0, W1_T)`` (with the torques of
    the minimum-command problems), the parameters from ``(J, eps, eps1, eps2)`` and the
    actuator's gain ``K`` (``None`` for the jet problems)."""
    data = _data(spec, *given)
    params = _params(spec, *inertia, data[0])
    K = _actuator(spec, params, C, K, data[0])
    return _torques(spec, params, data, tau0, tauT), params, K


def _walk(ctx: Context, steps: tuple[Step, ...], M0: int, initial: Any,
          K: float | None) -> BVPSolution:
    """The ladder's ``steps`` from the flat guess (or ``initial``) on ``M0`` segments:
    the solution, or :class:`~sasaki.errors.BVPConvergenceError`."""
    select.see_nominal(ctx, initial)
    rung = Rung.at(ctx, M0)
    _check_memory(ctx.spec, ctx.data[0], M0, rung.n)
    records: list[StageRecord] = []
    res = walk(ctx, steps, rung, records)
    if res is None:
        raise _failure(ctx, records, rung)
    sol = _solution(ctx, res, records)
    sol.data.update({} if K is None else {"K": K})
    return sol


def _initial(initial, T: float, spec: ProblemSpec):
    """The curve ``t -> states`` of ``initial`` (``None``: the flat guess)."""
    if initial is None:
        return None
    if not callable(initial):
        raise ValueError(
            f"initial must be a BVPSolution, a callable t -> states or None, "
            f"got {type(initial).__name__}"
        )
    if isinstance(initial, BVPSolution) and abs(initial.T - T) > 1e-12 * T:
        raise ValueError(f"initial has T = {initial.T:g}, but the problem's T is {T:g}")
    # its shape, before any work
    curve_states(initial, np.array([0.0, 0.5 * T, T]), sizes=(spec.dim, spec.n_mat))
    return initial


def _actuator(spec, params: dict, C, K, T: float) -> float | None:
    """Put ``C`` in ``params`` and return ``K`` (``min_command*`` problems), or refuse them."""
    if not spec.commands:
        for name, v in (("C", C), ("K", K)):
            if v is not None:
                raise ValueError(
                    f"{name} is a parameter of the min_command problems, not of {spec.name!r}"
                )
        return None
    for name, v in (("C", C), ("K", K)):
        if v is None:
            raise ValueError(f"{spec.name} needs the actuator's {name} (> 0), got None")
    params["C"] = validation.positive(C, "C")
    _within(T / params["C"], "T / C")
    return validation.positive(K, "K")


def _torques(spec, params: dict, data: tuple, tau0, tauT) -> tuple:
    """``min_command_clamped`` (``min_command_mixed``): the torques at both ends (at
    ``t = 0``) as ``W1 = J^-1 tau`` in ``data``; elsewhere they are refused."""
    if spec.name not in ("min_command_clamped", "min_command_mixed"):
        if tau0 is not None or tauT is not None:
            raise ValueError(
                f"tau0 / tauT are boundary data of 'min_command_clamped' (tau0 also of "
                f"'min_command_mixed') only, not of {spec.name!r}"
            )
        return data
    if spec.name == "min_command_mixed" and tauT is not None:
        raise ValueError("min_command_mixed leaves tau(T) free (M(T) = 0): tauT must be None")
    Jinv = np.linalg.inv(params[spec.metric])
    W1 = [np.zeros(spec.dim) if v is None else Jinv @ _wrench(spec, v, name)
          for name, v in (("tau0", tau0), ("tauT", tauT))]
    T = data[0]
    for name, v in zip(("tau0", "tauT"), W1):
        _within(float(np.abs(v).max()) * T * T, f"|J^-1 {name}| T^2")
    return data[:5] + tuple(W1)


def _wrench(spec, v, name: str) -> np.ndarray:
    """A given torque (SO(3)) or wrench (a ``d``-vector in the group's twist basis)."""
    return validation.vector3(v, name) if spec.group == "SO3" else validation.vector(
        v, spec.dim, name)


def _flag(x, name: str) -> bool:
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {x!r}")
    return bool(x)


def _check_memory(spec, T: float, M: int, n: int | None) -> None:
    """:class:`~sasaki.errors.MemoryLimitError` (a ``ValueError``) when the first rung
    (``M`` segments, ``n`` steps) needs more than the memory limit, before anything of
    that size is allocated (:func:`~sasaki.bvp.budget.check_memory`)."""
    check_memory(memory_bytes(M, n or 1, spec.n, spec.n_triv),
                 f"T={T:g} with segments={M} and steps={n or 1} per segment (the shooting)",
                 "a shorter T, fewer segments or steps, or smaller velocities/tensions")


def _solution(ctx: Context, res: LevelResult, records: list[StageRecord]) -> BVPSolution:
    """The :class:`BVPSolution` of a converged final level."""
    sh, n = res.shooter, res.steps
    method = ctx.opts.method
    traj = trajectory(ctx, res)
    data = dict(zip(("T", "R0", "RT", "Omega0", "OmegaT", "W1_0", "W1_T"), ctx.data))
    info = {
        "segments": sh.M,
        "steps_per_segment": n,
        "method": method,
        "integration_error_estimate": res.err,
        "backend": ctx.system.backend,
    }
    st = ctx.state
    return BVPSolution(ctx.spec.name, ctx.params, data, traj, st.iterations, list(st.history),
                       info, stages=tuple(records), group=ctx.spec.group, spec=ctx.spec)


def _failure(ctx: Context, records: list[StageRecord], rung: Rung) -> BVPConvergenceError:
    """The error of a ladder that found no solution: one summary line; the residual
    history, best iterate and stage records as attributes."""
    spec, best = ctx.spec, ctx.state.best
    if best.it is None:
        _offer_first_guess(ctx, rung)
    y0_best = None
    if best.it is not None:
        y0_best = ctx.full.y0_known()
        cols = np.concatenate([np.arange(spec.n)[spec.state[f]] for f in spec.written])
        E, _ = spec.linear_maps(ctx.params, ctx.full.Om0, ctx.full.Om1)
        y0_best[cols] += E @ best.it.u0
    last = records[-1].stage.value if records else "none"
    if ctx.state.spent:
        what, hint = f"stopped: {ctx.state.spent}", "a larger time_limit=..., or easier data"
    elif ctx.state.too_large:
        what = f"stopped: {ctx.state.too_large}, over the memory limit"
        hint = "a shorter T, fewer segments=..., or smaller velocities/tensions"
    elif select.above_ceiling(ctx):
        what = f"no minimal solution: {select.above_ceiling(ctx)}"
        hint = "another initial=..., more segments=..., or a larger time_limit=..."
    else:
        what = f"no convergence to |F| <= {ctx.opts.tol:g}"
        hint = ("more segments=..., a longer T, a smaller rotation/velocity; "
                "tensions >> 1/T make it stiff")
    return BVPConvergenceError(
        f"{spec.name}: {what} (best |F| {best.fn:.3e}; {len(records)} ladder stages, "
        f"last {last}, {ctx.budget.elapsed():.3g} s; details in .stages)",
        residual_history=list(ctx.state.history),
        best_iterate=y0_best,
        hint=hint,
        stages=records,
        best_residual=best.fn,
        reason=ctx.state.spent or ctx.state.too_large,
    )


#: the estimated cost (s) of the first guess's residual above which a failure does
#: not evaluate it (:func:`_offer_first_guess`)
_OFFER_SECONDS = 0.05


def _offer_first_guess(ctx: Context, rung: Rung) -> None:
    """Offer the first guess on the first ``rung`` to the best iterate: a ladder whose
    every iterate was non-finite (or that was stopped before its first residual) then
    still fails with a finite best, the guess's own residual (one coarse residual
    without its Jacobian, outside the spent budget, only when estimated under
    ``_OFFER_SECONDS`` and within the memory limit), appended to the history."""
    backend = "numpy" if ctx.bound.system.clib is None else "c"
    if (seconds_per_residual(rung.M, rung.n, ctx.spec.n_triv, backend, jac=False) > _OFFER_SECONDS
            or memory_bytes(rung.M, rung.n, ctx.spec.n, ctx.spec.n_triv) > memory_limit()):
        return  # a long or large residual: the best stays as the ladder left it
    try:
        sh = Shooter.of(ctx.full, rung.M, rung.n, method=ctx.opts.method)
        with np.errstate(all="ignore"):
            fn = float(sh.norm(sh.residual(rung.guess)[0], rung.guess))
    except (ArithmeticError, np.linalg.LinAlgError):
        return
    if math.isfinite(fn):
        ctx.state.history.append(fn)
        ctx.state.best.offer(fn, rung.guess, sh)


# ---------------------------------------------------------------------------
# Validation of the arguments
# ---------------------------------------------------------------------------
def _data(spec, T, R0, RT, Omega0, OmegaT, W1_0, W1_T) -> tuple:
    """``(T, R0, RT, Omega0, OmegaT, W1_0, W1_T)`` checked and as floats (a velocity
    ``None`` is rest, zero; ``W1_*``: ``None`` unless the problem is ``quintic_tension``)."""
    T = validation.positive(T, "T")
    if T < MIN_HORIZON:
        raise ValueError(f"T must be >= {MIN_HORIZON:g} s (a horizon, in seconds), got {T!r}")
    if spec.group == "SO3":
        R0 = validation.rotation_like(R0, "R0")
        RT = validation.rotation_like(RT, "RT")
        vec = validation.vector3
    elif spec.user is not None:
        R0 = spec.G.element_of(R0, "R0")
        RT = spec.G.element_of(RT, "RT")

        def vec(v, name):
            return validation.vector(v, spec.dim, name)
    else:
        R0 = validation.pose_like(R0, spec.group, "R0")
        RT = validation.pose_like(RT, spec.group, "RT")

        def vec(v, name):
            return validation.vector(v, spec.dim, name)
    if spec.name == "geodesic":
        if Omega0 is not None or OmegaT is not None:
            raise InputError("Omega0 / OmegaT are not data of the geodesic (its twist at "
                             "t = 0 is the unknown, only the poses are given): pass None")
    d = spec.dim
    Om0 = np.zeros(d) if Omega0 is None else vec(Omega0, "Omega0")
    Om1 = np.zeros(d) if OmegaT is None else vec(OmegaT, "OmegaT")
    if spec.name == "quintic_tension":
        W1_0 = np.zeros(d) if W1_0 is None else vec(W1_0, "W1_0")
        W1_T = np.zeros(d) if W1_T is None else vec(W1_T, "W1_T")
    elif W1_0 is not None or W1_T is not None:
        raise ValueError(
            f"W1_0 / W1_T are boundary data of 'quintic_tension' only, not of {spec.name!r}"
        )
    for name, v in (("Omega0", Om0), ("OmegaT", Om1)):
        _within(float(np.abs(v).max()) * T, f"|{name}| T")
    for name, v in (("W1_0", W1_0), ("W1_T", W1_T)):
        if v is not None:
            _within(float(np.abs(v).max()) * T * T, f"|{name}| T^2")
    return T, R0, RT, Om0, Om1, W1_0, W1_T


def _within(turn: float, what: str) -> None:
    """Refuse a datum that turns the body through more than :data:`MAX_TURN` rad."""
    if not turn <= MAX_TURN:
        raise ValueError(
            f"{what} = {turn:.3g} rad is above the limit {MAX_TURN:g} rad "
            "(a rate times the horizon: no manoeuvre turns that far)"
        )


def _system(spec, system, backend):
    if backend not in BACKEND_CHOICES:
        raise ValueError(f"backend must be one of {BACKEND_CHOICES}, got {backend!r}")
    if system is None:
        from sasaki.dynamics import load_system

        return load_system(spec.system, backend=backend)
    if system.name != spec.system:
        raise ValueError(f"problem {spec.name!r} needs system {spec.system!r}, got {system.name!r}")
    return system


def _problem(problem: str, group: Any, system: Any) -> tuple[ProblemSpec, Any]:
    """The problem on the solve's group, and the system given (a user's group: its
    loaded system, from ``system=`` or ``group=``)."""
    from sasaki.dynamics import System
    from sasaki.group import MatrixGroup

    if isinstance(group, System):
        if system is not None and system is not group:
            raise InputError("group= is a loaded system and system= another: pass it once")
        system, group = group, None
    if isinstance(system, System) and system.user:
        G = system.group
        same = isinstance(group, MatrixGroup) and isinstance(G, MatrixGroup) \
            and group.matrix_shape == G.matrix_shape and bool(np.array_equal(group.basis, G.basis))
        if group is not None and not same:
            raise InputError(f"group={group!r} is not the group of system {system.name!r} "
                             f"({G.name}, its basis): pass that system alone")
        return user_problem(problem, G, system.group_name), system
    if isinstance(group, MatrixGroup):
        raise InputError(f"group={group.name!r} (a MatrixGroup) needs its derived code: pass "
                         "system=sasaki.load_system('DIR/numpy_<name>_<family>.py'), written "
                         "by python -m sasaki.derive.lie.user")
    return get_problem(problem, _group(group, system)), system


def _group(group, system) -> str:
    """The group key of the solve: ``group`` (:func:`~sasaki.bvp.problems.group_key`), else
    that of ``system``'s name, else SO(3); both given must agree."""
    of_system = None if system is None else GROUP_OF.get(str(getattr(system, "name", "")))
    if group is None:
        return of_system or "SO3"
    key = group_key(group)
    if of_system is not None and of_system != key:
        raise InputError(f"group={group!r} but system {system.name!r} is on {of_system}: "
                         "pass one of them, or a system of that group")
    return key


def _metric(spec: ProblemSpec, J, metric):
    """The one metric of the solve: ``J`` (SO(3) only) or ``metric``, exactly one given."""
    if J is not None and metric is not None:
        raise InputError("pass one of J= and metric= (the same SO(3) inertia), not both")
    if spec.group == "SO3":
        return metric if J is None else J
    if J is not None:
        raise InputError(f"J= is the SO(3) inertia; on {spec.group} pass the "
                         f"{spec.dim}x{spec.dim} metric as metric=")
    if metric is None:
        raise InputError(f"metric (the {spec.dim}x{spec.dim} symmetric positive-definite "
                         f"metric on {spec.group}'s twists) is required")
    return metric


def _segments(segments, T, length: float = 2.0) -> int:
    if segments is None:
        return max(1, int(math.ceil(T / length)))
    return validation.integer(segments, "segments", 1)


def _options(method, tol, step_tol, max_iter, coarse_tol, int_tol, steps,
             steps_per_unit) -> Options:
    if method not in ORDER:
        raise ValueError(f"method must be one of {sorted(ORDER)}, got {method!r}")
    tol = validation.positive(tol, "tol")
    return Options(
        tol=tol, step_tol=validation.positive(step_tol, "step_tol"),
        max_iter=validation.integer(max_iter, "max_iter", 1),
        coarse_tol=max(validation.positive(coarse_tol, "coarse_tol"), tol),
        int_tol=tol if int_tol is None else validation.positive(int_tol, "int_tol"),
        steps=None if steps is None else validation.integer(steps, "steps", 1),
        method=method,
        steps_per_unit=(STEPS_PER_UNIT[method] if steps_per_unit is None
                        else validation.positive(steps_per_unit, "steps_per_unit")),
    )


def _params(spec, J, eps, eps1, eps2, T=None):
    given = {"eps": eps, "eps1": eps1, "eps2": eps2}
    if spec.group == "SO3":
        out = {"J": validation.inertia(J)}
    else:
        out = {"I": validation.spd(J, spec.dim, "metric")}
    for k, v in given.items():
        if k in spec.scalars:
            out[k] = 0.0 if v is None else validation.nonnegative(v, k)
            if T is not None:
                rate = math.sqrt(out[k]) if k == "eps1" else out[k]
                _within(rate * T, f"{'sqrt(eps1)' if k == 'eps1' else k} T")
        elif v is not None:
            raise ValueError(
                f"{k} is not a parameter of problem {spec.name!r} "
                f"(its parameters: {', '.join((spec.metric,) + spec.scalars)})"
            )
    return out
