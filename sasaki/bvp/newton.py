"""The results and schedules of the shooting Newton (:mod:`sasaki.bvp.shooting`).

:class:`Iterate` (the unknowns), :class:`NewtonResult` (a Newton, chord or
Levenberg-Marquardt run), :class:`CLevel` (the C level solve), the
Levenberg-Marquardt schedules (:class:`LMSchedule`: ``LM_SOLVE``,
``LM_DESCENT``) and :class:`Best` (the best iterate seen).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Best", "CLevel", "Iterate", "LMSchedule", "LMStep", "LM_DESCENT", "LM_SOLVE",
           "NewtonResult", "SegmentOut"]

#: one segment's output: its states ``(steps + 1, n)`` and its STM columns (or ``None``)
SegmentOut = tuple[np.ndarray, Any]


# ---------------------------------------------------------------------------
# Iterates and results
# ---------------------------------------------------------------------------
@dataclass
class Iterate:
    """The shooting unknowns: ``u0 (k0,)`` the unknown initial jets, ``nodes`` the
    ``M - 1`` interior node states, each ``(n,)`` (rotation row-major, then the jets)."""

    u0: np.ndarray
    nodes: list[np.ndarray] = field(default_factory=list)

    def copy(self) -> Iterate:
        return Iterate(self.u0.copy(), [y.copy() for y in self.nodes])

    def vector(self) -> np.ndarray:
        """The unknowns as one vector ``(k0 + (M - 1) n,)``."""
        return np.concatenate([self.u0] + [y for y in self.nodes]) if self.nodes else self.u0


@dataclass(frozen=True)
class NewtonResult:
    """What a Newton, chord or Levenberg-Marquardt run of a shooter returns
    (:class:`~sasaki.bvp.shooting.Shooter`).

    ``ok``: converged; ``iterate``: the last iterate; ``iterations``: the steps
    taken; ``outs``: the segment outputs at ``iterate`` (``outs[i][0]`` the states of
    segment ``i``, ``(steps + 1, n)``), ``None`` when none was evaluated; ``F``: the
    residual there, ``(n_unknowns,)`` or ``None``; ``status``: the C kernel's
    :class:`~sasaki.status.Status` when the run ended there, else ``None``.
    """

    ok: bool
    iterate: Iterate
    iterations: int
    outs: list[SegmentOut] | None
    F: np.ndarray | None
    status: int | None = None


@dataclass(frozen=True)
class CLevel:
    """What the C level solve (the C kernel's ``solve_level``) returns.

    ``status`` (:class:`~sasaki.status.Status`, ``OK`` when converged), the last
    ``iterate``, the ``iterations`` taken, the final step count ``steps`` per
    segment, the integration-error estimate ``err`` (``None`` when not
    estimated), the rounds of exact Newton ``exact_rounds``, the segment states
    ``outs`` at ``steps`` (``None`` unless converged) and the residual ``F``.
    """

    status: int
    iterate: Iterate
    iterations: int
    steps: int
    err: float | None
    exact_rounds: int
    outs: list[SegmentOut] | None
    F: np.ndarray | None


@dataclass(frozen=True)
class LMSchedule:
    """How Levenberg-Marquardt's damping ``mu`` moves (``Shooter._lm_step``).

    Each step solves ``(Jm^T Jm + mu D) dz = -Jm^T F`` (``D`` the diagonal of
    ``Jm^T Jm``) from ``mu0`` (or the ``mu`` the caller carries), ``mu`` times
    ``grow`` after each rejected trial, at most ``tries`` trials and none with
    ``mu > mu_max``.  A trial is accepted when ``|F_t|_2^2 <= (1 - decrease)
    |F|_2^2``, or for ``decrease = 0`` when ``|F_t|_2 < |F|_2``.  ``jacobian``:
    the trial's residual is evaluated with its Jacobian (the next step's).
    """

    mu0: float
    grow: float
    mu_max: float
    tries: float
    decrease: float
    jacobian: bool

    def accepts(self, ft2: float, f2: float) -> bool:
        """Whether a trial with ``|F_t|^2 = ft2`` is accepted from ``|F|^2 = f2``."""
        if self.decrease == 0.0:
            return ft2 < f2
        return ft2 <= (1.0 - self.decrease) * f2


#: :meth:`~sasaki.bvp.shooting.Shooter.levenberg_marquardt`: the whole solve, monotone
#: in ``|F|_2``; ``mu`` divided by 5 after an accepted step
LM_SOLVE = LMSchedule(mu0=1e-3, grow=4.0, mu_max=1e12, tries=math.inf, decrease=0.0,
                      jacobian=True)
#: :meth:`~sasaki.bvp.shooting.Shooter.newton`: one descent step where the line search failed
LM_DESCENT = LMSchedule(mu0=1e-6, grow=10.0, mu_max=math.inf, tries=12, decrease=1e-4,
                        jacobian=False)


@dataclass(frozen=True)
class LMStep:
    """An accepted step of ``Shooter._lm_step``: the new iterate, its residual, its
    Jacobian (``None`` when the schedule does not evaluate it), its segment outputs and
    the ``mu`` that was accepted."""

    iterate: Iterate
    F: np.ndarray
    J: np.ndarray | None
    outs: list[SegmentOut]
    mu: float



class Best:
    """The iterate with the smallest residual seen (for BVPConvergenceError)."""

    def __init__(self) -> None:
        self.fn = math.inf
        self.it: Iterate | None = None
        self.y0: np.ndarray | None = None

    def offer(self, fn: float, it: Iterate, shooter: Any = None) -> None:
        if fn < self.fn:
            self.fn = fn
            self.it = it.copy()
