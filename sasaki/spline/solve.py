"""``solve_spline``: the variational spline through attitudes at given times.

The spline minimises the problem's functional (the cubic, the cubic in
tension, the quintic in tension: :mod:`sasaki.bvp.problems`) over curves
through ``R_i`` at ``t_i``; on each segment it solves the same Euler-Lagrange
equations as the two-point problem, and at the knots it meets the conditions
derived from the boundary terms (:mod:`sasaki.spline.conditions`).  Newton
on all knots at once, with a banded Jacobian (:mod:`sasaki.spline.newton`),
from the knot rates of the piecewise-geodesic curve through the same attitudes, first
on coarse steps and then on steps that bound the integration error per
segment, as :func:`sasaki.bvp.level.solve_level` does for one problem; for
the quintics then from the cubic spline's jets.  Only when those fail, the
rescue routes of :mod:`sasaki.spline.rescue` (time scaled, segmentwise
two-point solves, continuation in the inertia), each verified; ``sol.stages``
records every route that ran.
"""
from __future__ import annotations

import math
import time
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sasaki import so3, validation
from sasaki.bvp.budget import (
    BudgetSpent,
    RunLimit,
    TimeBudget,
    check_memory,
    states_bytes,
)
from sasaki.bvp.budget import time_limit as budget_seconds
from sasaki.bvp.instance import frequency
from sasaki.bvp.problems import get_problem, group_key
from sasaki.bvp.solve import _metric, _within
from sasaki.bvp.stages import StageRecord
from sasaki.connection import self_nabla
from sasaki.defaults import BVP_TOL, COARSE_TOL, SPLINE_TIME_LIMIT
from sasaki.errors import BVPConvergenceError
from sasaki.integration import Trajectory
from sasaki.stepcontrol import ROUNDS, Steps, first_steps, refine, richardson

from . import lie, rescue
from .conditions import SPLINE_PROBLEMS, knot_maps
from .newton import Segments, SplineNewtonError, newton
from .rescue import SplineStage, time_left
from .solution import SplineSolution

__all__ = ["solve_spline", "SplineWarning"]

#: RKMK8 coarse steps per second per unit of the guess's time-scale (as the BVP)
STEPS_PER_UNIT = 0.25
ORDER = 8
RICH = richardson(ORDER)
#: waypoints closer than this to a half turn apart are ambiguous (see SplineWarning)
AMBIGUOUS_DEG = 175.0


class SplineWarning(UserWarning):
    """Consecutive waypoints almost a half turn apart: the spline takes the shorter way."""


def solve_spline(problem: str, times: ArrayLike, rotations: Any, *,
                 J: ArrayLike | None = None, eps: float | None = None,
                 eps1: float | None = None, eps2: float | None = None,
                 Omega0: ArrayLike | None = None, OmegaT: ArrayLike | None = None,
                 velocities: Any = None, W1_0: ArrayLike | None = None,
                 W1_T: ArrayLike | None = None, tol: float = BVP_TOL,
                 int_tol: float | None = None, coarse_tol: float = COARSE_TOL, max_iter: int = 40,
                 time_limit: float | None = SPLINE_TIME_LIMIT, system: Any = None,
                 backend: str = "auto", group: Any = None,
                 metric: ArrayLike | None = None) -> SplineSolution:
    """The variational spline of ``problem`` through ``rotations`` at ``times``.

    On SO(3) (the default) through attitudes; with ``group="SE3"`` or ``"SE2"`` (or
    4x4 waypoints, which mean SE(3)) through poses, in the metric ``metric``, with
    the knot conditions derived on that group
    (:data:`sasaki.spline.conditions.CONDITION_FILES`).

    Parameters
    ----------
    problem : ``"cubic"``, ``"cubic_tension"``, ``"quintic_tension"`` or
        ``"natural_quintic_tension"`` (:data:`sasaki.spline.conditions.SPLINE_PROBLEMS`).
    times : array_like, shape=[N + 1]
        Strictly increasing knot times, ``N >= 1``.
    rotations : rotations or poses, N + 1 of them
        The waypoints, on SO(3) in any form of :func:`sasaki.validation.rotations_like`
        (matrices, rotation vectors, a :class:`sasaki.Quaternion` stack with its
        order, a stacked scipy ``Rotation``); on SE(3) and SE(2) a sequence of poses in
        any form of :func:`sasaki.validation.pose_like` (homogeneous matrices,
        ``(rotation, translation)`` pairs).
    J : array_like, shape=[3, 3]
        Inertia, kg m^2: required, a symmetric positive-definite matrix (as in
        :func:`sasaki.solve_bvp`, and with its message when missing).  Keyword
        only, as is everything below.
    eps, eps1, eps2 : float
        Tensions (default 0), as in :func:`sasaki.solve_bvp`.
    Omega0, OmegaT : array_like, shape=[3], or None
        End body velocities, rad/s; ``None`` (the default) leaves that end's
        velocity free (its natural conditions: ``W1 = 0`` for the cubics,
        ``W2 = 0, W3 = eps2^2 W1`` for the quintics;
        ``generated/knot_conditions.json``).  Pass ``np.zeros(3)`` for an end
        at rest.
    velocities : array_like, shape=[N + 1, 3], or dict {index: (3,)}, optional
        Body velocities at interior knots (NaN rows: free); the ends come from
        ``Omega0``/``OmegaT``, or from here when those are ``None``.
    W1_0, W1_T : array_like, shape=[3]
        End covariant accelerations of ``quintic_tension`` (default 0), only at
        ends whose velocity is given (at a free end its natural conditions fix
        the jets: a ``ValueError``).
    tol, int_tol, coarse_tol, max_iter : as :func:`sasaki.solve_bvp`.
    time_limit : float or None
        Seconds (a finite number ``> 0``), or ``None`` for none, as in
        :func:`sasaki.solve_bvp`; past it the solve raises ``BVPConvergenceError``.
    group : str or sasaki.group.Group, optional
        ``"SO3"``, ``"SE3"`` or ``"SE2"`` (as :func:`sasaki.solve_bvp`); default the
        group of ``system``, else SE(3) for 4x4 waypoints and SO(3) otherwise.  On
        SE(3) and SE(2) the velocities, ``Omega0``, ``OmegaT``, ``W1_0`` and ``W1_T``
        are body twists (``d`` = 6, 3 entries), and of the rescue routes only the
        continuation in the metric runs (from an isotropic one, for an anisotropic
        ``metric``).
    metric : array_like, shape=[d, d]
        The left-invariant metric on SE(3) (``d = 6``) or SE(2) (``d = 3``), symmetric
        positive definite, in the twists' basis: required there (``J`` is SO(3)'s).

    Returns
    -------
    SplineSolution
        With ``sol(t)``, ``sol.R(t)``, ``sol.field(name, t)``, ``sol.cost``,
        ``sol.knots`` and per-knot ``sol.jumps``; ``sol.stages`` the routes that
        ran (:class:`sasaki.spline.rescue.SplineStage`), and after a rescue
        ``sol.info["route"]`` (the winner) and ``sol.info["segmentwise_cost"]``
        (the cost of the segmentwise curve, an upper bound of the minimum, or
        ``None`` when that route did not run).

    Raises
    ------
    ValueError
        Bad input, before any work: a string, boolean or complex value, data
        beyond :data:`sasaki.bvp.budget.MAX_TURN` over the horizon (as
        :func:`sasaki.solve_bvp`), or states beyond the memory limit.
    sasaki.errors.BVPConvergenceError
        No route converged, or the time limit was spent (``.stages``: the routes).
    """
    key = lie.spline_group(group, rotations, system)
    prob, params, times, R, vel, ends = _validate(problem, times, rotations, J, eps, eps1, eps2,
                                                  Omega0, OmegaT, velocities, W1_0, W1_T,
                                                  key, metric)
    tol, int_tol, coarse_tol, max_iter = _tolerances(tol, int_tol, coarse_tol, max_iter)
    deadline = TimeBudget(budget_seconds(time_limit))
    maps = knot_maps(prob, params, vel, ends, key)
    if system is None:
        from sasaki.dynamics import load_system

        system = load_system(get_problem(prob.system, key).system, backend=backend)
    mk = "J" if key == "SO3" else "I"
    bound = system.bind(**{mk: params[mk]}, **{k: params[k] for k in prob.scalars})
    E0 = maps[0].E
    assert E0 is not None  # the first knot starts a segment
    m = E0.shape[0] // vel.shape[1]
    history: list[float] = []
    opts = (coarse_tol, tol, int_tol, max_iter, history, deadline)
    data = (prob, params, system, bound, maps, times, R, vel, ends, m, opts)
    records: list[StageRecord] = []
    try:
        found = _first_route(data, records)
        if not isinstance(found, tuple):
            found = (_rescue(data, records, found) if key == "SO3"
                     else _rescue_metric(data, records, found))
    except BudgetSpent as e:
        found = e
    if not isinstance(found, tuple):
        raise _failure(prob.name, len(times), found, history, records) from None
    (seg, z, err, states), extra = found
    sol = _solution(prob, params, seg, z, history, err, vel, ends, system, states, records)
    return _compare(sol, extra)


def _tolerances(tol: float, int_tol: float | None, coarse_tol: float,
                max_iter: int) -> tuple[float, float, float, int]:
    """``(tol, int_tol, coarse_tol, max_iter)`` checked (``int_tol`` defaults to ``tol``,
    ``coarse_tol`` at least ``tol``)."""
    tol = validation.positive(tol, "tol")
    int_tol = tol if int_tol is None else validation.positive(int_tol, "int_tol")
    coarse_tol = max(validation.positive(coarse_tol, "coarse_tol"), tol)
    return tol, int_tol, coarse_tol, validation.integer(max_iter, "max_iter", 1)


def _failure(name: str, n_knots: int, why: object, history: list[float],
             records: list[StageRecord]) -> BVPConvergenceError:
    """The error of a spline no route found (``why``: the last route's reason)."""
    last = records[-1].stage.value if records else "none"
    best = min(history, default=math.inf)
    return BVPConvergenceError(
        f"{name} spline through {n_knots} waypoints: {why} (best |F| {best:.3e}; "
        f"routes {len(records)}, last {last})",
        residual_history=list(history), hint="a larger time_limit=..., closer waypoints "
        "in time or angle, or smaller tensions", best_residual=best, stages=records,
    )


def _route(records: list, stage: SplineStage, history: list, n_seg: int, fn, rescue=True):
    """Run one route ``fn() -> (segments, z, error, states)`` and append its
    :class:`StageRecord`: its result, or the exception that ended it (a rescue route's
    ``ValueError``, such as a memory refusal, ends only that route; the first route's
    is the caller's input error and propagates)."""
    start, h0 = time.perf_counter(), len(history)
    fails = (SplineNewtonError, BVPConvergenceError) + ((ValueError,) if rescue else ())
    try:
        out = fn()
    except fails as e:
        out = e
    except BudgetSpent:  # recorded, then it ends the solve
        _record(records, stage, start, history, h0, n_seg, None)
        raise
    _record(records, stage, start, history, h0, n_seg, out)
    return out


def _record(records, stage, start, history, h0, n_seg, out) -> None:
    ok = isinstance(out, tuple)
    res = history[-1] if len(history) > h0 else math.nan
    records.append(StageRecord(stage, time.perf_counter() - start, float(res), ok, n_seg,
                               int(np.max(out[0].steps)) if ok else 0, len(history) - h0))


def _first_route(data, records):
    """The knot-rate guess; for the quintics then the cubic spline's jets as the seed (the
    routes before any rescue: where they succeed, the result is theirs, unchanged):
    ``((segments, z, error, states), {})`` or the last route's exception."""
    prob, params, system, bound, maps, times, R, vel, ends, m, opts = data
    N, history, deadline = len(times) - 1, opts[4], opts[5]
    out = _route(records, SplineStage.NEWTON, history, N,
                 lambda: _attempt(prob, params, bound, maps, times, R, vel, m, None, opts),
                 rescue=False)
    if not isinstance(out, tuple) and prob.system != "cubic":
        def cubic_seed():
            # a quintic from the cubic spline through the same data: it is far easier
            # (half the order) and brings the curve's W0, W1, W2
            G = system.group
            a, b = G.n_mat, G.n_mat + 3 * G.dim
            metric = {"J": params["J"]} if "J" in params else {"metric": params["I"]}
            cub = solve_spline("cubic", times, R, **metric, velocities=vel,
                               tol=max(opts[1], 1e-8),
                               time_limit=time_left(deadline.remaining()), system=None,
                               backend=system.backend, group=G)
            seed = np.concatenate([cub.starts[:, a:b], cub.finals[-1:, a:b]])
            return _attempt(prob, params, bound, maps, times, R, vel, m,
                            seed.reshape(-1, 3, G.dim), opts)

        out = _route(records, SplineStage.CUBIC_SEED, history, N, cubic_seed, rescue=False)
    return (out, {}) if isinstance(out, tuple) else out


def _rescue(data, records, error):
    """The rescue routes (:mod:`sasaki.spline.rescue`), in order, each only when the
    routes before it failed: time scaled (gaps far from one second), segmentwise
    two-point solves, continuation in the inertia (anisotropic ``J``).  Each gives a
    seed for :func:`_attempt` on the spline's own problem; its result is verified
    (:func:`_verified`).  ``(result, {"route", "segmentwise_cost"})`` or the last
    route's exception."""
    prob, params, system, bound, maps, times, R, vel, ends, m, opts = data
    N, history, deadline = len(times) - 1, opts[4], opts[5]

    def from_seed(make_seed, p=params, b=bound):
        deadline.check()
        return _verified(_attempt(prob, p, b, maps, times, R, vel, m, make_seed(), opts),
                         opts[1])

    extra = {"segmentwise_cost": None}
    s = rescue.time_scale(times)
    if s is not None:
        out = _route(records, SplineStage.TIME_SCALED, history, N,
                     lambda: _time_scaled(data, s))
        if isinstance(out, tuple):
            return out, dict(extra, route=SplineStage.TIME_SCALED.value)
        error = out
    W0, W1 = rescue.knot_jets(times, R, vel, ends, params["J"], prob.given_end, _knot_rates)
    seeds = {}

    def segmentwise():
        seeds["segmentwise"], extra["segmentwise_cost"] = rescue.segmentwise(
            prob, params, times, R, W0, W1, system.backend, deadline.remaining)
        return seeds["segmentwise"]

    out = _route(records, SplineStage.SEGMENTWISE, history, N, lambda: from_seed(segmentwise))
    if isinstance(out, tuple):
        return out, dict(extra, route=SplineStage.SEGMENTWISE.value)
    ev = np.linalg.eigvalsh(params["J"])
    if ev[-1] > ev[0] * (1.0 + 1e-12):
        out = _route(records, SplineStage.CONTINUATION_INERTIA, history, N,
                     lambda: _verified(_inertia(data, seeds.get("segmentwise")), opts[1]))
        if isinstance(out, tuple):
            return out, dict(extra, route=SplineStage.CONTINUATION_INERTIA.value)
    return out if isinstance(out, Exception) else error


def _rescue_metric(data, records, error):
    """The rescue of a spline on another group: the continuation in the metric (its
    eigenvalue ratio grown from an isotropic one, :func:`_inertia`) when it is
    anisotropic, verified; ``(result, {"route", "segmentwise_cost": None})`` or the
    route's exception (``error`` when it does not run)."""
    prob, params, system, bound, maps, times, R, vel, ends, m, opts = data
    ev = np.linalg.eigvalsh(params["I"])
    if not ev[-1] > ev[0] * (1.0 + 1e-12):
        return error
    out = _route(records, SplineStage.CONTINUATION_INERTIA, opts[4], len(times) - 1,
                 lambda: _verified(_inertia(data, None), opts[1]))
    if isinstance(out, tuple):
        return out, {"segmentwise_cost": None, "route": SplineStage.CONTINUATION_INERTIA.value}
    return out


def _time_scaled(data, s: float):
    """The spline solved in ``tau = (t - t_0) / s`` (its own routes, its residual ``<= tol``
    in those units: the jets' rows of a gap of ``1e-3`` s are ``1e9`` times the attitude
    rows in seconds, beyond any absolute tolerance), mapped back to ``t``
    (:mod:`sasaki.spline.rescue`), and verified there: the attitude mismatch at every
    knot, which the scaling leaves alone, is ``<= tol``.  The result of
    :func:`_attempt`; the history gains the scaled solve's."""
    prob, params, system, bound, maps, times, R, vel, ends, m, opts = data
    p, t, v, e = rescue.time_scaled_data(params, times, vel, ends, s)
    given = np.isfinite(v).all(axis=1)
    W1: dict[str, Any] = (
        {"W1_0": e["W1_0"] if given[0] else None, "W1_T": e["W1_T"] if given[-1] else None}
        if prob.given_end == "W1" else {})
    sol = solve_spline(prob.name, t, R, J=p["J"], velocities=v,
                       **{k: p[k] for k in prob.scalars}, **W1, tol=opts[1], int_tol=opts[2],
                       coarse_tol=opts[0], max_iter=opts[3],
                       time_limit=time_left(opts[5].remaining()), system=system)
    opts[4].extend(sol.residual_history)
    seed = np.concatenate([sol.starts[:, 9:], sol.finals[-1:, 9:]]).reshape(len(t), -1, 3)
    z, _ = _guess(maps, times, R, vel, params["J"], m, rescue.scale_jets(seed, 1.0 / s))
    seg = Segments(bound, times, R, maps, m, np.asarray(sol.info["steps_per_segment"]),
                   RunLimit.of(opts[5]))
    F, _, states = seg.residual(z)
    att = max(float(np.abs(F[r: r + 3]).max()) for r in seg.row0[:-1])
    if not att <= opts[1]:
        raise SplineNewtonError(f"time-scaled spline's attitude mismatch {att:.3e} > tol "
                                f"{opts[1]:g} in the original time", opts[4])
    return seg, z, sol.info["integration_error_estimate"], states


def _inertia(data, seed):
    """Continuation in ``J(s)`` (:func:`sasaki.spline.rescue.inertia_path`) from an
    isotropic body (``s = 0``, from the knot rates, else from ``seed``) to ``J``: steps
    of 1/4 with a secant predictor, halved on failure down to 1/256, grown by 1.5.  On
    another group the same path of its metric ``I``."""
    prob, params, system, bound, maps, times, R, vel, ends, m, opts = data
    mk = "J" if "J" in params else "I"
    path = rescue.inertia_path(params[mk])
    G = system.group

    def at(s, seed):
        if s == 1.0:
            p, b = params, bound
        else:
            p = dict(params, **{mk: path(s)})
            b = system.bind(**{mk: p[mk]}, **{k: p[k] for k in prob.scalars})
        return _attempt(prob, p, b, maps, times, R, vel, m, seed, opts)

    try:  # an isotropic body: the knot rates are those of its geodesics
        out = at(0.0, None)
    except SplineNewtonError:
        if seed is None:
            raise
        out = at(0.0, seed)
    s, ds, prev = 0.0, 0.25, None
    while s < 1.0:
        opts[5].check()
        t = min(1.0, s + ds)
        seed = rescue.seed_of(out[3], G.n_mat, G.dim)
        if prev is not None:  # secant predictor on the knot jets
            seed = seed + (t - s) / (s - prev[0]) * (seed - prev[1])
        try:
            nxt = at(t, seed)
        except SplineNewtonError as e:
            ds *= 0.5
            if ds < 1.0 / 256:
                raise SplineNewtonError(f"inertia continuation stopped at s = {s:.4g}: {e}",
                                        e.history) from None
            continue
        prev, out, s, ds = (s, rescue.seed_of(out[3], G.n_mat, G.dim)), nxt, t, 1.5 * ds
    return out


def _verified(out, tol: float):
    """``out`` of :func:`_attempt` once its knot residual, evaluated afresh at its final
    steps, is ``<= tol``; else :class:`SplineNewtonError`."""
    seg, z = out[0], out[1]
    F, _, _ = seg.residual(z)
    fn = float(np.abs(F).max())
    if not fn <= tol:
        raise SplineNewtonError(f"rescued spline's knot residual {fn:.3e} > tol {tol:g}", [fn])
    return out


def _compare(sol: SplineSolution, extra: dict) -> SplineSolution:
    """Record the winning rescue route and compare the spline's cost with the
    segmentwise curve's (an admissible curve through the same waypoints: a minimum
    costs no more); a costlier spline is stationary but not minimal: warned."""
    if not extra:
        return sol
    seg_cost = extra.get("segmentwise_cost")
    sol.info.update(route=extra["route"], segmentwise_cost=seg_cost)
    if seg_cost is not None and sol.cost > seg_cost * (1.0 + 1e-9):
        warnings.warn(
            f"the {sol.problem} spline found by route {extra['route']} costs {sol.cost:.6g}, "
            f"more than the segmentwise curve's {seg_cost:.6g} through the same waypoints: "
            "it is stationary but not the minimum", SplineWarning, stacklevel=3)
    return sol


def _attempt(prob, params, bound, maps, times, R, vel, m, seed, opts):
    """One solve from the guess of :func:`_guess` (``seed``: jets ``(N + 1, 3, 3)`` of
    ``W0, W1, W2`` in place of the knot rates'): ``(segments, z, error estimate, the
    segment states at z)``."""
    G = bound.system.group
    so3_ = group_key(G) == "SO3"
    z, jets = _guess(maps, times, R, vel, params["J" if so3_ else "I"], m, seed,
                     None if so3_ else G)
    spec = get_problem(prob.name) if so3_ else get_problem(prob.system, G)
    rate = frequency(spec, params, jets)
    steps = np.maximum(2, np.ceil(STEPS_PER_UNIT * rate * np.diff(times)))
    _check_memory(steps, bound.n, rate)
    seg = Segments(bound, times, R, maps, m, steps.astype(int), RunLimit.of(opts[5]),
                   None if so3_ else G)
    z, seg.steps, err, states = _converge(seg, z, *opts)
    return seg, z, err, states


def _converge(seg: Segments, z: np.ndarray, coarse_tol: float, tol: float, int_tol: float,
              max_iter: int, history: list[float], deadline: TimeBudget
              ) -> tuple[np.ndarray, np.ndarray, float, list]:
    """Coarse Newton, then the step counts from the order law per segment, chord
    iterations on the coarse factors (Newton when they stall), and the
    verification ``|F_n - F_(n/2)| / (2^8 - 1) <= int_tol`` on every segment's rows
    (:func:`sasaki.stepcontrol.refine`)."""
    n_c = seg.steps.copy()
    z, F, _, lu = newton(seg, z, coarse_tol, max_iter, history, deadline=deadline)
    deadline.check()
    F2, _, _ = seg.residual(z, steps=2 * n_c)
    e = _per_segment(seg, np.abs(F2 - F)) * (RICH + 1.0) / RICH
    n = first_steps(n_c, e, order=ORDER, int_tol=int_tol)
    fine = _FineSpline(seg, z, lu, tol, max_iter, history, deadline)
    r = refine(fine, n, order=ORDER, int_tol=int_tol)
    assert r.err is not None  # verified rounds: always an estimate
    if not r.ok:
        raise SplineNewtonError(f"integration error {np.max(r.err):.2e} > int_tol after "
                                f"{ROUNDS} rounds", history)
    return fine.z, np.asarray(r.steps), float(np.max(r.err)), fine.states


class _FineSpline:
    """The spline's fine level as :class:`sasaki.stepcontrol.Refinable`: chord
    iterations at ``n`` steps per segment on the coarse factors (Newton when they
    stall), and ``|F_(n/2) - F_n|`` per segment."""

    def __init__(self, seg: Segments, z: np.ndarray, lu: Any, tol: float, max_iter: int,
                 history: list[float], deadline: TimeBudget) -> None:
        self.seg, self.z, self.lu, self.tol = seg, z, lu, tol
        self.max_iter, self.history, self.deadline = max_iter, history, deadline
        self.F: np.ndarray | None = None
        self.states: list = []

    def converge_at(self, n: Steps) -> bool:
        seg, n = self.seg, np.asarray(n)
        _check_memory(n, seg.bound.n)
        try:
            # no factors when the first iterate already met coarse_tol: Newton, not chord
            self.z, self.F, self.states, self.lu = newton(
                seg, self.z, self.tol, 8, self.history, steps=n, lu=self.lu,
                chord=self.lu is not None, deadline=self.deadline)
        except SplineNewtonError:
            seg.steps = n
            self.z, self.F, self.states, self.lu = newton(
                seg, self.z, self.tol, self.max_iter, self.history, deadline=self.deadline)
        self.deadline.check()
        return True

    def difference_at(self, n: Steps) -> np.ndarray:
        Fh, _, _ = self.seg.residual(self.z, steps=np.asarray(n) // 2)
        return _per_segment(self.seg, np.abs(Fh - self.F))


def _check_memory(steps: np.ndarray, n: int, rate: float | None = None) -> None:
    """``MemoryLimitError`` (a ``ValueError``) when the segment states at ``steps`` (per
    segment; twice: the residual's and the step's; the banded Jacobian's share is
    negligible) would exceed the memory limit, before they are allocated: the one
    estimate, :func:`sasaki.bvp.budget.check_memory`."""
    total = float(np.sum(np.asarray(steps, float) + 1.0))
    why = "" if rate is None else f", time-scale {1.0 / rate:.3g} s of the data and inertia"
    check_memory(states_bytes(total, n, copies=2),
                 f"the spline's segment states ({total:.3g} steps{why})",
                 "a less anisotropic J, shorter gaps between waypoints or smaller "
                 "velocities/tensions")


def _per_segment(seg: Segments, a: np.ndarray) -> np.ndarray:
    """``max |a|`` over the rows of each segment (those of the knot it arrives at)."""
    return np.array([a[seg.row0[i]: seg.row0[i + 1]].max() for i in range(seg.N)])


def _guess(maps, times, R, vel, J, m, seed=None, G=None):
    """The first iterate: each knot's jets from :func:`_knot_rates` (``W0`` the body rate,
    ``W1 = dW0/dt + nabla_W0 W0``, higher jets 0), the given
    velocities in place, or the jets ``seed`` (N + 1, k, d); and the guess's jets
    ``(N + 1, m, d)``.  ``G``: the group (``None``: SO(3), ``J`` its inertia; else ``J``
    is the metric ``I`` and the rates are :func:`sasaki.spline.lie.knot_rates`)."""
    jets = np.zeros((len(times), m, vel.shape[1]))
    if seed is not None:
        k = min(m, seed.shape[1])
        jets[:, :k] = seed[:, :k]
    else:
        W0, dW0 = _knot_rates(times, R, G)
        given = np.isfinite(vel).all(axis=1)
        W0[given] = vel[given]
        jets[:, 0] = W0
        jets[:, 1] = dW0 + (so3.nabla(J, W0, W0) if G is None else self_nabla(G, J, W0))
    z = []
    for i, k in enumerate(maps[:-1]):
        s = jets[i].ravel()
        free = k.E.shape == (s.size, s.size) and not k.c.any() and np.array_equal(
            k.E, np.eye(s.size))
        z.append(s if free else np.linalg.lstsq(k.E, s - k.c, rcond=None)[0])
    return np.concatenate(z), jets


def _knot_rates(times, R, G=None) -> tuple[np.ndarray, np.ndarray]:
    """Body rates and their derivatives at the knots, ``(N + 1, d)`` each, of the curve
    that turns at a constant body rate ``log(R_i^-1 R_(i+1)) / dt_i`` on each segment
    (a geodesic for J = I) (:func:`sasaki.spline.lie.knot_rates`); ``G`` the group
    (``None``: SO(3))."""
    dt = np.diff(times)
    if G is None:
        w = so3.log(np.einsum("iba,ibc->iac", R[:-1], R[1:])).reshape(-1, 3) / dt[:, None]
    else:
        w = G.log(G.between(R[:-1], R[1:])).reshape(-1, G.dim) / dt[:, None]
    return lie.knot_rates(times, w)


def _solution(prob, params, seg: Segments, z, history, err, vel, ends, system, states,
              records=()):
    ts = []
    for i in range(seg.N):
        t = seg.times[i] + (seg.times[i + 1] - seg.times[i]) / seg.steps[i] * np.arange(
            seg.steps[i] + 1)
        t[-1] = seg.times[i + 1]
        ts.append(t)
    traj = Trajectory(seg.bound, np.concatenate(ts), np.concatenate(states), "rk8")
    info = {"segments": seg.N, "steps_per_segment": seg.steps.tolist(), "method": "rk8",
            "integration_error_estimate": err, "backend": system.backend}
    return SplineSolution(prob.name, params, seg.times, seg.R, vel, ends, traj, history, info,
                          [s[0] for s in states], [s[-1] for s in states], stages=records,
                          group=group_key(seg.G))


def _validate(problem, times, rotations, J, eps, eps1, eps2, Omega0, OmegaT, velocities,
              W1_0, W1_T, key="SO3", metric=None
              ) -> tuple[Any, dict, np.ndarray, np.ndarray, np.ndarray, dict]:
    """Every argument checked before any work (errors name the argument and the index);
    ``key`` the group (:func:`sasaki.spline.lie.spline_group`)."""
    if problem not in SPLINE_PROBLEMS:
        raise ValueError(f"problem must be one of {sorted(SPLINE_PROBLEMS)}, got {problem!r}")
    prob = SPLINE_PROBLEMS[problem]
    times = validation.real_array(times, "times", "a 1-d array of knot times")
    if times.ndim != 1 or times.size < 2:
        raise ValueError(f"times must be a 1-d array of at least 2 knot times, got shape "
                         f"{times.shape}")
    for i, t in enumerate(times):
        if not math.isfinite(t):
            raise ValueError(f"times[{i}] must be finite, got {float(t)!r}")
    bad = np.nonzero(np.diff(times) <= 0.0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"times must be strictly increasing: times[{i}] = {float(times[i])!r} <= "
                         f"times[{i - 1}] = {float(times[i - 1])!r}")
    spec = get_problem(prob.system, key)
    d = spec.dim
    R = (_rotations(rotations, times.size) if key == "SO3"
         else lie.waypoints(rotations, key, times.size))
    vel = _velocities(velocities, times.size, Omega0, OmegaT, d)
    params: dict[str, Any] = (
        {"J": validation.inertia(_metric(spec, J, metric))} if key == "SO3"
        else {"I": validation.spd(_metric(spec, J, metric), d, "metric")})
    tension = {"eps": eps, "eps1": eps1, "eps2": eps2}
    for k, v in tension.items():
        if v is not None and k not in prob.scalars:
            raise ValueError(f"{k} is not a parameter of the {problem} spline")
    for k in prob.scalars:
        params[k] = 0.0 if tension[k] is None else validation.nonnegative(tension[k], k)
    ends = {"W1_0": np.zeros(d), "W1_T": np.zeros(d)}
    for k, v, i in (("W1_0", W1_0, 0), ("W1_T", W1_T, -1)):
        if v is not None:
            if prob.given_end != "W1":
                raise ValueError(f"{k} is a datum of the quintic_tension spline only")
            ends[k] = _vector(v, k, d)
            if not np.isfinite(vel[i]).all():
                # a free end's jets obey its natural conditions (W2 = 0, W3 = eps2^2 W1):
                # a given W1 there would be dropped, not met
                raise ValueError(
                    f"{k} = {ends[k].tolist()} is given at an end whose velocity is free: "
                    f"quintic_tension fixes W1 only where the velocity is given (pass "
                    f"{'Omega0' if i == 0 else 'OmegaT'}, or leave {k} out)")
    _within_turn(prob, params, times, vel, ends)
    _warn_half_turns(_angles(R) if key == "SO3" else lie.turn_angles(key, R))
    return prob, params, times, R, vel, ends


def _vector(v, name: str, d: int) -> np.ndarray:
    """A ``d``-vector datum: :func:`sasaki.validation.vector3` on SO(3) (its messages)."""
    return validation.vector3(v, name) if d == 3 else validation.vector(v, d, name)


def _within_turn(prob, params, times, vel, ends) -> None:
    """Refuse data beyond the two-point problem's limit :data:`sasaki.bvp.budget.MAX_TURN`
    over the spline's horizon ``T``: the tension rates (``eps T``, ``eps2 T``,
    ``sqrt(eps1) T``), the given velocities (``|Omega|_inf T``) and end accelerations
    (``|W1|_inf T^2``), as :func:`sasaki.solve_bvp` does (a two-waypoint spline is its
    problem); beyond it the integration overflows after many seconds of work."""
    T = float(times[-1] - times[0])
    for k in prob.scalars:
        rate = math.sqrt(params[k]) if k == "eps1" else params[k]
        _within(rate * T, f"{'sqrt(eps1)' if k == 'eps1' else k} T")
    given = np.isfinite(vel).all(axis=1)
    if given.any():
        i = int(np.argmax(np.where(given, np.abs(np.nan_to_num(vel)).max(axis=1), -1.0)))
        name = {0: "Omega0", len(vel) - 1: "OmegaT"}.get(i, f"velocities[{i}]")
        _within(float(np.abs(vel[i]).max()) * T, f"|{name}| T")
    if prob.given_end == "W1":
        for k, v in ends.items():
            _within(float(np.abs(v).max()) * T * T, f"|{k}| T^2")


def _rotations(rotations, n: int) -> np.ndarray:
    R = validation.rotations_like(rotations, "rotations")
    if R.shape[0] != n:
        raise ValueError(f"rotations: {R.shape[0]} waypoints for {n} knot times (one "
                         "rotation per time)")
    return R


def _velocities(velocities, n: int, Omega0, OmegaT, d: int = 3) -> np.ndarray:
    """``(n, d)`` with NaN rows at knots whose velocity is free."""
    vel = np.full((n, d), np.nan)
    if isinstance(velocities, dict):
        for i, v in velocities.items():
            if not (isinstance(i, (int, np.integer)) and 0 <= i < n):
                raise ValueError(f"velocities: key {i!r} is not a knot index in 0..{n - 1}")
            vel[i] = _vector(v, f"velocities[{i}]", d)
    elif velocities is not None:
        V = validation.real_array(velocities, "velocities", f"an ({n}, {d}) array")
        if V.shape != (n, d):
            raise ValueError(f"velocities must have shape ({n}, {d}) (NaN rows: free), got "
                             f"{V.shape}")
        for i in range(n):
            if np.isnan(V[i]).all():
                continue
            vel[i] = _vector(V[i], f"velocities[{i}]", d)
    for i, v, name in ((0, Omega0, "Omega0"), (n - 1, OmegaT, "OmegaT")):
        if v is None:
            continue
        v = _vector(v, name, d)
        if np.isfinite(vel[i]).all() and not np.array_equal(vel[i], v):
            raise ValueError(f"{name} = {v.tolist()} differs from velocities[{i}]")
        vel[i] = v
    return vel


def _angles(R: np.ndarray) -> list[float]:
    """The angles (deg) between consecutive attitudes ``R``."""
    return [math.degrees(float(np.linalg.norm(so3.log(R[i].T @ R[i + 1]))))
            for i in range(len(R) - 1)]


def _warn_half_turns(angles: list[float]) -> None:
    """Warn of consecutive waypoints whose rotations are nearly a half turn apart."""
    for i, ang in enumerate(angles):
        if ang > AMBIGUOUS_DEG:
            warnings.warn(
                f"waypoints {i} and {i + 1} are {ang:.1f} deg apart: a half turn is "
                "ambiguous, and the spline's first guess takes the shorter way (insert "
                "a waypoint between them to choose the other)", SplineWarning, stacklevel=3)
