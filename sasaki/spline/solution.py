"""The piecewise solution of :func:`sasaki.solve_spline`: a BVP solution with knots."""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, cast

import numpy as np

from sasaki.bvp.solution import BVPSolution
from sasaki.bvp.stages import Stage, StageRecord
from sasaki.solution_io import read_solution, write_solution

__all__ = ["SplineSolution", "load_spline"]


class SplineSolution(BVPSolution):
    """A converged spline: the interface of :class:`sasaki.bvp.BVPSolution` plus its knots.

    ``sol(t)``, ``sol.R(t)``, ``sol.field(name, t)``, ``sol.cost``, and the
    physical quantities ``sol.rotation(t)``, ``sol.angular_velocity(t)``,
    ``sol.angular_acceleration(t)``, ``sol.torque(t)``, ``sol.command(t, C=, K=)``
    as for a two-point solution (at a knot the state is the right-hand one: the top jet
    may jump there); ``sol.knots`` (N+1,), ``sol.waypoints`` (N+1, 3, 3),
    ``sol.velocities`` (N+1, 3; NaN rows where free), ``sol.starts`` and
    ``sol.finals`` (N, n): the states at the start and at the end of every
    segment, and ``sol.jumps`` (N-1, m, 3): every jet's jump
    ``W_k(t_i+) - W_k(t_i-)`` at each interior knot (``[W_k]`` in row ``k``).

    On SE(3) and SE(2) (``sol.group``): ``sol.waypoints`` the poses (N+1, k, k), the
    jets twists of ``d`` components (``sol.velocities`` (N+1, d), ``sol.jumps``
    (N-1, m, d)), and ``sol.pose(t)``, ``sol.rotation(t)``, ``sol.translation(t)``,
    ``sol.twist(t)`` as for a two-point solution on that group; the file records the
    group.
    """

    def __init__(self, problem, params, knots, waypoints, velocities, ends, trajectory,
                 history, info, starts, ends_states, stages=(), group="SO3"):
        knots = np.asarray(knots, float)
        data = {"T": float(knots[-1] - knots[0]), "R0": waypoints[0], "RT": waypoints[-1],
                "Omega0": trajectory.field("W0", knots[0]),
                "OmegaT": trajectory.field("W0", knots[-1])}
        if problem == "quintic_tension":
            data.update(W1_0=ends["W1_0"], W1_T=ends["W1_T"])
        super().__init__(problem, params, data, trajectory, len(history), history, info,
                         stages=stages, group=group)
        self.knots = knots
        self.waypoints = np.asarray(waypoints, float)
        self.velocities = np.asarray(velocities, float)
        self.ends = {k: np.asarray(v, float) for k, v in ends.items()}
        self.starts = np.asarray(starts, float)  # (N, n): segment starts (right states)
        self.finals = np.asarray(ends_states, float)  # (N, n): segment ends (left states)

    def __repr__(self):
        return (f"<SplineSolution {self.problem} through {len(self.knots)} waypoints "
                f"cost={self.cost:.6g} residual={self.residual:.2e}>")

    @property
    def jumps(self) -> np.ndarray:
        """``(N-1, m, d)``: ``W_k(t_i+) - W_k(t_i-)`` at each interior knot."""
        nm, k = self.spec.n_mat, self.spec.dim
        d = self.starts[1:, nm:] - self.finals[:-1, nm:]
        # explicit jet count: a one-segment spline has (0, m, d), not a reshape error
        return d.reshape(d.shape[0], d.shape[1] // k, k)

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` atomically, with the metadata of every solution
        (:func:`sasaki.solution_io.write_solution`); :func:`load_spline` reads it back."""
        extra = {"knots": self.knots, "waypoints": self.waypoints,
                 "velocities": self.velocities, "starts": self.starts, "finals": self.finals,
                 **{f"end_{k}": v for k, v in self.ends.items()}}
        return write_solution(path, self, "sasaki.SplineSolution", extra)

    @classmethod
    def load(cls, path: str | Path, system: Any = None,
             backend: str = "auto") -> SplineSolution:
        """:func:`load_spline`."""
        return load_spline(path, system=system, backend=backend)


def load_spline(path: str | Path, system: Any = None, backend: str = "auto") -> SplineSolution:
    """Load a :class:`SplineSolution` written by :meth:`SplineSolution.save`."""
    from sasaki.integration import Trajectory

    meta, a, system, params = read_solution(path, "sasaki.SplineSolution", "spline solution",
                                            system, backend)
    traj = Trajectory(system.bind(**params), a["t"], a["states"], meta.get("method", "rk8"))
    ends = {k[4:]: a[k] for k in a if k.startswith("end_")}
    stages = tuple(_stage(d) for d in meta.get("stages", ()))
    return SplineSolution(meta["problem"], params, a["knots"], a["waypoints"], a["velocities"],
                          ends, traj, a["residual_history"].tolist(), meta["info"], a["starts"],
                          a["finals"], stages=stages, group=meta.get("group", "SO3"))


def _stage(d: dict) -> StageRecord:
    """A spline's stage record from JSON: a spline route (:class:`SplineStage`)."""
    from .rescue import SplineStage

    rec = StageRecord.from_json(dict(d, stage=Stage.NEWTON.value))
    # a spline route in the record's stage field, as solve_spline records it
    return dataclasses.replace(rec, stage=cast(Any, SplineStage(d["stage"])))
