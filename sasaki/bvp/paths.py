"""Continuation paths of the rescue ladder: families of boundary data ``s in [0, 1] -> instance``.

A path's :meth:`begin` gives a :class:`Family`: the instance at each ``s``
(``s = 1`` is the given data) and, where one is known, an iterate that
solves the instance at ``s = 0``.  :class:`~sasaki.bvp.ladder.Continuation`
follows a family in natural parameter, :class:`~sasaki.bvp.arclength.Arclength`
by pseudo-arclength.

* :class:`DataPath`: the data scaled toward zero (``s log(R0^T R1)``,
  ``s Omega``, ...), optionally with the inertia ``J(s) = (1 - s) tr(J)/3 I
  + s J``; at ``s = 0`` the solution is the rest state, and the flat guess of
  a small ``s`` is close to it.
* the data as given with ``J(s)``: at ``s = 0`` an isotropic body, whose
  problems the free motion and the flat guess solve far more often.
* :class:`FreeMotionPath`: from the free motion of the body (from ``R0,
  Omega0``, Euler's equations: a geodesic, stationary for every functional
  here, :func:`~sasaki.bvp.instance.free_motion`) to the data, the end
  rotation and velocity moved from the free motion's end to ``R1, Omega1``
  (:meth:`~sasaki.bvp.instance.Instance.toward`).  For long horizons with
  fast data the free motion is close to the solution where every flat guess
  is far from it: the curve spins the way the data spin.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from .instance import Instance, free_motion
from .shooting import Iterate
from .stages import Stage

__all__ = ["ARCLENGTH_PATHS", "DataPath", "Family", "FreeMotionPath", "PATHS"]


class Family(NamedTuple):
    """``instance(s)`` for ``s in [0, 1]`` (``instance(1.0)`` is the data) and an iterate
    solving ``instance(0.0)``, or ``None`` (then the flat guess of each instance)."""

    instance: Callable[[float], Instance]
    start: Iterate | None


@dataclass(frozen=True)
class DataPath:
    """``s -> (rotation scale, velocity-data scale, inertia parameter)``
    (:meth:`~sasaki.bvp.level.Context.instance`)."""

    scales: Callable[[float], tuple[float, float, float]]

    def begin(self, ctx, rung) -> Family:
        def instance(s: float) -> Instance:
            if s == 1.0:
                return ctx.full
            s_rot, s_vel, s_J = self.scales(s)
            # the inertia is only interpolated: J(s) outside [0, 1] need not be SPD (a
            # pseudo-arclength corrector may step past either end)
            return ctx.instance(s_rot, s_vel, min(1.0, max(0.0, s_J)))

        return Family(instance, None)


@dataclass(frozen=True)
class FreeMotionPath:
    """From the free motion's end state to the data (the module docstring)."""

    def begin(self, ctx, rung) -> Family | None:
        return self.of(ctx.full, rung.M, rung.n, ctx.opts.method, ctx.budget)

    @staticmethod
    def of(inst: Instance, M: int, n: int, method: str, budget=None) -> Family | None:
        """The family from the free motion to ``inst`` (``None``: the coarse steps
        cannot integrate the free motion); :func:`~sasaki.bvp.instance.free_motion`
        refuses it over the memory limit or ``budget``."""
        it, y = free_motion(inst, M, n, method, budget)
        if not (np.isfinite(y).all() and all(np.isfinite(v).all() for v in it.nodes)):
            return None
        R_f, Om_f = inst.spec.G.element(y).copy(), y[inst.spec.state["W0"]].copy()
        return Family(lambda s: inst if s == 1.0 else inst.toward(R_f, Om_f, s), it)


def _rotation_then_velocity(s: float) -> tuple[float, float, float]:
    return min(1.0, 2.0 * s), max(0.0, 2.0 * s - 1.0), 1.0


def _velocity_then_rotation(s: float) -> tuple[float, float, float]:
    return max(0.0, 2.0 * s - 1.0), min(1.0, 2.0 * s), 1.0


class Path(Protocol):
    """A continuation family's maker: ``begin(ctx, rung)``, ``None`` when it does not
    apply to the data."""

    def begin(self, ctx: Any, rung: Any) -> Family | None: ...


# natural-parameter paths, in ladder order.  A fold of one path (the s = 1 solution on
# another branch of its family) is often absent from the others.
PATHS: dict[Stage, Path] = {
    Stage.CONTINUATION_FREE_MOTION: FreeMotionPath(),
    Stage.CONTINUATION_INERTIA: DataPath(lambda s: (1.0, 1.0, s)),
    Stage.CONTINUATION_DATA: DataPath(lambda s: (s, s, 1.0)),
    Stage.CONTINUATION_DATA_INERTIA: DataPath(lambda s: (s, s, s)),
    Stage.CONTINUATION_ROTATION_VELOCITY: DataPath(_rotation_then_velocity),
    Stage.CONTINUATION_VELOCITY_ROTATION: DataPath(_velocity_then_rotation),
}
# pseudo-arclength paths: the families whose folds the natural paths met most
ARCLENGTH_PATHS: dict[Stage, Path] = {
    Stage.ARCLENGTH_FREE_MOTION: PATHS[Stage.CONTINUATION_FREE_MOTION],
    Stage.ARCLENGTH_INERTIA: PATHS[Stage.CONTINUATION_INERTIA],
    Stage.ARCLENGTH_DATA_INERTIA: PATHS[Stage.CONTINUATION_DATA_INERTIA],
}
