"""geomstats 2.8's left-invariant geodesics on ``SpecialEuclidean(3)``, in our conventions.

geomstats (``pip install geomstats==2.8.*``, the ``[bench]`` extra) builds the
group as ``SpecialEuclidean(3)`` (4x4 matrices) and its metric as
``equip_with_metric(InvariantMetric, metric_mat_at_identity=A, left=True)``.
Measured facts this module relies on (``tests/test_bench_se3.py`` checks each):

- the basis of ``lie_algebra.basis`` is ours, in our order: ``hat(e_1)``,
  ``hat(e_2)``, ``hat(e_3)``, then the three translations (body twists
  ``(omega, v)``, rotation first, :mod:`sasaki.se3`);
- the matrix ``A`` weighs the entries of the 4x4 algebra matrix (the Frobenius
  product of ``X`` and ``A``'s entries placed as the basis places them), so a
  rotation generator, with two unit entries, counts twice: our metric ``I``
  is ``A = S^{-1} I S^{-1}``, ``S = diag(sqrt 2, sqrt 2, sqrt 2, 1, 1, 1)``
  (``diag(J/2, M)`` for ``I = diag(J, M)``);
- a non-diagonal ``A`` is ignored: the inner product is then the plain
  Frobenius product (``_InvariantMetricMatrix.inner_product_at_identity``), so
  only a diagonal ``I`` can be given to geomstats (:func:`geomstats_matrix`
  refuses others);
- ``metric.exp`` integrates the Euler-Poincare equation with scipy's RK45 at
  ``atol = 1e-8`` (and scipy's default ``rtol = 1e-3``); ``metric.log`` solves
  the geodesic boundary problem on the 32 entries of ``(g, g xi)`` with
  ``scipy.integrate.solve_bvp`` (100 nodes, ``tol = 1e-8``, no Jacobian),
  from a straight-line first guess. Both are used as shipped.

geomstats 2.8 imports ``numpy.trapz``, which numpy 2.4 removed; :func:`load`
aliases it to ``numpy.trapezoid`` (the same function under its new name) before
the import, and nothing else.

:func:`geomstats_log` judges a log honestly: it converged only if the twist is
finite and, re-exponentiated by an accurate Euler-Poincare integration
(:func:`reexponentiate`), lands on the target pose.

The judge (:func:`judge`) integrates ``g' = g hat(xi)``, ``I xi' = ad_xi^T I xi``
on the 16 + 6 numbers of ``(g, xi)`` with scipy's DOP853 (order 8, adaptive) at
``rtol = atol = JUDGE_RTOL``, and measures its own error as the distance of that
end pose from the one at ``JUDGE_RTOL / 10``: at most 2.4e-10 on the benchmark's
twists that end within 1e-3 of their target (``tests/test_bench_se3.py`` shows it
against RKMK4 at 10,000 and 20,000 steps). A fixed-step RKMK4 at 500 steps, the
first judge, misses the end of a correct geodesic of this metric spinning at 140
rad/s by 3e-3: its error grows as ``(|omega| / steps)^4`` and these geodesics spin
at up to 240 rad/s.
"""
from __future__ import annotations

import time
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp

from sasaki import se3

__all__ = ["ENDPOINT_TOL", "JUDGE_RTOL", "endpoint_error", "geomstats_exp", "geomstats_log",
           "geomstats_matrix", "geomstats_twist", "judge", "load", "reexponentiate"]

#: the end-pose error (``|log(g_end^{-1} g1)|``) under which a log converged
ENDPOINT_TOL = 1e-6
#: DOP853's relative and absolute tolerance in the re-exponentiation
JUDGE_RTOL = 1e-12
#: twists beyond this norm (rad/s, m/s) are not integrated (a diverged log's
#: twist; no geodesic of the benchmark comes near it) and fail the judge
MAX_TWIST = 1e4

_S = np.diag([np.sqrt(2.0)] * 3 + [1.0] * 3)


@lru_cache(maxsize=1)
def load():
    """geomstats' ``(SpecialEuclidean, InvariantMetric)`` classes (imported once)."""
    if not hasattr(np, "trapz"):
        np.trapz = np.trapezoid  # noqa: NPY201 (geomstats 2.8's backend imports the old name)
    from geomstats.geometry.invariant_metric import InvariantMetric
    from geomstats.geometry.special_euclidean import SpecialEuclidean

    return SpecialEuclidean, InvariantMetric


def geomstats_matrix(I: np.ndarray) -> np.ndarray:  # noqa: E741
    """geomstats' ``metric_mat_at_identity`` of our metric ``I`` (module docstring).

    Raises
    ------
    ValueError
        ``I`` is not diagonal (geomstats 2.8 would silently ignore its
        off-diagonal entries).
    """
    I = np.asarray(I, dtype=float)  # noqa: E741
    if I.shape != (6, 6) or np.any(I != np.diag(np.diag(I))):
        raise ValueError(f"geomstats 2.8 takes only a diagonal 6x6 metric (it ignores the "
                         f"off-diagonal entries of any other); got {I.tolist()}: give its "
                         f"diagonal form, in the body's principal axes")
    Si = np.linalg.inv(_S)
    return Si @ I @ Si


def _space(I: np.ndarray):  # noqa: E741
    SpecialEuclidean, InvariantMetric = load()
    space = SpecialEuclidean(3)
    space.equip_with_metric(InvariantMetric, metric_mat_at_identity=geomstats_matrix(I),
                            left=True)
    return space


def geomstats_exp(g0: np.ndarray, xi: np.ndarray, I: np.ndarray) -> np.ndarray:  # noqa: E741
    """geomstats' ``exp`` at ``g0`` of the body twist ``xi`` over unit time, 4x4."""
    space = _space(I)
    g0 = np.asarray(g0, dtype=float)
    return np.asarray(space.metric.exp(g0 @ se3.hat(xi), g0))


def reexponentiate(g0: np.ndarray, xi: np.ndarray, I: np.ndarray,  # noqa: E741
                   rtol: float = JUDGE_RTOL) -> np.ndarray:
    """The end pose ``g(1)``, 4x4, of the geodesic of ``I`` from ``g0`` with body twist
    ``xi`` (over unit time), by DOP853 at ``rtol = atol = rtol`` (module docstring)."""
    I = np.asarray(I, dtype=float)  # noqa: E741
    Iinv = np.linalg.inv(I)

    def rhs(_t, y):
        g, x = y[:16].reshape(4, 4), y[16:]
        return np.concatenate([(g @ se3.hat(x)).ravel(), Iinv @ (se3.ad(x).T @ (I @ x))])

    y0 = np.concatenate([np.asarray(g0, dtype=float).ravel(), np.asarray(xi, dtype=float)])
    sol = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=rtol, atol=rtol)
    return sol.y[:16, -1].reshape(4, 4)


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    with np.errstate(all="ignore"):  # a diverged twist's end overflows
        d = float(np.linalg.norm(se3.log(se3.inverse(a) @ b)))
    return d if np.isfinite(d) else float("inf")


def judge(g0: np.ndarray, xi: np.ndarray, g1: np.ndarray,
          I: np.ndarray) -> tuple[float, float]:  # noqa: E741
    """``(error, judge_error)``: ``|log(g(1)^{-1} g1)|`` of the geodesic of ``I`` from
    ``g0`` with twist ``xi``, and the judge's own error on it (the distance of its end
    pose at ``JUDGE_RTOL`` from the one at ``JUDGE_RTOL / 10``); ``(inf, 0)`` for a
    twist that is not finite or beyond ``MAX_TWIST``."""
    xi = np.asarray(xi, dtype=float)
    if not np.all(np.isfinite(xi)) or np.linalg.norm(xi) > MAX_TWIST:
        return float("inf"), 0.0
    with np.errstate(all="ignore"):
        end = reexponentiate(g0, xi, I)
        finer = reexponentiate(g0, xi, I, JUDGE_RTOL / 10.0)
    return _distance(end, g1), _distance(end, finer)


def endpoint_error(g0: np.ndarray, xi: np.ndarray, g1: np.ndarray,
                   I: np.ndarray) -> float:  # noqa: E741
    """``|log(g(1)^{-1} g1)|`` for the geodesic of ``I`` from ``g0`` with twist ``xi``
    (:func:`judge`'s first value)."""
    return judge(g0, xi, g1, I)[0]


def geomstats_twist(g0: np.ndarray, g1: np.ndarray,
                    I: np.ndarray) -> tuple[np.ndarray, float]:  # noqa: E741
    """geomstats' left-invariant log from ``g0`` to ``g1`` as a body twist over unit
    time, unjudged: ``(twist, seconds)``, the twist ``vee(g0^{-1} log)`` (NaN where
    geomstats returned NaN or raised) and the wall time of geomstats' solve alone."""
    space = _space(I)
    g0 = np.asarray(g0, dtype=float)
    g1 = np.asarray(g1, dtype=float)
    solver = space.metric.log_solver
    t0 = time.perf_counter()
    try:
        # the body of LogODESolver._log_single: the algebra element X = g0^{-1} log
        X = np.asarray(solver._simplify_log_result(solver._solve(g1, g0)))
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        X = np.full((4, 4), np.nan)
    seconds = time.perf_counter() - t0
    twist = se3.vee(X) if np.all(np.isfinite(X)) else np.full(6, np.nan)
    return twist, seconds


def geomstats_log(g0: np.ndarray, g1: np.ndarray, I: np.ndarray,  # noqa: E741
                  tol: float = ENDPOINT_TOL) -> tuple[np.ndarray, bool, float]:
    """geomstats' left-invariant log from ``g0`` to ``g1``, as a body twist over unit time.

    Parameters
    ----------
    g0, g1 : ndarray, shape=[4, 4]
        The poses.
    I : ndarray, shape=[6, 6]
        Our metric on ``(omega, v)``, diagonal (:func:`geomstats_matrix`).
    tol : float, optional
        The end-pose error under which the log counts as converged.

    Returns
    -------
    twist : ndarray, shape=[6]
        ``vee(g0^{-1} log)`` (NaN where geomstats returned NaN).
    converged : bool
        The twist is finite and its geodesic ends within ``tol`` of ``g1`` by
        :func:`judge`; scipy's own flag is not consulted (it reports "maximum
        number of mesh nodes exceeded" on some logs that are right, and succeeds
        on none that are wrong by this judge).
    seconds : float
        Wall time of geomstats' solve alone (not of the check).
    """
    twist, seconds = geomstats_twist(g0, g1, I)
    return twist, endpoint_error(g0, twist, g1, I) <= tol, seconds
