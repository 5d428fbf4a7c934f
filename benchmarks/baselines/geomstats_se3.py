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
(:func:`sasaki.lie_flow.integrate_geodesic`), lands on the target pose.
"""
from __future__ import annotations

import time
from functools import lru_cache

import numpy as np

from sasaki import se3
from sasaki.group import SE3
from sasaki.lie_flow import integrate_geodesic

__all__ = ["ENDPOINT_TOL", "geomstats_exp", "geomstats_log", "geomstats_matrix", "load"]

#: the end-pose error (``|log(g_end^{-1} g1)|``) under which a log converged
ENDPOINT_TOL = 1e-6
#: RKMK4 steps of the re-exponentiation over unit time (its error, O(steps^-4),
#: is far below ENDPOINT_TOL for twists of a few rad/s)
CHECK_STEPS = 500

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


def endpoint_error(g0: np.ndarray, xi: np.ndarray, g1: np.ndarray, I: np.ndarray,  # noqa: E741
                   steps: int = CHECK_STEPS) -> float:
    """``|log(g(1)^{-1} g1)|`` for the geodesic of ``I`` from ``g0`` with twist ``xi``."""
    if not np.all(np.isfinite(xi)):
        return float("inf")
    with np.errstate(all="ignore"):  # a diverged log's twist overflows the flow
        end = integrate_geodesic(SE3(), I, g0, xi, 1.0, steps).g[-1]
        err = float(np.linalg.norm(se3.log(se3.inverse(end) @ g1)))
    return err if np.isfinite(err) else float("inf")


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
        The twist is finite and its geodesic ends within ``tol`` of ``g1``; scipy's
        own flag is not consulted (it reports "maximum number of mesh nodes
        exceeded" on some logs that are right, and succeeds on none that are
        wrong by this judge).
    seconds : float
        Wall time of geomstats' solve alone (not of the check).
    """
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
    converged = endpoint_error(g0, twist, g1, I) <= tol
    return twist, converged, seconds
