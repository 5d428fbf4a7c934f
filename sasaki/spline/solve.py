"""``solve_spline``: the variational spline through attitudes at given times (issue 13).

The spline minimises the problem's functional (the cubic, the cubic in
tension, the quintic in tension: :mod:`sasaki.bvp.problems`) over curves
through ``R_i`` at ``t_i``; on each segment it solves the same Euler-Lagrange
equations as the two-point problem, and at the knots it meets the conditions
derived from the boundary terms (:mod:`sasaki.spline.conditions`).  Newton
on all knots at once, with a banded Jacobian (:mod:`sasaki.spline.newton`),
from the knot rates of the piecewise-geodesic curve through the same attitudes, first
on coarse steps and then on steps that bound the integration error per
segment, as :func:`sasaki.bvp.level.solve_level` does for one problem.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from sasaki import so3, validation
from sasaki.bvp.budget import BudgetSpent, TimeBudget
from sasaki.bvp.instance import frequency
from sasaki.bvp.problems import get_problem
from sasaki.command import nabla
from sasaki.errors import BVPConvergenceError
from sasaki.integration import Trajectory

from .conditions import SPLINE_PROBLEMS, knot_maps
from .newton import Segments, SplineNewtonError, newton
from .solution import SplineSolution

__all__ = ["solve_spline", "SplineWarning"]

#: RKMK8 coarse steps per second per unit of the guess's time-scale (as the BVP)
STEPS_PER_UNIT = 0.25
ORDER = 8
RICH = 2.0**ORDER - 1.0
#: waypoints closer than this to a half turn apart are ambiguous (see SplineWarning)
AMBIGUOUS_DEG = 175.0


class SplineWarning(UserWarning):
    """Consecutive waypoints almost a half turn apart: the spline takes the shorter way."""


def solve_spline(problem: str, times, rotations, J=None, eps=None, eps1=None, eps2=None,
                 Omega0=None, OmegaT=None, velocities=None, W1_0=None, W1_T=None, *,
                 tol: float = 1e-10, int_tol: float | None = None, coarse_tol: float = 1e-3,
                 max_iter: int = 40, time_limit: float = 60.0, system=None,
                 backend: str = "auto") -> SplineSolution:
    """The variational spline of ``problem`` through ``rotations`` at ``times``.

    Parameters
    ----------
    problem : ``"cubic"``, ``"cubic_tension"``, ``"quintic_tension"`` or
        ``"natural_quintic_tension"`` (:data:`sasaki.spline.conditions.SPLINE_PROBLEMS`).
    times : array_like, shape=[N + 1]
        Strictly increasing knot times, ``N >= 1``.
    rotations : rotations, N + 1 of them
        The waypoints, in any form of :func:`sasaki.validation.rotations_like`
        (matrices, rotation vectors, a :class:`sasaki.Quaternion` stack with its
        order, a stacked scipy ``Rotation``).
    J : array_like, shape=[3, 3]
        Inertia (default the identity).
    eps, eps1, eps2 : float
        Tensions (default 0), as in :func:`sasaki.solve_bvp`.
    Omega0, OmegaT : array_like, shape=[3], or None
        End body velocities; ``None`` leaves that end's velocity free (its
        natural conditions: ``W1 = 0`` for the cubics, ``W2 = 0, W3 = eps2^2 W1``
        for the quintics; ``generated/knot_conditions.json``).
    velocities : array_like, shape=[N + 1, 3], or dict {index: (3,)}, optional
        Body velocities at interior knots (NaN rows: free); the ends come from
        ``Omega0``/``OmegaT``, or from here when those are ``None``.
    W1_0, W1_T : array_like, shape=[3]
        End covariant accelerations of ``quintic_tension`` (default 0), at
        ends whose velocity is given.
    tol, int_tol, coarse_tol, max_iter : as :func:`sasaki.solve_bvp`.
    time_limit : seconds; past it the solve raises ``BVPConvergenceError``.

    Returns
    -------
    SplineSolution
        With ``sol(t)``, ``sol.R(t)``, ``sol.field(name, t)``, ``sol.cost``,
        ``sol.knots`` and per-knot ``sol.jumps``.
    """
    prob, params, times, R, vel, ends = _validate(problem, times, rotations, J, eps, eps1, eps2,
                                                  Omega0, OmegaT, velocities, W1_0, W1_T)
    tol = validation.positive(tol, "tol")
    int_tol = tol if int_tol is None else validation.positive(int_tol, "int_tol")
    coarse_tol = max(validation.positive(coarse_tol, "coarse_tol"), tol)
    max_iter = validation.integer(max_iter, "max_iter", 1)
    deadline = TimeBudget(validation.positive(time_limit, "time_limit"))
    if system is None:
        from sasaki.dynamics import load_system

        system = load_system(prob.system, backend=backend)
    bound = system.bind(J=params["J"], **{k: params[k] for k in prob.scalars})
    maps = knot_maps(prob, params, vel, ends)
    m = maps[0].E.shape[0] // 3
    history: list[float] = []
    opts = (coarse_tol, tol, int_tol, max_iter, history, deadline)
    try:
        try:
            seg, z, err, states = _attempt(prob, params, bound, maps, times, R, vel, m, None,
                                           opts)
        except SplineNewtonError:
            if prob.system == "cubic":
                raise
            # a quintic from the cubic spline through the same data: it is far easier
            # (half the order) and brings the curve's W0, W1, W2
            cub = solve_spline("cubic", times, R, J=params["J"], velocities=vel,
                               tol=max(tol, 1e-8), time_limit=max(deadline.remaining(), 1e-3),
                               system=None, backend=system.backend)
            seed = np.concatenate([cub.starts[:, 9:18], cub.finals[-1:, 9:18]])
            seg, z, err, states = _attempt(prob, params, bound, maps, times, R, vel, m,
                                           seed.reshape(-1, 3, 3), opts)
    except (SplineNewtonError, BudgetSpent, BVPConvergenceError) as e:
        raise BVPConvergenceError(
            f"{prob.name} spline through {len(times)} waypoints: {e} (best |F| "
            f"{min(history, default=math.inf):.3e})",
            residual_history=list(history), hint="a larger time_limit=..., closer waypoints "
            "in time or angle, or smaller tensions", best_residual=min(history, default=math.inf),
        ) from None
    return _solution(prob, params, seg, z, history, err, vel, ends, system, states)


def _attempt(prob, params, bound, maps, times, R, vel, m, seed, opts):
    """One solve from the guess of :func:`_guess` (``seed``: jets ``(N + 1, 3, 3)`` of
    ``W0, W1, W2`` in place of the knot rates'): ``(segments, z, error estimate, the
    segment states at z)``."""
    z, jets = _guess(maps, times, R, vel, params["J"], m, seed)
    rate = frequency(get_problem(prob.name), params, jets)
    steps = np.maximum(2, np.ceil(STEPS_PER_UNIT * rate * np.diff(times))).astype(int)
    seg = Segments(bound, times, R, maps, m, steps)
    z, seg.steps, err, states = _converge(seg, z, *opts)
    return seg, z, err, states


def _converge(seg: Segments, z, coarse_tol, tol, int_tol, max_iter, history, deadline):
    """Coarse Newton, then the step counts from the order law per segment, chord
    iterations on the coarse factors (Newton when they stall), and the
    verification ``|F_n - F_(n/2)| / (2^8 - 1) <= int_tol`` on every segment's rows."""
    n_c = seg.steps.copy()
    z, F, _, lu = newton(seg, z, coarse_tol, max_iter, history)
    deadline.check()
    F2, _, _ = seg.residual(z, steps=2 * n_c)
    e = _per_segment(seg, np.abs(F2 - F)) * (RICH + 1.0) / RICH
    n = np.maximum(n_c, np.ceil(n_c * (e / (0.5 * int_tol)) ** (1.0 / ORDER))).astype(int)
    for _ in range(6):
        n += n % 2
        try:
            z, F, states, lu = newton(seg, z, tol, 8, history, steps=n, lu=lu, chord=True)
        except SplineNewtonError:
            seg.steps = n
            z, F, states, lu = newton(seg, z, tol, max_iter, history)
        deadline.check()
        Fh, _, _ = seg.residual(z, steps=n // 2)
        e = _per_segment(seg, np.abs(Fh - F)) / RICH
        if (e <= int_tol).all():
            return z, n, float(e.max()), states
        g = np.maximum(1.25, (e / (0.5 * int_tol)) ** (1.0 / ORDER))
        n = np.where(e > int_tol, np.ceil(n * g), n).astype(int)
    raise SplineNewtonError(f"integration error {e.max():.2e} > int_tol after 6 rounds",
                            history)


def _per_segment(seg: Segments, a: np.ndarray) -> np.ndarray:
    """``max |a|`` over the rows of each segment (those of the knot it arrives at)."""
    return np.array([a[seg.row0[i]: seg.row0[i + 1]].max() for i in range(seg.N)])


def _guess(maps, times, R, vel, J, m, seed=None):
    """The first iterate: each knot's jets from :func:`_knot_rates` (``W0`` the body rate,
    ``W1 = dW0/dt + nabla_W0 W0``, higher jets 0), the given
    velocities in place, or the jets ``seed`` (N + 1, k, 3); and the guess's jets
    ``(N + 1, m, 3)``."""
    jets = np.zeros((len(times), m, 3))
    if seed is not None:
        k = min(m, seed.shape[1])
        jets[:, :k] = seed[:, :k]
    else:
        W0, dW0 = _knot_rates(times, R)
        given = np.isfinite(vel).all(axis=1)
        W0[given] = vel[given]
        jets[:, 0] = W0
        jets[:, 1] = dW0 + nabla(J, np.linalg.inv(J), W0, W0)
    z = []
    for i, k in enumerate(maps[:-1]):
        s = jets[i].ravel()
        free = k.E.shape == (s.size, s.size) and not k.c.any() and np.array_equal(
            k.E, np.eye(s.size))
        z.append(s if free else np.linalg.lstsq(k.E, s - k.c, rcond=None)[0])
    return np.concatenate(z), jets


def _knot_rates(times, R) -> tuple[np.ndarray, np.ndarray]:
    """Body rates and their derivatives at the knots, ``(N + 1, 3)`` each, of the curve
    that turns at a constant body rate ``log(R_i^T R_(i+1)) / dt_i`` on each segment
    (a geodesic for J = I): the duration-weighted mean of the two rates at a knot
    (the one segment's at an end), and their difference over the mean duration."""
    dt = np.diff(times)
    w = so3.log(np.einsum("iba,ibc->iac", R[:-1], R[1:])).reshape(-1, 3) / dt[:, None]
    W0 = np.concatenate([w[:1], w[-1:]])
    dW0 = np.zeros((len(times), 3))
    if len(dt) > 1:
        a, b = dt[:-1, None], dt[1:, None]
        W0 = np.concatenate([w[:1], (b * w[:-1] + a * w[1:]) / (a + b), w[-1:]])
        dW0[1:-1] = (w[1:] - w[:-1]) / (0.5 * (a + b))
    return W0, dW0


def _solution(prob, params, seg: Segments, z, history, err, vel, ends, system, states):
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
                          [s[0] for s in states], [s[-1] for s in states])


def _validate(problem, times, rotations, J, eps, eps1, eps2, Omega0, OmegaT, velocities,
              W1_0, W1_T):
    """Every argument checked before any work (errors name the argument and the index)."""
    if problem not in SPLINE_PROBLEMS:
        raise ValueError(f"problem must be one of {sorted(SPLINE_PROBLEMS)}, got {problem!r}")
    prob = SPLINE_PROBLEMS[problem]
    times = np.asarray(times, dtype=float)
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
    R = _rotations(rotations, times.size)
    vel = _velocities(velocities, times.size, Omega0, OmegaT)
    params = {"J": validation.inertia(J)}
    tension = {"eps": eps, "eps1": eps1, "eps2": eps2}
    for k, v in tension.items():
        if v is not None and k not in prob.scalars:
            raise ValueError(f"{k} is not a parameter of the {problem} spline")
    for k in prob.scalars:
        params[k] = 0.0 if tension[k] is None else validation.nonnegative(tension[k], k)
    ends = {"W1_0": np.zeros(3), "W1_T": np.zeros(3)}
    for k, v in (("W1_0", W1_0), ("W1_T", W1_T)):
        if v is not None:
            if prob.given_end != "W1":
                raise ValueError(f"{k} is a datum of the quintic_tension spline only")
            ends[k] = validation.vector3(v, k)
    _warn_half_turns(R)
    return prob, params, times, R, vel, ends


def _rotations(rotations, n: int) -> np.ndarray:
    R = validation.rotations_like(rotations, "rotations")
    if R.shape[0] != n:
        raise ValueError(f"rotations: {R.shape[0]} waypoints for {n} knot times (one "
                         "rotation per time)")
    return R


def _velocities(velocities, n: int, Omega0, OmegaT) -> np.ndarray:
    """``(n, 3)`` with NaN rows at knots whose velocity is free."""
    vel = np.full((n, 3), np.nan)
    if isinstance(velocities, dict):
        for i, v in velocities.items():
            if not (isinstance(i, (int, np.integer)) and 0 <= i < n):
                raise ValueError(f"velocities: key {i!r} is not a knot index in 0..{n - 1}")
            vel[i] = validation.vector3(v, f"velocities[{i}]")
    elif velocities is not None:
        V = np.asarray(velocities, dtype=float)
        if V.shape != (n, 3):
            raise ValueError(f"velocities must have shape ({n}, 3) (NaN rows: free), got "
                             f"{V.shape}")
        for i in range(n):
            if np.isnan(V[i]).all():
                continue
            vel[i] = validation.vector3(V[i], f"velocities[{i}]")
    for i, v, name in ((0, Omega0, "Omega0"), (n - 1, OmegaT, "OmegaT")):
        if v is None:
            continue
        v = validation.vector3(v, name)
        if np.isfinite(vel[i]).all() and not np.array_equal(vel[i], v):
            raise ValueError(f"{name} = {v.tolist()} differs from velocities[{i}]")
        vel[i] = v
    return vel


def _warn_half_turns(R: np.ndarray) -> None:
    for i in range(len(R) - 1):
        ang = math.degrees(float(np.linalg.norm(so3.log(R[i].T @ R[i + 1]))))
        if ang > AMBIGUOUS_DEG:
            warnings.warn(
                f"waypoints {i} and {i + 1} are {ang:.1f} deg apart: a half turn is "
                "ambiguous, and the spline's first guess takes the shorter way (insert "
                "a waypoint between them to choose the other)", SplineWarning, stacklevel=3)
