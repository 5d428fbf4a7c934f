"""A minimum-command level at its rounding floor: measured, and accepted only there.

On groups other than SO(3) the minimum command's shooting Jacobian is so
ill-conditioned (condition number 6e14 and 2e13 after row and column
equilibration on the SE(3) battery, seed 2024 #2 and #14, on 88 and 128
segments) that the residual of the floating-point neighbours of its solution
can lie above ``tol``: from the direct optimum Newton there reaches ``|F|
2e-9`` in two steps and every later step wanders between 5e-10 and 6e-9
(#14), never meeting ``tol = 1e-10``.  :func:`accept_at_floor` measures that
floor from the residual itself, ``phi = max_k |F(z + delta_k) - F(z)|`` for
perturbations ``delta_k`` of one unit in the last place of every unknown, and
accepts the iterate only if

* ``|F(z)| <= FLOOR_FACTOR phi`` and ``|F(z)| <= FLOOR_CAP`` (the C kernel's
  rounding level, ``1e3 tol``): the residual is as small as rounding the
  unknowns makes it;
* the Newton step from ``z`` is at most ``FLOOR_FACTOR`` times the largest
  step those perturbations' residuals give (``J^-1 (F(z + delta_k) - F(z))``),
  in ``step_tol``'s scaled norm: the step is rounding noise too;
* the integration error ``|F_(n/2) - F_n| / (2^p - 1) <= int_tol`` (step 4 of
  :func:`sasaki.bvp.level.solve_level`).

The level then counts as solved at ``|F(z)|``; the record's note says so.  On #14
(128 segments, 30 steps): ``phi`` 2.6e-10 to 5.3e-10 over three seeds, the best
iterate's ``|F|`` 7.4e-10 and Newton step 3e-4 of ``|z|_inf`` against the
perturbations' 7e-4 (``J^-1`` times rounding: condition number times ``eps``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .newton import Iterate
from .shooting import Shooter

__all__ = ["FLOOR_CAP", "FLOOR_FACTOR", "Floor", "accept_at_floor", "rounding_floor"]

#: the residual and the step may be this many times what rounding the unknowns gives
FLOOR_FACTOR = 10.0
#: ... and the residual at most this multiple of ``tol`` (the C kernel's "rounding
#: level", where its Newton and chord accept steps that do not decrease ``|F|``)
FLOOR_CAP = 1e3
#: the perturbations drawn to measure the floor
_DRAWS = 3


@dataclass(frozen=True)
class Floor:
    """The measured floor at an iterate: ``residual`` ``|F(z)|``, ``noise`` ``phi``
    (both in :meth:`~sasaki.bvp.shooting.Shooter.norm`), ``step`` the Newton step's
    and ``noise_step`` the perturbations' largest step (``|dz|_inf / max(1,
    |z|_inf)``), ``err`` the integration-error estimate; ``accepted`` whether the
    module's three tests pass."""

    residual: float
    noise: float
    step: float
    noise_step: float
    err: float
    accepted: bool

    def note(self) -> str:
        """One line for the stage record."""
        return (f"at its rounding floor: |F| {self.residual:.3g} (rounding of the unknowns "
                f"{self.noise:.3g}), step {self.step:.3g} ({self.noise_step:.3g})")


def _perturbation(sh: Shooter, it: Iterate, rng: np.random.Generator) -> np.ndarray:
    """``delta``: one unit in the last place of each unknown (trivialised layout), of
    random sign; the node's group part on the scale 1."""
    g, nm = sh.G.dim, sh.G.n_mat
    parts = [np.maximum(1.0, np.abs(it.u0))]
    for y in it.nodes:
        parts += [np.ones(g), np.maximum(1.0, np.abs(y[nm:]))]
    scale = np.concatenate(parts)
    return np.spacing(scale) * rng.choice((-1.0, 1.0), scale.size)


def rounding_floor(sh: Shooter, it: Iterate, F: np.ndarray, seed: int = 0
                   ) -> tuple[float, list[np.ndarray]]:
    """``phi`` (module docstring) at ``it`` with residual ``F``, and the differences
    ``F(z + delta_k) - F(z)``."""
    rng = np.random.default_rng(seed)
    diffs = [sh.residual(sh.apply(it, _perturbation(sh, it, rng)), jac=False)[0] - F
             for _ in range(_DRAWS)]
    return max(sh.norm(d, it) for d in diffs), diffs


def accept_at_floor(sh: Shooter, half: Shooter, it: Iterate, tol: float, int_tol: float,
                    rich: float) -> tuple[Floor, list] | None:
    """The :class:`Floor` at ``it`` on ``sh``'s steps (``half``: on half of them;
    ``rich = 2^p - 1``) and the segment outputs there; ``None`` when the residual is
    above ``FLOOR_CAP tol`` (no Jacobian is formed then)."""
    F, _, outs = sh.residual(it, jac=False)
    fn = sh.norm(F, it)
    if not fn <= FLOOR_CAP * tol:
        return None
    phi, diffs = rounding_floor(sh, it, F)
    _, J, _ = sh.residual(it, jac=True)
    assert J is not None  # asked for
    scale = sh.scale(it)
    try:
        step = float(np.abs(np.linalg.solve(J, F)).max()) / scale
        noise_step = max(float(np.abs(np.linalg.solve(J, d)).max()) for d in diffs) / scale
    except np.linalg.LinAlgError:
        return None
    Fh, _, _ = half.residual(it, jac=False)
    err = half.norm(Fh - F, it) / rich
    ok = (fn <= FLOOR_FACTOR * phi and step <= FLOOR_FACTOR * noise_step
          and bool(err <= int_tol))
    return Floor(fn, phi, step, noise_step, float(err), ok), outs
