"""``solve_bvp``: validate the data, build the flat guess, walk the rescue ladder."""
from __future__ import annotations

import math

import numpy as np

from sasaki import so3
from sasaki.errors import BVPConvergenceError
from sasaki.integrate import Trajectory

from .ladder import Rung, ladder, walk
from .level import ORDER, STEPS_PER_UNIT, Context, LevelResult, Options
from .problems import STATE, get_problem
from .solution import BVPSolution
from .stages import StageRecord

__all__ = ["solve_bvp"]


def solve_bvp(problem, T, R0, R1, Omega0, Omega1, J=None, eps=None, eps1=None, eps2=None,
              W1_0=None, W1_T=None, *, segments=None, steps=None, tol=1e-10, step_tol=1e-12,
              max_iter=40, continuation=True, int_tol=None, coarse_tol=1e-3,
              steps_per_unit=None, method="rk8", system=None,
              backend="auto") -> BVPSolution:
    """Solve a boundary-value problem on SO(3) by multiple shooting with exact sensitivities.

    Parameters
    ----------
    problem : ``"cubic"``, ``"cubic_tension"``, ``"quintic_tension"`` or
        ``"natural_quintic_tension"`` (see :mod:`sasaki.bvp.problems`).
    T : horizon ``> 0``.
    R0, R1 : rotations ``(3, 3)`` at ``t = 0`` and ``t = T``.
    Omega0, Omega1 : body angular velocities ``(3,)`` at both ends.
    J : inertia (symmetric positive definite ``(3, 3)``).
    eps : tension of ``cubic_tension`` (default 0); eps1, eps2 : tensions of
        the quintics (default 0: the plain quintic).
    W1_0, W1_T : covariant accelerations at both ends (``quintic_tension``
        only; default 0).
    segments : number of shooting segments (default ``ceil(T / 2)``).
    steps : integrator steps per segment of the final solve (default: chosen
        so that the estimated integration error of the residual,
        ``|F_{n/2} - F_n| / (2^p - 1)`` at the solution, ``p`` the method's
        order, is ``<= int_tol``).
    tol, step_tol : convergence: ``|F|_inf <= tol`` and Newton step
        ``<= step_tol * max(1, |z|_inf)``, both at the final step count.
    int_tol : integration-error target of the residual (default ``tol``),
        so the returned curve meets the boundary data of the continuous
        problem to about ``tol + int_tol``.
    coarse_tol, steps_per_unit : the coarse level: Newton with exact
        Jacobians on ``~ steps_per_unit * T * (time-scale of the guess)``
        steps in total (default 0.25 for ``rk8``, at least 2 per segment; 8
        for ``cf4``), to ``|F| <= coarse_tol``; its Jacobian then drives chord
        iterations at the final step count (:func:`sasaki.bvp.level.solve_level`).
    method : the integrator of the shooting, ``"rk8"`` (RKMK on DOP853,
        order 8; default) or ``"cf4"`` (order 4); the returned trajectory's
        partial steps use the same method.
    continuation : on failure, walk the rescue ladder
        (:func:`sasaki.bvp.ladder.ladder`): 4x the coarse steps; the flat guess
        through another preimage of ``R0^T R1`` (the curve winds once more: the
        solution found is then a stationary curve of another homotopy class,
        still meeting all the data); Levenberg-Marquardt on twice the segments;
        continuation in the boundary data (``s * log(R0^T R1)``, ``s * Omega``,
        ... for ``s -> 1``), in the data and the inertia together (``J(s) = (1 - s)
        tr(J)/3 I + s J``), in the rotation first and the velocities after, and
        the reverse; then all of it with 4x and 8x the segments.
    system : a loaded ``System`` (default ``load_system(spec.system, backend)``).

    Returns
    -------
    BVPSolution
        Its ``stages`` record the ladder steps that ran.  Raises
        :class:`sasaki.errors.BVPConvergenceError` on failure (its
        ``best_iterate`` is the initial state of the best iterate).
    """
    spec = get_problem(problem)
    data = _data(spec, T, R0, R1, Omega0, Omega1, W1_0, W1_T)
    params = _params(spec, J, eps, eps1, eps2)
    system = _system(spec, system, backend)
    bound = system.bind(**params)
    M0 = _segments(segments, data[0])
    opts = _options(method, tol, step_tol, max_iter, coarse_tol, int_tol, steps, steps_per_unit)
    ctx = Context(spec, params, system, bound, data, opts)
    records: list[StageRecord] = []
    res = walk(ctx, ladder(continuation), Rung.at(ctx, M0), records)
    if res is None:
        raise _failure(ctx, records)
    return _solution(ctx, res, records)


def _solution(ctx: Context, res: LevelResult, records: list[StageRecord]) -> BVPSolution:
    """The :class:`BVPSolution` of a converged final level."""
    sh, n = res.shooter, res.steps
    ts, states = [], []
    for i in range(sh.M):
        t = sh.t_nodes[i] + sh._h(i) * np.arange(n + 1)
        t[-1] = sh.t_nodes[i + 1]
        ts.append(t)
        states.append(res.outs[i][0])
    method = ctx.opts.method
    traj = Trajectory(ctx.bound, np.concatenate(ts), np.concatenate(states), method)
    data = dict(zip(("T", "R0", "R1", "Omega0", "Omega1", "W1_0", "W1_T"), ctx.data))
    info = {
        "segments": sh.M,
        "steps_per_segment": n,
        "method": method,
        "integration_error_estimate": res.err,
        "backend": ctx.system.backend,
    }
    return BVPSolution(ctx.spec.name, ctx.params, data, traj, ctx.iterations, ctx.history, info,
                       stages=tuple(records))


def _failure(ctx: Context, records: list[StageRecord]) -> BVPConvergenceError:
    """The error of a ladder that found no solution: residual history, best iterate, hint."""
    spec, best = ctx.spec, ctx.best
    y0_best = None
    if best.it is not None:
        y0_best = ctx.full.y0_known()
        cols = np.concatenate([np.arange(spec.n)[STATE[f]] for f in spec.unknown])
        y0_best[cols] = best.it.u0
    return BVPConvergenceError(
        f"{spec.name}: no convergence to |F| <= {ctx.opts.tol:g} (best {best.fn:.3e}; "
        f"stages: {'; '.join(map(str, records))})",
        residual_history=ctx.history,
        best_iterate=y0_best,
        hint=(
            "the boundary data may be too aggressive for the horizon: try more "
            "segments=..., a longer T, or a smaller rotation/velocity; tension "
            "parameters much larger than 1/T make the problem stiff"
        ),
    )


# ---------------------------------------------------------------------------
# Validation of the arguments
# ---------------------------------------------------------------------------
def _data(spec, T, R0, R1, Omega0, Omega1, W1_0, W1_T) -> tuple:
    """``(T, R0, R1, Omega0, Omega1, W1_0, W1_T)`` checked and as floats (``W1_*``:
    ``None`` unless the problem is ``quintic_tension``)."""
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ValueError(f"T must be a real number > 0, got {T!r}") from None
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"T must be finite and > 0, got {T!r}")
    R0 = so3.validate_rotation(R0, name="R0").copy()
    R1 = so3.validate_rotation(R1, name="R1").copy()
    if R0.shape != (3, 3) or R1.shape != (3, 3):
        raise ValueError(f"R0 and R1 must be single (3, 3) rotations, got {R0.shape}, {R1.shape}")
    Om0, Om1 = _vec3(Omega0, "Omega0"), _vec3(Omega1, "Omega1")
    if spec.name == "quintic_tension":
        W1_0 = np.zeros(3) if W1_0 is None else _vec3(W1_0, "W1_0")
        W1_T = np.zeros(3) if W1_T is None else _vec3(W1_T, "W1_T")
    elif W1_0 is not None or W1_T is not None:
        raise ValueError(
            f"W1_0 / W1_T are boundary data of 'quintic_tension' only, not of {spec.name!r}"
        )
    return T, R0, R1, Om0, Om1, W1_0, W1_T


def _system(spec, system, backend):
    if system is None:
        from sasaki.systems import load_system

        return load_system(spec.system, backend=backend)
    if system.name != spec.system:
        raise ValueError(f"problem {spec.name!r} needs system {spec.system!r}, got {system.name!r}")
    return system


def _segments(segments, T) -> int:
    M0 = int(segments) if segments is not None else max(1, int(math.ceil(T / 2.0)))
    if M0 < 1:
        raise ValueError(f"segments must be >= 1, got {segments!r}")
    return M0


def _options(method, tol, step_tol, max_iter, coarse_tol, int_tol, steps,
             steps_per_unit) -> Options:
    if method not in ORDER:
        raise ValueError(f"method must be one of {sorted(ORDER)}, got {method!r}")
    return Options(
        tol=tol, step_tol=step_tol, max_iter=max_iter, coarse_tol=max(float(coarse_tol), tol),
        int_tol=tol if int_tol is None else float(int_tol), steps=steps, method=method,
        steps_per_unit=STEPS_PER_UNIT[method] if steps_per_unit is None else steps_per_unit,
    )


def _vec3(v, name):
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real 3-vector, got {v!r}") from None
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} has non-finite entries: {a.tolist()}")
    return a


def _scalar(v, name):
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {v!r}") from None
    if not math.isfinite(x) or x < 0:
        raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
    return x


def _inertia(J):
    if J is None:
        raise ValueError("J (the 3x3 symmetric positive-definite inertia) is required")
    try:
        A = np.array(J, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"J must be a real 3x3 matrix, got {J!r}") from None
    if A.shape != (3, 3):
        raise ValueError(f"J must have shape (3, 3), got shape {A.shape}")
    q = A.tolist()  # 3x3: float arithmetic beats a dozen numpy calls
    flat = q[0] + q[1] + q[2]
    if not math.isfinite(sum(flat)) or not all(map(math.isfinite, flat)):
        raise ValueError(f"J has non-finite entries: {q}")
    asym = max(abs(q[0][1] - q[1][0]), abs(q[0][2] - q[2][0]), abs(q[1][2] - q[2][1]))
    if asym > 1e-12 * max(1e-300, max(map(abs, flat))):
        raise ValueError(f"J is not symmetric (max |J - J^T| = {asym:.3g}): {q}")
    S = 0.5 * (A + A.T)
    # Sylvester: all leading principal minors > 0; eigenvalues only for the message
    m2 = q[0][0] * q[1][1] - q[0][1] * q[1][0]
    if not (q[0][0] > 0 and m2 > 0 and _det3(q) > 0):
        ev = np.linalg.eigvalsh(S).tolist()
        raise ValueError(f"J is not positive definite (eigenvalues {ev})")
    return S


def _det3(q):
    return (q[0][0] * (q[1][1] * q[2][2] - q[1][2] * q[2][1])
            - q[0][1] * (q[1][0] * q[2][2] - q[1][2] * q[2][0])
            + q[0][2] * (q[1][0] * q[2][1] - q[1][1] * q[2][0]))


def _params(spec, J, eps, eps1, eps2):
    given = {"eps": eps, "eps1": eps1, "eps2": eps2}
    out = {"J": _inertia(J)}
    for k, v in given.items():
        if k in spec.scalars:
            out[k] = 0.0 if v is None else _scalar(v, k)
        elif v is not None:
            raise ValueError(
                f"{k} is not a parameter of problem {spec.name!r} "
                f"(its parameters: {', '.join(('J',) + spec.scalars)})"
            )
    return out
