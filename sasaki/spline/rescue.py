"""First guesses for a spline whose Newton failed from the knot rates (the rescue routes).

Each route returns the jets ``(N + 1, m, 3)`` of a curve through the waypoints
(the start jets of every segment, then the end jets of the last): the seed
from which :func:`sasaki.spline.solve.solve_spline` runs its Newton on the
spline's own problem again, so that every rescued spline meets the same
tolerance and the same integration-error test as one found directly.

* :func:`time_scaled`: the spline of the same waypoints with time scaled by
  ``s``.  The problems are invariant under ``t -> t / s``: if ``R(t)`` is a
  spline of knot times ``t_i``, then ``R(s tau)`` is one of knot times
  ``t_i / s``, with ``W_k -> s^(k+1) W_k`` (``W_k`` the ``k``-th covariant
  derivative of the rate, each derivative a factor ``s``), tensions ``eps ->
  s eps``, ``eps2 -> s eps2``, ``eps1 -> s^2 eps1``, and cost ``s^(2k-1)``
  times the original (``k = 2`` cubics, ``k = 3`` quintics): every term of
  the Lagrangian (``eps^2 |W0|^2 + |W1|^2``; ``eps1^2 |W0|^2 + eps2^2 |W1|^2 +
  |W2|^2``) then scales as ``s^(2k)`` and ``dt`` as ``1 / s``, so the
  Euler-Lagrange equations and the knot and end conditions (homogeneous in
  the same weights) map to themselves.  Gaps of ``1e6`` s become gaps of one.
* :func:`segmentwise`: every segment solved as a two-point problem by
  :func:`sasaki.solve_bvp` with its rescue ladder, on the horizon ``1`` (the
  scaling above, segment by segment), clamped at the knots to the knot-rate
  guess's velocities (and accelerations, for the quintics); the curve is
  admissible (continuous in the jets the functional needs), so its cost bounds
  the spline's minimum from above.
* continuation in the inertia (:func:`inertia_path`): the spline of an isotropic
  body, followed in ``J(s)`` to ``s = 1`` (as the BVP's inertia path,
  :mod:`sasaki.bvp.paths`, but geometric in the eigenvalues).
"""
from __future__ import annotations

import enum
import math

import numpy as np

from sasaki.bvp.solve import solve_bvp
from sasaki.so3 import nabla

__all__ = ["SplineStage", "inertia_path", "knot_jets", "scale_jets", "scale_params", "seed_of",
           "segmentwise", "time_left", "time_scale", "time_scaled_data"]


class SplineStage(enum.Enum):
    """A route of :func:`sasaki.solve_spline`, as recorded in ``sol.stages``."""

    NEWTON = "spline:newton"  # from the knot rates of the piecewise-constant-rate curve
    CUBIC_SEED = "spline:cubic-seed"  # a quintic from the cubic spline of the same data
    TIME_SCALED = "spline:time-scaled"  # the spline at gaps of order one, scaled back
    SEGMENTWISE = "spline:segmentwise"  # from two-point solves of every segment
    CONTINUATION_INERTIA = "continuation:spline,inertia"  # from tr(J)/3 I to J

    @property
    def is_continuation(self) -> bool:
        return self.value.startswith("continuation:")


#: gaps between knots (seconds) outside these bounds, in their median, are scaled to one
#: by the time-scaled route
GAP_RANGE = (1e-2, 1e2)
#: jets' order per problem: cost ~ s^(2k - 1) under t -> t / s
ORDER = {"cubic": 2, "cubic_tension": 2, "quintic_tension": 3}


def time_scale(times: np.ndarray) -> float | None:
    """The factor ``s`` (seconds) the time-scaled route divides the times by: the median
    gap, when it lies outside :data:`GAP_RANGE`; ``None`` otherwise."""
    s = float(np.median(np.diff(times)))
    return s if not GAP_RANGE[0] <= s <= GAP_RANGE[1] else None


def scale_params(params: dict, s: float) -> dict:
    """The tensions of the problem in ``tau = t / s``: ``eps, eps2 -> s eps, s eps2``,
    ``eps1 -> s^2 eps1`` (``J`` unchanged)."""
    out = dict(params)
    for k in ("eps", "eps2"):
        if k in out:
            out[k] = out[k] * s
    if "eps1" in out:
        out["eps1"] = out["eps1"] * s * s
    return out


def scale_jets(jets: np.ndarray, s: float) -> np.ndarray:
    """Jets ``(..., m, 3)`` of the problem in ``tau = t / s`` from those in ``t``:
    ``W_k -> s^(k+1) W_k`` (use ``1 / s`` for the way back)."""
    m = jets.shape[-2]
    return jets * (s ** np.arange(1, m + 1))[:, None]


def time_scaled_data(params, times, vel, ends, s):
    """``(params, times, velocities, ends)`` of the spline in ``tau = (t - t_0) / s``."""
    return (scale_params(params, s), (times - times[0]) / s, vel * s,
            {k: v * s * s for k, v in ends.items()})


def knot_jets(times, R, vel, ends, J, given_end, knot_rates) -> tuple[np.ndarray, np.ndarray]:
    """``(W0, W1)`` at every knot ``(N + 1, 3)`` each: the given velocities (and, for
    ``quintic_tension``, end accelerations) where given, the knot-rate guess's elsewhere
    (``W1 = dW0/dt + nabla_W0 W0``, as the first guess)."""
    W0, dW0 = knot_rates(times, R)
    given = np.isfinite(vel).all(axis=1)
    W0[given] = vel[given]
    W1 = dW0 + nabla(J, W0, W0)
    if given_end == "W1":
        for i, k in ((0, "W1_0"), (-1, "W1_T")):
            if given[i]:
                W1[i] = ends[k]
    return W0, W1


def time_left(seconds: float) -> float | None:
    """The ``time_limit`` of a nested solve with ``seconds`` left: at least 1 ms, ``None``
    (no limit) when the outer solve has none."""
    return None if math.isinf(seconds) else max(seconds, 1e-3)


def segmentwise(prob, params, times, R, W0, W1, backend, remaining):
    """Two-point solves of every segment (module docstring): ``(seed jets (N + 1, m, 3),
    the curve's cost)``.  ``remaining()`` gives each solve's time limit; the first
    failure raises its ``BVPConvergenceError`` (or ``ValueError``)."""
    problem = prob.system  # cubic, cubic_tension or quintic_tension: clamped ends
    k = ORDER[problem]
    tension = {p: params[p] for p in prob.scalars}
    starts, cost, last = [], 0.0, None
    for i, dt in enumerate(np.diff(times)):
        dt = float(dt)
        kw = scale_params(tension, dt)
        if problem == "quintic_tension":
            kw.update(W1_0=W1[i] * dt * dt, W1_T=W1[i + 1] * dt * dt)
        sol = solve_bvp(problem, 1.0, R[i], R[i + 1], W0[i] * dt, W0[i + 1] * dt,
                        J=params["J"], time_limit=time_left(remaining()), backend=backend,
                        **kw)
        ends = sol(np.array([0.0, 1.0]))[:, 9:]
        jets = scale_jets(ends.reshape(2, -1, 3), 1.0 / dt)
        starts.append(jets[0])
        last = jets[1]
        cost += sol.cost * dt ** (1 - 2 * k)
    return np.stack(starts + [last]), cost


def inertia_path(J: np.ndarray):
    """``s -> J(s) = Q diag(g^(1 - s) l^s) Q^T`` for ``J = Q diag(l) Q^T`` and ``g`` the
    geometric mean of ``l``: from the isotropic ``g I`` to ``J``, the eigenvalue ratio
    growing as ``(l_max / l_min)^s``.  (The BVP's linear path ``(1 - s) tr(J)/3 I + s J``
    moves the small eigenvalues fastest just before ``s = 1``, where the continuation of
    a spline through a strongly anisotropic body stalled.)"""
    lam, Q = np.linalg.eigh(J)
    g = float(np.exp(np.log(lam).mean()))

    def at(s: float) -> np.ndarray:
        if s == 1.0:
            return J
        d = g ** (1.0 - s) * lam**s
        return 0.5 * ((Q * d) @ Q.T + ((Q * d) @ Q.T).T)

    return at


def seed_of(states, n_mat: int = 9, d: int = 3) -> np.ndarray:
    """The seed jets ``(N + 1, m, d)`` of a converged attempt's segment states (the
    group element's ``n_mat`` entries first: SO(3)'s 9 by default)."""
    jets = [s[0, n_mat:] for s in states] + [states[-1][-1, n_mat:]]
    return np.stack(jets).reshape(len(jets), -1, d)
