"""Step-count control by the order-p error law and Richardson verification.

The one loop of the boundary-value solves (:func:`sasaki.bvp.level.solve_level`,
one step count for all segments) and of the splines
(:func:`sasaki.spline.solve.solve_spline`, a step count per segment): from a
coarse solution at ``n_c`` steps and the difference of its residual at
``2 n_c``, the step count ``n`` whose integration error meets ``int_tol`` by
the law ``e(n) = e(n_c) (n_c / n)^p``; then converge at ``n``, verify
``e(n) ~ |F_(n/2) - F_n| / (2^p - 1) <= int_tol``, and where it fails grow
``n`` by the same law (at least by 1.25) and repeat.

A problem takes part through :class:`Refinable`: ``converge_at(n)`` and
``difference_at(n)``.  Step counts and errors are either one number (the
whole problem) or arrays with one entry per part (a spline's segments); the
same arithmetic serves both.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["Refinable", "Refinement", "first_steps", "grown", "refine", "richardson"]

#: a step count: one for the whole problem, or one per part
Steps = int | np.ndarray
#: an integration-error estimate, as :data:`Steps`
Errors = float | np.ndarray

#: the rounds of converge, verify and grow before giving up
ROUNDS = 6


class Refinable(Protocol):
    """A problem whose step count the loop of :func:`refine` controls."""

    def converge_at(self, n: Steps) -> bool:
        """Converge at ``n`` steps (from the current iterate, which it then replaces);
        whether it converged (a problem may raise instead)."""
        ...

    def difference_at(self, n: Steps) -> Errors:
        """``|F_(n/2) - F_n|`` at the current iterate, in the problem's norm (one value,
        or one per part)."""
        ...


@dataclass(frozen=True)
class Refinement:
    """The end of :func:`refine`: ``ok``, the step count ``steps`` reached (the grown
    one when the rounds ran out) and the last error estimate ``err`` (``None`` when
    none was made)."""

    ok: bool
    steps: Steps
    err: Errors | None


def richardson(order: int) -> float:
    """``2^p - 1``: ``e(n) ~ (F_(n/2) - F_n) / (2^p - 1)`` for a method of order ``p``."""
    return 2.0**order - 1.0


def _as_steps(n: np.ndarray) -> Steps:
    """Whole step counts from the law's floats: one as a Python ``int`` (unbounded, so a
    runaway count stays a large positive number for the memory check to refuse)."""
    a = np.asarray(n)
    return int(float(a)) if a.ndim == 0 else a.astype(int)


def first_steps(n_c: Steps, e_c: Errors, *, order: int, int_tol: float) -> Steps:
    """The step count for ``int_tol`` from the error estimate ``e_c`` at ``n_c`` steps:
    ``max(n_c, ceil(n_c (e_c / (int_tol / 2))^(1/p)))`` (a non-finite estimate keeps
    ``n_c``: the verification grows it)."""
    x = np.ceil(n_c * (e_c / (0.5 * int_tol)) ** (1.0 / order))
    return _as_steps(np.where(np.isfinite(x), np.maximum(n_c, x), n_c))


def grown(n: Steps, err: Errors, *, order: int, int_tol: float) -> Steps:
    """``n`` where ``err <= int_tol``, else ``ceil(n max(1.25, (err / (int_tol / 2))^(1/p)))``
    (a non-finite ``err``: 1.25)."""
    g = (err / (0.5 * int_tol)) ** (1.0 / order)
    g = np.where(np.isfinite(g), np.fmax(1.25, g), 1.25)
    return _as_steps(np.where(err <= int_tol, n, np.ceil(n * g)))


def refine(problem: Refinable, n: Steps, *, order: int, int_tol: float,
           verify: bool = True) -> Refinement:
    """Converge ``problem`` at ``n`` steps (made even), verify and grow, at most
    :data:`ROUNDS` times.

    Parameters
    ----------
    problem : Refinable
        What is solved; its iterate moves.
    n : int or ndarray of int
        The first step count (:func:`first_steps`).
    order : int
        The integrator's order ``p``.
    int_tol : float
        The integration-error target of the residual.
    verify : bool
        ``False``: converge once at ``n`` (a fixed step count), no estimate.

    Returns
    -------
    Refinement
        ``ok`` when converged and verified.
    """
    rich = richardson(order)
    err: Errors | None = None
    for _ in range(ROUNDS):
        n = n + n % 2
        if not problem.converge_at(n):
            return Refinement(False, n, err)
        if not verify:
            return Refinement(True, n, None)
        err = problem.difference_at(n) / rich
        if np.all(err <= int_tol):
            return Refinement(True, n, err)
        n = grown(n, err, order=order, int_tol=int_tol)
    return Refinement(False, n, err)
